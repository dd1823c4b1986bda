// docs/model.md in GLSL, arranged for SIMD throughput on a CPU driver.
//
// Lights arrive grouped by kind, so each kind has its own loop with no
// per-light branch on the kind, and two at a time, so a loop iteration
// adds two independent chains to the sums in one write. Inside a loop
// nothing branches: every test is a select, because a SIMD implementation
// such as lavapipe runs both sides of a divergent branch anyway. Whatever
// depends only on the pixel is computed once per pixel, not per light
// (lavapipe hoists nothing out of loops):
//
// * the material colours factor out of the sums, since
//   sum(k_d ndotl (c_in o c_m)) = k_d c_m o sum(ndotl c_in), and likewise
//   for specular, so a light adds two scalar-times-colour products;
// * Phong's r.v, with r = u - 2 (u.n) n, is u.m with m = v - 2 (n.v) n;
//   Blinn-Phong's n.h is n.(v - u) / |v - u| with v - u formed explicitly
//   (|h|^2 as 2 - 2 u.v cancels where u ~ v);
// * x^n at x <= 0 is the pixel's `zero_pow`;
// * a point light's inverse-square factor 1 / max(d^2, 1e-4) is
//   min(r^2, 1e4) with r = inversesqrt(d^2), which the direction needs
//   anyway: one division fewer per light;
// * "plain" lights (no range, no falloff: the model at its simplest) skip the
//   attenuation altogether.

#ifndef VKSHADE_SHADING_GLSL
#define VKSHADE_SHADING_GLSL

#include "types.glsl"

layout(constant_id = SPEC_SPECULAR_MODEL) const uint SPECULAR_MODEL = SPECULAR_PHONG;
// Whether the lights that reach each pixel are counted (the lightcount
// AOV); without it, a light's test is one compare fewer.
layout(constant_id = SPEC_COUNT_LIGHTS) const bool COUNT_LIGHTS = true;

// The smallest positive normal float, to keep log2 finite.
const float TINY = 1.17549435e-38;

// One covered pixel, with what every light's evaluation needs.
struct Surface {
    vec3 p;
    vec3 n;          // unit normal
    vec3 m;          // Phong: v - 2 (n.v) n; Blinn-Phong: v (unit view vector)
    float ndotv;     // n.v, for Phong's m
    float exponent;  // n_s
    float zero_pow;  // x^n_s at x <= 0: 1 for n_s = 0 (x^0 = 1), else 0
};

// Sums over lights of ndotl * c_in and spec * c_in, and the count of
// lights that contributed.
struct Sums {
    vec3 diffuse;
    vec3 specular;
    uint count;
};

// x^n for x > 0. GLSL's pow is undefined at x = 0; here log2 sees at least
// TINY, and callers choose the result for x <= 0 themselves.
float pow_positive(float x, float n) {
    return exp2(n * log2(max(x, TINY)));
}

// The weights of a light arriving along u with distance weight a = s * a
// (0 for a light that cannot reach the point): diffuse a * ndotl and
// specular a * spec, zero where the light is behind the surface, and
// whether it counts.
void weights(Surface s, vec3 u, float a, out float wd, out float ws, out uint lit) {
    float ndotl = -dot(u, s.n);
    float x;
    if (SPECULAR_MODEL == SPECULAR_BLINN) {
        // x = n.h / |h| with h = v - u, formed explicitly: where u ~ v (a
        // light behind a back-facing point, on the view ray) |h| is small,
        // and 2 - 2 u.v would lose all but a few bits of |h|^2.
        vec3 h = s.m - u;
        x = dot(s.n, h) * inversesqrt(max(dot(h, h), TINY));
    } else {
        x = dot(u, s.m);
    }
    float spec = x > 0.0 ? pow_positive(x, s.exponent) : s.zero_pow;
    float w;
    if (COUNT_LIGHTS) {
        bool on = ndotl > 0.0 && a > 0.0;
        w = on ? a : 0.0;
        lit = on ? 1u : 0u;
    } else {
        // A light with a = 0 adds zeros; only the count must skip it.
        w = ndotl > 0.0 ? a : 0.0;
        lit = 0u;
    }
    wd = w * ndotl;
    ws = w * spec;
}

// Adds a pair of lights with weights (d0, s0, c0) and (d1, s1, c1).
void add_pair(vec3 color0, float d0, float s0, uint c0, vec3 color1, float d1, float s1, uint c1,
              inout Sums sums) {
    sums.diffuse += d0 * color0 + d1 * color1;
    sums.specular += s0 * color0 + s1 * color1;
    if (COUNT_LIGHTS) {
        sums.count += c0 + c1;
    }
}

void directional_weights(GpuDirectional l, Surface s, bool plain, out float wd, out float ws,
                         out uint lit) {
    weights(s, l.direction, l.weight, wd, ws, lit);
}

// Defines NAME(l0, l1, s, sums), which adds a pair of LIGHTs weighed by
// WEIGHTS(light, s, PLAIN, wd, ws, lit) in one write.
#define PAIR_ADDER(NAME, LIGHT, WEIGHTS, PLAIN)                         \
    void NAME(LIGHT l0, LIGHT l1, Surface s, inout Sums sums) {         \
        float d0, s0, d1, s1;                                           \
        uint c0, c1;                                                    \
        WEIGHTS(l0, s, PLAIN, d0, s0, c0);                              \
        WEIGHTS(l1, s, PLAIN, d1, s1, c1);                              \
        add_pair(l0.color, d0, s0, c0, l1.color, d1, s1, c1, sums);     \
    }

PAIR_ADDER(add_directional_pair, GpuDirectional, directional_weights, true)

// The direction u from a light at `position`, and r = 1 / dist. At the
// light itself u = 0, so ndotl = 0 and it adds nothing, as docs/model.md's
// undefined direction requires.
vec3 direction_from(vec3 position, Surface s, out float dist_sq, out float r) {
    vec3 d = s.p - position;
    dist_sq = dot(d, d);
    r = inversesqrt(max(dist_sq, TINY));
    return d * r;
}

// The distance weight a = F * W, where F is the inverse-square factor when
// `code` < 0 and `f_none` otherwise.
float attenuation(float dist_sq, float r, float inv_range_sq, float code, float f_none) {
    float f = code < 0.0 ? min(r * r, 1e4) : f_none;
    // W = saturate(1 - (dist/r)^4)^2 with (dist/r)^4 = (dist^2 / r^2)^2,
    // which is never negative, so 1 - it is at most 1.
    float q = dist_sq * inv_range_sq;
    float w = max(1.0 - q * q, 0.0);
    return f * w * w;
}

// PLAIN: the light has no range and no falloff (a = 1, or 0 for padding).
void point_weights(GpuPoint l, Surface s, bool plain, out float wd, out float ws, out uint lit) {
    float dist_sq, r;
    vec3 u = direction_from(l.position, s, dist_sq, r);
    // F = code for code >= 0: 1, or 0 for padding.
    float a = plain ? l.code : attenuation(dist_sq, r, l.inv_range_sq, l.code, l.code);
    weights(s, u, a, wd, ws, lit);
}

PAIR_ADDER(add_point_pair, GpuPoint, point_weights, false)
PAIR_ADDER(add_plain_point_pair, GpuPoint, point_weights, true)

void spot_weights(GpuSpot l, Surface s, bool plain, out float wd, out float ws, out uint lit) {
    float dist_sq, r;
    vec3 u = direction_from(l.position, s, dist_sq, r);
    float a = plain ? 1.0 : attenuation(dist_sq, r, l.inv_range_sq, l.code, 1.0);
    float cos_phi = dot(u, l.direction);
    // Inside a cone of at most 180 degrees cos_phi > 0, so pow_positive
    // is exact there; outside it the spot factor is 0.
    float spot = cos_phi < l.cos_half_angle ? 0.0 : pow_positive(cos_phi, abs(l.code) - 1.0);
    weights(s, u, spot * a, wd, ws, lit);
}

PAIR_ADDER(add_spot_pair, GpuSpot, spot_weights, false)
PAIR_ADDER(add_plain_spot_pair, GpuSpot, spot_weights, true)

#endif
