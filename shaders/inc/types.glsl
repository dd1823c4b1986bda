// GPU data shared with Rust: src/gpu/types.rs defines the same structs,
// field for field, in std430 layout, and the same constants. Change both
// together; the layout tests (`gpu::types::tests`) read the compiled
// SPIR-V and this file, and fail on any difference.

#ifndef VKSHADE_TYPES_GLSL
#define VKSHADE_TYPES_GLSL

const uint CAMERA_PERSPECTIVE = 0u;
const uint CAMERA_ORTHOGRAPHIC = 1u;

const uint SPECULAR_PHONG = 0u;
const uint SPECULAR_BLINN = 1u;

// The edge of the square screen tile a workgroup shades, in pixels; the
// culling tile too.
const uint TILE = 8u;
// How workgroups are spread over the band's tiles (see shade.comp).
const uint INTERLEAVE = 64u;

// ShadeConstants.flags
const uint FLAG_FIRST_WINDOW = 1u;  // start the sums from zero
const uint FLAG_LAST_WINDOW = 2u;   // write the pixel, not the sums
const uint FLAG_ALBEDO = 4u;        // pixel_colors holds diffuse colours
const uint FLAG_GLOSS = 8u;         // pixel_colors holds specular colours

// The light loops a pipeline has (its LOOPS specialization constant).
// "Plain" lights have no range and no falloff (the seed's model).
const uint LOOP_DIRECTIONAL = 1u;    // directional lights, every pixel
const uint LOOP_PLAIN_POINTS = 2u;   // plain point lights, every pixel
const uint LOOP_POINTS = 4u;         // other point lights, every pixel
const uint LOOP_PLAIN_SPOTS = 8u;    // plain spot lights, every pixel
const uint LOOP_SPOTS = 16u;         // other spot lights, every pixel
const uint LOOP_LISTED_POINTS = 32u; // the tile's list of point lights
const uint LOOP_LISTED_SPOTS = 64u;  // the tile's list of spot lights

// The rows of a spectral frame's constants (shade.comp's spectral_data),
// SPECTRUM_TEXELS texels each, in the order src/gpu/pack/spectral.rs writes
// them.
const uint SD_CMF = 0u;               // x̄, ȳ, z̄: each band's weight in X, Y, Z
const uint SD_SMITS = 3u;             // Smits' seven basis spectra
const uint SD_BACKGROUND = 10u;       // the background spectrum
const uint SD_MATERIALS = 11u;        // then per material:
const uint SD_ROWS_PER_MATERIAL = 3u; // k_d C_d, k_s C_s, k_a (C_a o I_a)

// Normals shorter than this mark an empty pixel (src/gbuffer/mod.rs's
// EMPTY_NORMAL_LENGTH).
const float EMPTY_NORMAL_LENGTH = 1e-6;

// CIE XYZ to linear sRGB (IEC 61966-2-1), column-major: the transpose of
// src/spectral/mod.rs's row-major XYZ_TO_SRGB.
const mat3 XYZ_TO_SRGB = mat3(3.2404542, -0.9692660, 0.0556434,
                              -1.5371385, 1.8760108, -0.2040259,
                              -0.4985314, 0.0415560, 1.0572252);

// Lights are records of RGBA32F texels in one texel buffer, each kind in
// runs of its own record (src/gpu/types.rs lays them out). Every run has
// an even length, padded with a light that adds nothing, so the shader
// always takes lights two at a time.

// Two texels.
struct GpuDirectional {
    vec3 direction;       // where the rays travel (unit)
    float weight;         // 1; 0 for padding
    vec3 color;           // c_L with intensity applied
    float pad0;
};

// Two texels. `code` is 1 for no falloff, -1 for inverse-square falloff,
// and 0 for padding (the light then weighs nothing).
struct GpuPoint {
    vec3 position;
    float inv_range_sq;   // 1 / r^2, or 0 for no range
    vec3 color;
    float code;
};

// Three texels: two plain point lights (no range, no falloff), which only
// ever come in pairs, so need no padding and no code.
struct GpuPointPair {
    vec3 position0;
    float color0_r;
    float color0_g;
    float color0_b;
    float position1_x;
    float position1_y;
    float position1_z;
    float color1_r;
    float color1_g;
    float color1_b;
};

// Three texels. `code` is (1 + n_L), negated for inverse-square falloff;
// padding has cos_half_angle = 2, outside any cone.
struct GpuSpot {
    vec3 position;
    float inv_range_sq;
    vec3 color;
    float code;
    vec3 direction;       // the aim (unit)
    float cos_half_angle; // cos(cone_angle / 2)
};

// Three texels. The material's factors and colours multiplied on the
// host: kd_diffuse = k_d c_m, ks_specular = k_s c_s and
// ka_ambient = k_a (c_a o c_am), with the scene's ambient light c_a.
struct GpuMaterial {
    vec3 kd_diffuse;
    float exponent;       // n_s
    vec3 ks_specular;
    float kd;             // k_d, for a pixel with its own diffuse colour
    vec3 ka_ambient;
    float ks;             // k_s, for a pixel with its own specular colour
};

// Two texels.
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

// A pixel's lights are one sequence of light pairs, the loops' runs in
// the order of LOOP_*: the directional pairs, the plain and other point
// pairs, the plain and other spot pairs, then the tile's listed point
// pairs and listed spot pairs. Each dispatch applies the part [window_begin,
// window_end) of it, which keeps every invocation's loops inside
// lavapipe's budget of 65535 iterations.
struct ShadeConstants {
    vec3 camera;          // perspective: eye position; orthographic: v
    uint camera_kind;     // CAMERA_*
    vec3 background;
    uint flags;           // FLAG_*
    uint width;           // pixels per row
    uint rows;            // rows in this band
    uint tiles_x;         // tiles per row
    uint tile_count;      // tiles this band shades: those with a covered pixel
    uint tile_stride;     // ceil(tile_count / INTERLEAVE): the visiting order
    uint material_count;
    uint window_begin;    // in light pairs
    uint window_end;
    uint directional_texel; // where the run of directional lights starts,
    uint directional_pairs; // and its length in pairs
    uint plain_point_texel; // the plain point lights
    uint plain_point_pairs;
    uint point_texel;     // the other point lights every pixel takes
    uint point_pairs;
    uint plain_spot_texel;
    uint plain_spot_pairs;
    uint spot_texel;      // the other spot lights every pixel takes
    uint spot_pairs;
    uint pad0;
    uint pad1;
};

// Partial sums between the dispatches of one band.
struct GpuSums {
    vec3 diffuse;
    uint count;
    vec3 specular;
    uint pad0;
};

// One tile's light list (src/gpu/cull.rs): from texel `first_texel` of
// the list buffer, `point_pairs` pairs of point records (GpuPoint), then
// `spot_pairs` pairs of spot records (GpuSpot), copies of the lights'.
struct TileInfo {
    uint first_texel;
    uint point_pairs;
    uint spot_pairs;
    uint pad0;
};

// Device culling (shaders/cull.comp, src/gpu/cull/device.rs): the pass a
// dispatch runs; the ranged lights (or a block's candidates) one BLOCK,
// COUNT or FILL dispatch tests, 64 an invocation, which keeps every
// invocation's loops inside lavapipe's budget of 65535 iterations; and
// the tiles a block has along each side.
const uint CULL_PASS_COUNT = 0u;    // count each tile's lights, a window of candidates
const uint CULL_PASS_ALLOCATE = 1u; // place each tile's list; pad it
const uint CULL_PASS_FILL = 2u;     // copy each tile's lights, a window of candidates
const uint CULL_PASS_RESET = 3u;    // zero the totals (and compile the shader)
const uint CULL_PASS_BLOCK = 4u;    // each block's candidates, a window of lights
const uint CULL_LIGHTS_PER_DISPATCH = 4096u;
const uint CULL_BLOCK_TILES = 4u;

// The push constants of one culling dispatch.
struct CullConstants {
    vec3 origin;           // where the host grid's cells start (its split boxes)
    float group_size;      // a tile wider than this gets a box per cell
    uint pass;             // CULL_PASS_*
    uint width;            // pixels per row
    uint rows;             // rows in this band
    uint tiles_x;          // tiles per row
    uint tile_count;       // tiles in this band
    uint light_begin;      // the window: of ranged lights (BLOCK), or of a
    uint light_end;        //   block's candidates (COUNT, FILL)
    uint first_window;     // 1: counts start from zero
    uint ranged_points;    // ranged-local lights below this are points
    uint point_texel;      // the first ranged point record in the light buffer
    uint spot_texel;       // the first ranged spot record
    uint padding_texel;    // the padding record (GpuSpot's, read as either kind)
    uint capacity_texels;  // the lists' room
    uint blocks_x;         // blocks per row
    uint block_capacity;   // candidates a block holds; past it, its tiles test every light
    uint light_count;      // the ranged lights
};

// What the culling of one band left for the host.
struct CullTotals {
    uint texels;           // the list texels placed
    uint overflowed_tiles; // tiles whose list found no room (listed nothing)
    uint longest_pairs;    // the most pairs of any tile's list
    uint pad0;
};

#endif
