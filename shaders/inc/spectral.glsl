// The end of a spectral frame's pixel (docs/spectral.md, "On the GPU"):
// Smits' upsampling of per-pixel RGB colours, the band values, and their
// conversion through the CIE observer to XYZ and linear sRGB. Include in
// shade.comp after its bindings and the per-band sums `sd` and `ss`.

#ifndef VKSHADE_SPECTRAL_GLSL
#define VKSHADE_SPECTRAL_GLSL

// Texel t of row `row` of the frame's spectral constants (SD_*).
vec4 spectral_row(uint row, uint t) {
    return texelFetch(spectral_data, int(row * SPECTRUM_TEXELS + t));
}

// Smits' upsampling of `rgb` at band texel t: the weights of his seven
// basis spectra (white, cyan, magenta, yellow, red, green, blue) applied
// to their values there.
vec4 smits(vec3 rgb, uint t) {
    float r = rgb.r, g = rgb.g, b = rgb.b;
    float w[7] = float[7](0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    if (r <= g && r <= b) {
        w[0] = r;
        if (g <= b) { w[1] = g - r; w[6] = b - g; } else { w[1] = b - r; w[5] = g - b; }
    } else if (g <= r && g <= b) {
        w[0] = g;
        if (r <= b) { w[2] = r - g; w[6] = b - r; } else { w[2] = b - g; w[4] = r - b; }
    } else {
        w[0] = b;
        if (r <= g) { w[3] = r - b; w[5] = g - r; } else { w[3] = g - b; w[4] = r - g; }
    }
    vec4 out_ = vec4(0.0);
    [[unroll]] for (uint k = 0u; k < 7u; ++k) {
        out_ += w[k] * spectral_row(SD_SMITS + k, t);
    }
    return out_;
}

// Pixel i (the invocation's pixel j) of a spectral frame: its sums kept
// for the next window, or its bands, RGB and AOVs written.
void shade_spectral(uint i, uint j, bool covered, uint material, uint count) {
    if ((pc.flags & FLAG_LAST_WINDOW) == 0u) {
        partial[i] = GpuSums(vec3(0.0), count, vec3(0.0), 0u);
        uint at = PARTIAL_SPECTRA * SPECTRUM_TEXELS * i;
        [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {
            partial_spectrum[at + t] = sd[j * TS + t];
            partial_spectrum[at + SPECTRUM_TEXELS + t] = ss[j * TS + t];
            if (FRESNEL) {
                partial_spectrum[at + 2u * SPECTRUM_TEXELS + t] = sf[j * TS + t];
            }
        }
        return;
    }
    if (!covered) {
        [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {
            spectrum[i * SPECTRUM_TEXELS + t] = spectral_row(SD_BACKGROUND, t);
        }
        color[i] = vec4(pc.background, 0.0);
        if (AOVS) {
            aovs[i] = GpuAov(vec3(0.0), 0u, vec3(0.0), 0u, vec3(0.0), 0u);
        }
        return;
    }
    uint row = SD_MATERIALS + SD_ROWS_PER_MATERIAL * material;
    GpuMaterial m = fetch_material(material);
    vec3 albedo = fetch_albedo(i);
    vec3 gloss = fetch_gloss(i);
    vec3 xyz_a = vec3(0.0), xyz_d = vec3(0.0), xyz_s = vec3(0.0);
    [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {
        vec4 kd_diffuse = (pc.flags & FLAG_ALBEDO) != 0u
                              ? m.kd * smits(albedo, t)
                              : spectral_row(row, t);
        vec4 ks_specular = (pc.flags & FLAG_GLOSS) != 0u
                               ? m.ks * smits(gloss, t)
                               : spectral_row(row + 1u, t);
        vec4 ambient = spectral_row(row + 2u, t);
        vec4 diffuse = kd_diffuse * sd[j * TS + t];
        // With the Principled Fresnel, F = f0 (1 - F_H) + F_H per band.
        vec4 spec_sum = ss[j * TS + t];
        if (FRESNEL) {
            vec4 f0 = spectral_row(row + 3u, t);
            spec_sum = f0 * (spec_sum - sf[j * TS + t]) + sf[j * TS + t];
        }
        vec4 specular = ks_specular * spec_sum;
        spectrum[i * SPECTRUM_TEXELS + t] = ambient + diffuse + specular;
        vec4 cx = spectral_row(SD_CMF + 0u, t);
        vec4 cy = spectral_row(SD_CMF + 1u, t);
        vec4 cz = spectral_row(SD_CMF + 2u, t);
        xyz_a += vec3(dot(ambient, cx), dot(ambient, cy), dot(ambient, cz));
        xyz_d += vec3(dot(diffuse, cx), dot(diffuse, cy), dot(diffuse, cz));
        xyz_s += vec3(dot(specular, cx), dot(specular, cy), dot(specular, cz));
    }
    vec3 a = XYZ_TO_SRGB * xyz_a, d = XYZ_TO_SRGB * xyz_d, sp = XYZ_TO_SRGB * xyz_s;
    color[i] = vec4(XYZ_TO_SRGB * (xyz_a + xyz_d + xyz_s), 1.0);
    if (AOVS) {
        aovs[i] = GpuAov(a, count, d, 0u, sp, 0u);
    }
}

#endif
