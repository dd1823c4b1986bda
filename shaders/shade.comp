#version 460
// Shades one band of the frame: every light applied to every pixel.

#include "shading.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly restrict buffer GBuffer { GpuPixel pixels[]; };
layout(std430, set = 0, binding = 1) readonly restrict buffer Lights { GpuLight lights[]; };
layout(std430, set = 0, binding = 2) readonly restrict buffer Materials { GpuMaterial materials[]; };
layout(std430, set = 0, binding = 3) writeonly restrict buffer Color { vec4 color[]; };
layout(std430, set = 0, binding = 4) writeonly restrict buffer Aovs { GpuAov aovs[]; };

layout(push_constant) uniform Push { ShadeConstants pc; };

void main() {
    uvec2 xy = gl_GlobalInvocationID.xy;
    if (xy.x >= pc.width || xy.y >= pc.rows) {
        return;
    }
    uint i = xy.y * pc.width + xy.x;
    GpuPixel px = pixels[i];

    float len = length(px.normal);
    if (len < 1e-6) {
        color[i] = vec4(pc.background, 0.0);
        if ((pc.flags & FLAG_AOVS) != 0u) {
            aovs[i] = GpuAov(vec3(0.0), 0u, vec3(0.0), 0u, vec3(0.0), 0u);
        }
        return;
    }
    vec3 n = px.normal / len;
    vec3 p = px.position;
    vec3 v = pc.camera_kind == CAMERA_PERSPECTIVE ? normalize(pc.camera - p) : pc.camera;
    GpuMaterial m = materials[min(px.material, pc.material_count - 1u)];

    vec3 ambient = m.ka * (pc.ambient * m.ambient);
    vec3 diffuse = vec3(0.0);
    vec3 specular = vec3(0.0);
    uint count = 0u;
    for (uint k = 0u; k < pc.light_count; ++k) {
        if (add_light(lights[k], m, pc.specular_model, p, n, v, diffuse, specular)) {
            count += 1u;
        }
    }
    color[i] = vec4(ambient + diffuse + specular, 1.0);
    if ((pc.flags & FLAG_AOVS) != 0u) {
        aovs[i] = GpuAov(ambient, count, diffuse, 0u, specular, 0u);
    }
}
