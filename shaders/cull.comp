#version 460
// Builds one 8x8 tile's light list per invocation (see src/gpu/cull.rs).
//
// A light that reaches a pixel lies in that pixel's grid cell, since the
// host bins each light into every cell its sphere's box overlaps. So the
// tile gathers the distinct cells of its covered pixels, each with the box
// around the tile's pixels in it, and takes each light of those cells whose
// sphere touches that box. A light in several of the tile's cells is taken
// at the first cell whose box it touches. CULL_COUNT only counts;
// CULL_WRITE writes the lists at the offsets the host computed from the
// counts; both passes make the same decisions, in the same order.
//
// lavapipe stops any loop after 65535 iterations in all (a guard against
// hangs, counted per invocation), so the walk keeps a budget: a tile whose
// walk would exceed it is marked to fall back to every ranged light, which
// is slower but exact.

#include "types.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

// Two RGBA32F texels per GpuPixel: (position, material bits), (normal, pad).
layout(set = 0, binding = 0) uniform samplerBuffer pixel_texels;
layout(set = 0, binding = 1) uniform usamplerBuffer cell_start;
layout(set = 0, binding = 2) uniform usamplerBuffer cell_lights;
layout(set = 0, binding = 3) uniform samplerBuffer spheres;
// Per ranged light: its first and last cell, x | y << 8 | z << 16.
layout(set = 0, binding = 4) uniform usamplerBuffer light_cells;
layout(set = 0, binding = 5) uniform usamplerBuffer large_lights;
layout(set = 0, binding = 6) uniform usamplerBuffer tile_info;
layout(std430, set = 0, binding = 7) writeonly restrict buffer TileCounts { TileInfo tile_counts[]; };
layout(std430, set = 0, binding = 8) writeonly restrict buffer TileLights { uint tile_lights[]; };

layout(push_constant) uniform Push { CullConstants pc; };

// Loop iterations a tile's walk may use: lavapipe allows 65535, and the
// rest of the shader loops at most about 2,300 times (64 pixels, the
// distinct-cell search, the cell loop).
const uint BUDGET = 60000u;

bool touches(vec4 sphere, vec3 lo, vec3 hi) {
    vec3 d = max(max(lo - sphere.xyz, sphere.xyz - hi), vec3(0.0));
    return dot(d, d) <= sphere.w * sphere.w;
}

uvec3 unpack_cell(uint packed) {
    return uvec3(packed & 255u, (packed >> 8u) & 255u, packed >> 16u);
}

uint cell_count = 0u;
uint cell_index[64];
uvec3 cell_xyz[64];
vec3 box_lo[64];
vec3 box_hi[64];

uint points = 0u;
uint spots = 0u;
uint point_cursor = 0u;
uint spot_cursor = 0u;

void take(uint local) {
    if (local < pc.ranged_points) {
        if (pc.mode == CULL_WRITE) {
            tile_lights[point_cursor++] = pc.ranged_begin + local;
        }
        points += 1u;
    } else {
        if (pc.mode == CULL_WRITE) {
            tile_lights[spot_cursor++] = pc.ranged_begin + local;
        }
        spots += 1u;
    }
}

// Whether `local`, found in the tile's cell `j`, was already taken at an
// earlier cell of the tile.
bool seen_before(uint local, uint j, vec4 sphere) {
    uvec2 range = texelFetch(light_cells, int(local)).xy;
    uvec3 first = unpack_cell(range.x);
    uvec3 last = unpack_cell(range.y);
    for (uint i = 0u; i < j; ++i) {
        bool inside = all(greaterThanEqual(cell_xyz[i], first)) && all(lessThanEqual(cell_xyz[i], last));
        if (inside && touches(sphere, box_lo[i], box_hi[i])) {
            return true;
        }
    }
    return false;
}

void main() {
    uint tile = gl_GlobalInvocationID.x;
    if (tile >= pc.tile_count) {
        return;
    }
    if (pc.mode == CULL_WRITE) {
        uvec4 info = texelFetch(tile_info, int(tile));
        if (info.w != 0u) {
            return; // this tile falls back to every ranged light
        }
        point_cursor = info.x;
        spot_cursor = info.x + info.y;
    }

    // The distinct cells of the tile's covered pixels, with their boxes.
    uvec2 corner = uvec2(tile % pc.tiles_x, tile / pc.tiles_x) * 8u;
    ivec3 top = ivec3(pc.grid_dims) - 1;
    for (uint k = 0u; k < 64u; ++k) {
        uvec2 p = corner + uvec2(k % 8u, k / 8u);
        if (p.x >= pc.width || p.y >= pc.rows) {
            continue;
        }
        int i = int(p.y * pc.width + p.x);
        vec3 n = texelFetch(pixel_texels, 2 * i + 1).xyz;
        if (length(n) < 1e-6) {
            continue;
        }
        vec3 pos = texelFetch(pixel_texels, 2 * i).xyz;
        uvec3 c = uvec3(clamp(ivec3(floor((pos - pc.grid_origin) / pc.cell_size)), ivec3(0), top));
        uint index = (c.z * pc.grid_dims.y + c.y) * pc.grid_dims.x + c.x;
        uint slot = cell_count;
        for (uint j = 0u; j < cell_count; ++j) {
            if (cell_index[j] == index) {
                slot = j;
                break;
            }
        }
        if (slot == cell_count) {
            cell_index[slot] = index;
            cell_xyz[slot] = c;
            box_lo[slot] = pos;
            box_hi[slot] = pos;
            cell_count += 1u;
        } else {
            box_lo[slot] = min(box_lo[slot], pos);
            box_hi[slot] = max(box_hi[slot], pos);
        }
    }

    // The walk's cost is known before it starts: the entries of each cell
    // times the earlier cells each may be checked against.
    uint cost = 0u;
    for (uint j = 0u; j < cell_count; ++j) {
        uint entries = texelFetch(cell_start, int(cell_index[j]) + 1).x - texelFetch(cell_start, int(cell_index[j])).x;
        // Each entry: one iteration, and one loop over the j earlier cells
        // (lavapipe counts a loop's exit as an iteration too).
        cost += entries * (j + 2u);
        cost = min(cost, BUDGET + 1u);
    }
    cost += pc.large_count * (cell_count + 1u);
    bool fallback = cost > BUDGET;

    if (!fallback) {
        for (uint j = 0u; j < cell_count; ++j) {
            uint begin = texelFetch(cell_start, int(cell_index[j])).x;
            uint end = texelFetch(cell_start, int(cell_index[j]) + 1).x;
            for (uint e = begin; e < end; ++e) {
                uint local = texelFetch(cell_lights, int(e)).x;
                vec4 sphere = texelFetch(spheres, int(local));
                if (touches(sphere, box_lo[j], box_hi[j]) && (j == 0u || !seen_before(local, j, sphere))) {
                    take(local);
                }
            }
        }
        for (uint e = 0u; e < pc.large_count; ++e) {
            uint local = texelFetch(large_lights, int(e)).x;
            vec4 sphere = texelFetch(spheres, int(local));
            for (uint j = 0u; j < cell_count; ++j) {
                if (touches(sphere, box_lo[j], box_hi[j])) {
                    take(local);
                    break;
                }
            }
        }
    }
    if (pc.mode == CULL_COUNT) {
        tile_counts[tile] = TileInfo(0u, points, spots, fallback ? 1u : 0u);
    }
}
