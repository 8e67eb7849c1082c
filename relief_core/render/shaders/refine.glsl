// Offset-guided refinement: the offset map says which sheet of surface a pixel sees and a
// point near where its ray meets it; steps along the pixel's own eye ray against the
// height field (docs/design.md's bilinear surface, clamped at the edges, none over empty texels)
// find the ray's first crossing — finely near the guess, coarsely elsewhere — and settle
// it by regula falsi. Where the ray has no crossing the guess stands, or the pixel is
// dropped (ray_misses).

uniform int u_refine;          // coarse steps - 1, and the settling steps; 0 = none
uniform sampler2D u_depth;     // R32F depth, LINEAR; 8 where empty (the peers' texture)
uniform mat3 u_eye_to_tex;     // eye-space vector → (s, t, d) along (u_axis, v_axis, depth_axis)
uniform mat3 u_tex_to_eye;
uniform vec3 u_origin_eye;     // the capture plane's origin, eye space
uniform float u_depth_min;     // the relief's shallowest sample: no surface in front of it

// The surface's depth below (s, t); none (1e9: never crossed) off the quad or over an
// object face's empty texels (stored as 8, blended up past 1).
float height_at(vec2 st) {
    if (any(lessThan(st, vec2(0.0))) || any(greaterThan(st, vec2(1.0)))) return 1e9;
    float h = texture(u_depth, vec2(st.x, 1.0 - st.y)).r;
    return h > 1.0 ? 1e9 : h;
}

// f(d) = h(s, t) − d along the ray: > 0 above the surface, ≤ 0 on or under it.
vec3 RAY_EYE;     // the eye, in (s, t, d)
vec2 RAY_SLOPE;   // (s, t) per unit of d
float TEXEL_D;    // a texel's worth of the ray, in depth
const float NEAR_TEXELS = 2.0;  // texels before the guess scanned finely
float above(float d) { return height_at(RAY_EYE.xy + (d - RAY_EYE.z) * RAY_SLOPE) - d; }

// Regula falsi, Illinois variant, on a bracket with f(a) > 0 ≥ f(b): u_refine steps.
float settle(float a, float b, float fa, float fb) {
    int side = 0;
    float wa = fa, wb = fb;  // the weights of the secant (Illinois halves the stale one)
    for (int k = 0; k < u_refine; ++k) {
        float c = wb == wa ? 0.5 * (a + b) : (a * wb - b * wa) / (wb - wa);
        float fc = above(c);
        if (fc <= 0.0) {
            b = c; fb = fc; wb = fc;
            wa = side == -1 ? 0.5 * wa : fa;
            side = -1;
        } else {
            a = c; fa = fc; wa = fc;
            wb = side == 1 ? 0.5 * wb : fb;
            side = 1;
        }
    }
    return abs(fa) < abs(fb) ? a : b;  // the end nearer the surface
}

// The first crossing of the ray into the surface in [a, b], in n equal steps, then
// settled; vec3(-1) without one. A crossing is from above the surface on the quad to on
// or under it: not where the ray comes onto the quad already under it (it has no side
// walls: off the quad is "above", 1e9), where it goes on until it leaves the surface.
vec3 crossing_in(float a, float b, int n) {
    if (!(b > a)) return vec3(-1.0);
    float step_d = (b - a) / float(n);
    float fa = above(a);
    for (int i = 1; i <= n; ++i) {
        float d = a + float(i) * step_d;
        float fd = above(d);
        if (fd <= 0.0 && fa > 0.0 && fa < 1e8) {
            float hit = settle(d - step_d, d, fa, fd);
            return vec3(RAY_EYE.xy + (hit - RAY_EYE.z) * RAY_SLOPE, hit);
        }
        fa = fd;
    }
    return vec3(-1.0);
}

// The refined (s, t, d) on the ray through q_eye (any point on it, eye space) near the
// offset map's guess d0, or vec3(-1) where no crossing is found near it.
//
// The ray is searched front to back for its first crossing: coarsely (u_refine + 1 steps)
// from the relief's shallowest depth to a few texels before the guess — the warp may have
// put a farther sheet here than the ray meets first (its two passes decide visibility
// early, at steep walls) — then in half-texel steps to a texel past the guess, where a
// wall's lip the ray pierces is thin, then coarsely to the slab's far side: a guess in
// front of a contour the ray passes behind.
vec3 refine_hit(vec3 q_eye, float d0, vec2 texels) {
    RAY_EYE = u_eye_to_tex * (-u_origin_eye);
    vec3 dir = u_eye_to_tex * q_eye;
    if (!(dir.z > 0.0)) return vec3(-1.0);
    RAY_SLOPE = dir.xy / dir.z;
    float entry = max(RAY_EYE.z, 0.0);
    // A texel's worth of the ray, in depth.
    TEXEL_D = clamp(1.0 / (max(texels.x, texels.y) * max(length(RAY_SLOPE), 1e-6)), 1e-5, 0.05);
    float start = max(u_depth_min, entry);
    float lo = max(d0 - (NEAR_TEXELS + 1.0) * TEXEL_D, start);
    float hi = min(d0 + TEXEL_D, 1.0);
    vec3 hit = crossing_in(start, lo, u_refine + 1);
    if (hit.z < 0.0) hit = crossing_in(lo, hi, int(ceil(2.0 * (hi - lo) / TEXEL_D)));
    if (hit.z < 0.0) hit = crossing_in(hi, 1.0, u_refine + 1);
    // Without a crossing, a guess on the surface at its edge (the ray grazes it, or leaves
    // the quad just past it) is the hit.
    if (hit.z < 0.0 && abs(above(d0)) <= 0.25 * TEXEL_D)
        hit = vec3(RAY_EYE.xy + (d0 - RAY_EYE.z) * RAY_SLOPE, d0);
    return hit;
}

// Whether the ray of a pixel the warp covered, whose refinement found no crossing, misses
// the surface: at the guess's depth it is off the quad (beyond the surface's edge, where
// the warp's coverage overshoots by up to half a texel), under the surface having come onto
// the quad through its side (it has no side walls), or above it and leaving the quad by
// the slab's far side. Otherwise the guess stands: a coarse step may have stepped over a
// thin crossing.
bool ray_misses(float d0) {
    float f0 = above(d0);
    return f0 >= 1e8 || f0 < -1e-3 || (f0 > 2.0 * TEXEL_D && above(1.0) >= 1e8);
}

