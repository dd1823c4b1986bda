#version 460
#extension GL_EXT_control_flow_attributes : require
// Device culling: one band's tile lists, built on the device in the layout
// shade.comp reads (TileInfo, then each tile's point records padded to a
// pair, then its spot records, likewise), the same lists as the host's
// (src/gpu/cull/lists.rs), in three passes with no read-back between:
//
// COUNT (a window of lights a dispatch): each workgroup, one 8x8 tile,
//   finds its covered pixels' boxes (one, or one per grid cell when they
//   spread wider than `group_size`, exactly as the host groups them) and
//   counts the ranged lights whose f32 sphere touches one, in the host's
//   arithmetic (`precise`: no fused multiply-add).
// ALLOCATE: one invocation a tile places its list (an atomic counter
//   against the room, CAS so that it never wraps), writes its TileInfo and
//   its padding; a list that finds no room lists nothing and is counted in
//   `overflowed_tiles`, and the host shades that band from host lists.
// FILL (windows again): the same tests, each hit written at its rank in
//   light order (a scan over the workgroup), so every list is ascending:
//   points, then spots, as the host sorts them.

#include "types.glsl"

layout(local_size_x = TILE, local_size_y = TILE, local_size_z = 1) in;

// Two texels per pixel: (position, material bits), (normal, 0).
layout(set = 0, binding = 0) uniform samplerBuffer pixel_texels;
layout(set = 0, binding = 1) uniform samplerBuffer light_texels;
// Per ranged light: its bounding sphere's centre and squared radius, the
// host grid's f32 values; a negative r² reaches no covered pixel.
layout(set = 0, binding = 2) uniform samplerBuffer spheres;
layout(std430, set = 0, binding = 3) restrict buffer Tiles { TileInfo tile_info[]; };
layout(std430, set = 0, binding = 4) writeonly restrict buffer Lists { vec4 tile_lights[]; };
// Per tile: (points, spots) found, (points, spots) written.
layout(std430, set = 0, binding = 5) restrict buffer Counts { uvec4 counts[]; };
layout(std430, set = 0, binding = 6) restrict buffer Totals { CullTotals totals; };

layout(push_constant) uniform Push { CullConstants pc; };

const uint GROUP = TILE * TILE;

shared vec3 s_pos[GROUP];
shared bool s_cov[GROUP];
shared uint s_key[GROUP];
shared vec3 box_lo[GROUP];
shared vec3 box_hi[GROUP];
shared uint box_count;
shared uint scan[GROUP];

// The host's gap from [lo, hi] to c along one axis (0 inside).
float gap(float c, float lo, float hi) {
    precise float below = lo - c;
    precise float above = c - hi;
    float d = below > above ? below : above;
    return d > 0.0 ? d : 0.0;
}

bool touches(vec4 s, vec3 lo, vec3 hi) {
    float dx = gap(s.x, lo.x, hi.x);
    float dy = gap(s.y, lo.y, hi.y);
    float dz = gap(s.z, lo.z, hi.z);
    precise float d2 = dx * dx + dy * dy + dz * dz;
    return d2 <= s.w;
}

void copy_texels(uint to, uint from, uint n) {
    [[unroll]] for (uint k = 0u; k < 3u; ++k) {
        if (k < n) {
            tile_lights[to + k] = texelFetch(light_texels, int(from + k));
        }
    }
}

// ALLOCATE: invocation t places tile t's list.
void allocate(uint tile) {
    uvec4 c = counts[tile];
    uint pp = (c.x + 1u) / 2u;
    uint sp = (c.y + 1u) / 2u;
    uint texels = 4u * pp + 6u * sp;
    counts[tile].zw = uvec2(0u);
    if (texels == 0u) {
        tile_info[tile] = TileInfo(0u, 0u, 0u, 0u);
        return;
    }
    uint cur = totals.texels;
    bool placed = false;
    // At most one try a tile that places a list at the same time: each
    // failed compare-and-swap is another tile's success.
    for (uint tries = 0u; tries < 1000000u; ++tries) {
        if (texels > pc.capacity_texels || cur > pc.capacity_texels - texels) {
            break;
        }
        uint prev = atomicCompSwap(totals.texels, cur, cur + texels);
        if (prev == cur) {
            placed = true;
            break;
        }
        cur = prev;
    }
    if (!placed) {
        atomicAdd(totals.overflowed_tiles, 1u);
        tile_info[tile] = TileInfo(0u, 0u, 0u, 1u);
        return;
    }
    tile_info[tile] = TileInfo(cur, pp, sp, 0u);
    atomicMax(totals.longest_pairs, pp + sp);
    if ((c.x & 1u) == 1u) {
        copy_texels(cur + 2u * c.x, pc.padding_texel, 2u);
    }
    if ((c.y & 1u) == 1u) {
        copy_texels(cur + 4u * pp + 3u * c.y, pc.padding_texel, 3u);
    }
}

uint rotl(uint v, uint n) {
    return (v << n) | (v >> (32u - n));
}

void main() {
    uint lid = gl_LocalInvocationIndex;
    if (pc.pass == CULL_PASS_RESET) {
        if (gl_WorkGroupID.x == 0u && lid == 0u) {
            totals = CullTotals(0u, 0u, 0u, 0u);
        }
        return;
    }
    if (pc.pass == CULL_PASS_ALLOCATE) {
        uint tile = gl_WorkGroupID.x * GROUP + lid;
        if (tile < pc.tile_count) {
            allocate(tile);
        }
        return;
    }
    bool fill = pc.pass == CULL_PASS_FILL;
    uint tile = gl_WorkGroupID.y * pc.tiles_x + gl_WorkGroupID.x;
    uint x = gl_WorkGroupID.x * TILE + gl_LocalInvocationID.x;
    uint y = gl_WorkGroupID.y * TILE + gl_LocalInvocationID.y;

    // The tile's covered pixels, and the box around them.
    vec3 p = vec3(0.0);
    bool cov = false;
    if (x < pc.width && y < pc.rows) {
        uint i = y * pc.width + x;
        vec4 a = texelFetch(pixel_texels, int(2u * i));
        vec4 n = texelFetch(pixel_texels, int(2u * i + 1u));
        precise float len_sq = n.x * n.x + n.y * n.y + n.z * n.z;
        cov = sqrt(len_sq) >= EMPTY_NORMAL_LENGTH;
        p = a.xyz;
    }
    s_pos[lid] = p;
    s_cov[lid] = cov;
    if (lid == 0u) {
        box_count = 0u;
    }
    barrier();
    vec3 lo = vec3(3.402823466e38);
    vec3 hi = vec3(-3.402823466e38);
    bool any_covered = false;
    [[unroll]] for (uint j = 0u; j < GROUP; ++j) {
        if (s_cov[j]) {
            lo = min(lo, s_pos[j]);
            hi = max(hi, s_pos[j]);
            any_covered = true;
        }
    }
    // Uniform over the workgroup: every invocation saw the same pixels.
    if (!any_covered) {
        if (!fill && pc.first_window == 1u && lid == 0u) {
            counts[tile] = uvec4(0u);
        }
        return;
    }
    precise vec3 spread = hi - lo;
    if (all(lessThanEqual(spread, vec3(pc.group_size)))) {
        if (lid == 0u) {
            box_lo[0] = lo;
            box_hi[0] = hi;
            box_count = 1u;
        }
    } else {
        // A box per cell of the host grid's group size, as the host keys
        // them (a hash whose collisions merely merge boxes, there too).
        uint key = 0u;
        if (cov) {
            precise vec3 q = (p - pc.origin) / pc.group_size;
            uvec3 c = uvec3(max(q, vec3(0.0)));
            key = c.x ^ rotl(c.y, 11u) ^ rotl(c.z, 22u);
        }
        s_key[lid] = key;
        barrier();
        if (cov) {
            bool leader = true;
            vec3 blo = p;
            vec3 bhi = p;
            [[unroll]] for (uint j = 0u; j < GROUP; ++j) {
                if (s_cov[j] && s_key[j] == key) {
                    leader = leader && j >= lid;
                    blo = min(blo, s_pos[j]);
                    bhi = max(bhi, s_pos[j]);
                }
            }
            if (leader) {
                uint b = atomicAdd(box_count, 1u);
                box_lo[b] = blo;
                box_hi[b] = bhi;
            }
        }
    }
    barrier();
    uint boxes = box_count;

    TileInfo info = TileInfo(0u, 0u, 0u, 0u);
    uvec2 done = uvec2(0u);
    if (fill) {
        info = tile_info[tile];
        // No list (no room, or no light): nothing to copy. Uniform.
        if (info.pad0 != 0u || info.point_pairs + info.spot_pairs == 0u) {
            return;
        }
        done = counts[tile].zw;
    }
    uvec2 found = uvec2(0u);
    uint base = pc.light_begin;
    // A do-while: lavapipe runs a top-tested loop's body once more, masked.
    if (base < pc.light_end) {
        do {
            uint l = base + lid;
            bool hit = false;
            if (l < pc.light_end) {
                vec4 s = texelFetch(spheres, int(l));
                if (s.w >= 0.0) {
                    for (uint b = 0u; b < boxes; ++b) {
                        if (touches(s, box_lo[b], box_hi[b])) {
                            hit = true;
                            break;
                        }
                    }
                }
            }
            bool point = l < pc.ranged_points;
            // Points in the low half, spots in the high half: one scan.
            uint mine = hit ? (point ? 1u : 0x10000u) : 0u;
            scan[lid] = mine;
            barrier();
            [[unroll]] for (uint d = 1u; d < GROUP; d <<= 1u) {
                uint v = lid >= d ? scan[lid - d] : 0u;
                barrier();
                scan[lid] += v;
                barrier();
            }
            uint before = scan[lid] - mine;
            uint total = scan[GROUP - 1u];
            if (fill && hit) {
                if (point) {
                    uint rank = done.x + found.x + (before & 0xffffu);
                    copy_texels(info.first_texel + 2u * rank, pc.point_texel + 2u * l, 2u);
                } else {
                    uint rank = done.y + found.y + (before >> 16u);
                    uint spot = l - pc.ranged_points;
                    copy_texels(info.first_texel + 4u * info.point_pairs + 3u * rank,
                                pc.spot_texel + 3u * spot, 3u);
                }
            }
            found += uvec2(total & 0xffffu, total >> 16u);
            barrier();
            base += GROUP;
        } while (base < pc.light_end);
    }
    if (lid == 0u) {
        if (fill) {
            counts[tile].zw = done + found;
        } else if (pc.first_window == 1u) {
            counts[tile] = uvec4(found, 0u, 0u);
        } else {
            counts[tile].xy += found;
        }
    }
}
