// The light loops of shade.comp, written once for RGB and spectral frames.
//
// A pixel's lights are one sequence of light pairs (types.glsl,
// ShadeConstants): the runs below in order, each run's pairs applied by a
// loop of its own. A dispatch applies only the part of the sequence in
// its window, so `slot` counts the pairs before each run. Include inside
// shade.comp's main, where the pixels' surfaces `s`, sums `sums`, the
// tile's list `info` and `slot` are in scope.

#ifndef VKSHADE_LOOPS_GLSL
#define VKSHADE_LOOPS_GLSL

// Every run a pipeline may loop over, in the order of the sequence:
// RUN(bit of LOOPS, pairs, light type, FETCH_PAIR(q) reading pair q into
// `a` and `b`, the RGB pair adder, the weights, whether the run is plain).
#define LIGHT_RUNS(RUN)                                                                        \
    RUN(LOOP_DIRECTIONAL, pc.directional_pairs, GpuDirectional,                                \
        directional_pair(pc.directional_texel + 4u * q, a, b), add_directional_pair,           \
        directional_weights, true)                                                             \
    RUN(LOOP_PLAIN_POINTS, pc.plain_point_pairs, GpuPoint,                                     \
        plain_point_pair(pc.plain_point_texel + 3u * q, a, b), add_plain_point_pair,           \
        point_weights, true)                                                                   \
    RUN(LOOP_POINTS, pc.point_pairs, GpuPoint, point_pair(pc.point_texel + 4u * q, a, b),      \
        add_point_pair, point_weights, false)                                                  \
    RUN(LOOP_PLAIN_SPOTS, pc.plain_spot_pairs, GpuSpot,                                        \
        spot_pair(pc.plain_spot_texel + 6u * q, a, b), add_plain_spot_pair, spot_weights,      \
        true)                                                                                  \
    RUN(LOOP_SPOTS, pc.spot_pairs, GpuSpot, spot_pair(pc.spot_texel + 6u * q, a, b),          \
        add_spot_pair, spot_weights, false)                                                    \
    RUN(LOOP_LISTED_POINTS, info.y, GpuPoint, listed_point_pair(info.x + 4u * q, a, b),        \
        add_point_pair, point_weights, false)                                                  \
    RUN(LOOP_LISTED_SPOTS, info.z, GpuSpot,                                                    \
        listed_spot_pair(info.x + 4u * info.y + 6u * q, a, b), add_spot_pair, spot_weights,    \
        false)

// The part [x, y) of a run of `n` pairs starting at `slot` of the pixel's
// sequence that lies in this dispatch's window.
uvec2 window(uint slot, uint n) {
    uint lo = clamp(pc.window_begin, slot, slot + n) - slot;
    uint hi = clamp(pc.window_end, slot, slot + n) - slot;
    return uvec2(lo, hi);
}

// Applies the window's pairs of a run of N pairs at `slot`, BODY once a
// pair after FETCH_PAIR, then moves `slot` past the run. A do-while,
// since lavapipe runs a top-tested loop's body once more, masked, at its
// end. Loops a pipeline leaves out (LOOPS) have no pairs in its frames.
#define APPLY(BIT, N, LIGHT, FETCH_PAIR, BODY)                    \
    if ((LOOPS & BIT) != 0u) {                                    \
        uvec2 w = window(slot, N);                                \
        if (w.x < w.y) {                                          \
            uint q = w.x;                                         \
            do {                                                  \
                LIGHT a, b;                                       \
                FETCH_PAIR;                                       \
                BODY                                              \
                q += 1u;                                          \
            } while (q < w.y);                                    \
        }                                                         \
        slot += N;                                                \
    }

// RGB: ADD adds the pair to each of the invocation's pixels.
#define RGB_BODY(ADD)                                             \
    [[unroll]] for (uint j = 0u; j < PX; ++j) {                   \
        ADD(a, b, s[j], sums[j]);                                 \
    }

#define RGB_RUN(BIT, N, LIGHT, FETCH_PAIR, ADD, WEIGHTS, PLAIN)   \
    APPLY(BIT, N, LIGHT, FETCH_PAIR, RGB_BODY(ADD))

// Spectral: the pair's weights at each pixel first, then each band texel
// of the two lights' spectra fetched once and added to every pixel's sums.
#define SPECTRAL_BODY(WEIGHTS, PLAIN)                                          \
    vec4 wt[PX];                                                               \
    vec2 fh[PX];                                                               \
    [[unroll]] for (uint j = 0u; j < PX; ++j) {                                \
        uint c0, c1;                                                           \
        WEIGHTS(a, s[j], PLAIN, wt[j].x, wt[j].y, fh[j].x, c0);                \
        WEIGHTS(b, s[j], PLAIN, wt[j].z, wt[j].w, fh[j].y, c1);                \
        fh[j] *= wt[j].yw;                                                     \
        if (COUNT_LIGHTS) {                                                    \
            sums[j].count += c0 + c1;                                          \
        }                                                                      \
    }                                                                          \
    uint ra = uint(a.color.x) * SPECTRUM_TEXELS;                               \
    uint rb = uint(b.color.x) * SPECTRUM_TEXELS;                               \
    [[unroll]] for (uint t = 0u; t < SPECTRUM_TEXELS; ++t) {                   \
        vec4 la = texelFetch(light_spectra, int(ra + t));                      \
        vec4 lb = texelFetch(light_spectra, int(rb + t));                      \
        [[unroll]] for (uint j = 0u; j < PX; ++j) {                            \
            sd[j * TS + t] += wt[j].x * la + wt[j].z * lb;                     \
            ss[j * TS + t] += wt[j].y * la + wt[j].w * lb;                     \
            if (FRESNEL) {                                                     \
                sf[j * TS + t] += fh[j].x * la + fh[j].y * lb;                 \
            }                                                                  \
        }                                                                      \
    }

#define SPECTRAL_RUN(BIT, N, LIGHT, FETCH_PAIR, ADD, WEIGHTS, PLAIN)  \
    APPLY(BIT, N, LIGHT, FETCH_PAIR, SPECTRAL_BODY(WEIGHTS, PLAIN))

#endif
