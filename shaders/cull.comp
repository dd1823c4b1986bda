#version 460
#extension GL_EXT_control_flow_attributes : require
// Device culling: one band's tile lists, built on the device in the layout
// shade.comp reads (TileInfo, then each tile's point records padded to a
// pair, then its spot records, likewise), the same lists as the host's
// (src/gpu/cull/lists.rs), in passes with no read-back between:
//
// BLOCK (a window of lights a dispatch): each workgroup, a block of 4x4
//   tiles, boxes the block's covered pixels and keeps, in light order, the
//   ranged lights whose sphere touches the box: its candidates. A light
//   that touches a tile's box touches its block's (f32 rounding is
//   monotone), so no list loses a light; a block with more candidates
//   than it has room for takes every light instead.
// COUNT (a window of candidates a dispatch): each workgroup, one 8x8 tile,
//   finds its covered pixels' boxes (one, or one per grid cell when they
//   spread wider than `group_size`, exactly as the host groups them) and
//   counts the candidates whose f32 sphere touches one, in the host's
//   arithmetic (`precise`: no fused multiply-add).
// ALLOCATE: one invocation a tile places its list (an atomic counter
//   against the room, CAS so that it never wraps), writes its TileInfo and
//   its padding; a list that finds no room lists nothing and is counted in
//   `overflowed_tiles`, and the host shades that band from host lists.
// FILL (windows again): the same tests, each hit written at its rank in
//   candidate order, which is light order (one scan over the workgroup a
//   dispatch), so every list is ascending: points, then spots, as the host
//   sorts them.
// Each invocation tests a run of 64 lights (or candidates) and keeps its
// hits as a 64-bit mask, so a dispatch has one scan, not one a light.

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
// Per block: `block_capacity` candidates, ranged-local light indices.
layout(std430, set = 0, binding = 7) restrict buffer Candidates { uint candidates[]; };
// Per block: (candidates, whether they overflowed: every light then, 0, 0).
layout(std430, set = 0, binding = 8) restrict buffer Blocks { uvec4 blocks[]; };

layout(push_constant) uniform Push { CullConstants pc; };

const uint GROUP = TILE * TILE;
// The lights (or candidates) one invocation tests in a dispatch.
const uint RUN = CULL_LIGHTS_PER_DISPATCH / GROUP;
const float BIG = 3.402823466e38;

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

// The pixel's position, and whether it is covered (the host's test).
bool pixel_at(uint x, uint y, out vec3 p) {
    p = vec3(0.0);
    if (x >= pc.width || y >= pc.rows) {
        return false;
    }
    uint i = y * pc.width + x;
    vec4 a = texelFetch(pixel_texels, int(2u * i));
    vec4 n = texelFetch(pixel_texels, int(2u * i + 1u));
    precise float len_sq = n.x * n.x + n.y * n.y + n.z * n.z;
    p = a.xyz;
    return sqrt(len_sq) >= EMPTY_NORMAL_LENGTH;
}

// An inclusive scan of `v` over the workgroup; returns it, and the total
// in `total`. Call from uniform control flow.
uint scan_group(uint v, out uint total) {
    uint lid = gl_LocalInvocationIndex;
    scan[lid] = v;
    barrier();
    [[unroll]] for (uint d = 1u; d < GROUP; d <<= 1u) {
        uint u = lid >= d ? scan[lid - d] : 0u;
        barrier();
        scan[lid] += u;
        barrier();
    }
    uint mine = scan[lid];
    total = scan[GROUP - 1u];
    barrier();
    return mine;
}

bool bit(uvec2 m, uint k) {
    return ((k < 32u ? m.x >> k : m.y >> (k - 32u)) & 1u) == 1u;
}

uvec2 with_bit(uvec2 m, uint k) {
    return k < 32u ? uvec2(m.x | (1u << k), m.y) : uvec2(m.x, m.y | (1u << (k - 32u)));
}

// BLOCK: block (gl_WorkGroupID) keeps its candidates of this window.
void block_pass() {
    uint lid = gl_LocalInvocationIndex;
    uint block = gl_WorkGroupID.y * pc.blocks_x + gl_WorkGroupID.x;
    const uint SIDE = CULL_BLOCK_TILES * TILE;
    uvec2 origin = gl_WorkGroupID.xy * SIDE;
    vec3 lo = vec3(BIG);
    vec3 hi = vec3(-BIG);
    bool any_covered = false;
    [[unroll]] for (uint k = 0u; k < SIDE * SIDE / GROUP; ++k) {
        uint at = lid + GROUP * k;
        vec3 p;
        if (pixel_at(origin.x + at % SIDE, origin.y + at / SIDE, p)) {
            lo = min(lo, p);
            hi = max(hi, p);
            any_covered = true;
        }
    }
    box_lo[lid] = lo;
    box_hi[lid] = hi;
    s_cov[lid] = any_covered;
    barrier();
    [[unroll]] for (uint j = 0u; j < GROUP; ++j) {
        if (s_cov[j]) {
            lo = min(lo, box_lo[j]);
            hi = max(hi, box_hi[j]);
            any_covered = true;
        }
    }
    uvec4 state = pc.first_window == 1u ? uvec4(0u) : blocks[block];
    // Uniform: every invocation saw the same boxes and state.
    if (!any_covered || state.y != 0u) {
        if (lid == 0u && pc.first_window == 1u) {
            blocks[block] = uvec4(0u);
        }
        return;
    }
    uint first = pc.light_begin + lid * RUN;
    uvec2 mask = uvec2(0u);
    uint n = 0u;
    for (uint k = 0u; k < RUN; ++k) {
        uint l = first + k;
        if (l >= pc.light_end) {
            break;
        }
        vec4 s = texelFetch(spheres, int(l));
        if (s.w >= 0.0 && touches(s, lo, hi)) {
            mask = with_bit(mask, k);
            n += 1u;
        }
    }
    uint total;
    uint before = scan_group(n, total) - n;
    bool over = state.x + total > pc.block_capacity;
    if (!over) {
        uint at = block * pc.block_capacity + state.x + before;
        for (uint k = 0u; k < RUN; ++k) {
            if (bit(mask, k)) {
                candidates[at] = first + k;
                at += 1u;
            }
        }
    }
    if (lid == 0u) {
        blocks[block] = over ? uvec4(state.x, 1u, 0u, 0u) : uvec4(state.x + total, 0u, 0u, 0u);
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
    // Each failed compare-and-swap is another tile's success.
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

// COUNT and FILL: tile (gl_WorkGroupID) tests this window of its block's
// candidates against its boxes.
void tile_pass(bool fill) {
    uint lid = gl_LocalInvocationIndex;
    uint tile = gl_WorkGroupID.y * pc.tiles_x + gl_WorkGroupID.x;
    if (!fill && pc.first_window == 1u && lid == 0u) {
        counts[tile] = uvec4(0u);
    }
    uvec2 b = gl_WorkGroupID.xy / CULL_BLOCK_TILES;
    uint block = b.y * pc.blocks_x + b.x;
    uvec4 state = blocks[block];
    bool every = state.y != 0u;
    uint end = min(pc.light_end, every ? pc.light_count : state.x);
    // Uniform: nothing in this window for the tile's block.
    if (pc.light_begin >= end) {
        return;
    }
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

    // The tile's covered pixels, and the box around them.
    uint x = gl_WorkGroupID.x * TILE + gl_LocalInvocationID.x;
    uint y = gl_WorkGroupID.y * TILE + gl_LocalInvocationID.y;
    vec3 p;
    bool cov = pixel_at(x, y, p);
    s_pos[lid] = p;
    s_cov[lid] = cov;
    if (lid == 0u) {
        box_count = 0u;
    }
    barrier();
    vec3 lo = vec3(BIG);
    vec3 hi = vec3(-BIG);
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
                uint at = atomicAdd(box_count, 1u);
                box_lo[at] = blo;
                box_hi[at] = bhi;
            }
        }
    }
    barrier();
    uint boxes = box_count;

    // This invocation's run of the window's candidates.
    uint first = pc.light_begin + lid * RUN;
    uint base = block * pc.block_capacity;
    uvec2 mask = uvec2(0u);
    uint found = 0u; // points in the low half, spots in the high half
    for (uint k = 0u; k < RUN; ++k) {
        uint at = first + k;
        if (at >= end) {
            break;
        }
        uint l = every ? at : candidates[base + at];
        vec4 s = texelFetch(spheres, int(l));
        bool hit = false;
        if (s.w >= 0.0) {
            for (uint j = 0u; j < boxes; ++j) {
                if (touches(s, box_lo[j], box_hi[j])) {
                    hit = true;
                    break;
                }
            }
        }
        if (hit) {
            mask = with_bit(mask, k);
            found += l < pc.ranged_points ? 1u : 0x10000u;
        }
    }
    uint total;
    uint before = scan_group(found, total) - found;
    if (fill) {
        uvec2 rank = done + uvec2(before & 0xffffu, before >> 16u);
        for (uint k = 0u; k < RUN; ++k) {
            if (!bit(mask, k)) {
                continue;
            }
            uint at = first + k;
            uint l = every ? at : candidates[base + at];
            if (l < pc.ranged_points) {
                copy_texels(info.first_texel + 2u * rank.x, pc.point_texel + 2u * l, 2u);
                rank.x += 1u;
            } else {
                uint spot = l - pc.ranged_points;
                copy_texels(info.first_texel + 4u * info.point_pairs + 3u * rank.y,
                            pc.spot_texel + 3u * spot, 3u);
                rank.y += 1u;
            }
        }
    }
    if (lid == 0u) {
        uvec2 sum = uvec2(total & 0xffffu, total >> 16u);
        if (fill) {
            counts[tile].zw = done + sum;
        } else {
            counts[tile].xy += sum;
        }
    }
}

void main() {
    if (pc.pass == CULL_PASS_RESET) {
        if (gl_WorkGroupID.x == 0u && gl_LocalInvocationIndex == 0u) {
            totals = CullTotals(0u, 0u, 0u, 0u);
        }
    } else if (pc.pass == CULL_PASS_ALLOCATE) {
        uint tile = gl_WorkGroupID.x * GROUP + gl_LocalInvocationIndex;
        if (tile < pc.tile_count) {
            allocate(tile);
        }
    } else if (pc.pass == CULL_PASS_BLOCK) {
        block_pass();
    } else {
        tile_pass(pc.pass == CULL_PASS_FILL);
    }
}
