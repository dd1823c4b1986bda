#version 460
// Not dispatched: it declares every GPU struct in a std430 block so that
// the layout test (`gpu::types::tests`) sees each struct's member offsets
// and array stride as glslang lays them out, including structs that the
// real shaders read through texel buffers.

#include "types.glsl"

layout(local_size_x = 1) in;

layout(std430, set = 0, binding = 0) buffer Directional { GpuDirectional directional[]; };
layout(std430, set = 0, binding = 1) buffer Points { GpuPoint points[]; };
layout(std430, set = 0, binding = 2) buffer Spots { GpuSpot spots[]; };
layout(std430, set = 0, binding = 9) buffer PointPairs { GpuPointPair point_pairs[]; };
layout(std430, set = 0, binding = 3) buffer Materials { GpuMaterial materials[]; };
layout(std430, set = 0, binding = 4) buffer Pixels { GpuPixel pixels[]; };
layout(std430, set = 0, binding = 5) buffer Aovs { GpuAov aovs[]; };
layout(std430, set = 0, binding = 6) buffer Constants { ShadeConstants constants[]; };
layout(std430, set = 0, binding = 7) buffer Tiles { TileInfo tiles[]; };
layout(std430, set = 0, binding = 8) buffer Partial { GpuSums partial[]; };
layout(std430, set = 0, binding = 10) buffer CullPush { CullConstants cull_constants[]; };
layout(std430, set = 0, binding = 11) buffer Totals { CullTotals totals[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    directional[i + 1u] = directional[i];
    points[i + 1u] = points[i];
    spots[i + 1u] = spots[i];
    point_pairs[i + 1u] = point_pairs[i];
    materials[i + 1u] = materials[i];
    pixels[i + 1u] = pixels[i];
    aovs[i + 1u] = aovs[i];
    constants[i + 1u] = constants[i];
    tiles[i + 1u] = tiles[i];
    partial[i + 1u] = partial[i];
    cull_constants[i + 1u] = cull_constants[i];
    totals[i + 1u] = totals[i];
}
