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
layout(constant_id = SPEC_PX) const uint PX = 1u;
// The light loops this pipeline has (LOOP_*). lavapipe runs the body of
// any loop at least once, even with no lights, so a frame's pipeline
// leaves out the loops it has no lights for.
layout(constant_id = SPEC_LOOPS) const uint LOOPS = 127u;
// Whether the AOVs are written (COUNT_LIGHTS goes with it).
layout(constant_id = SPEC_AOVS) const bool AOVS = true;
// The workgroup is TILE x (TILE / PX): the host sets its rows to TILE / PX.
layout(local_size_x = TILE, local_size_y_id = SPEC_WORKGROUP_ROWS, local_size_z = 1) in;

// Two texels per pixel: (position, material bits), (normal, 0).
layout(set = 0, binding = 0) uniform samplerBuffer pixel_texels;
layout(set = 0, binding = 1) uniform samplerBuffer light_texels;
layout(set = 0, binding = 2) uniform samplerBuffer material_texels;
layout(std430, set = 0, binding = 3) writeonly restrict buffer Color { vec4 color[]; };
layout(std430, set = 0, binding = 4) writeonly restrict buffer Aovs { GpuAov aovs[]; };
// Per tile (culled frames): the tile's TileInfo; the lists, each light's
// record copied, so that a tile's lights are read in order, with no index
// to look up first (src/gpu/cull/).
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

// Spectral mode (docs/spectral.md): SPECTRUM_TEXELS texels of four bands each
// per spectrum; 0 in RGB mode, where the bindings below are placeholders.
// A light's record carries the row of its spectrum in `color.x`; the
// geometry of a light-pixel pair is computed once and applied to every
// band.
layout(constant_id = SPEC_SPECTRUM_TEXELS) const uint SPECTRUM_TEXELS = 0u;
const bool SPECTRAL = SPECTRUM_TEXELS > 0u;
const uint TS = SPECTRAL ? SPECTRUM_TEXELS : 1u;
// Each light's c_L per band, SPECTRUM_TEXELS texels a light.
layout(set = 0, binding = 10) uniform samplerBuffer light_spectra;
// The frame's spectral constants, each SPECTRUM_TEXELS texels: x̄, ȳ, z̄ (the
// bands' weights in X, Y, Z), Smits' seven basis spectra, the background;
// then per material k_d C_d, k_s C_s, k_a (C_a o I_a), f0.
layout(set = 0, binding = 11) uniform samplerBuffer spectral_data;
layout(std430, set = 0, binding = 12) writeonly restrict buffer Spectrum { vec4 spectrum[]; };
layout(std430, set = 0, binding = 13) restrict buffer PartialSpectrum { vec4 partial_spectrum[]; };

// The per-band sums of the invocation's pixels: pixel j's band texel t of
// sum(ndotl c_in) is sd[j * TS + t], of sum(spec c_in) ss[j * TS + t],
// and with the Principled Fresnel of sum(F_H spec c_in) sf[j * TS + t].
vec4 sd[PX * TS];
vec4 ss[PX * TS];
vec4 sf[FRESNEL ? PX * TS : 1u];
// The per-band sums a pixel carries between light windows.
const uint PARTIAL_SPECTRA = FRESNEL ? 3u : 2u;

layout(push_constant) uniform Push { ShadeConstants pc; };

#include "fetch.glsl"
#include "loops.glsl"
#include "spectral.glsl"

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
        GpuPixel pixel = fetch_pixel(i);
        float len = length(pixel.normal);
        covered[j] = x < pc.width && y < pc.rows && len >= EMPTY_NORMAL_LENGTH;
        any_covered = any_covered || covered[j];
        material[j] = min(pixel.material, pc.material_count - 1u);
        vec3 n = covered[j] ? pixel.normal / len : vec3(0.0, 0.0, 1.0);
        vec3 v = pc.camera_kind == CAMERA_PERSPECTIVE ? normalize(pc.camera - pixel.position)
                                                      : pc.camera;
        s[j] = surface_at(pixel.position, n, v, fetch_material(material[j]));
        sums[j] = Sums(vec3(0.0), vec3(0.0), 0u);
        if (SPECTRAL) {
            [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {
                sd[j * TS + t] = vec4(0.0);
                ss[j * TS + t] = vec4(0.0);
                if (FRESNEL) {
                    sf[j * TS + t] = vec4(0.0);
                }
            }
        }
        if ((pc.flags & FLAG_FIRST_WINDOW) == 0u && x < pc.width && y < pc.rows) {
            GpuSums p = partial[y * pc.width + x];
            sums[j] = Sums(p.diffuse, p.specular, p.count);
            if (SPECTRAL) {
                uint at = PARTIAL_SPECTRA * SPECTRUM_TEXELS * (y * pc.width + x);
                [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {
                    sd[j * TS + t] = partial_spectrum[at + t];
                    ss[j * TS + t] = partial_spectrum[at + SPECTRUM_TEXELS + t];
                    if (FRESNEL) {
                        sf[j * TS + t] = partial_spectrum[at + 2u * SPECTRUM_TEXELS + t];
                    }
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
        uint slot = 0u;
        if (!SPECTRAL) {
            LIGHT_RUNS(RGB_RUN)
        } else {
            LIGHT_RUNS(SPECTRAL_RUN)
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
            GpuMaterial m = fetch_material(material[j]);
            vec3 ambient = m.ka_ambient;
            vec3 kd_diffuse = m.kd_diffuse;
            vec3 ks_specular = m.ks_specular;
            if ((pc.flags & FLAG_ALBEDO) != 0u) {
                kd_diffuse = m.kd * fetch_albedo(i);
            }
            if ((pc.flags & FLAG_GLOSS) != 0u) {
                ks_specular = m.ks * fetch_gloss(i);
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
