#version 460
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_vote : require
// Shades one band of the frame: every light applied to every pixel.

#include "shading.glsl"

const uint INTERLEAVE = 64u;

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly restrict buffer GBuffer { GpuPixel pixels[]; };
layout(set = 0, binding = 1) uniform samplerBuffer light_texels;
layout(std430, set = 0, binding = 2) readonly restrict buffer Materials { GpuMaterial materials[]; };
layout(std430, set = 0, binding = 3) writeonly restrict buffer Color { vec4 color[]; };
layout(std430, set = 0, binding = 4) writeonly restrict buffer Aovs { GpuAov aovs[]; };
// With FLAG_CULLED: each tile's TileInfo and the light lists (cull.comp).
layout(set = 0, binding = 5) uniform usamplerBuffer tile_info;
layout(set = 0, binding = 6) uniform usamplerBuffer tile_lights;
layout(std430, set = 0, binding = 7) restrict buffer Partial { GpuSums partial[]; };

layout(push_constant) uniform Push { ShadeConstants pc; };

// Lights are read as RGBA32F texels, four per GpuLight (see types.glsl),
// rather than from a storage buffer: lavapipe loads storage-buffer data one
// lane at a time, while a texel fetch is one vector gather per texel.
GpuLight fetch_light(uint k) {
    vec4 t0 = texelFetch(light_texels, int(4u * k));
    vec4 t1 = texelFetch(light_texels, int(4u * k + 1u));
    vec4 t2 = texelFetch(light_texels, int(4u * k + 2u));
    vec4 t3 = texelFetch(light_texels, int(4u * k + 3u));
    return GpuLight(t0.xyz, floatBitsToUint(t0.w), t1.xyz, t1.w, t2.xyz, t2.w, t3.x, floatBitsToUint(t3.y), t3.z,
                    floatBitsToUint(t3.w));
}

// Applies ADD(light, s, sums) to the lights INDEX for k in [LO, HI), where
// INDEX is an expression in k: two lights an iteration, into two sums. The
// two dependency chains overlap on a CPU driver (lavapipe: 1.3x on
// unculled points); a GPU hides the latency anyway.
#define APPLY_LIGHTS(LO, HI, INDEX, ADD)                                   \
    {                                                                      \
        Sums odd_ = Sums(vec3(0.0), vec3(0.0), 0u);                        \
        uint k0_ = (LO);                                                   \
        for (; k0_ + 1u < (HI); k0_ += 2u) {                               \
            { uint k = k0_; ADD(fetch_light(INDEX), s, sums); }            \
            { uint k = k0_ + 1u; ADD(fetch_light(INDEX), s, odd_); }       \
        }                                                                  \
        if (k0_ < (HI)) {                                                  \
            uint k = k0_;                                                  \
            ADD(fetch_light(INDEX), s, sums);                              \
        }                                                                  \
        sums.diffuse += odd_.diffuse;                                      \
        sums.specular += odd_.specular;                                    \
        sums.count += odd_.count;                                          \
    }

// The part [x, y) of a run of `n` slots starting at `slot` that lies in
// this dispatch's window.
uvec2 window(uint slot, uint n) {
    uint lo = clamp(pc.window_begin, slot, slot + n) - slot;
    uint hi = clamp(pc.window_end, slot, slot + n) - slot;
    return uvec2(lo, hi);
}

void main() {
    // Workgroups are visited interleaved: group g shades tile
    // (g % INTERLEAVE) * tile_stride + g / INTERLEAVE. A CPU driver such as
    // lavapipe hands each thread a contiguous run of workgroups, and
    // neighbouring tiles cost alike (sky is cheap, geometry is not), so in
    // plain order one core idles while the other shades the ground.
    uint tiles_x = (pc.width + 7u) / 8u;
    uint group = gl_WorkGroupID.x;
    uint tile = (group % INTERLEAVE) * pc.tile_stride + group / INTERLEAVE;
    if (tile >= pc.tile_count) {
        return; // the whole workgroup: uniform
    }
    uvec2 xy = uvec2(tile % tiles_x, tile / tiles_x) * 8u + gl_LocalInvocationID.xy;
    bool inside = xy.x < pc.width && xy.y < pc.rows;
    uint i = min(xy.y, pc.rows - 1u) * pc.width + min(xy.x, pc.width - 1u);
    GpuPixel px = pixels[i];

    float len = length(px.normal);
    bool covered = inside && len >= 1e-6;
    GpuMaterial m = materials[min(px.material, pc.material_count - 1u)];
    Surface s;
    s.p = px.position;
    s.n = covered ? px.normal / len : vec3(0.0, 0.0, 1.0);
    s.v = pc.camera_kind == CAMERA_PERSPECTIVE ? normalize(pc.camera - s.p) : pc.camera;
    s.ndotv = dot(s.n, s.v);
    s.exponent = m.exponent;

    Sums sums = Sums(vec3(0.0), vec3(0.0), 0u);
    if ((pc.flags & FLAG_FIRST_WINDOW) == 0u && inside) {
        GpuSums p = partial[i];
        sums = Sums(p.diffuse, p.specular, p.count);
    }
    // A subgroup with no covered pixel skips the lights.
    if (subgroupAny(covered)) {
        // The pixel's lights form one sequence: directional, point and spot
        // lights applied to every pixel, then the tile's listed points and
        // spots. This dispatch applies the part inside its window, so no
        // invocation loops more than lavapipe's 65535 times (its guard
        // against hangs stops any longer loop early, silently).
        uint end_directional = pc.directional_count;
        uint end_point = end_directional + pc.point_count;
        bool culled = (pc.flags & FLAG_CULLED) != 0u;
        uvec4 info = culled ? texelFetch(tile_info, int(tile)) : uvec4(0u, 0u, 0u, 1u);
        bool all_ranged = info.w != 0u;
        uint ranged_end = pc.ranged_begin + pc.ranged_points + pc.ranged_spots;
        uint point_stop = all_ranged ? end_point : pc.ranged_begin;
        uint spot_start = all_ranged ? end_point : ranged_end;
        uint listed_points = all_ranged ? 0u : info.y;
        uint listed_spots = all_ranged ? 0u : info.z;

        uint slot = 0u;
        uvec2 w = window(slot, end_directional);
        for (uint k = w.x; k < w.y; ++k) {
            add_directional(fetch_light(k), s, sums);
        }
        slot += end_directional;
        w = window(slot, point_stop - end_directional);
        APPLY_LIGHTS(w.x, w.y, end_directional + k, add_point)
        slot += point_stop - end_directional;
        w = window(slot, pc.light_count - spot_start);
        APPLY_LIGHTS(w.x, w.y, spot_start + k, add_spot)
        slot += pc.light_count - spot_start;
        w = window(slot, listed_points);
        APPLY_LIGHTS(w.x, w.y, texelFetch(tile_lights, int(info.x + k)).x, add_point)
        slot += listed_points;
        w = window(slot, listed_spots);
        APPLY_LIGHTS(w.x, w.y, texelFetch(tile_lights, int(info.x + listed_points + k)).x, add_spot)
    }
    if (!inside) {
        return;
    }
    if ((pc.flags & FLAG_LAST_WINDOW) == 0u) {
        partial[i] = GpuSums(sums.diffuse, sums.count, sums.specular, 0u);
        return;
    }
    if (!covered) {
        color[i] = vec4(pc.background, 0.0);
        if ((pc.flags & FLAG_AOVS) != 0u) {
            aovs[i] = GpuAov(vec3(0.0), 0u, vec3(0.0), 0u, vec3(0.0), 0u);
        }
        return;
    }
    vec3 ambient = m.ka * (pc.ambient * m.ambient);
    vec3 diffuse = m.kd * (m.diffuse * sums.diffuse);
    vec3 specular = m.ks * (m.specular * sums.specular);
    color[i] = vec4(ambient + diffuse + specular, 1.0);
    if ((pc.flags & FLAG_AOVS) != 0u) {
        aovs[i] = GpuAov(ambient, sums.count, diffuse, 0u, specular, 0u);
    }
}
