// Typed reads of shade.comp's texel buffers: each returns the struct of
// types.glsl that the host wrote (src/gpu/pack/), built from its texels in
// member order, so the layout test's offsets are what the kernel reads.
// Everything is read through texel buffers: lavapipe loads storage-buffer
// data one lane and one component at a time, while a texel fetch is one
// gather per texel. Include after shade.comp's bindings.

#ifndef VKSHADE_FETCH_GLSL
#define VKSHADE_FETCH_GLSL

GpuPixel fetch_pixel(uint i) {
    vec4 a = texelFetch(pixel_texels, int(2u * i));
    vec4 b = texelFetch(pixel_texels, int(2u * i + 1u));
    return GpuPixel(a.xyz, floatBitsToUint(a.w), b.xyz, floatBitsToUint(b.w));
}

GpuMaterial fetch_material(uint m) {
    vec4 a = texelFetch(material_texels, int(5u * m));
    vec4 b = texelFetch(material_texels, int(5u * m + 1u));
    vec4 c = texelFetch(material_texels, int(5u * m + 2u));
    vec4 d = texelFetch(material_texels, int(5u * m + 3u));
    vec4 e = texelFetch(material_texels, int(5u * m + 4u));
    return GpuMaterial(a.xyz, a.w, b.xyz, b.w, c.xyz, c.w, d.xyz, d.w, e.x, e.y, e.z, e.w);
}

// Pixel i's own diffuse and specular colours (where FLAG_ALBEDO and
// FLAG_GLOSS say the band has them).
vec3 fetch_albedo(uint i) {
    return texelFetch(pixel_colors, int(2u * i)).xyz;
}

vec3 fetch_gloss(uint i) {
    return texelFetch(pixel_colors, int(2u * i + 1u)).xyz;
}

GpuDirectional directional_at(samplerBuffer records, uint t) {
    vec4 a = texelFetch(records, int(t));
    vec4 b = texelFetch(records, int(t + 1u));
    return GpuDirectional(a.xyz, a.w, b.xyz, b.w);
}

GpuPoint point_at(samplerBuffer records, uint t) {
    vec4 a = texelFetch(records, int(t));
    vec4 b = texelFetch(records, int(t + 1u));
    return GpuPoint(a.xyz, a.w, b.xyz, b.w);
}

GpuSpot spot_at(samplerBuffer records, uint t) {
    vec4 a = texelFetch(records, int(t));
    vec4 b = texelFetch(records, int(t + 1u));
    vec4 c = texelFetch(records, int(t + 2u));
    return GpuSpot(a.xyz, a.w, b.xyz, b.w, c.xyz, c.w);
}

GpuPointPair point_pair_at(samplerBuffer records, uint t) {
    vec4 a = texelFetch(records, int(t));
    vec4 b = texelFetch(records, int(t + 1u));
    vec4 c = texelFetch(records, int(t + 2u));
    return GpuPointPair(a.xyz, a.w, b.x, b.y, b.z, b.w, c.x, c.y, c.z, c.w);
}

// The pairs every loop takes: record pair q of a run from texel `t` (the
// frame's light buffer, or a tile's list). A plain pair is one record of
// two lights with no range and no falloff (code 1).
void directional_pair(uint t, out GpuDirectional l0, out GpuDirectional l1) {
    l0 = directional_at(light_texels, t);
    l1 = directional_at(light_texels, t + 2u);
}

void plain_point_pair(uint t, out GpuPoint l0, out GpuPoint l1) {
    GpuPointPair p = point_pair_at(light_texels, t);
    l0 = GpuPoint(p.position0, 0.0, vec3(p.color0_r, p.color0_g, p.color0_b), 1.0);
    l1 = GpuPoint(vec3(p.position1_x, p.position1_y, p.position1_z), 0.0,
                  vec3(p.color1_r, p.color1_g, p.color1_b), 1.0);
}

void point_pair(uint t, out GpuPoint l0, out GpuPoint l1) {
    l0 = point_at(light_texels, t);
    l1 = point_at(light_texels, t + 2u);
}

void spot_pair(uint t, out GpuSpot l0, out GpuSpot l1) {
    l0 = spot_at(light_texels, t);
    l1 = spot_at(light_texels, t + 3u);
}

void listed_point_pair(uint t, out GpuPoint l0, out GpuPoint l1) {
    l0 = point_at(tile_lights, t);
    l1 = point_at(tile_lights, t + 2u);
}

void listed_spot_pair(uint t, out GpuSpot l0, out GpuSpot l1) {
    l0 = spot_at(tile_lights, t);
    l1 = spot_at(tile_lights, t + 3u);
}

#endif
