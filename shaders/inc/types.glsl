// GPU data shared with Rust: src/gpu/types.rs defines the same structs,
// field for field, in std430 layout. Change both together; the layout test
// (`gpu::types::tests`) reads this file's compiled SPIR-V and fails on any
// difference.

#ifndef VKSHADE_TYPES_GLSL
#define VKSHADE_TYPES_GLSL

const uint LIGHT_POINT = 0u;
const uint LIGHT_DIRECTIONAL = 1u;
const uint LIGHT_SPOT = 2u;

const uint FALLOFF_NONE = 0u;
const uint FALLOFF_INVERSE_SQUARE = 1u;

const uint CAMERA_PERSPECTIVE = 0u;
const uint CAMERA_ORTHOGRAPHIC = 1u;

const uint SPECULAR_PHONG = 0u;
const uint SPECULAR_BLINN = 1u;

const uint FLAG_AOVS = 1u;

struct GpuLight {
    vec3 position;        // point, spot
    uint kind;            // LIGHT_*
    vec3 direction;       // directional: where rays travel; spot: aim (unit)
    float cos_half_angle; // spot: cos(cone_angle / 2); others: -2 (always inside)
    vec3 color;           // c_L with intensity applied
    float spot_exponent;  // n_L; 0 for other kinds
    float inv_range_sq;   // 1 / r^2, or 0 for no range
    uint falloff;         // FALLOFF_*
    float range;          // r, or 0 for no range (for culling)
    uint pad0;
};

struct GpuMaterial {
    vec3 diffuse;
    float exponent;
    vec3 specular;
    float ka;
    vec3 ambient;
    float kd;
    float ks;
    uint pad0;
    uint pad1;
    uint pad2;
};

struct GpuPixel {
    vec3 position;
    uint material;
    vec3 normal;          // not normalised; length < 1e-6 marks an empty pixel
    uint pad0;
};

struct GpuAov {
    vec3 ambient;
    uint lightcount;
    vec3 diffuse;
    uint pad0;
    vec3 specular;
    uint pad1;
};

struct ShadeConstants {
    vec3 camera;          // perspective: eye position; orthographic: v
    uint camera_kind;     // CAMERA_*
    vec3 ambient;         // the scene's c_a
    uint specular_model;  // SPECULAR_*
    vec3 background;
    uint light_count;
    uint width;           // pixels per row
    uint rows;            // rows in this dispatch (one band of the frame)
    uint material_count;
    uint flags;           // FLAG_*
    uint directional_count; // lights[0, d) are directional,
    uint point_count;     // lights[d, d + p) point, the rest spot
    uint tile_count;      // 8x8 tiles in this band
    uint tile_stride;     // ceil(tile_count / INTERLEAVE): the visiting order
    uint ranged_begin;    // lights[ranged_begin, + ranged_points) are ranged points,
    uint ranged_points;   // then ranged_spots ranged spots; with FLAG_CULLED they
    uint ranged_spots;    // come from the tile's list instead of every pixel
    uint tiles_x;         // tiles per row
    uint window_begin;    // this dispatch applies the pixel's lights
    uint window_end;      // [window_begin, window_end) of its sequence
    uint pad0;
    uint pad1;
};

const uint FLAG_CULLED = 2u;
const uint FLAG_FIRST_WINDOW = 4u;  // start the sums from zero
const uint FLAG_LAST_WINDOW = 8u;   // write the pixel, not the sums

// Partial sums between the dispatches of one band.
struct GpuSums {
    vec3 diffuse;
    uint count;
    vec3 specular;
    uint pad0;
};

// Per-tile light list, as the culling pass leaves it: `offset` into the
// list buffer, then `points` point and `spots` spot light indices;
// `fallback` != 0 means the list did not fit and the tile applies every
// ranged light instead.
struct TileInfo {
    uint offset;
    uint points;
    uint spots;
    uint fallback;
};

const uint CULL_COUNT = 0u;
const uint CULL_WRITE = 1u;

struct CullConstants {
    vec3 grid_origin;
    float cell_size;
    uvec3 grid_dims;
    uint mode;            // CULL_COUNT or CULL_WRITE
    uint width;
    uint rows;
    uint tiles_x;
    uint tile_count;
    uint ranged_begin;
    uint ranged_points;
    uint ranged_spots;
    uint large_count;     // ranged lights too big for the grid, tested by every tile
};

#endif
