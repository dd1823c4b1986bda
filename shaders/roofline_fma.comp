#version 460
// FMA throughput: each invocation runs ITERATIONS rounds of eight
// independent vec4 FMA chains (64 flops per round), then stores one value
// so nothing is optimised away. ITERATIONS stays far below lavapipe's loop
// limit of 65535.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;
layout(std430, set = 0, binding = 0) writeonly restrict buffer Out { vec4 result[]; };
layout(push_constant) uniform Push { float seed; uint iterations; } pc;

void main() {
    vec4 a = vec4(pc.seed, pc.seed * 0.5, pc.seed * 0.25, pc.seed * 0.125) + float(gl_GlobalInvocationID.x) * 1e-7;
    vec4 m = vec4(0.999999);
    vec4 c = vec4(1e-7);
    vec4 x0 = a, x1 = a + 1.0, x2 = a + 2.0, x3 = a + 3.0, x4 = a + 4.0, x5 = a + 5.0, x6 = a + 6.0, x7 = a + 7.0;
    for (uint i = 0u; i < pc.iterations; ++i) {
        x0 = fma(x0, m, c); x1 = fma(x1, m, c); x2 = fma(x2, m, c); x3 = fma(x3, m, c);
        x4 = fma(x4, m, c); x5 = fma(x5, m, c); x6 = fma(x6, m, c); x7 = fma(x7, m, c);
    }
    result[gl_GlobalInvocationID.x] = x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7;
}
