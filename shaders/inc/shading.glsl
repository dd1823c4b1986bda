// SHADING.md in GLSL: one light's contribution at one surface point.

#ifndef VKSHADE_SHADING_GLSL
#define VKSHADE_SHADING_GLSL

#include "types.glsl"

// x^n with x^0 = 1 (also for x = 0); GLSL's pow is undefined for x = 0, n <= 0.
float pow0(float x, float n) {
    if (n == 0.0) {
        return 1.0;
    }
    return x > 0.0 ? pow(x, n) : 0.0;
}

// Adds light `l`'s k_d*I_d and k_s*I_s at point p (unit normal n, unit view
// vector v) to `diffuse` and `specular`; returns whether it contributed.
bool add_light(GpuLight l, GpuMaterial m, uint specular_model, vec3 p, vec3 n, vec3 v,
               inout vec3 diffuse, inout vec3 specular) {
    vec3 u;
    float a = 1.0;
    if (l.kind == LIGHT_DIRECTIONAL) {
        u = l.direction;
    } else {
        vec3 d = p - l.position;
        float dist_sq = dot(d, d);
        if (dist_sq == 0.0) {
            return false; // the direction is undefined at the light itself
        }
        u = d * inversesqrt(dist_sq);
        if (l.falloff == FALLOFF_INVERSE_SQUARE) {
            a = 1.0 / max(dist_sq, 1e-4);
        }
        // W = saturate(1 - (dist/r)^4)^2, with (dist/r)^4 = (dist^2 / r^2)^2.
        float q = dist_sq * l.inv_range_sq;
        float w = clamp(1.0 - q * q, 0.0, 1.0);
        a *= w * w;
    }

    float s = 1.0;
    if (l.kind == LIGHT_SPOT) {
        float cos_phi = dot(u, l.direction);
        if (cos_phi < l.cos_half_angle) {
            return false;
        }
        s = pow0(max(cos_phi, 0.0), l.spot_exponent);
    }
    if (s * a <= 0.0) {
        return false;
    }

    float ndotl = -dot(u, n);
    if (ndotl <= 0.0) {
        return false;
    }
    vec3 c_in = l.color * (s * a);

    float spec;
    if (specular_model == SPECULAR_BLINN) {
        vec3 h = v - u;
        float h_sq = dot(h, h);
        spec = h_sq > 0.0 ? pow0(max(dot(n, h * inversesqrt(h_sq)), 0.0), m.exponent) : 0.0;
    } else {
        vec3 r = u - 2.0 * dot(u, n) * n;
        spec = pow0(max(dot(r, v), 0.0), m.exponent);
    }
    diffuse += m.kd * ndotl * (c_in * m.diffuse);
    specular += m.ks * spec * (c_in * m.specular);
    return true;
}

#endif
