#version 460
// Memory bandwidth: each invocation copies one vec4 from a storage buffer
// (MODE 0) or from a texel buffer (MODE 1) to a storage buffer, with a
// multiply so the copy is real work: 32 bytes of traffic per invocation.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;
layout(constant_id = 0) const uint MODE = 0u;
layout(std430, set = 0, binding = 0) readonly restrict buffer In { vec4 src[]; };
layout(set = 0, binding = 1) uniform samplerBuffer src_texels;
layout(std430, set = 0, binding = 2) writeonly restrict buffer Out { vec4 dst[]; };
layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.y * 65535u * 64u + gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    vec4 v = MODE == 0u ? src[i] : texelFetch(src_texels, int(i));
    dst[i] = v * 1.0001;
}
