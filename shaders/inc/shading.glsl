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
//   attenuation altogether;
// * GGX's D G1(n.v) G1(n.l) / (4 n.v) keeps its per-pixel part (alpha^2
//   G1(n.v) / n.v) in the Surface, forms sin^2 of the half vector's angle
//   as |n x h|^2 (1 - c^2 cancels near the highlight, where it matters
//   most) and takes one division and one square root per light;
// * the Principled Fresnel's colour F = f0 (1 - F_H) + F_H is applied per
//   light in RGB (f0 is the pixel's); spectral frames keep sum(F_H spec
//   c_in) beside sum(spec c_in) instead, since f0 is per band.

#ifndef VKSHADE_SHADING_GLSL
#define VKSHADE_SHADING_GLSL

#include "types.glsl"

layout(constant_id = SPEC_SPECULAR_MODEL) const uint SPECULAR_MODEL = SPECULAR_PHONG;
// Whether the lights that reach each pixel are counted (the lightcount
// AOV); without it, a light's test is one compare fewer.
layout(constant_id = SPEC_COUNT_LIGHTS) const bool COUNT_LIGHTS = true;
// Whether any material has the Principled Fresnel (GGX) or the Principled
// diffuse: without them, neither costs a pipeline anything.
layout(constant_id = SPEC_FRESNEL) const bool FRESNEL = false;
layout(constant_id = SPEC_PRINCIPLED_DIFFUSE) const bool PRINCIPLED_DIFFUSE = false;

// The smallest positive normal float, to keep log2 finite.
const float TINY = 1.17549435e-38;

// One covered pixel, with what every light's evaluation needs.
struct Surface {
    vec3 p;
    vec3 n;          // unit normal
    vec3 m;          // Phong: v - 2 (n.v) n; Blinn-Phong and GGX: v (unit view vector)
    float ndotv;     // n.v, for Phong's m
    float exponent;  // n_s
    float zero_pow;  // x^n_s at x <= 0: 1 for n_s = 0 (x^0 = 1), else 0
    // GGX: alpha^2 (at least GGX_MIN_ALPHA_SQ, so nothing divides by 0),
    // and k = alpha^2 g(n.v) / 2 with g(x) = G1(x) / x, 0 where GGX is
    // dark (n.v <= 0, or alpha^2 at the cut-off).
    float alpha_sq;
    float ggx_k;
    // The Principled Fresnel: f0 (1 for a material without it), eta^2 - 1,
    // F(1) and 1 / (1 - F(1)).
    vec3 f0;
    float eta_sq_minus_1;
    float fresnel_f0;
    float fresnel_scale;
    // The Principled diffuse: roughness (-1: Lambert) and (1 - n.v)^5.
    float diffuse_roughness;
    float fv;
};

// The per-pixel parts of a surface of material `mat` with normal n and
// view vector v (covered or not: a pixel's values are finite either way).
Surface surface_at(vec3 p, vec3 n, vec3 v, GpuMaterial mat) {
    Surface s;
    s.p = p;
    s.n = n;
    s.ndotv = dot(n, v);
    s.m = SPECULAR_MODEL == SPECULAR_PHONG ? v - 2.0 * s.ndotv * n : v;
    s.exponent = mat.exponent;
    s.zero_pow = mat.exponent == 0.0 ? 1.0 : 0.0;
    s.alpha_sq = max(mat.alpha_sq, GGX_MIN_ALPHA_SQ);
    float nv = max(s.ndotv, 0.0);
    float gv = 2.0 / (nv + sqrt(s.alpha_sq + (1.0 - s.alpha_sq) * nv * nv));
    s.ggx_k = s.ndotv > 0.0 && mat.alpha_sq > 0.0 ? 0.5 * s.alpha_sq * gv : 0.0;
    s.f0 = mat.f0;
    s.eta_sq_minus_1 = mat.eta_sq_minus_1;
    s.fresnel_f0 = mat.fresnel_f0;
    s.fresnel_scale = mat.fresnel_scale;
    s.diffuse_roughness = mat.diffuse_roughness;
    float q = clamp(1.0 - s.ndotv, 0.0, 1.0);
    s.fv = (q * q) * (q * q) * q;
    return s;
}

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

// GGX in vkshade's units for a light along u: pi D G1(n.v) G1(n.l) /
// (4 n.v) = k n.l |h|^4 / ((n.l + sqrt(a2 + (1 - a2) n.l^2)) Y^2), with h
// = v - u unnormalised and Y = a2 (n.h)^2 + |n x h|^2, so that D's
// 1 + (a2 - 1) c^2 = Y / |h|^2 has no cancellation. Finite for any u (a
// light that adds nothing is masked by its weight).
float ggx_term(Surface s, float ndotl, vec3 h, float hh) {
    float c = dot(s.n, h);
    vec3 x = cross(s.n, h);
    float y = max(s.alpha_sq * c * c + dot(x, x), 1e-30);
    float nl = max(ndotl, 0.0);
    float g = nl + sqrt(s.alpha_sq + (1.0 - s.alpha_sq) * nl * nl);
    return s.ggx_k * nl * (hh * hh) / (g * y * y);
}

// The Principled Fresnel's interpolant F_H for half vector h (v - u,
// unnormalised, hh = |h|^2): the dielectric Fresnel at l.h, (F(l.h) -
// F(1)) / (1 - F(1)), its two quotients A and B over one division.
float fresnel_h(Surface s, vec3 u, vec3 h, float hh) {
    float c = clamp(-dot(u, h) * inversesqrt(max(hh, TINY)), 0.0, 1.0);
    float g = sqrt(s.eta_sq_minus_1 + c * c);
    float gm = g - c, gp = g + c;
    float b_den = c * gm + 1.0, b_num = c * gp - 1.0;
    float f = 0.5 * gm * gm * (b_den * b_den + b_num * b_num) / max(gp * gp * b_den * b_den, TINY);
    return clamp((f - s.fresnel_f0) * s.fresnel_scale, 0.0, 1.0);
}

// The Principled diffuse over Lambert, for a light along u with n.l = ndotl.
float principled_diffuse(Surface s, vec3 u, float ndotl) {
    float q = clamp(1.0 - ndotl, 0.0, 1.0);
    float fl = (q * q) * (q * q) * q;
    // u.v, with Phong's m = v - 2 (n.v) n.
    float udotv = dot(u, s.m) - (SPECULAR_MODEL == SPECULAR_PHONG ? 2.0 * s.ndotv * ndotl : 0.0);
    float rr = s.diffuse_roughness * (1.0 - udotv);
    float f = (1.0 - 0.5 * s.fv) * (1.0 - 0.5 * fl) + rr * (fl + s.fv + fl * s.fv * (rr - 1.0));
    return s.diffuse_roughness < 0.0 ? 1.0 : f;
}

// The weights of a light arriving along u with distance weight a = s * a
// (0 for a light that cannot reach the point): diffuse a * ndotl (times
// the Principled diffuse's factor) and specular a * spec, zero where the
// light is behind the surface, the Principled Fresnel's F_H (0 without
// it), and whether it counts.
void weights(Surface s, vec3 u, float a, out float wd, out float ws, out float fh, out uint lit) {
    float ndotl = -dot(u, s.n);
    float spec;
    fh = 0.0;
    if (SPECULAR_MODEL == SPECULAR_GGX) {
        vec3 h = s.m - u;
        float hh = dot(h, h);
        spec = ggx_term(s, ndotl, h, hh);
        if (FRESNEL) {
            fh = fresnel_h(s, u, h, hh);
        }
    } else {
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
        spec = x > 0.0 ? pow_positive(x, s.exponent) : s.zero_pow;
    }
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
    float diffuse = PRINCIPLED_DIFFUSE ? ndotl * principled_diffuse(s, u, ndotl) : ndotl;
    wd = w * diffuse;
    ws = w * spec;
}

// Adds a pair of lights with weights (d0, s0, f0, c0) and (d1, s1, f1,
// c1) at surface s in one write.
void add_pair(Surface s, vec3 color0, float d0, float s0, float f0, uint c0, vec3 color1,
              float d1, float s1, float f1, uint c1, inout Sums sums) {
    sums.diffuse += d0 * color0 + d1 * color1;
    if (FRESNEL) {
        sums.specular += (s0 * (s.f0 + (1.0 - s.f0) * f0)) * color0 +
                         (s1 * (s.f0 + (1.0 - s.f0) * f1)) * color1;
    } else {
        sums.specular += s0 * color0 + s1 * color1;
    }
    if (COUNT_LIGHTS) {
        sums.count += c0 + c1;
    }
}

void directional_weights(GpuDirectional l, Surface s, bool plain, out float wd, out float ws,
                         out float fh, out uint lit) {
    weights(s, l.direction, l.weight, wd, ws, fh, lit);
}

// Defines NAME(l0, l1, s, sums), which adds a pair of LIGHTs weighed by
// WEIGHTS(light, s, PLAIN, wd, ws, fh, lit) in one write.
#define PAIR_ADDER(NAME, LIGHT, WEIGHTS, PLAIN)                                  \
    void NAME(LIGHT l0, LIGHT l1, Surface s, inout Sums sums) {                  \
        float d0, s0, f0, d1, s1, f1;                                            \
        uint c0, c1;                                                             \
        WEIGHTS(l0, s, PLAIN, d0, s0, f0, c0);                                   \
        WEIGHTS(l1, s, PLAIN, d1, s1, f1, c1);                                   \
        add_pair(s, l0.color, d0, s0, f0, c0, l1.color, d1, s1, f1, c1, sums);   \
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
void point_weights(GpuPoint l, Surface s, bool plain, out float wd, out float ws, out float fh,
                   out uint lit) {
    float dist_sq, r;
    vec3 u = direction_from(l.position, s, dist_sq, r);
    // F = code for code >= 0: 1, or 0 for padding.
    float a = plain ? l.code : attenuation(dist_sq, r, l.inv_range_sq, l.code, l.code);
    weights(s, u, a, wd, ws, fh, lit);
}

PAIR_ADDER(add_point_pair, GpuPoint, point_weights, false)
PAIR_ADDER(add_plain_point_pair, GpuPoint, point_weights, true)

void spot_weights(GpuSpot l, Surface s, bool plain, out float wd, out float ws, out float fh,
                  out uint lit) {
    float dist_sq, r;
    vec3 u = direction_from(l.position, s, dist_sq, r);
    float a = plain ? 1.0 : attenuation(dist_sq, r, l.inv_range_sq, l.code, 1.0);
    float cos_phi = dot(u, l.direction);
    // Inside a cone of at most 180 degrees cos_phi > 0, so pow_positive
    // is exact there; outside it the spot factor is 0.
    float spot = cos_phi < l.cos_half_angle ? 0.0 : pow_positive(cos_phi, abs(l.code) - 1.0);
    weights(s, u, spot * a, wd, ws, fh, lit);
}

PAIR_ADDER(add_spot_pair, GpuSpot, spot_weights, false)
PAIR_ADDER(add_plain_spot_pair, GpuSpot, spot_weights, true)

#endif
