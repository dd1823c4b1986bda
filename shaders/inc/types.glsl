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
};

#endif
