#version 460
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_EXT_control_flow_attributes : require
// Shades one band of the frame: each workgroup one 8x8 tile, each
// invocation a column of PX pixels of it, every light the pixel takes
// applied to it.

#include "shading.glsl"

// Pixels one invocation shades (1, 2, 4 or 8), chosen per device: on a
// CPU driver several pixels share each light's fetch and the loop's
// overhead; a GPU prefers one.
layout(constant_id = 1) const uint PX = 1u;
// The light loops this pipeline has (LOOP_*). lavapipe runs the body of
// any loop at least once, even with no lights, so a frame's pipeline
// leaves out the loops it has no lights for.
layout(constant_id = 2) const uint LOOPS = 127u;
// Whether the AOVs are written (constant_id 4, COUNT_LIGHTS, goes with it).
layout(constant_id = 5) const bool AOVS = true;
// The workgroup is TILE x (TILE / PX): the host sets id 3 to TILE / PX.
layout(local_size_x = 8, local_size_y_id = 3, local_size_z = 1) in;

// Two texels per pixel: (position, material bits), (normal, 0).
layout(set = 0, binding = 0) uniform samplerBuffer pixel_texels;
layout(set = 0, binding = 1) uniform samplerBuffer light_texels;
layout(set = 0, binding = 2) uniform samplerBuffer material_texels;
layout(std430, set = 0, binding = 3) writeonly restrict buffer Color { vec4 color[]; };
layout(std430, set = 0, binding = 4) writeonly restrict buffer Aovs { GpuAov aovs[]; };
// Per tile (culled frames): the tile's TileInfo; the lists, each light's
// record copied, so that a tile's lights are read in order, with no index
// to look up first (src/gpu/cull.rs).
layout(set = 0, binding = 5) uniform usamplerBuffer tile_info;
layout(set = 0, binding = 6) uniform samplerBuffer tile_lights;
layout(std430, set = 0, binding = 7) restrict buffer Partial { GpuSums partial[]; };
// The band's tiles that have a covered pixel; the host fills the others
// with the background.
layout(set = 0, binding = 8) uniform usamplerBuffer occupied_tiles;
// Per pixel, where the G-buffer has them (FLAG_ALBEDO, FLAG_GLOSS): the
// diffuse colour, then the specular colour, in place of the material's.
// Read once a pixel, after the lights.
layout(set = 0, binding = 9) uniform samplerBuffer pixel_colors;

// Spectral mode (docs/spectral.md): BAND_TEXELS texels of four bands each
// per spectrum; 0 in RGB mode, where the bindings below are placeholders.
// A light's record carries the row of its spectrum in `color.x`; the
// geometry of a light-pixel pair is computed once and applied to every
// band.
layout(constant_id = 6) const uint BAND_TEXELS = 0u;
const bool SPECTRAL = BAND_TEXELS > 0u;
const uint TS = SPECTRAL ? BAND_TEXELS : 1u;
// Each light's c_L per band, BAND_TEXELS texels a light.
layout(set = 0, binding = 10) uniform samplerBuffer light_spectra;
// The frame's spectral constants, each BAND_TEXELS texels: x̄, ȳ, z̄ (the
// bands' weights in X, Y, Z), Smits' seven basis spectra, the background;
// then per material k_d C_d, k_s C_s, k_a (C_a o I_a).
layout(set = 0, binding = 11) uniform samplerBuffer spectral_data;
layout(std430, set = 0, binding = 12) writeonly restrict buffer Spectrum { vec4 spectrum[]; };
layout(std430, set = 0, binding = 13) restrict buffer PartialSpectrum { vec4 partial_spectrum[]; };

const uint SD_CMF = 0u;
const uint SD_SMITS = 3u;
const uint SD_BACKGROUND = 10u;
const uint SD_MATERIALS = 11u;

// The per-band sums of the invocation's pixels: pixel j's band texel t of
// sum(ndotl c_in) is sd[j * TS + t], of sum(spec c_in) ss[j * TS + t].
vec4 sd[PX * TS];
vec4 ss[PX * TS];

layout(push_constant) uniform Push { ShadeConstants pc; };

// Everything is read through texel buffers: lavapipe loads storage-buffer
// data one lane and one component at a time, while a texel fetch is one
// gather per texel.
GpuPoint fetch_listed_point(uint t) {
    vec4 a = texelFetch(tile_lights, int(t));
    vec4 b = texelFetch(tile_lights, int(t + 1u));
    return GpuPoint(a.xyz, a.w, b.xyz, b.w);
}

GpuSpot fetch_listed_spot(uint t) {
    vec4 a = texelFetch(tile_lights, int(t));
    vec4 b = texelFetch(tile_lights, int(t + 1u));
    vec4 c = texelFetch(tile_lights, int(t + 2u));
    return GpuSpot(a.xyz, a.w, b.xyz, b.w, c.xyz, c.w);
}

GpuDirectional fetch_directional(uint t) {
    vec4 a = texelFetch(light_texels, int(t));
    vec4 b = texelFetch(light_texels, int(t + 1u));
    return GpuDirectional(a.xyz, a.w, b.xyz, 0.0);
}

GpuPoint fetch_point(uint t) {
    vec4 a = texelFetch(light_texels, int(t));
    vec4 b = texelFetch(light_texels, int(t + 1u));
    return GpuPoint(a.xyz, a.w, b.xyz, b.w);
}

// A plain pair record, as two point lights.
void fetch_point_pair(uint t, out GpuPoint l0, out GpuPoint l1) {
    vec4 a = texelFetch(light_texels, int(t));
    vec4 b = texelFetch(light_texels, int(t + 1u));
    vec4 c = texelFetch(light_texels, int(t + 2u));
    l0 = GpuPoint(a.xyz, 0.0, vec3(a.w, b.xy), 1.0);
    l1 = GpuPoint(vec3(b.zw, c.x), 0.0, c.yzw, 1.0);
}

GpuSpot fetch_spot(uint t) {
    vec4 a = texelFetch(light_texels, int(t));
    vec4 b = texelFetch(light_texels, int(t + 1u));
    vec4 c = texelFetch(light_texels, int(t + 2u));
    return GpuSpot(a.xyz, a.w, b.xyz, b.w, c.xyz, c.w);
}

// The part [x, y) of a run of `n` pairs starting at `slot` of the pixel's
// sequence that lies in this dispatch's window.
uvec2 window(uint slot, uint n) {
    uint lo = clamp(pc.window_begin, slot, slot + n) - slot;
    uint hi = clamp(pc.window_end, slot, slot + n) - slot;
    return uvec2(lo, hi);
}

// Applies pairs [w.x, w.y) of a run of N pairs at `slot` of the pixel's
// sequence, then moves `slot` past the run: OFFSETS (an expression in the
// pair index q) gives the pair's two texel offsets, FETCH reads a LIGHT,
// ADD adds a pair to each of the invocation's pixels. A do-while, since
// lavapipe runs a top-tested loop's body once more, masked, at its end.
#define APPLY_PAIRS(N, OFFSETS, LIGHT, FETCH, ADD)                \
    APPLY(N, LIGHT, uvec2 o = OFFSETS; a = FETCH(o.x); b = FETCH(o.y), ADD)

// The same for a run of pair records: FETCH_PAIR(q, a, b) reads pair q.
#define APPLY(N, LIGHT, FETCH_PAIR, ADD)                          \
    {                                                             \
        uvec2 w = window(slot, N);                                \
        if (w.x < w.y) {                                          \
            uint q = w.x;                                         \
            do {                                                  \
                LIGHT a, b;                                       \
                FETCH_PAIR;                                       \
                [[unroll]] for (uint j = 0u; j < PX; ++j) {       \
                    ADD(a, b, s[j], sums[j]);                     \
                }                                                 \
                q += 1u;                                          \
            } while (q < w.y);                                    \
        }                                                         \
    }                                                             \
    slot += N;

// The spectral APPLY: the pair's weights at each pixel first, then each
// band texel of the two lights' spectra fetched once and added to every
// pixel's sums.
#define APPLY_SPECTRAL(N, LIGHT, FETCH_PAIR, WEIGHTS, PLAIN)                   \
    {                                                                          \
        uvec2 w = window(slot, N);                                             \
        if (w.x < w.y) {                                                       \
            uint q = w.x;                                                      \
            do {                                                               \
                LIGHT a, b;                                                    \
                FETCH_PAIR;                                                    \
                vec4 wt[PX];                                                   \
                [[unroll]] for (uint j = 0u; j < PX; ++j) {                    \
                    uint c0, c1;                                               \
                    WEIGHTS(a, s[j], PLAIN, wt[j].x, wt[j].y, c0);             \
                    WEIGHTS(b, s[j], PLAIN, wt[j].z, wt[j].w, c1);             \
                    if (COUNT_LIGHTS) {                                        \
                        sums[j].count += c0 + c1;                              \
                    }                                                          \
                }                                                              \
                uint ra = uint(a.color.x) * BAND_TEXELS;                       \
                uint rb = uint(b.color.x) * BAND_TEXELS;                       \
                [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {           \
                    vec4 la = texelFetch(light_spectra, int(ra + t));          \
                    vec4 lb = texelFetch(light_spectra, int(rb + t));          \
                    [[unroll]] for (uint j = 0u; j < PX; ++j) {                \
                        sd[j * TS + t] += wt[j].x * la + wt[j].z * lb;         \
                        ss[j * TS + t] += wt[j].y * la + wt[j].w * lb;         \
                    }                                                          \
                }                                                              \
                q += 1u;                                                       \
            } while (q < w.y);                                                 \
        }                                                                      \
    }                                                                          \
    slot += N;

#define APPLY_PAIRS_SPECTRAL(N, OFFSETS, LIGHT, FETCH, WEIGHTS, PLAIN)         \
    APPLY_SPECTRAL(N, LIGHT, uvec2 o = OFFSETS; a = FETCH(o.x); b = FETCH(o.y), WEIGHTS, PLAIN)

// CIE XYZ to linear sRGB (IEC 61966-2-1; src/spectral/mod.rs has the
// same matrix), column-major.
const mat3 XYZ_TO_SRGB = mat3(3.2404542, -0.9692660, 0.0556434,
                              -1.5371385, 1.8760108, -0.2040259,
                              -0.4985314, 0.0415560, 1.0572252);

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
        out_ += w[k] * texelFetch(spectral_data, int((SD_SMITS + k) * BAND_TEXELS + t));
    }
    return out_;
}

// Pixel i (the invocation's pixel j) of a spectral frame: its sums kept
// for the next window, or its bands, RGB and AOVs written.
void shade_spectral(uint i, uint j, bool covered, uint material, uint count) {
    if ((pc.flags & FLAG_LAST_WINDOW) == 0u) {
        partial[i] = GpuSums(vec3(0.0), count, vec3(0.0), 0u);
        uint at = 2u * BAND_TEXELS * i;
        [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {
            partial_spectrum[at + t] = sd[j * TS + t];
            partial_spectrum[at + BAND_TEXELS + t] = ss[j * TS + t];
        }
        return;
    }
    if (!covered) {
        [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {
            spectrum[i * BAND_TEXELS + t] =
                texelFetch(spectral_data, int(SD_BACKGROUND * BAND_TEXELS + t));
        }
        color[i] = vec4(pc.background, 0.0);
        if (AOVS) {
            aovs[i] = GpuAov(vec3(0.0), 0u, vec3(0.0), 0u, vec3(0.0), 0u);
        }
        return;
    }
    uint m = SD_MATERIALS * BAND_TEXELS + 3u * BAND_TEXELS * material;
    float kd = texelFetch(material_texels, int(3u * material + 1u)).w;
    float ks = texelFetch(material_texels, int(3u * material + 2u)).w;
    vec3 albedo = texelFetch(pixel_colors, int(2u * i)).xyz;
    vec3 gloss = texelFetch(pixel_colors, int(2u * i + 1u)).xyz;
    vec3 xyz_a = vec3(0.0), xyz_d = vec3(0.0), xyz_s = vec3(0.0);
    [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {
        vec4 kd_diffuse = (pc.flags & FLAG_ALBEDO) != 0u
                              ? kd * smits(albedo, t)
                              : texelFetch(spectral_data, int(m + t));
        vec4 ks_specular = (pc.flags & FLAG_GLOSS) != 0u
                               ? ks * smits(gloss, t)
                               : texelFetch(spectral_data, int(m + BAND_TEXELS + t));
        vec4 ambient = texelFetch(spectral_data, int(m + 2u * BAND_TEXELS + t));
        vec4 diffuse = kd_diffuse * sd[j * TS + t];
        vec4 specular = ks_specular * ss[j * TS + t];
        spectrum[i * BAND_TEXELS + t] = ambient + diffuse + specular;
        vec4 cx = texelFetch(spectral_data, int((SD_CMF + 0u) * BAND_TEXELS + t));
        vec4 cy = texelFetch(spectral_data, int((SD_CMF + 1u) * BAND_TEXELS + t));
        vec4 cz = texelFetch(spectral_data, int((SD_CMF + 2u) * BAND_TEXELS + t));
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

void main() {
    // Workgroups are visited interleaved: group g shades occupied tile
    // (g % INTERLEAVE) * tile_stride + g / INTERLEAVE. A CPU driver such as
    // lavapipe hands each thread a contiguous run of workgroups, and
    // neighbouring tiles cost alike, so in plain order one core could idle
    // while the other shades the ground.
    uint group = gl_WorkGroupID.x;
    uint place = (group % INTERLEAVE) * pc.tile_stride + group / INTERLEAVE;
    if (place >= pc.tile_count) {
        return; // the whole workgroup: uniform
    }
    uint tile = texelFetch(occupied_tiles, int(place)).x;
    uvec2 origin = uvec2(tile % pc.tiles_x, tile / pc.tiles_x) * TILE;
    uint x = origin.x + gl_LocalInvocationID.x;
    uint y0 = origin.y + gl_LocalInvocationID.y * PX;

    Surface s[PX];
    Sums sums[PX];
    bool covered[PX];
    uint material[PX];
    bool any_covered = false;
    [[unroll]] for (uint j = 0u; j < PX; ++j) {
        uint y = y0 + j;
        uint i = min(y, pc.rows - 1u) * pc.width + min(x, pc.width - 1u);
        vec4 t0 = texelFetch(pixel_texels, int(2u * i));
        vec3 normal = texelFetch(pixel_texels, int(2u * i + 1u)).xyz;
        float len = length(normal);
        covered[j] = x < pc.width && y < pc.rows && len >= 1e-6;
        any_covered = any_covered || covered[j];
        material[j] = min(floatBitsToUint(t0.w), pc.material_count - 1u);
        s[j].p = t0.xyz;
        s[j].n = covered[j] ? normal / len : vec3(0.0, 0.0, 1.0);
        vec3 v = pc.camera_kind == CAMERA_PERSPECTIVE ? normalize(pc.camera - s[j].p) : pc.camera;
        s[j].ndotv = dot(s[j].n, v);
        s[j].m = SPECULAR_MODEL == SPECULAR_BLINN ? v : v - 2.0 * s[j].ndotv * s[j].n;
        s[j].exponent = texelFetch(material_texels, int(3u * material[j])).w;
        s[j].zero_pow = s[j].exponent == 0.0 ? 1.0 : 0.0;
        sums[j] = Sums(vec3(0.0), vec3(0.0), 0u);
        if (SPECTRAL) {
            [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {
                sd[j * TS + t] = vec4(0.0);
                ss[j * TS + t] = vec4(0.0);
            }
        }
        if ((pc.flags & FLAG_FIRST_WINDOW) == 0u && x < pc.width && y < pc.rows) {
            GpuSums p = partial[y * pc.width + x];
            sums[j] = Sums(p.diffuse, p.specular, p.count);
            if (SPECTRAL) {
                uint at = 2u * BAND_TEXELS * (y * pc.width + x);
                [[unroll]] for (uint t = 0u; t < BAND_TEXELS; ++t) {
                    sd[j * TS + t] = partial_spectrum[at + t];
                    ss[j * TS + t] = partial_spectrum[at + BAND_TEXELS + t];
                }
            }
        }
    }

    // A subgroup with no covered pixel skips the lights (on a GPU; a CPU
    // driver masks them instead).
    if (subgroupAny(any_covered)) {
        uvec4 info = (LOOPS & (LOOP_LISTED_POINTS | LOOP_LISTED_SPOTS)) != 0u
                         ? texelFetch(tile_info, int(tile))
                         : uvec4(0u);
        // Loops a pipeline leaves out have no pairs in its frames.
        uint slot = 0u;
        if (!SPECTRAL) {
            if ((LOOPS & LOOP_DIRECTIONAL) != 0u) {
                APPLY_PAIRS(pc.directional_pairs, pc.directional_texel + 4u * q + uvec2(0u, 2u),
                            GpuDirectional, fetch_directional, add_directional_pair)
            }
            if ((LOOPS & LOOP_PLAIN_POINTS) != 0u) {
                APPLY(pc.plain_point_pairs, GpuPoint,
                      fetch_point_pair(pc.plain_point_texel + 3u * q, a, b), add_plain_point_pair)
            }
            if ((LOOPS & LOOP_POINTS) != 0u) {
                APPLY_PAIRS(pc.point_pairs, pc.point_texel + 4u * q + uvec2(0u, 2u),
                            GpuPoint, fetch_point, add_point_pair)
            }
            if ((LOOPS & LOOP_PLAIN_SPOTS) != 0u) {
                APPLY_PAIRS(pc.plain_spot_pairs, pc.plain_spot_texel + 6u * q + uvec2(0u, 3u),
                            GpuSpot, fetch_spot, add_plain_spot_pair)
            }
            if ((LOOPS & LOOP_SPOTS) != 0u) {
                APPLY_PAIRS(pc.spot_pairs, pc.spot_texel + 6u * q + uvec2(0u, 3u),
                            GpuSpot, fetch_spot, add_spot_pair)
            }
            if ((LOOPS & LOOP_LISTED_POINTS) != 0u) {
                APPLY_PAIRS(info.y, info.x + 4u * q + uvec2(0u, 2u),
                            GpuPoint, fetch_listed_point, add_point_pair)
            }
            if ((LOOPS & LOOP_LISTED_SPOTS) != 0u) {
                APPLY_PAIRS(info.z, info.x + 4u * info.y + 6u * q + uvec2(0u, 3u),
                            GpuSpot, fetch_listed_spot, add_spot_pair)
            }
        } else {
            if ((LOOPS & LOOP_DIRECTIONAL) != 0u) {
                APPLY_PAIRS_SPECTRAL(pc.directional_pairs,
                                     pc.directional_texel + 4u * q + uvec2(0u, 2u), GpuDirectional,
                                     fetch_directional, directional_weights, true)
            }
            if ((LOOPS & LOOP_PLAIN_POINTS) != 0u) {
                APPLY_SPECTRAL(pc.plain_point_pairs, GpuPoint,
                               fetch_point_pair(pc.plain_point_texel + 3u * q, a, b),
                               point_weights, true)
            }
            if ((LOOPS & LOOP_POINTS) != 0u) {
                APPLY_PAIRS_SPECTRAL(pc.point_pairs, pc.point_texel + 4u * q + uvec2(0u, 2u),
                                     GpuPoint, fetch_point, point_weights, false)
            }
            if ((LOOPS & LOOP_PLAIN_SPOTS) != 0u) {
                APPLY_PAIRS_SPECTRAL(pc.plain_spot_pairs,
                                     pc.plain_spot_texel + 6u * q + uvec2(0u, 3u), GpuSpot,
                                     fetch_spot, spot_weights, true)
            }
            if ((LOOPS & LOOP_SPOTS) != 0u) {
                APPLY_PAIRS_SPECTRAL(pc.spot_pairs, pc.spot_texel + 6u * q + uvec2(0u, 3u),
                                     GpuSpot, fetch_spot, spot_weights, false)
            }
            if ((LOOPS & LOOP_LISTED_POINTS) != 0u) {
                APPLY_PAIRS_SPECTRAL(info.y, info.x + 4u * q + uvec2(0u, 2u), GpuPoint,
                                     fetch_listed_point, point_weights, false)
            }
            if ((LOOPS & LOOP_LISTED_SPOTS) != 0u) {
                APPLY_PAIRS_SPECTRAL(info.z, info.x + 4u * info.y + 6u * q + uvec2(0u, 3u),
                                     GpuSpot, fetch_listed_spot, spot_weights, false)
            }
        }
    }

    [[unroll]] for (uint j = 0u; j < PX; ++j) {
        uint y = y0 + j;
        if (x >= pc.width || y >= pc.rows) {
            continue;
        }
        uint i = y * pc.width + x;
        if (SPECTRAL) {
            shade_spectral(i, j, covered[j], material[j], sums[j].count);
            continue;
        }
        if ((pc.flags & FLAG_LAST_WINDOW) == 0u) {
            partial[i] = GpuSums(sums[j].diffuse, sums[j].count, sums[j].specular, 0u);
        } else if (!covered[j]) {
            color[i] = vec4(pc.background, 0.0);
            if (AOVS) {
                aovs[i] = GpuAov(vec3(0.0), 0u, vec3(0.0), 0u, vec3(0.0), 0u);
            }
        } else {
            uint m = 3u * material[j];
            vec4 m1 = texelFetch(material_texels, int(m + 1u));
            vec4 m2 = texelFetch(material_texels, int(m + 2u));
            vec3 ambient = m2.xyz;
            vec3 kd_diffuse = texelFetch(material_texels, int(m)).xyz;
            vec3 ks_specular = m1.xyz;
            if ((pc.flags & FLAG_ALBEDO) != 0u) {
                kd_diffuse = m1.w * texelFetch(pixel_colors, int(2u * i)).xyz;
            }
            if ((pc.flags & FLAG_GLOSS) != 0u) {
                ks_specular = m2.w * texelFetch(pixel_colors, int(2u * i + 1u)).xyz;
            }
            vec3 diffuse = kd_diffuse * sums[j].diffuse;
            vec3 specular = ks_specular * sums[j].specular;
            color[i] = vec4(ambient + diffuse + specular, 1.0);
            if (AOVS) {
                aovs[i] = GpuAov(ambient, sums[j].count, diffuse, 0u, specular, 0u);
            }
        }
    }
}
