// Reconstruction of a pre-warped map at a canvas position — one rule for the offset
// map and for the software method's pre-warped images.
// Bilinear where the four neighbours are covered and continuous (|Δd| within the
// joining threshold: the warp's own rule); the nearest texel elsewhere; nothing where
// the nearest texel is uncovered. Never the hardware's filter: filtering source
// coordinates across a discontinuity would point at unrelated texels.

struct Quad4 { vec4 t00; vec4 t10; vec4 t01; vec4 t11; };

// A pre-warp may store the canvas transposed (column by column, as its second pass
// walked it); swap to storage coordinates once, and every fetch and weight below works in storage order.
uniform bool u_transposed;

vec2 storage_pos(vec2 canvas_pos) { return u_transposed ? canvas_pos.yx : canvas_pos; }
ivec2 storage_size(ivec2 canvas_size) { return u_transposed ? canvas_size.yx : canvas_size; }

vec4 canvas_fetch(sampler2D map, ivec2 p, ivec2 size) {
    if (any(lessThan(p, ivec2(0))) || any(greaterThanEqual(p, size))) return vec4(0.0);
    return texelFetch(map, p, 0);
}

// The four texels around canvas position pc (texel centres at integers).
Quad4 fetch4(sampler2D map, vec2 pc, ivec2 size) {
    ivec2 i0 = ivec2(floor(pc));
    return Quad4(canvas_fetch(map, i0, size), canvas_fetch(map, i0 + ivec2(1, 0), size),
                 canvas_fetch(map, i0 + ivec2(0, 1), size), canvas_fetch(map, i0 + ivec2(1, 1), size));
}

vec4 onehot(int i) { return vec4(equal(ivec4(i), ivec4(0, 1, 2, 3))); }

// Weights of (t00, t10, t01, t11); all zero where nothing is there.
// The nearest texel decides coverage, so silhouettes stay where the warp put them. Inside,
// an uncovered neighbour borrows its covered row partner (then column partner), as GL's
// clamp-to-edge would: along the surface's edge the reconstruction stays linear.
vec4 reconstruction_weights(vec2 pc, vec4 coverage, vec4 depth, float threshold) {
    vec2 f = pc - floor(pc);
    bvec4 c = greaterThan(coverage, vec4(0.5));
    int n = (f.y < 0.5 ? 0 : 2) + (f.x < 0.5 ? 0 : 1);
    if (!c[n]) return vec4(0.0);
    int a0 = c.x ? 0 : 1, b0 = c.y ? 1 : 0;   // row 0 after clamping in x
    int a1 = c.z ? 2 : 3, b1 = c.w ? 3 : 2;   // row 1
    if (!(c.x || c.y)) { a0 = a1; b0 = b1; }  // a whole row missing: clamp in y
    if (!(c.z || c.w)) { a1 = a0; b1 = b0; }
    vec4 d = vec4(depth[a0], depth[b0], depth[a1], depth[b1]);
    float spread = max(max(d.x, d.y), max(d.z, d.w)) - min(min(d.x, d.y), min(d.z, d.w));
    if (spread > threshold) return onehot(n);
    return onehot(a0) * ((1.0 - f.x) * (1.0 - f.y)) + onehot(b0) * (f.x * (1.0 - f.y))
         + onehot(a1) * ((1.0 - f.x) * f.y) + onehot(b1) * (f.x * f.y);
}

vec4 blend(Quad4 q, vec4 w) { return q.t00 * w.x + q.t10 * w.y + q.t01 * w.z + q.t11 * w.w; }

// A covered texel of the four (w > ½), or one with w = 0 where none is.
vec4 any_covered(Quad4 q) {
    return q.t00.w > 0.5 ? q.t00 : (q.t10.w > 0.5 ? q.t10 : (q.t01.w > 0.5 ? q.t01 : q.t11));
}

// A covered texel of the four q about canvas position pc, else of the eight next to them
// (left, right, above, below: the first found), or one with w = 0 where none is. A relief
// quad's ray decides its silhouette from such a texel's depth (relief_offset.frag.glsl):
// where a surface turns away, its last samples land more than a canvas texel from where its
// silhouette is, and from the four alone the courtyard along the sweep's six views missed
// 906 of the mesh's 905 k pixels; from the twelve 730, its colour 36.75 → 37.17 dB against
// the mesh (every view better; extra pixels 201 → 203).
vec4 covered_near(sampler2D map, Quad4 q, vec2 pc, ivec2 size) {
    vec4 t = any_covered(q);
    ivec2 i0 = ivec2(floor(pc));
    const ivec2 RING[8] = ivec2[8](ivec2(-1, 0), ivec2(-1, 1), ivec2(2, 0), ivec2(2, 1),
                                   ivec2(0, -1), ivec2(1, -1), ivec2(0, 2), ivec2(1, 2));
    for (int k = 0; k < 8 && !(t.w > 0.5); ++k) t = canvas_fetch(map, i0 + RING[k], size);
    return t;
}

// The texel of the four nearest canvas position pc.
vec4 nearest(Quad4 q, vec2 pc) {
    vec2 f = pc - floor(pc);
    return f.y < 0.5 ? (f.x < 0.5 ? q.t00 : q.t10) : (f.x < 0.5 ? q.t01 : q.t11);
}

#include "coverage_links.glsl"

// Whether the texels the weights w use are one sheet: every edge of the 2×2 quad between
// two of them is a link the warp recorded.
bool one_sheet(Quad4 q, vec4 w) {
    ivec2 l00 = links_of(q.t00.w), l10 = links_of(q.t10.w), l01 = links_of(q.t01.w);
    bool ok = true;
    if (w.x > 0.0 && w.y > 0.0) ok = ok && l00.x == 1;
    if (w.z > 0.0 && w.w > 0.0) ok = ok && l01.x == 1;
    if (w.x > 0.0 && w.z > 0.0) ok = ok && l00.y == 1;
    if (w.y > 0.0 && w.w > 0.0) ok = ok && l10.y == 1;
    // Two diagonal texels alone have no edge between them: no link says they are one.
    bool diagonal = (w.x > 0.0 && w.w > 0.0 && w.y == 0.0 && w.z == 0.0)
                 || (w.y > 0.0 && w.z > 0.0 && w.x == 0.0 && w.w == 0.0);
    return ok && !diagonal;
}
