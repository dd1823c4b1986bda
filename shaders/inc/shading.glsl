// SHADING.md in GLSL, arranged for SIMD throughput.
//
// Lights arrive grouped by kind (directional, then point, then spot), so
// each group has its own loop with no per-light branch on the kind. Inside
// a loop nothing branches: every test becomes a select, because a SIMD
// implementation such as lavapipe runs both sides of a divergent branch
// anyway. Per-pixel constants are hoisted out of the loops:
//
// * the material colours factor out of the sums, since
//   sum(k_d ndotl (c_in * c_m)) = k_d c_m * sum(ndotl c_in), and likewise
//   for specular, so a light adds two scalar-times-colour FMAs;
// * Phong's r.v = u.v - 2 (u.n)(n.v) needs one dot product per light.

#ifndef VKSHADE_SHADING_GLSL
#define VKSHADE_SHADING_GLSL

#include "types.glsl"

layout(constant_id = 0) const uint SPECULAR_MODEL = SPECULAR_PHONG;

// The smallest positive normal float, to keep log2 finite.
const float TINY = 1.17549435e-38;

// x^n with x^0 = 1 (also for x = 0) and 0^n = 0 for n > 0; GLSL's pow is
// undefined at x = 0, so it is only ever evaluated at x > 0.
float pow0(float x, float n) {
    float r = exp2(n * log2(max(x, TINY)));
    return n == 0.0 ? 1.0 : (x > 0.0 ? r : 0.0);
}

// One covered pixel, with what every light's evaluation needs.
struct Surface {
    vec3 p;
    vec3 n;          // unit normal
    vec3 v;          // unit view vector
    float ndotv;
    float exponent;  // n_s
};

// Sums over lights of ndotl * c_in and spec * c_in, and the count of lights
// that contributed.
struct Sums {
    vec3 diffuse;
    vec3 specular;
    uint count;
};

// Specular factor for incoming direction u, with ndotl = -dot(u, n).
float specular_factor(Surface s, vec3 u, float ndotl) {
    if (SPECULAR_MODEL == SPECULAR_BLINN) {
        vec3 h = s.v - u;
        float h_sq = dot(h, h);
        float ndoth = dot(s.n, h) * inversesqrt(max(h_sq, TINY));
        return h_sq > 0.0 ? pow0(max(ndoth, 0.0), s.exponent) : 0.0;
    } else {
        // r = u - 2 dot(u, n) n, so dot(r, v) = dot(u, v) + 2 ndotl ndotv.
        float rdotv = dot(u, s.v) + 2.0 * ndotl * s.ndotv;
        return pow0(max(rdotv, 0.0), s.exponent);
    }
}

// Adds a light arriving along u with colour c_in = color * weight, where
// `weight` (s * a) is 0 for a light that cannot reach the point.
void accumulate(Surface s, vec3 u, vec3 color, float weight, inout Sums sums) {
    float ndotl = -dot(u, s.n);
    bool lit = ndotl > 0.0 && weight > 0.0;
    float spec = specular_factor(s, u, ndotl);
    float wd = lit ? weight * ndotl : 0.0;
    float ws = lit ? weight * spec : 0.0;
    sums.diffuse += wd * color;
    sums.specular += ws * color;
    sums.count += lit ? 1u : 0u;
}

void add_directional(GpuLight l, Surface s, inout Sums sums) {
    accumulate(s, l.direction, l.color, 1.0, sums);
}

// The direction from a positioned light and its distance weight a = F * W;
// `ok` is false at the light itself, where the direction is undefined.
float positioned(GpuLight l, Surface s, out vec3 u) {
    vec3 d = s.p - l.position;
    float dist_sq = dot(d, d);
    u = d * inversesqrt(max(dist_sq, TINY));
    float f = l.falloff == FALLOFF_INVERSE_SQUARE ? 1.0 / max(dist_sq, 1e-4) : 1.0;
    // W = saturate(1 - (dist/r)^4)^2 with (dist/r)^4 = (dist^2 / r^2)^2.
    float q = dist_sq * l.inv_range_sq;
    float w = clamp(1.0 - q * q, 0.0, 1.0);
    return dist_sq > 0.0 ? f * w * w : 0.0;
}

void add_point(GpuLight l, Surface s, inout Sums sums) {
    vec3 u;
    float a = positioned(l, s, u);
    accumulate(s, u, l.color, a, sums);
}

void add_spot(GpuLight l, Surface s, inout Sums sums) {
    vec3 u;
    float a = positioned(l, s, u);
    float cos_phi = dot(u, l.direction);
    float spot = cos_phi < l.cos_half_angle ? 0.0 : pow0(max(cos_phi, 0.0), l.spot_exponent);
    accumulate(s, u, l.color, spot * a, sums);
}

#endif
