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

// A pixel's eye ray in the relief's (s, t, d), made once (pixel_ray) and handed to every
// step of the search.
struct Ray {
    vec3 eye;       // the eye, in (s, t, d)
    vec2 slope;     // (s, t) per unit of d
    float texel_d;  // a texel's worth of the ray, in depth
    bool deeper;    // whether d grows along it (the ray can meet the surface)
};

// The ray through q_eye (any point on it, eye space); texels: the maps' size.
Ray pixel_ray(vec3 q_eye, vec2 texels) {
    Ray r;
    r.eye = u_eye_to_tex * (-u_origin_eye);
    vec3 dir = u_eye_to_tex * q_eye;
    r.deeper = dir.z > 0.0;
    r.slope = r.deeper ? dir.xy / dir.z : vec2(0.0);
    r.texel_d = clamp(1.0 / (max(texels.x, texels.y) * max(length(r.slope), 1e-6)), 1e-5, 0.05);
    return r;
}

const float NEAR_TEXELS = 2.0;  // texels before the guess scanned finely

vec3 at_depth(Ray r, float d) { return vec3(r.eye.xy + (d - r.eye.z) * r.slope, d); }

// f(d) = h(s, t) − d along the ray: > 0 above the surface, ≤ 0 on or under it.
float above(Ray r, float d) { return height_at(at_depth(r, d).xy) - d; }

// Regula falsi, Illinois variant, on a bracket [a, b] of depths with f(a) > 0 ≥ f(b): each
// step puts the secant's point c in place of the end on its side; the weights of the secant
// are the ends' values, but the stale end's is halved when the same side moves twice. The
// loop calls its own f (here `above`, sheet_refine.glsl's `above_sheet`): GLSL passes no
// functions.
struct Bracket {
    float a, b, fa, fb;
    float wa, wb;  // the secant's weights
    int side;      // which end moved last: -1 b, 1 a, 0 none yet
};

Bracket bracket(float a, float b, float fa, float fb) { return Bracket(a, b, fa, fb, fa, fb, 0); }

float secant(Bracket k) {
    return k.wb == k.wa ? 0.5 * (k.a + k.b) : (k.a * k.wb - k.b * k.wa) / (k.wb - k.wa);
}

void narrow(inout Bracket k, float c, float fc) {
    if (fc <= 0.0) {
        k.b = c; k.fb = fc; k.wb = fc;
        k.wa = k.side == -1 ? 0.5 * k.wa : k.fa;
        k.side = -1;
    } else {
        k.a = c; k.fa = fc; k.wa = fc;
        k.wb = k.side == 1 ? 0.5 * k.wb : k.fb;
        k.side = 1;
    }
}

float nearer_end(Bracket k) { return abs(k.fa) < abs(k.fb) ? k.a : k.b; }

// The surface's crossing in [a, b] after u_refine steps.
float settle(Ray r, float a, float b, float fa, float fb) {
    Bracket k = bracket(a, b, fa, fb);
    for (int i = 0; i < u_refine; ++i) {
        float c = secant(k);
        narrow(k, c, above(r, c));
    }
    return nearer_end(k);
}

// The depths along the ray over which it is on the quad ((s, t) in [0, 1]², linear in
// depth along it): (enter, leave), empty (enter > leave) where it never is.
vec2 on_quad(Ray r) {
    vec2 span = vec2(-1e9, 1e9);
    for (int i = 0; i < 2; ++i) {
        float g = r.slope[i], e = r.eye[i] - r.eye.z * g;  // s_i(d) = e + d g
        if (g == 0.0) {
            if (e < 0.0 || e > 1.0) return vec2(1.0, 0.0);
            continue;
        }
        float d0 = -e / g, d1 = (1.0 - e) / g;
        span = vec2(max(span.x, min(d0, d1)), min(span.y, max(d0, d1)));
    }
    return span;
}

// The first crossing of the ray into the surface in [a, b], in n equal steps, then
// settled; vec3(-1) without one. A crossing is from above the surface on the quad to on
// or under it: not where the ray comes onto the quad already under it (it has no side
// walls), where it goes on until it leaves the surface. The steps span only the part of
// [a, b] where the ray is over the quad (on_quad): a step from off the quad, where nothing
// is crossed, to under the surface hid a crossing where the ray came onto the quad above it
// (a quad's edge seen from the side, the guess too far along the ray for the fine steps to
// reach: the courtyard at its starting distance missed 205 of the mesh's 295 k pixels,
// along the cobbles' edges; 61 now).
vec3 crossing_in(Ray r, float a, float b, int n) {
    vec2 q = on_quad(r);
    float eps = 1e-6 * (b - a);
    a = max(a, q.x + eps);
    b = min(b, q.y - eps);
    if (!(b > a)) return vec3(-1.0);
    float step_d = (b - a) / float(n);
    float fa = above(r, a);
    for (int i = 1; i <= n; ++i) {
        float d = a + float(i) * step_d;
        float fd = above(r, d);
        if (fd <= 0.0 && fa > 0.0 && fa < 1e8) return at_depth(r, settle(r, d - step_d, d, fa, fd));
        fa = fd;
    }
    return vec3(-1.0);
}

// The refined (s, t, d) on the pixel's ray near the offset map's guess d0, or vec3(-1)
// where no crossing is found near it.
//
// The ray is searched front to back for its first crossing: coarsely (u_refine + 1 steps)
// from the relief's shallowest depth to a few texels before the guess — the warp may have
// put a farther sheet here than the ray meets first (its two passes decide visibility
// early, at steep walls) — then in half-texel steps to a texel past the guess, where a
// wall's lip the ray pierces is thin, then coarsely to the slab's far side: a guess in
// front of a contour the ray passes behind.
vec3 refine_hit(Ray r, float d0) {
    if (!r.deeper) return vec3(-1.0);
    float start = max(u_depth_min, max(r.eye.z, 0.0));
    float lo = max(d0 - (NEAR_TEXELS + 1.0) * r.texel_d, start);
    float hi = min(d0 + r.texel_d, 1.0);
    vec3 hit = crossing_in(r, start, lo, u_refine + 1);
    if (hit.z < 0.0) hit = crossing_in(r, lo, hi, int(ceil(2.0 * (hi - lo) / r.texel_d)));
    if (hit.z < 0.0) hit = crossing_in(r, hi, 1.0, u_refine + 1);
    // Without a crossing, a guess on the surface at its edge (the ray grazes it, or leaves
    // the quad just past it) is the hit.
    if (hit.z < 0.0 && abs(above(r, d0)) <= 0.25 * r.texel_d) hit = at_depth(r, d0);
    return hit;
}

// Whether the ray of a pixel the warp covered, whose refinement found no crossing, misses
// the surface: at the guess's depth it is off the quad (beyond the surface's edge, where
// the warp's coverage overshoots by up to half a texel), under the surface having come onto
// the quad through its side (it has no side walls), or above it and leaving the quad by
// the slab's far side. Otherwise the guess stands: a coarse step may have stepped over a
// thin crossing.
bool ray_misses(Ray r, float d0) {
    float f0 = above(r, d0);
    return f0 >= 1e8 || f0 < -1e-3 || (f0 > 2.0 * r.texel_d && above(r, 1.0) >= 1e8);
}

