#version 460
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_EXT_control_flow_attributes : require
// Device culling: a band's tile lists built on the device by the host's
// algorithm (src/gpu/cull/lists.rs) from a light grid binned by the
// host's rules, so that `TileInfo` and the list buffer are the host's bit
// for bit. Passes, one pipeline each (the CULL_PASS specialization), one
// subgroup a workgroup (llvmpipe runs a workgroup of one SIMD group
// without coroutine switches, and a GPU's subgroup operations need no
// shared memory):
//
// The grid, once a frame before the first band (the host's counting sort
// of src/gpu/cull/grid.rs): ZERO the counts of every level's cells and of
// the large lights' slot; COUNT each light into the cell of its centre at
// the finest level that reaches its radius (or the large slot; none where
// it misses the covered pixels' box), its rank there from the atomic add;
// SUMS, TOP and STARTS scan the counts into the cells' starts, in chunks;
// SCATTER each light's sphere and index to its entry. The order within a
// cell is the atomics', which nothing depends on: a block's candidates
// are sorted by light.
//
// LIST (a workgroup per block of 4x4 tiles): each tile's covered pixels
//   counted and boxed (one box, or one per grouping cell where they spread
//   wider than `group_size`, keyed as the host keys them); the block's
//   query boxes (one around its tiles' boxes, or those grouped by the cell
//   of their centres); each query walks each grid level's cells within
//   reach, row by row, and keeps the lights whose sphere touches it (the
//   large lights too): the block's candidates, sorted by light and
//   without repeats, so in the host's order; each tile keeps the
//   candidates that touch one of its boxes (the host's f32 test, no fused
//   multiply-add) as a bit mask, and writes them, in order, to its run of
//   `hit_lights`, reserved for the block with one atomic add.
// SCAN (one workgroup): the tiles' list lengths in tile order, each
//   tile's `TileInfo` at the running offset, as the host lays them out;
//   the totals (texels, pairs, the longest list) for the host.
// FILL (a workgroup per block): each tile's lights' records copied to its
//   list, points then spots, each kind padded to a pair.
//
// A block with more candidates or boxes than it holds, or more loop
// iterations than lavapipe allows (`budget`), marks its tiles failed and
// counts itself: the host then lists the band. Hits past their
// room, or lists past theirs, write nothing and are seen in the totals:
// the host grows the buffer and runs the passes again, before shading.

#include "types.glsl"

layout(constant_id = SPEC_CULL_PASS) const uint CULL_PASS = CULL_PASS_LIST;
layout(local_size_x_id = SPEC_CULL_GROUP, local_size_y = 1, local_size_z = 1) in;

// Two texels per pixel: (position, material bits), (normal, 0).
layout(set = 0, binding = 0) uniform samplerBuffer pixel_texels;
layout(set = 0, binding = 1) uniform samplerBuffer light_texels;
// Per grid entry (the cells' lights, then the large ones): the light's
// f32 bounding sphere, centre and squared radius, and its ranged-local
// index; per ranged light, its sphere (the host's).
layout(std430, set = 0, binding = 2) restrict buffer GridSpheres { vec4 grid_spheres[]; };
layout(std430, set = 0, binding = 3) restrict buffer GridLights { uint grid_lights[]; };
layout(std430, set = 0, binding = 4) readonly restrict buffer LightSpheres { vec4 light_spheres[]; };
// Per cell of every level, then the large lights' slot: their counts,
// then (scanned) their first entries, and the end of the last.
layout(std430, set = 0, binding = 5) restrict buffer CellStarts { uint cell_starts[]; };
layout(std430, set = 0, binding = 6) readonly restrict buffer Levels { CullLevel levels[]; };
layout(std430, set = 0, binding = 7) restrict buffer Infos { TileInfo tile_info[]; };
layout(std430, set = 0, binding = 8) writeonly restrict buffer Lists { vec4 tile_lights[]; };
layout(std430, set = 0, binding = 9) restrict buffer Hits { TileHits tile_hits[]; };
layout(std430, set = 0, binding = 10) restrict buffer HitLights { uint hit_lights[]; };
layout(std430, set = 0, binding = 11) restrict buffer Totals { CullTotals totals; };
// Split tiles' boxes past their first: (lo, 0), (hi, 0) each.
layout(std430, set = 0, binding = 12) restrict buffer ExtraBoxes { vec4 extra_boxes[]; };
// Per ranged light, its slot in `cell_starts` (NO_ENTRY: left out) and its
// rank there; per chunk of cells, its counts' sum, then its start.
layout(std430, set = 0, binding = 13) restrict buffer GridPlaces { uvec2 grid_places[]; };
layout(std430, set = 0, binding = 14) restrict buffer GridSums { uint grid_sums[]; };

layout(push_constant) uniform Push { CullConstants pc; };

const uint N = gl_WorkGroupSize.x;
const uint BLOCK_TILES = CULL_BLOCK_TILES * CULL_BLOCK_TILES;
const uint TILE_PIXELS = TILE * TILE;
const uint NO_ENTRY = 0xffffffffu;
const float BIG = 3.402823466e38;
// The steps of `row_of`'s search, and its loop's last pass.
const uint SEARCH = 7u;

// The block's tiles: covered pixels and first boxes. The boxes past a
// split tile's first are its extras, in `extra_boxes` from `x_first`:
// one run a split tile.
shared uint t_covered[BLOCK_TILES];
shared vec3 t_lo[BLOCK_TILES];
shared vec3 t_hi[BLOCK_TILES];
shared uint x_first[BLOCK_TILES];
shared uint x_count[BLOCK_TILES];
shared uint x_tile[BLOCK_TILES];
// Boxes being grouped by key (a split tile's pixels, or the block's
// boxes for its queries), and the groups found.
shared vec3 p_lo[TILE_PIXELS];
shared vec3 p_hi[TILE_PIXELS];
shared uint p_key[TILE_PIXELS];
shared vec3 g_lo[TILE_PIXELS];
shared vec3 g_hi[TILE_PIXELS];
shared vec3 q_lo[CULL_QUERIES];
shared vec3 q_hi[CULL_QUERIES];
// A walk's rows: each lane's first entry and where its entries start
// among the rows'.
shared uint w_begin[CULL_MAX_GROUP];
shared uint w_offset[CULL_MAX_GROUP];
// The candidates (grid entries while the walk finds them, then lights,
// sorted), and the tiles each touches, a bit a tile.
shared uint c_light[CULL_CANDIDATES];
shared uint c_tiles[CULL_CANDIDATES];

// Shared memory written by some lanes, then read by others: the workgroup
// is one subgroup.
void sync() {
    subgroupMemoryBarrierShared();
    subgroupBarrier();
}

// The host's gap from [lo, hi] to c along one axis (0 inside).
float gap(float c, float lo, float hi) {
    precise float below = lo - c;
    precise float above = c - hi;
    float d = below > above ? below : above;
    return d > 0.0 ? d : 0.0;
}

// Whether sphere s (centre, squared radius) touches [lo, hi]: the host's
// `touch_mask`, operation for operation.
bool touches(vec4 s, vec3 lo, vec3 hi) {
    float dx = gap(s.x, lo.x, hi.x);
    float dy = gap(s.y, lo.y, hi.y);
    float dz = gap(s.z, lo.z, hi.z);
    precise float d2 = dx * dx + dy * dy + dz * dz;
    return d2 <= s.w;
}

// The pixel's position, and whether it is covered: the host's test of
// its normal, which it wrote into the material.
bool pixel_at(uint x, uint y, out vec3 p) {
    bool inside = x < pc.width && y < pc.rows;
    vec4 a = texelFetch(pixel_texels, int(inside ? 2u * (y * pc.width + x) : 0u));
    p = a.xyz;
    return inside && floatBitsToUint(a.w) != EMPTY_MATERIAL;
}

uint rotl(uint v, uint n) {
    return (v << n) | (v >> (32u - n));
}

// The host's `group_key`: the cell of `group_size` that holds p.
uint group_key(vec3 p) {
    precise vec3 q = (p - pc.origin) * pc.group_inv;
    uvec3 c = uvec3(max(q, vec3(0.0)));
    return c.x ^ rotl(c.y, 11u) ^ rotl(c.z, 22u);
}

bool spread_within(vec3 lo, vec3 hi) {
    precise vec3 spread = hi - lo;
    return all(lessThanEqual(spread, vec3(pc.group_size)));
}

// Groups boxes [0, n) of p_lo/p_hi by p_key (NO_ENTRY: none) into
// g_lo/g_hi, a box a key: each box's lane finds whether an earlier box
// has its key, and if not, grows its box over its key's boxes. Returns the
// groups; counts its loops.
uint group_boxes(uint n, inout uint iterations) {
    uint groups = 0u;
    for (uint k0 = 0u; k0 < n; k0 += N) {
        uint k = k0 + gl_SubgroupInvocationID;
        bool leader = false;
        vec3 lo = vec3(BIG);
        vec3 hi = vec3(-BIG);
        uint key = k < n ? p_key[k] : NO_ENTRY;
        if (key != NO_ENTRY) {
            leader = true;
            for (uint j = 0u; j < n; ++j) {
                if (p_key[j] == key) {
                    leader = leader && j >= k;
                    lo = min(lo, p_lo[j]);
                    hi = max(hi, p_hi[j]);
                }
            }
        }
        iterations += n + 1u;
        uvec4 ballot = subgroupBallot(leader);
        uint slot = groups + subgroupBallotExclusiveBitCount(ballot);
        if (leader) {
            g_lo[slot] = lo;
            g_hi[slot] = hi;
        }
        groups += subgroupBallotBitCount(ballot);
    }
    iterations += n / N + 2u;
    sync();
    return groups;
}

// The slot of the row holding flat entry j of a walk's rows (the last row
// whose offset is at most j: empty rows share the next row's offset).
uint row_of(uint j) {
    uint s = 0u;
    for (uint step = CULL_MAX_GROUP / 2u; step > 0u; step >>= 1u) {
        if (s + step < N && w_offset[s + step] <= j) {
            s += step;
        }
    }
    return s;
}

// The cell along one axis of a coordinate local to the grid, clamped.
int cell_of(float local, float cell_size, int top) {
    float c = clamp(local / cell_size, 0.0, float(top));
    return int(c);
}

// The distance along one axis from [lo, hi] to the slab of cell i (the
// face cells reach to infinity), less the margin.
float slab_gap(int i, int top, float lo, float hi, float cell_size, float margin) {
    float below = i == 0 ? -BIG : float(i) * cell_size;
    float above = i == top ? BIG : float(i + 1) * cell_size;
    return max(max(below - hi, lo - above) - margin, 0.0);
}

// Whether sphere s touches each of the block's tiles' boxes, a bit a tile:
// their first boxes (in registers), then the extra boxes of split tiles.
uint tiles_touched(vec4 s, vec3 lo[BLOCK_TILES], vec3 hi[BLOCK_TILES], uint runs) {
    uint bits = 0u;
    [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
        bits |= touches(s, lo[t], hi[t]) ? 1u << t : 0u;
    }
    for (uint r = 0u; r < runs; ++r) {
        uint end = x_first[r] + x_count[r];
        for (uint x = x_first[r]; x < end; ++x) {
            bool hit = touches(s, extra_boxes[2u * x].xyz, extra_boxes[2u * x + 1u].xyz);
            bits |= hit ? 1u << x_tile[r] : 0u;
        }
    }
    return bits;
}

// LIST: block gl_WorkGroupID lists its tiles' lights into tile_hits and
// hit_lights.
void list_pass() {
    uint lane = gl_SubgroupInvocationID;
    uvec2 block = gl_WorkGroupID.xy;
    uint iterations = 0u;
    bool failed = false;
    uint tests = 0u;
    // The split tiles' runs of extra boxes, and all their boxes.
    uint runs = 0u;
    uint extras = 0u;

    // Each tile's covered pixels and boxes.
    for (uint t = 0u; t < BLOCK_TILES; ++t) {
        uint tx = block.x * CULL_BLOCK_TILES + t % CULL_BLOCK_TILES;
        uint ty = block.y * CULL_BLOCK_TILES + t / CULL_BLOCK_TILES;
        bool in_band = tx < pc.tiles_x && ty < pc.tile_rows;
        vec3 lo = vec3(BIG);
        vec3 hi = vec3(-BIG);
        uint covered = 0u;
        for (uint k0 = 0u; k0 < TILE_PIXELS; k0 += N) {
            uint k = k0 + lane;
            vec3 p;
            if (pixel_at(tx * TILE + k % TILE, ty * TILE + k / TILE, p) && in_band) {
                lo = min(lo, p);
                hi = max(hi, p);
                covered += 1u;
            }
        }
        iterations += TILE_PIXELS / N + 1u;
        lo = subgroupMin(lo);
        hi = subgroupMax(hi);
        covered = subgroupAdd(covered);
        if (covered > 0u && spread_within(lo, hi)) {
            if (lane == 0u) {
                t_lo[t] = lo;
                t_hi[t] = hi;
            }
        } else if (covered > 0u) {
            // A box per grouping cell, as the host's `tile_boxes`: the
            // tile read again, which only tiles on a silhouette need. The
            // first box is the tile's, the others extras.
            for (uint k0 = 0u; k0 < TILE_PIXELS; k0 += N) {
                uint k = k0 + lane;
                vec3 p;
                bool cov = pixel_at(tx * TILE + k % TILE, ty * TILE + k / TILE, p);
                p_lo[k] = p;
                p_hi[k] = p;
                p_key[k] = cov ? group_key(p) : NO_ENTRY;
            }
            iterations += TILE_PIXELS / N + 1u;
            sync();
            uint groups = group_boxes(TILE_PIXELS, iterations);
            uint more = groups - 1u;
            uint first = 0u;
            if (lane == 0u) {
                first = atomicAdd(totals.boxes, more);
                x_first[runs] = first;
                x_count[runs] = more;
                x_tile[runs] = t;
                t_lo[t] = g_lo[0];
                t_hi[t] = g_hi[0];
            }
            first = subgroupBroadcastFirst(first);
            // Past the buffer: the host makes room and lists the band again.
            failed = failed || first + more > pc.box_capacity || first + more < first;
            for (uint g = 1u + lane; g < groups && !failed; g += N) {
                extra_boxes[2u * (first + g - 1u)] = vec4(g_lo[g], 0.0);
                extra_boxes[2u * (first + g - 1u) + 1u] = vec4(g_hi[g], 0.0);
            }
            iterations += groups / N + 1u;
            runs += 1u;
            extras += more;
        }
        if (lane == 0u) {
            t_covered[t] = covered;
            if (covered == 0u) {
                t_lo[t] = vec3(BIG);
                t_hi[t] = vec3(-BIG);
            }
        }
        sync();
    }

    // The query boxes: the box around the block's boxes, or those grouped
    // by the cell of their centres (the host's `gather`).
    uint boxes = BLOCK_TILES + extras;
    vec3 lo = lane < BLOCK_TILES ? t_lo[min(lane, BLOCK_TILES - 1u)] : vec3(BIG);
    vec3 hi = lane < BLOCK_TILES ? t_hi[min(lane, BLOCK_TILES - 1u)] : vec3(-BIG);
    for (uint k = lane + N; k < BLOCK_TILES; k += N) {
        lo = min(lo, t_lo[k]);
        hi = max(hi, t_hi[k]);
    }
    for (uint r = 0u; r < runs; ++r) {
        for (uint x = x_first[r] + lane; x < x_first[r] + x_count[r]; x += N) {
            lo = min(lo, extra_boxes[2u * x].xyz);
            hi = max(hi, extra_boxes[2u * x + 1u].xyz);
        }
        iterations += x_count[r] / N + 2u;
    }
    iterations += 2u;
    lo = subgroupMin(lo);
    hi = subgroupMax(hi);
    uint queries = 0u;
    if (lo.x <= hi.x) {
        queries = 1u;
        if (lane == 0u) {
            q_lo[0] = lo;
            q_hi[0] = hi;
        }
        // (A block of more boxes than a group holds walks the one box.)
        if (!spread_within(lo, hi) && boxes <= TILE_PIXELS) {
            for (uint k = lane; k < BLOCK_TILES; k += N) {
                p_lo[k] = t_lo[k];
                p_hi[k] = t_hi[k];
                precise vec3 centre = 0.5 * (t_lo[k] + t_hi[k]);
                p_key[k] = t_covered[k] > 0u ? group_key(centre) : NO_ENTRY;
            }
            uint at = BLOCK_TILES;
            for (uint r = 0u; r < runs; ++r) {
                for (uint j = lane; j < x_count[r]; j += N) {
                    uint x = x_first[r] + j;
                    vec3 a = extra_boxes[2u * x].xyz;
                    vec3 b = extra_boxes[2u * x + 1u].xyz;
                    p_lo[at + j] = a;
                    p_hi[at + j] = b;
                    precise vec3 centre = 0.5 * (a + b);
                    p_key[at + j] = group_key(centre);
                }
                at += x_count[r];
                iterations += x_count[r] / N + 2u;
            }
            iterations += boxes / N + 1u;
            sync();
            uint groups = group_boxes(boxes, iterations);
            if (groups <= CULL_QUERIES) {
                queries = groups;
                for (uint g = lane; g < groups; g += N) {
                    q_lo[g] = g_lo[g];
                    q_hi[g] = g_hi[g];
                }
            }
        }
    }
    sync();

    // The walk: each query, each level's cells within reach, row by row
    // (a level without lights skipped); then the large lights. Candidates
    // are kept as grid entries.
    uint large_first = cell_starts[pc.large_slot];
    uint large_count = cell_starts[pc.large_slot + 1u] - large_first;
    uint n = 0u;
    for (uint q = 0u; q < queries && !failed; ++q) {
        vec3 qlo = q_lo[q];
        vec3 qhi = q_hi[q];
        vec3 local_lo = qlo - pc.origin;
        vec3 local_hi = qhi - pc.origin;
        // Slack for the f32 walk against the host's f64 one.
        vec3 far = max(abs(qlo), abs(qhi)) + abs(pc.origin);
        float scale = max(far.x, max(far.y, far.z));
        for (uint k = 0u; k < pc.levels && !failed; ++k) {
            CullLevel level = levels[k];
            uint level_cells = level.dims_x * level.dims_y * level.dims_z;
            if (cell_starts[level.first_start] == cell_starts[level.first_start + level_cells]) {
                continue;
            }
            float cs = level.cell_size;
            float margin = 1e-4 * cs + 1e-6 * level.reach + 1e-6 * scale;
            float reach = level.reach + margin;
            ivec3 top = ivec3(level.dims_x, level.dims_y, level.dims_z) - 1;
            ivec3 a = ivec3(cell_of(local_lo.x - reach, cs, top.x),
                            cell_of(local_lo.y - reach, cs, top.y),
                            cell_of(local_lo.z - reach, cs, top.z));
            ivec3 b = ivec3(cell_of(local_hi.x + reach, cs, top.x),
                            cell_of(local_hi.y + reach, cs, top.y),
                            cell_of(local_hi.z + reach, cs, top.z));
            uint ny = uint(b.y - a.y + 1);
            uint rows = uint(b.z - a.z + 1) * ny;
            for (uint r0 = 0u; r0 < rows && !failed; r0 += N) {
                uint r = r0 + lane;
                uint begin = 0u;
                uint len = 0u;
                if (r < rows) {
                    int z = a.z + int(r / ny);
                    int y = a.y + int(r % ny);
                    float dz = slab_gap(z, top.z, local_lo.z, local_hi.z, cs, margin);
                    float dy = slab_gap(y, top.y, local_lo.y, local_hi.y, cs, margin);
                    float left = reach * reach - dz * dz - dy * dy;
                    if (left >= 0.0) {
                        float dx = sqrt(left) + margin;
                        int x0 = cell_of(local_lo.x - dx, cs, top.x);
                        int x1 = cell_of(local_hi.x + dx, cs, top.x);
                        uint row = (uint(z) * level.dims_y + uint(y)) * level.dims_x;
                        uint first = level.first_start + row;
                        begin = cell_starts[first + uint(x0)];
                        len = cell_starts[first + uint(x1) + 1u] - begin;
                    }
                }
                uint offset = subgroupExclusiveAdd(len);
                uint total = subgroupAdd(len);
                w_begin[lane] = begin;
                w_offset[lane] = r < rows ? offset : total;
                sync();
                iterations += 2u;
                for (uint j0 = 0u; j0 < total; j0 += N) {
                    uint j = j0 + lane;
                    bool hit = false;
                    uint entry = 0u;
                    if (j < total) {
                        uint s = row_of(j);
                        entry = w_begin[s] + (j - w_offset[s]);
                        hit = touches(grid_spheres[entry], qlo, qhi);
                    }
                    uvec4 ballot = subgroupBallot(hit);
                    uint slot = n + subgroupBallotExclusiveBitCount(ballot);
                    if (hit && slot < pc.candidate_cap) {
                        c_light[slot] = entry;
                    }
                    n += subgroupBallotBitCount(ballot);
                    iterations += 1u + SEARCH;
                }
                tests += total;
                sync();
                failed = failed || n > pc.candidate_cap || iterations > pc.budget;
            }
        }
        for (uint j0 = 0u; j0 < large_count && !failed; j0 += N) {
            uint j = j0 + lane;
            uint entry = large_first + j;
            bool hit = j < large_count && touches(grid_spheres[entry], qlo, qhi);
            uvec4 ballot = subgroupBallot(hit);
            uint slot = n + subgroupBallotExclusiveBitCount(ballot);
            if (hit && slot < pc.candidate_cap) {
                c_light[slot] = entry;
            }
            n += subgroupBallotBitCount(ballot);
            iterations += 1u;
        }
        tests += large_count;
        failed = failed || n > pc.candidate_cap || iterations > pc.budget;
    }
    sync();

    // The candidates' lights, sorted (bitonic, padded to a power of two);
    // a light two queries found is kept once.
    uint size = N;
    while (size < n && !failed) {
        size <<= 1u;
    }
    if (!failed) {
        for (uint i = lane; i < size; i += N) {
            c_light[i] = i < n ? grid_lights[c_light[i]] : NO_ENTRY;
        }
        iterations += size / N + 1u;
        sync();
        for (uint k = 2u; k <= size; k <<= 1u) {
            for (uint j = k >> 1u; j > 0u; j >>= 1u) {
                for (uint i = lane; i < size / 2u; i += N) {
                    uint low = ((i & ~(j - 1u)) << 1u) | (i & (j - 1u));
                    uint high = low | j;
                    uint a = c_light[low];
                    uint b = c_light[high];
                    bool ascending = (low & k) == 0u;
                    c_light[low] = ascending ? min(a, b) : max(a, b);
                    c_light[high] = ascending ? max(a, b) : min(a, b);
                }
                iterations += size / (2u * N) + 1u;
                sync();
            }
        }
    }

    // The tiles' first boxes in registers (an empty tile's touches
    // nothing); the extras are read where they are.
    vec3 box_lo[BLOCK_TILES];
    vec3 box_hi[BLOCK_TILES];
    uint tiles_covered = 0u;
    [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
        box_lo[t] = t_lo[t];
        box_hi[t] = t_hi[t];
        tiles_covered += t_covered[t] > 0u ? 1u : 0u;
    }

    // Each candidate's tiles: each lane takes a run of consecutive
    // candidates and counts, per tile, the points and spots it finds.
    uint run = (n + N - 1u) / N;
    uint mine = lane * run;
    uint points[BLOCK_TILES];
    uint spots[BLOCK_TILES];
    [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
        points[t] = 0u;
        spots[t] = 0u;
    }
    uint real_count = 0u;
    for (uint c = 0u; c < run && !failed; ++c) {
        uint i = min(mine + c, CULL_CANDIDATES - 1u);
        uint light = c_light[i];
        bool real = mine + c < n && (i == 0u || light != c_light[max(i, 1u) - 1u]);
        uint bits = 0u;
        if (real) {
            bits = tiles_touched(light_spheres[light], box_lo, box_hi, runs);
            real_count += 1u;
        }
        if (mine + c < n) {
            c_tiles[i] = bits;
        }
        uint point = light < pc.ranged_points ? 1u : 0u;
        [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
            uint hit = bits >> t & 1u;
            points[t] += hit & point;
            spots[t] += hit & (point ^ 1u);
        }
        iterations += extras + 2u * runs + 1u;
    }
    tests += (tiles_covered + extras) * subgroupAdd(real_count);
    iterations += run * (BLOCK_TILES + 2u) + 1u; // the writing below
    failed = failed || iterations > pc.budget;
    sync();

    // The block's hits reserved at once; each lane's hits of each tile go
    // after those of the lanes before it, which hold earlier candidates:
    // each tile's list is in candidate order, which is light order.
    uint first[BLOCK_TILES];
    uint listed = 0u;
    [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
        uint mine_t = points[t] + spots[t];
        first[t] = listed + subgroupExclusiveAdd(mine_t);
        points[t] = subgroupAdd(points[t]);
        spots[t] = subgroupAdd(spots[t]);
        listed += points[t] + spots[t];
    }
    uint base = 0u;
    if (lane == 0u) {
        if (failed) {
            atomicAdd(totals.failed_blocks, 1u);
        } else if (listed > 0u) {
            base = atomicAdd(totals.hits, listed);
        }
        uint before = atomicAdd(totals.tests, tests);
        if (before + tests < before) {
            atomicAdd(totals.tests_carry, 1u);
        }
    }
    base = subgroupBroadcastFirst(base);
    bool room = !failed && base + listed <= pc.hit_capacity && base + listed >= base;
    uint tile_first = base;
    [[unroll]] for (uint t = 0u; t < BLOCK_TILES; ++t) {
        uint tx = block.x * CULL_BLOCK_TILES + t % CULL_BLOCK_TILES;
        uint ty = block.y * CULL_BLOCK_TILES + t / CULL_BLOCK_TILES;
        if (lane == 0u && tx < pc.tiles_x && ty < pc.tile_rows) {
            tile_hits[ty * pc.tiles_x + tx] = failed
                ? TileHits(0u, CULL_FAILED, 0u, t_covered[t])
                : TileHits(tile_first, points[t], spots[t], t_covered[t]);
        }
        tile_first += points[t] + spots[t];
        first[t] += base;
    }
    for (uint c = 0u; c < run && room; ++c) {
        uint i = min(mine + c, CULL_CANDIDATES - 1u);
        uint bits = mine + c < n ? c_tiles[i] : 0u;
        uint light = c_light[i];
        // One store a tile it touches (a store under a mask costs the
        // same as one that every lane makes).
        while (bits != 0u) {
            uint t = uint(findLSB(bits));
            bits &= bits - 1u;
            uint at = 0u;
            [[unroll]] for (uint u = 0u; u < BLOCK_TILES; ++u) {
                at = u == t ? first[u] : at;
                first[u] += u == t ? 1u : 0u;
            }
            hit_lights[at] = light;
        }
    }
}

// SCAN: every tile's list placed in tile order, as the host places them.
void scan_pass() {
    uint lane = gl_SubgroupInvocationID;
    if (pc.tile_count == 0u) {
        // Over no tile: the totals reset for the band's passes.
        if (lane == 0u) {
            totals = CullTotals(0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
        }
        return;
    }
    uint running = 0u;
    uint pairs = 0u;
    uint longest = 0u;
    for (uint t0 = 0u; t0 < pc.tile_count; t0 += N) {
        uint t = t0 + lane;
        uint pp = 0u;
        uint sp = 0u;
        if (t < pc.tile_count) {
            TileHits h = tile_hits[t];
            if (h.points != CULL_FAILED) {
                pp = (h.points + 1u) / 2u;
                sp = (h.spots + 1u) / 2u;
            }
        }
        uint texels = 4u * pp + 6u * sp;
        uint offset = running + subgroupExclusiveAdd(texels);
        if (t < pc.tile_count) {
            tile_info[t] = TileInfo(offset, pp, sp, 0u);
        }
        running += subgroupAdd(texels);
        pairs += subgroupAdd(pp + sp);
        longest = max(longest, subgroupMax(pp + sp));
    }
    if (lane == 0u) {
        totals.texels = running;
        totals.pairs = pairs;
        totals.longest_pairs = longest;
    }
}

void copy_texels(uint to, uint from, uint n) {
    for (uint k = 0u; k < n; ++k) {
        tile_lights[to + k] = texelFetch(light_texels, int(from + k));
    }
}

// FILL: block gl_WorkGroupID's tiles' lists, from their hits.
void fill_pass() {
    uint lane = gl_SubgroupInvocationID;
    uvec2 block = gl_WorkGroupID.xy;
    // Lists that do not fit, or a band the host lists: nothing to write.
    if (totals.texels > pc.capacity_texels || totals.hits > pc.hit_capacity
        || totals.failed_blocks > 0u) {
        return;
    }
    for (uint t = 0u; t < BLOCK_TILES; ++t) {
        uint tx = block.x * CULL_BLOCK_TILES + t % CULL_BLOCK_TILES;
        uint ty = block.y * CULL_BLOCK_TILES + t / CULL_BLOCK_TILES;
        if (tx >= pc.tiles_x || ty >= pc.tile_rows) {
            continue;
        }
        uint tile = ty * pc.tiles_x + tx;
        TileInfo info = tile_info[tile];
        TileHits h = tile_hits[tile];
        for (uint k = lane; k < h.points; k += N) {
            uint l = hit_lights[h.first + k];
            copy_texels(info.first_texel + 2u * k, pc.point_texel + 2u * l, 2u);
        }
        uint spots = info.first_texel + 4u * info.point_pairs;
        for (uint k = lane; k < h.spots; k += N) {
            uint l = hit_lights[h.first + h.points + k] - pc.ranged_points;
            copy_texels(spots + 3u * k, pc.spot_texel + 3u * l, 3u);
        }
        if (lane == 0u && h.points % 2u == 1u) {
            copy_texels(info.first_texel + 2u * h.points, pc.padding_texel, 2u);
        }
        if (lane == 0u && h.spots % 2u == 1u) {
            copy_texels(spots + 3u * h.spots, pc.padding_texel, 3u);
        }
    }
}

// The grid passes' cell slots: every level's cells, the large lights',
// and the end.
uint grid_slots() {
    return pc.large_slot + 2u;
}

// The slot of a light of sphere s (centre, squared radius): the cell of
// its centre at the finest level that reaches its radius, the large
// lights' past the coarsest, or NO_ENTRY where it cannot reach the covered
// pixels' box (with slack for f32: leaving in a light only costs tests).
uint grid_slot(vec4 s) {
    float r = sqrt(s.w);
    vec3 far = max(abs(pc.grid_lo), abs(pc.grid_hi));
    float margin = 1e-5 * r + 1e-6 * max(far.x, max(far.y, far.z));
    float dx = gap(s.x, pc.grid_lo.x, pc.grid_hi.x);
    float dy = gap(s.y, pc.grid_lo.y, pc.grid_hi.y);
    float dz = gap(s.z, pc.grid_lo.z, pc.grid_hi.z);
    float reach = r + margin;
    if (dx * dx + dy * dy + dz * dz > reach * reach) {
        return NO_ENTRY;
    }
    vec3 local = s.xyz - pc.origin;
    for (uint k = 0u; k < pc.levels; ++k) {
        CullLevel level = levels[k];
        if (level.reach >= r) {
            ivec3 top = ivec3(level.dims_x, level.dims_y, level.dims_z) - 1;
            uint x = uint(cell_of(local.x, level.cell_size, top.x));
            uint y = uint(cell_of(local.y, level.cell_size, top.y));
            uint z = uint(cell_of(local.z, level.cell_size, top.z));
            return level.first_start + (z * level.dims_y + y) * level.dims_x + x;
        }
    }
    return pc.large_slot;
}

// ZERO, COUNT, SUMS, STARTS and SCATTER: chunk after chunk, from the
// workgroup's own (a dispatch has at most 65,535 workgroups).
void grid_pass() {
    uint lane = gl_SubgroupInvocationID;
    uint slots = grid_slots();
    bool lights = CULL_PASS == CULL_PASS_GRID_COUNT || CULL_PASS == CULL_PASS_GRID_SCATTER;
    uint chunks = lights ? pc.light_chunks : pc.cell_chunks;
    for (uint g = gl_WorkGroupID.x; g < chunks; g += gl_NumWorkGroups.x) {
        if (CULL_PASS == CULL_PASS_GRID_ZERO) {
            for (uint k = lane; k < CULL_GRID_CHUNK; k += N) {
                uint c = g * CULL_GRID_CHUNK + k;
                if (c < slots) {
                    cell_starts[c] = 0u;
                }
            }
        } else if (CULL_PASS == CULL_PASS_GRID_COUNT) {
            for (uint k = lane; k < CULL_GRID_LIGHTS; k += N) {
                uint i = g * CULL_GRID_LIGHTS + k;
                if (i < pc.ranged_lights) {
                    uint slot = grid_slot(light_spheres[i]);
                    uint rank = slot == NO_ENTRY ? 0u : atomicAdd(cell_starts[slot], 1u);
                    grid_places[i] = uvec2(slot, rank);
                }
            }
        } else if (CULL_PASS == CULL_PASS_GRID_SUMS) {
            uint sum = 0u;
            for (uint k = lane; k < CULL_GRID_CHUNK; k += N) {
                uint c = g * CULL_GRID_CHUNK + k;
                sum += c < slots ? cell_starts[c] : 0u;
            }
            sum = subgroupAdd(sum);
            if (lane == 0u) {
                grid_sums[g] = sum;
            }
        } else if (CULL_PASS == CULL_PASS_GRID_STARTS) {
            uint running = grid_sums[g];
            for (uint k0 = 0u; k0 < CULL_GRID_CHUNK; k0 += N) {
                uint c = g * CULL_GRID_CHUNK + k0 + lane;
                uint count = c < slots ? cell_starts[c] : 0u;
                uint start = running + subgroupExclusiveAdd(count);
                if (c < slots) {
                    cell_starts[c] = start;
                }
                running += subgroupAdd(count);
            }
        } else {
            for (uint k = lane; k < CULL_GRID_LIGHTS; k += N) {
                uint i = g * CULL_GRID_LIGHTS + k;
                if (i < pc.ranged_lights) {
                    uvec2 place = grid_places[i];
                    if (place.x != NO_ENTRY) {
                        uint entry = cell_starts[place.x] + place.y;
                        grid_spheres[entry] = light_spheres[i];
                        grid_lights[entry] = i;
                    }
                }
            }
        }
    }
}

// TOP (one workgroup): the chunks' sums scanned into their starts.
void grid_top_pass() {
    uint lane = gl_SubgroupInvocationID;
    uint running = 0u;
    for (uint g0 = 0u; g0 < pc.cell_chunks; g0 += N) {
        uint g = g0 + lane;
        uint sum = g < pc.cell_chunks ? grid_sums[g] : 0u;
        uint start = running + subgroupExclusiveAdd(sum);
        if (g < pc.cell_chunks) {
            grid_sums[g] = start;
        }
        running += subgroupAdd(sum);
    }
}

void main() {
    if (CULL_PASS == CULL_PASS_LIST) {
        list_pass();
    } else if (CULL_PASS == CULL_PASS_SCAN) {
        scan_pass();
    } else if (CULL_PASS == CULL_PASS_FILL) {
        fill_pass();
    } else if (CULL_PASS == CULL_PASS_GRID_TOP) {
        grid_top_pass();
    } else {
        grid_pass();
    }
}
