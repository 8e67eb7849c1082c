// Contours to the sub-texel on an object's face. Where a pixel's 2×2 canvas texels are not
// one covered sheet (a contour, a depth step, a fold, a steep surface's lone samples), its
// own eye ray is cast against the face's surface in source space, near the samples those
// texels hold: the offset map says where to look, the ray says whether and where it meets a
// sheet. So a contour or a depth step lies where the surface's does, not at the edge of a
// canvas texel, and the maps are read where the ray met the surface.
//
// The surface is the one the warp joins (docs/design.md's bilinear surface with its gaps):
// in a 2×2 cell of source texels, bilinear among the texels joined to the nearest one (valid,
// |Δd| ≤ the joining threshold), a missing one borrowing its row partner, a missing row the
// other row — reconstruct.glsl's rule, in source space; toward a neighbour the nearest is not
// joined to (a steep surface's lone samples, a sheet's edge), on the nearest's tangent plane
// (cell_height). A sheet ends half a texel beyond its last texel centres, and
// no skin spans a gap: refine.glsl's bilinear height field, which does span them, is what an
// object's face must not be refined against.
// Needs refine.glsl (Ray, at_depth, Bracket) and reconstruct.glsl (Quad4, onehot).

uniform float u_sheet_threshold;  // the warp's joining threshold, in depth
uniform float u_skirt_depth;      // a texel's width in depth: how far a sheet's edge hangs down
                                  // (< 0: none, on a later layer)
uniform float u_texel_depth;      // a texel's width in depth
uniform bool u_edge_skirts;       // a closed surface's face, every layer: skirts at sharp edges
                                  // reach to the next texel centre (edge_skirt)
uniform bool u_edge_reaches;      // the depth texture's A holds where its sheets end (edge_reach.py)

// How far from a canvas texel's sample, in the depth texture's texels along each axis, the
// ray may meet its sheet: a contour seen at a grazing angle meets the ray a few texels from
// the sample the warp put there. Eight texels of the level the samples come from
// (renderer.py's CONTOUR_REACH_TEXELS). Over 50 directions, 256² views: 2 left 0.25 % of the
// blob missing, 3 0.10 %, 4 0.07 %, 8 0.03 % (and the figure 0.21 → 0.16 %, its lone
// pixels 135 → 128, three-materials' worst missing 1.95 → 0.89 %; extra up by at most
// 0.02 %, the draw by 7 % on llvmpipe); 12 and 16 no better. From a coarser level's
// samples, spaced 2^k texels of the full-resolution depth apart, the reach in
// full-resolution texels fell a ring of the blob's contour short (55 of its 22.6 k pixels,
// at level 1).
uniform float u_reach;

float min4(vec4 v) { return min(min(v.x, v.y), min(v.z, v.w)); }
float max4(vec4 v) { return max(max(v.x, v.y), max(v.z, v.w)); }

// Narrows the depths [lo, hi] of four samples, at texel positions xs along one axis, to
// those over which the ray — at p0 + d·g along that axis at depth d — is within u_reach of each.
void within_reach(vec4 xs, float p0, float g, inout vec4 lo, inout vec4 hi) {
    if (abs(g) > 1e-9) {
        vec4 u = (xs - u_reach - p0) / g, v = (xs + u_reach - p0) / g;
        lo = max(lo, min(u, v));
        hi = min(hi, max(u, v));
    } else {
        hi = mix(hi, vec4(-1e9), step(vec4(u_reach), abs(xs - p0)));
    }
}

// Where (s, t) falls among the source texels, centres at integers (x right, y down).
vec2 texel_pos(vec2 st) { return vec2(st.x, 1.0 - st.y) * vec2(textureSize(u_depth, 0)) - 0.5; }

// Which texels of a cell of depths d are joined to the one nearest f (the position in the
// cell, [0, 1]²), itself included; none where that texel is empty (stored as 8).
vec4 joined_to_nearest(vec4 d, vec2 f) {
    vec2 h = step(vec2(0.5), f);  // the nearest texel's column and row
    float dn = mix(mix(d.x, d.y, h.x), mix(d.z, d.w, h.x), h.y);
    return step(d, vec4(1.0)) * step(abs(d - dn), vec4(u_sheet_threshold)) * step(dn, 1.0);
}

// The weights, in a cell whose texels j are joined to the one nearest f, of the sheet that
// texel holds. Straight arithmetic, no indexing by the nearest texel and no branches:
// llvmpipe runs every lane of a block through both sides of a branch.
vec4 cell_weights(vec4 j, vec2 f) {
    vec2 fx = vec2(1.0 - f.x, f.x);
    vec2 row0 = j.xy * mix(vec2(1.0), fx, j.x * j.y);  // a missing texel borrows its partner
    vec2 row1 = j.zw * mix(vec2(1.0), fx, j.z * j.w);
    vec2 rows = vec2(max(j.x, j.y), max(j.z, j.w));
    vec2 c = rows * mix(vec2(1.0), vec2(1.0 - f.y, f.y), rows.x * rows.y);  // a missing row too
    return vec4(row0 * c.x, row1 * c.y);
}

// The 2×2 source texels around texel position p, fetched once (clamped at the edges: the
// half-texel border).
struct Cell {
    ivec2 i0, lo, hi;  // the cell's corner, and its columns (lo.x, hi.x) and rows (lo.y, hi.y)
    vec4 d;            // depths of (lo.x lo.y), (hi.x lo.y), (lo.x hi.y), (hi.x hi.y)
    vec4 sx, sy;       // their tangent planes' slopes, d per texel along x and y
    vec4 e;            // where their sheets end, four distances packed (reach_of)
};

Cell cell_at(vec2 p) {
    Cell c;
    ivec2 size = textureSize(u_depth, 0);
    c.i0 = ivec2(floor(p));
    c.lo = clamp(c.i0, ivec2(0), size - 1);
    c.hi = clamp(c.i0 + 1, ivec2(0), size - 1);
    vec4 a = texelFetch(u_depth, c.lo, 0), b = texelFetch(u_depth, ivec2(c.hi.x, c.lo.y), 0);
    vec4 e = texelFetch(u_depth, ivec2(c.lo.x, c.hi.y), 0), g = texelFetch(u_depth, c.hi, 0);
    c.d = vec4(a.x, b.x, e.x, g.x);
    c.sx = vec4(a.y, b.y, e.y, g.y);
    c.sy = vec4(a.z, b.z, e.z, g.z);
    c.e = vec4(a.w, b.w, e.w, g.w);
    return c;
}

// Whether texel position p lies beyond the quad (past the half-texel border).
bool off_quad(vec2 p) {
    vec2 size = vec2(textureSize(u_depth, 0));
    return any(lessThan(p, vec2(-0.5))) || any(greaterThan(p, size - 0.5));
}

// The weights of the sheet under p in cell c; zero off the quad.
vec4 weights_at(Cell c, vec2 p) {
    if (off_quad(p)) return vec4(0.0);
    vec2 f = clamp(p - vec2(c.i0), 0.0, 1.0);
    return cell_weights(joined_to_nearest(c.d, f), f);
}

// The steepest a lone texel's tread may tilt, in joining thresholds per texel (a quarter:
// three texel widths of depth per texel at the default join_slope). Over the bench's
// objects' view spheres, steeper treads took the extra pixels and wrong depths further
// down but left more of frontal silhouettes missing (at 2: the teapot from straight
// below, 0.36 → 0.69 % of its pixels missing).
const float TREAD_SLOPE = 0.25;

// The sheet's depth at p in cell c; 1e9 where there is none (never crossed).
float cell_height(Cell c, vec2 p) {
    if (off_quad(p)) return 1e9;
    vec2 f = clamp(p - vec2(c.i0), 0.0, 1.0);
    vec4 j = joined_to_nearest(c.d, f);
    vec4 w = cell_weights(j, f);
    if (w == vec4(0.0)) return 1e9;
    // Toward the neighbour in the cell that the nearest texel is not joined to, along either
    // axis (a steep surface's lone samples, a sheet's edge), the sheet is not flat at the
    // nearest's depth but the surface's tangent plane there (the slopes its normal gives, normals.depth_slopes),
    // at most TREAD_SLOPE thresholds a texel, and within the face's depths: a tread tilted
    // off its slab is no surface the ray can meet.
    vec2 hn = step(vec2(0.5), f);
    vec4 nearest = onehot(int(hn.x + 2.0 * hn.y));
    vec2 apart = vec2(1.0) - vec2(dot(j, onehot(int(1.0 - hn.x + 2.0 * hn.y))),
                                  dot(j, onehot(int(hn.x + 2.0 * (1.0 - hn.y)))));
    float limit = TREAD_SLOPE * u_sheet_threshold;
    vec2 slope = clamp(vec2(dot(c.sx, nearest), dot(c.sy, nearest)), -limit, limit);
    return clamp(dot(w, c.d) + dot(apart * slope, f - hn), u_depth_min, 1.0);
}

float sheet_height(vec2 p) { return cell_height(cell_at(p), p); }

// A source map read as the sheet at p (in cell c: cell_at(p), fetched once for every map a
// pixel reads) is: its texels blended by the sheet's weights, each read at its centre at mip
// level lod (0: the texel itself) — at level 0 never a texel of the surface beyond a step,
// which one filtered read at a contour blends in.
vec4 sheet_read(sampler2D map, Cell c, vec2 p, float lod) {
    vec4 w = weights_at(c, p);
    vec2 size = vec2(textureSize(u_depth, 0));
    vec2 lo = (vec2(c.lo) + 0.5) / size, hi = (vec2(c.hi) + 0.5) / size;
    return textureLod(map, lo, lod) * w.x + textureLod(map, vec2(hi.x, lo.y), lod) * w.y
         + textureLod(map, vec2(lo.x, hi.y), lod) * w.z + textureLod(map, hi, lod) * w.w;
}

// A stretch of the ray, walked by its own parameter u in [0, 1]: at u it is at texel
// position p0 + u·dp and depth lo + u·span. Its points are found and returned in u, not in
// depth: seen edge on, a plane's row of pixels has rays that cross many texels within a
// float's rounding of depth, and a point recomputed from its depth (at_depth) landed tenths
// of a texel from where the walk had found it — in the square of the deeper sheet beyond a
// ring's edge, whose colour it then read (the figure's ring top at eye level: brown dots).
struct Walk { vec2 p0, dp; float lo, span; };

float above_sheet(Walk w, float u) { return sheet_height(w.p0 + u * w.dp) - (w.lo + u * w.span); }

// The walk's point at u, as a hit: (s, t) and d.
vec3 walk_at(Walk w, float u) {
    vec2 p = w.p0 + u * w.dp, size = vec2(textureSize(u_depth, 0));
    return vec3((p.x + 0.5) / size.x, 1.0 - (p.y + 0.5) / size.y, w.lo + u * w.span);
}

// Regula falsi (refine.glsl's Illinois bracket) within one piece of the surface, f(a) > 0 ≥
// f(b), in u: the end nearer the surface after SETTLE steps (3 place the figure's and the
// blob's contours as 6 do, over their view spheres).
const int SETTLE = 3;
float settle_sheet(Walk w, float a, float b, float fa, float fb) {
    Bracket k = bracket(a, b, fa, fb);
    for (int i = 0; i < SETTLE; ++i) {
        float c = secant(k);
        narrow(k, c, above_sheet(w, c));
    }
    return nearer_end(k);
}

// The squares one window's walk may cross: 64 at the full resolution, whose windows span
// at most twice the reach; from a coarser level's samples the reach grows with their
// spacing, and so does this (u_max_pieces). At 64 from level 2 the walk stopped short of
// the crossing: a ring of the blob's silhouette lost from four times its distance (110 of
// its 5.7 k pixels; 1 at 160).
uniform int u_max_pieces;

// Within a square the sheet is bilinear in each of its four quarters and kinks where they
// meet, on the lines through the texel centre: a ray above the sheet at both ends of its
// piece in the square may yet dip under it at a kink and out again (a valley between two
// joined texels, grazed). dip_crossing looks at those lines where the ray crosses them
// within [u0, u1] of the walk wk (above the sheet by f_a at u_a) and returns the u where it
// enters the sheet, or -1. Asked once a search, of the piece where the ray
// passed nearest above the sheet at its ends (within a texel of depth): the figure's body
// where it meets the neck under the head's overhang, from 35° above, showed the rod inside
// it through such a miss.
float dip_crossing(Walk wk, float u0, float u1, float u_a, float f_a) {
    vec2 p0 = wk.p0, dp = wk.dp;
    float lo = wk.lo, span = wk.span;
    vec2 centre = floor(p0 + 0.5 * (u0 + u1) * dp + 0.5);
    vec2 uc = vec2(dp.x != 0.0 ? (centre.x - p0.x) / dp.x : -1.0,
                   dp.y != 0.0 ? (centre.y - p0.y) / dp.y : -1.0);
    vec2 uk = vec2(min(uc.x, uc.y), max(uc.x, uc.y));
    // A dip needs a ridge: the texel centre's own depth no deeper than the ray there.
    float d_c = texelFetch(u_depth, clamp(ivec2(centre), ivec2(0), textureSize(u_depth, 0) - 1), 0).x;
    float u_mid = clamp(0.5 * (uk.x + uk.y), u0, u1);
    if (d_c > lo + u_mid * span + u_texel_depth) return -1.0;
    float u_prev = u_a, f_prev = f_a;
    for (int m = 0; m < 2; ++m) {
        float u = m == 0 ? uk.x : uk.y;
        if (!(u > u0 && u < u1)) continue;
        float f_k = above_sheet(wk, u);
        if (f_k <= 0.0) return settle_sheet(wk, u_prev, u, f_prev, f_k);
        u_prev = u;
        f_prev = f_k;
    }
    return -1.0;
}

// A sheet ends half a texel beyond its last texel centres, but the surface's edge lies
// anywhere up to the next texel centre. Where the sheet faces the face at its edge (its
// tangent plane there tilts by at most a texel of depth a texel along the axis crossed) the
// surface is a flat wall that ends at a sharp edge, and another face holds what lies
// beyond it (a ring's flat top beyond its outer wall, seen from eye level): both faces' sheets
// ended short of that edge, and a dotted crack along it showed what is behind. So its skirt
// reaches down to where the ray is SKIRT_REACH texels past the sheet's end — the rest of the
// way to the next texel centre — at most SKIRT_MAX texels of depth. A sheet that tilts away
// at its edge is a surface turning toward a silhouette, whose skirt would widen it (the
// blob: extra 0.089 -> 0.094 % over 50 directions with every edge's skirt reaching so).
const float SKIRT_REACH = 0.5;
const float SKIRT_MAX = 4.0;

// How far below the sheet at p (in cell c, just past a half-texel line the ray crosses —
// a column's line where cross_x — with per_texel of depth a texel) an edge's skirt reaches:
// 0 where the sheet tilts away there.
float edge_skirt(Cell c, vec2 p, bool cross_x, float per_texel) {
    vec2 f = clamp(p - vec2(c.i0), 0.0, 1.0);
    vec4 nearest = onehot(int(step(0.5, f.x) + 2.0 * step(0.5, f.y)));
    float tilt = abs(dot(cross_x ? c.sx : c.sy, nearest));
    return tilt > u_texel_depth ? 0.0 : min(SKIRT_REACH * per_texel, SKIRT_MAX * u_texel_depth);
}

// Where a sheet ends between texel centres. A sheet ends half a texel past its last texel
// centre by the nearest-texel rule, but a flat one ends at a wall that another face of the
// box holds: edge_reach.py reads, for each texel and each direction along the axes, how far
// from its centre (in texels) its solid is left, and that distance — under a texel — is
// where the sheet ends, short of the half-texel line or past it. Along an edge that is not
// parallel to an axis the distance changes from texel to texel, so the edge near a texel is
// the line through its distances along the two axes, or, along one axis, between its own
// and its joined partner's across the other. On the figure over 50 directions, against the
// mesh: colour 31.3 -> 34.5 dB (42.1 where both cover), extra 0.25 -> 0.17 %, wrong depth
// 0.44 -> 0.35 % (worst 0.97 -> 0.73); the table's extra 0.15 -> 0.02 % (docs/objects.md).
#include "sheet_ends.glsl"

// How far past the end of the sheet of texel n (one-hot in cell c) a point dxy from its
// centre lies: over 1 beyond it. unjoined: whether its neighbour in the cell along each axis
// (on the point's side) is another sheet or none, on an axis along which it is flat; flat:
// whether it is flat along each axis; h: its column and row in the cell.
float edge_measure(Cell c, vec4 n, vec2 dxy, vec2 unjoined, vec2 flat_, vec2 h) {
    float code = dot(c.e, n);
    int kx = dxy.x >= 0.0 ? 0 : 1, ky = dxy.y >= 0.0 ? 2 : 3;
    vec2 near_e = vec2(reach_of(code, kx), reach_of(code, ky));
    vec2 far_e = vec2(reach_of(code, 1 - kx), reach_of(code, 5 - ky));
    // Along x, between its distance and its partner's across y (the cell's other row, on the
    // point's side) where that one is joined to it and ends within a texel too; so along y.
    vec4 partner_y = onehot(int(h.x + 2.0 * (1.0 - h.y)));
    vec4 partner_x = onehot(int(1.0 - h.x + 2.0 * h.y));
    vec2 partner_e = vec2(reach_of(dot(c.e, partner_y), kx), reach_of(dot(c.e, partner_x), ky));
    vec2 along = (vec2(1.0) - unjoined.yx) * step(partner_e, vec2(0.999)) * step(near_e, vec2(0.999));
    near_e = mix(near_e, mix(near_e, partner_e, abs(dxy.yx)), along);
    vec2 a = abs(dxy);
    // An end on the point's side counts toward it; an end only on the other side of the
    // other axis tilts the line back (a diagonal edge: further along x a row further in),
    // by at most a texel a texel: at a corner the two ends lie on two walls, and the line
    // through them drew the crate's top over its wall (its wrong depth 0.046 -> 0.063 %;
    // with the limit 0.049).
    vec2 has_near = unjoined * step(near_e, vec2(0.999));
    vec2 toward = has_near * a / max(near_e, vec2(1e-3));
    vec2 back = (vec2(1.0) - has_near) * flat_ * step(far_e, vec2(0.999)) * a / max(max(far_e, near_e.yx), vec2(1e-3));
    return toward.x + toward.y - back.x - back.y;
}

// The one-hot nearest texel of p in cell c, its column and row, whether its neighbours in
// the cell (on p's side) hold another sheet or none along each axis, and whether it is flat
// along each (its tangent plane tilts by at most a texel of depth a texel).
struct Nearest { vec4 n; vec2 h, unjoined, flat_; };

Nearest nearest_of(Cell c, vec2 p) {
    Nearest q;
    vec2 f = clamp(p - vec2(c.i0), 0.0, 1.0);
    q.h = step(vec2(0.5), f);
    q.n = onehot(int(q.h.x + 2.0 * q.h.y));
    vec4 j = joined_to_nearest(c.d, f);
    q.unjoined = vec2(1.0) - vec2(dot(j, onehot(int(1.0 - q.h.x + 2.0 * q.h.y))),
                                  dot(j, onehot(int(q.h.x + 2.0 * (1.0 - q.h.y)))));
    q.flat_ = step(vec2(abs(dot(c.sx, q.n)), abs(dot(c.sy, q.n))), vec2(u_texel_depth));
    q.unjoined *= q.flat_;
    return q;
}

// Whether p (in cell c), on its nearest texel's sheet, lies past where that sheet ends.
bool past_end(Cell c, vec2 p) {
    if (!u_edge_reaches) return false;
    Nearest q = nearest_of(c, p);
    return edge_measure(c, q.n, p - (vec2(c.i0) + q.h), q.unjoined, q.flat_, q.h) > 1.0;
}

// A ray that leaves the square of texel pb's sheet (in cell c) above it, across the
// half-texel line of one axis (cross_x) into a deeper sheet or none, and meets the sheet's
// depth at p_hit before the sheet ends past that line (a brim) — or that comes from over a
// deeper sheet or none into that square already under the sheet, having met its depth at
// p_hit short of the line: where, as a source point read as that texel's (at pb) at the
// sheet's depth h_b; z < 0 where it does not.
vec3 brim(Cell c, vec2 pb, vec2 p_hit, float h_b, bool cross_x) {
    if (!u_edge_reaches || off_quad(p_hit)) return vec3(-1.0);
    Nearest q = nearest_of(c, pb);
    if ((cross_x ? q.flat_.x : q.flat_.y) < 0.5) return vec3(-1.0);
    vec2 dxy = p_hit - (vec2(c.i0) + q.h);
    float e = reach_of(dot(c.e, q.n), cross_x ? (dxy.x >= 0.0 ? 0 : 1) : (dxy.y >= 0.0 ? 2 : 3));
    if (!(e > 0.5 && e < 0.999) || edge_measure(c, q.n, dxy, q.unjoined, q.flat_, q.h) > 1.0)
        return vec3(-1.0);
    vec2 size = vec2(textureSize(u_depth, 0));
    return vec3((pb.x + 0.5) / size.x, 1.0 - (pb.y + 0.5) / size.y, h_b);
}

// The brim a ray met from above the sheet at pb, where it crossed the half-texel line of one
// axis (cross_x), at p_hit, where it reached the sheet's depth h_b: read in the texel of
// pb's row (column) that lies beside p_hit, or z < 0. The ray moves along the line too, at a
// grazing angle by several texels (the rod's top seen across the post: five), and the end
// that holds is that texel's, not the one where it crossed.
vec3 beside_brim(vec2 pb, vec2 p_hit, float h_b, bool cross_x) {
    if (!u_edge_reaches) return vec3(-1.0);  // (no sheet ends read: no brims, and no fetch)
    vec2 p = cross_x ? vec2(pb.x, p_hit.y) : vec2(p_hit.x, pb.y);
    Cell c = cell_at(p);
    float h = cell_height(c, p);
    if (abs(h - h_b) > u_sheet_threshold) return vec3(-1.0);
    return brim(c, p, p_hit, h, cross_x);
}

// The brim a ray met from outside (sheet_crossing's entry: u past the line it crossed into
// the sheet's square, u where it met the depth h there, h, cross_x), read in the texel of
// the row crossed into that lies beside where it met that depth (the ray moves along the
// row too), or z < 0.
vec3 entry_brim(vec2 p0, vec2 dp, float lo, float span, vec4 entry) {
    vec2 p_in = p0 + entry.x * dp;
    bool cross_x = entry.w > 0.5;
    // The sheet carried across the line unchanged along the axis crossed: its height at the
    // point of the row (column) crossed into beside the ray's.
    vec2 beside = cross_x ? vec2(1.0, 0.0) : vec2(0.0, 1.0);
    vec2 pb = mix(p0 + entry.y * dp, p_in, beside);
    Cell cb = cell_at(pb);
    float h_e = cell_height(cb, pb);
    float u_hit = (h_e - lo) / span;
    // Where that sheet slopes along the line (a curved wall's top row, seen across it), the
    // ray meets it between where it met the depth at the crossing and the crossing itself:
    // found there by bisection. One step from the crossing's depth put the point past the
    // line, in the sheet proper, on the wrong side of the texel for its end (the figure's
    // ring from eye level at 30°: lone pixels of the body through the ring's wall).
    if (lo + entry.y * span < h_e) {
        float a = entry.y, b = entry.x;
        for (int i = 0; i < 12; ++i) {
            float m = 0.5 * (a + b);
            vec2 pm = mix(p0 + m * dp, p_in, beside);
            if (lo + m * span < cell_height(cell_at(pm), pm)) a = m; else b = m;
        }
        u_hit = 0.5 * (a + b);
        pb = mix(p0 + u_hit * dp, p_in, beside);
        cb = cell_at(pb);
        h_e = cell_height(cb, pb);
        // A crossing, not a step the bisection closed on: the sheet there at the ray's depth.
        // (Not within the threshold of the depth met at the crossing: along a curved row the
        // ray passes texels whose depths differ by more — lone pixels over 50 directions
        // 12 -> 8.)
        if (abs(h_e - lo - u_hit * span) > u_sheet_threshold) return vec3(-1.0);
        return brim(cb, pb, p0 + u_hit * dp, h_e, cross_x);
    }
    if (abs(h_e - entry.z) > u_sheet_threshold) return vec3(-1.0);
    return brim(cb, pb, p0 + u_hit * dp, h_e, cross_x);
}

// The ray's first crossing into a sheet within depths [lo, hi], or vec3(-1). Within the
// square about one texel centre (one nearest texel) the surface is continuous; it may step
// where the nearest texel changes, on the half-texel lines. So the ray is followed square by
// square (a DDA over those lines, at most u_max_pieces): a crossing within a square is settled
// there; where the ray passes from above one square's sheet to under the next one's, that is
// a crossing only if the two are joined (|Δd| ≤ the threshold) — else it is the next sheet's
// edge, which has no wall, and the ray goes on under it. But a ray that passes under a
// sheet's edge by less than a texel — from an empty square, or from above a deeper sheet
// it is not joined to — meets that edge's skirt (skirt = true). A sheet ends within half a
// texel of where its surface does, and where two faces' sheets both end short, a crack
// showed what is behind: at a corner of two faces (the rod's post: 122 pixels from one eye,
// 35 with skirts onto empty squares), and where a surface turns away over a deeper one (the
// figure's ring over its base, from above: 12 lone pixels of the surface behind, 4 with
// skirts at steps too). A skirt loses every depth tie (relief_offset.frag.glsl), so it
// shows only where no other face draws the surface.
vec3 sheet_crossing(Ray r, float lo, float hi, out bool skirt) {
    skirt = false;
    if (!(hi > lo)) return vec3(-1.0);
    vec2 p0 = texel_pos(at_depth(r, lo).xy);
    vec2 dp = texel_pos(at_depth(r, hi).xy) - p0;  // over the whole of [lo, hi]
    // The next half-texel line along each axis, as a fraction u of [lo, hi].
    vec2 dir = sign(dp);
    vec2 step_u = vec2(dp.x != 0.0 ? 1.0 / abs(dp.x) : 2.0, dp.y != 0.0 ? 1.0 / abs(dp.y) : 2.0);
    vec2 first = vec2(dir.x > 0.0 ? floor(p0.x + 0.5) + 0.5 : ceil(p0.x - 0.5) - 0.5,
                      dir.y > 0.0 ? floor(p0.y + 0.5) + 0.5 : ceil(p0.y - 0.5) - 0.5);
    vec2 next_u = vec2(dp.x != 0.0 ? (first.x - p0.x) / dp.x : 2.0,
                       dp.y != 0.0 ? (first.y - p0.y) / dp.y : 2.0);
    float span = hi - lo;
    Walk wk = Walk(p0, dp, lo, span);
    // The square the ray is in, entered at u_a: above its sheet there where f_a > 0.
    float u_a = 0.0;
    float f_a = sheet_height(p0) - lo;
    float u0 = 0.0;
    // What the walk finds: a crossing within a square, to settle between u_a and u1; or a
    // depth where it meets a sheet on a line (joined, or a skirt); and before either, the
    // piece where it passed nearest above the sheet, within a texel of depth
    // (dip_crossing's). Both settled after the walk: inside it, llvmpipe paid for that code
    // on every piece, taken or not (the objects' draw 1.2-1.3x).
    bool settle = false;
    vec4 settle_at = vec4(0.0);  // u0, u1 (less the inset), f_a, f_b
    float met = -1.0;           // the u where it meets a sheet on a line
    vec4 near = vec4(-1.0);     // u0, u1, u_a, f_a of the piece it passes nearest above
    float near_gap = u_texel_depth;
    vec4 entry = vec4(-1.0);    // u past the line, u where it met the depth h, h, cross_x
    vec4 brim_from = vec4(-1.0);  // the first brim's square end, u where it meets its depth, cross_x
    int k_near = -1, k_entry = -1, k_brim = -1;  // the pieces each was found on
    for (int k = 0; k < u_max_pieces && u0 < 1.0; ++k) {
        float u1 = min(min(next_u.x, next_u.y), 1.0);
        // The axis whose line the ray crosses here, and its depth per texel along it.
        bool cross_x = next_u.x <= next_u.y;
        float per_texel = span * (cross_x ? step_u.x : step_u.y);
        if (cross_x) next_u.x += step_u.x; else next_u.y += step_u.y;
        if (u1 <= u0) continue;
        // This square's end and the next one's start: either side of the line at u1, in one
        // cell (a half-texel line runs through the middle of a cell), fetched once.
        float inset = 1e-3 * min(u1 - u0, 1.0 - u1 + 1e-3);
        float d_b = lo + (u1 - inset) * span, d_n = lo + (u1 + inset) * span;
        Cell c = cell_at(p0 + u1 * dp);
        float h_b = cell_height(c, p0 + (u1 - inset) * dp);
        float f_b = h_b - d_b;
        // Into the sheet within this square — unless where it does the sheet has ended.
        if (f_b <= 0.0 && f_a > 0.0 && f_a < 1e8
            && !past_end(c, p0 + mix(u0, u1, f_a / (f_a - f_b)) * dp)) {
            settle = true;
            settle_at = vec4(u_a, u1 - inset, f_a, f_b);
            break;
        }
        float gap = min(f_a, f_b);
        if (f_a > 0.0 && f_b > 0.0 && gap < near_gap) {
            near = vec4(u0, u1, u_a, f_a);
            near_gap = gap;
            k_near = k;
        }
        float h_n = cell_height(c, p0 + (u1 + inset) * dp);
        float f_n = h_n - d_n;
        if (u1 < 1.0 && f_n <= 0.0 && f_b > 0.0 && f_b < 1e8 && abs(h_n - h_b) <= u_sheet_threshold) {
            met = u1 + inset;  // onto the next square's sheet, joined to this one's
            break;
        }
        float skirt_depth = u_skirt_depth;
        if (u_edge_skirts) skirt_depth = max(skirt_depth, edge_skirt(c, p0 + (u1 + inset) * dp, cross_x, per_texel));
        if (u1 < 1.0 && f_b > 0.0 && f_n <= 0.0 && f_n >= -skirt_depth) {
            skirt = true;  // from nothing, or over a deeper sheet, to just under an edge
            met = u1 + inset;
            break;
        }
        // From over a deeper sheet or none into this one's square, already under it: where
        // the ray met its depth, short of the line, may still be before its end (a brim
        // met from outside: the figure's ring seen at eye level, its wall's top edge and its
        // top's outer edge both ending at the corner they share, and a pixel's ray passing
        // between them to the body behind — lone pixels over 50 directions 57 -> 41). The
        // first such line is kept and settled after the walk, as the dip is.
        float u_entry = (h_n - lo) / span;
        if (entry.x < 0.0 && u1 < 1.0 && f_b > 0.0 && f_n < 0.0 && h_b > h_n + u_sheet_threshold
            && u_entry < u1) {
            entry = vec4(u1 + inset, u_entry, h_n, cross_x ? 1.0 : 0.0);
            k_entry = k;
        }
        // Over a deeper sheet or none, from above this one: its end may lie past the line.
        // So under a nearer one, whose square the ray enters from the side: a sheet that
        // runs into a nearer part (a post's wall where a rod comes out of it) ends where it
        // meets it (edge_reach's concave ends), and a ray between the rod's top and the
        // post met neither (the rod across the post, from above: 3 pixels of the post).
        // The first such line is kept and its brim read after the walk (beside_brim fetches
        // a cell: inside the walk llvmpipe paid for it on every piece, the blob's draw
        // 1.7x, though none of its faces has a brim).
        float u_brim = (h_b - lo) / span;
        bool beyond = h_n > h_b + u_sheet_threshold
            ? f_n > 0.0
            : u_edge_reaches && f_n <= 0.0 && h_n < h_b - u_sheet_threshold;
        if (k_brim < 0 && u1 < 1.0 && f_b > 0.0 && f_b < 1e8 && beyond && u_brim > u1
            && u_brim <= 1.0) {
            brim_from = vec4(p0 + (u1 - inset) * dp, u_brim, cross_x ? 1.0 : 0.0);
            k_brim = k;
        }
        u_a = u1 + inset;
        f_a = f_n;
        u0 = u1;
    }
    // A brim met stops the walk at its line: what the walk found past it is further along.
    vec3 brim_at = k_brim >= 0 ? beside_brim(brim_from.xy, p0 + brim_from.z * dp,
                                             lo + brim_from.z * span, brim_from.w > 0.5)
                               : vec3(-1.0);
    if (brim_at.z >= 0.0) {
        settle = false;
        met = -1.0;
        if (k_near > k_brim) near = vec4(-1.0);
        if (k_entry > k_brim) entry = vec4(-1.0);
    }
    // Both before where the walk stopped: the nearer along the ray first.
    float u_dip = near.x >= 0.0 ? dip_crossing(wk, near.x, near.y, near.z, near.w) : -1.0;
    vec3 met_entry = entry.x >= 0.0 ? entry_brim(p0, dp, lo, span, entry) : vec3(-1.0);
    if (u_dip >= 0.0 && (met_entry.z < 0.0 || u_dip <= entry.y)) {
        skirt = false;
        return walk_at(wk, u_dip);
    }
    if (met_entry.z >= 0.0) {
        skirt = true;  // (loses every depth tie, as a skirt)
        return met_entry;
    }
    if (brim_at.z >= 0.0) {
        skirt = true;  // (loses every depth tie, as a skirt)
        return brim_at;
    }
    if (settle) return walk_at(wk, settle_sheet(wk, settle_at.x, settle_at.y, settle_at.z, settle_at.w));
    return met >= 0.0 ? walk_at(wk, met) : vec3(-1.0);
}



// The ray's first crossing into the face's sheets where it passes near the samples that the
// covered texels of q hold, or vec3(-1); skirt: whether it met a sheet's skirt. Each sample's window is the depths over which the
// ray passes within u_reach texels of it; the windows are searched nearest first, each from
// where the one before ended, so the first crossing found is the ray's first among them.
// Vector arithmetic throughout: four windows in an array, indexed in a loop, cost llvmpipe
// more than the search itself (the figure's draw 1.60× → 1.22× the warp's alone).
vec3 contour_hit(Ray r, Quad4 q, out bool skirt) {
    skirt = false;
    // From just before the shallowest sample (or the eye, inside the slab): a surface at
    // that very depth must be crossed, not started on.
    float start = max(u_depth_min - 1e-3, r.eye.z);
    vec2 size = vec2(textureSize(u_depth, 0));
    vec2 p_at0 = texel_pos(at_depth(r, 0.0).xy);
    vec2 g = texel_pos(at_depth(r, 1.0).xy) - p_at0;  // texels per unit of depth
    vec4 xs = vec4(q.t00.x, q.t10.x, q.t01.x, q.t11.x) * size.x - 0.5;
    vec4 ys = vec4(q.t00.y, q.t10.y, q.t01.y, q.t11.y) * size.y - 0.5;
    vec4 covered = step(vec4(0.5), vec4(q.t00.w, q.t10.w, q.t01.w, q.t11.w));
    // Per axis, the depths over which the ray is within u_reach of each sample.
    vec4 lo = vec4(start), hi = vec4(1.0);
    within_reach(xs, p_at0.x, g.x, lo, hi);
    within_reach(ys, p_at0.y, g.y, lo, hi);
    // And on to the sample's own depth: at a grazing angle the ray passes u_reach texels in a
    // sliver of depth, and meets a flat sheet far from its sample, at the sample's depth (a
    // ledge's top seen from just above it: missing 0.53 → 0.18 % of the pixels).
    vec4 ds = vec4(q.t00.z, q.t10.z, q.t01.z, q.t11.z);
    lo = max(min(lo, ds), vec4(start));
    hi = min(max(hi, ds), vec4(1.0));
    lo = mix(vec4(1e9), lo, covered);
    float done = -1e9;
    for (int i = 0; i < 4; ++i) {
        float a = min4(lo);
        if (a >= 1e9) break;
        vec4 these = step(lo, vec4(a));  // the nearest window (and any that starts with it)
        float b = max4(mix(vec4(-1e9), hi, these));
        lo = mix(lo, vec4(1e9), these);
        a = max(a, done);
        if (!(b > a)) continue;
        vec3 hit = sheet_crossing(r, a, b, skirt);
        if (hit.z >= 0.0) return hit;
        done = b;
    }
    return vec3(-1.0);
}

// The samples a contour pixel's ray is searched near: its four canvas texels' or, where all
// four are empty, the next texel out either side along the canvas axis the ray crosses the
// face's texels along most (a halo). Where a surface turns away from the face, its last
// sample lands far from the sheet's end in the canvas (the warp stretches half a source
// texel over many canvas texels along the ray's parallax), so a pixel a canvas texel past
// the warp's coverage may yet see that sheet: the figure's ring top from eye level and the
// table's top edge were dotted with pixels of the surface behind or of nothing. Over the
// figure's 50 directions, lone pixels 227 → 182 and wrong depth 0.53 → 0.48 %; the 8
// texels of the ring all round also took the lone pixels to 178, but grew the rods seen from
// above by a pixel (extra 0.60 → 1.79 % there): across the ray's path the halo only
// widens a sheet's half-texel end.
Quad4 contour_samples(sampler2D offset, Quad4 q, Ray r, vec2 pc, ivec2 size) {
    if (max4(vec4(q.t00.w, q.t10.w, q.t01.w, q.t11.w)) > 0.5) return q;
    vec2 g = abs(r.slope * vec2(textureSize(u_depth, 0)));  // texels crossed per unit depth
    bool along_x = (u_transposed ? g.y : g.x) >= (u_transposed ? g.x : g.y);
    ivec2 i = ivec2(floor(pc));
    ivec2 a = along_x ? ivec2(-1, 0) : ivec2(0, -1), b = along_x ? ivec2(2, 0) : ivec2(1, -1);
    ivec2 c = along_x ? ivec2(-1, 1) : ivec2(0, 2), e = along_x ? ivec2(2, 1) : ivec2(1, 2);
    return Quad4(canvas_fetch(offset, i + a, size), canvas_fetch(offset, i + b, size),
                 canvas_fetch(offset, i + c, size), canvas_fetch(offset, i + e, size));
}

// Two texels of a sheet whose normals are further apart than this (about 32°) meet at a
// crease: the bake's normals are the mesh's, split there. Over 50 directions, lone pixels
// at 46° / 32° / 26°: the figure 147 / 135 / 127, the torus through the sphere 38 / 2 / 2;
// but the blob baked at 64² lost 0.1 dB of colour in `normal` mode at 26° (its smooth
// surface's texels a few degrees apart, steeply seen, taken for creases), none at 32°.
const float CREASE_COS = 0.85;
// And two whose depths step by more than this many texel widths beyond what the nearest
// one's tangent plane says, with no crease between (a part standing out of another by less
// than the joining threshold, the same normal either side), meet at a step.
const float STEP_TEXELS = 2.0;

// Where a sheet's texels meet at a crease or a step, the texel whose tangent plane the
// surface is at texel position p, in cell c (found): its stored normal (0.5·n + 0.5, as the
// map holds it) and where it is (the colour and normal maps share the depth's grid). Between two
// texels that meet at a crease the surface is one plane or the other, never between — and
// so is the mesh's part: where two of its parts meet (the teapot's spout and body, the
// figure's ring and body) they meet at a crease. The bilinear normal, turned half way,
// caught the highlight (a bright dashed line along the figure's rim from below, 1.00 → 0.52
// % of that close-up's pixels off); bilinear colours drew a pixel of neither part's colour
// where the mesh has one or the other (lone pixels over 50 directions: the teapot 116 → 5,
// the torus through the sphere 271 → 43, the figure 159 → 147; at a step, a bar standing
// out of a cube, from the 26 view-cube directions: 954 → 22 pixels of neither part's
// colour). Which plane: of the texels' tangent planes at p (their slopes,
// normals.depth_slopes) the deepest at a ridge — the nearest texel's plane passing in front
// of the others' samples — and the shallowest in a valley.
struct Crease { bool found; vec3 normal; ivec2 texel; };

Crease crease_at(sampler2D normals, Cell c, vec2 p) {
    Crease out_;
    out_.found = false;
    vec4 on = step(vec4(1e-6), weights_at(c, p));
    ivec2 i1 = ivec2(c.hi.x, c.lo.y), i2 = ivec2(c.lo.x, c.hi.y);
    vec4 s0 = texelFetch(normals, c.lo, 0), s1 = texelFetch(normals, i1, 0);
    vec4 s2 = texelFetch(normals, i2, 0), s3 = texelFetch(normals, c.hi, 0);
    vec3 n0 = normalize(s0.xyz - 0.5), n1 = normalize(s1.xyz - 0.5);
    vec3 n2 = normalize(s2.xyz - 0.5), n3 = normalize(s3.xyz - 0.5);
    // The smallest cosine between two texels of the sheet (1 for a pair not both in it).
    vec3 k = min(mix(vec3(1.0), vec3(dot(n0, n1), dot(n0, n2), dot(n0, n3)), on.x * on.yzw),
                 mix(vec3(1.0), vec3(dot(n1, n2), dot(n1, n3), dot(n2, n3)),
                     vec3(on.y * on.z, on.y * on.w, on.z * on.w)));
    vec4 xs = vec4(c.lo.x, c.hi.x, c.lo.x, c.hi.x), ys = vec4(c.lo.y, c.lo.y, c.hi.y, c.hi.y);
    vec2 hn = step(vec2(0.5), clamp(p - vec2(c.i0), 0.0, 1.0));
    vec4 nearest = onehot(int(hn.x + 2.0 * hn.y));
    vec4 from_nearest = dot(c.d, nearest) + dot(c.sx, nearest) * (xs - dot(xs, nearest))
                      + dot(c.sy, nearest) * (ys - dot(ys, nearest));
    bool stepped = max4(on * abs(from_nearest - c.d)) > STEP_TEXELS * u_texel_depth;
    if (min(min(k.x, k.y), k.z) >= CREASE_COS && !stepped) return out_;
    vec4 plane = c.d + c.sx * (p.x - xs) + c.sy * (p.y - ys);  // each texel's plane at p
    bool ridge = dot(on * (1.0 - nearest), from_nearest - c.d) < 0.0;
    vec4 score = mix(vec4(-1e9), ridge ? plane : -plane, on);
    vec4 pick = step(vec4(max4(score)), score);
    out_.found = true;
    out_.normal = pick.x > 0.0 ? s0.xyz : (pick.y > 0.0 ? s1.xyz : (pick.z > 0.0 ? s2.xyz : s3.xyz));
    out_.texel = pick.x > 0.0 ? c.lo : (pick.y > 0.0 ? i1 : (pick.z > 0.0 ? i2 : c.hi));
    return out_;
}

// Two texels of an object's own colours (the mesh's, no colour texture) further apart than
// this, in their largest channel as stored, belong to two parts: the mesh's colours change
// smoothly within a part and step only where one part meets another.
const float PART_STEP = 0.1;

float color_step(vec3 a, vec3 b) { vec3 d = abs(a - b); return max(max(d.x, d.y), d.z); }

// The colour of an object's own colours map at texel position p in cell c (found), where
// the sheet's texels there belong to two parts; parted false where they do not. Blended
// across the edge, the pixel took a colour of neither part (the figure's rods where they
// enter its body, which the top face sees at one depth: lone pixels of the rod's blue and
// the body's brown mixed). The edge lies where the bilinear share of one part's texels is
// one half, so it is a smooth curve between texels, not their staircase; each side reads
// its own part's texels only.
vec3 parted_read(sampler2D map, Cell c, vec2 p, out bool parted) {
    parted = false;
    vec4 w = weights_at(c, p);
    vec4 on = step(vec4(1e-6), w);
    vec3 k0 = texelFetch(map, c.lo, 0).rgb, k1 = texelFetch(map, ivec2(c.hi.x, c.lo.y), 0).rgb;
    vec3 k2 = texelFetch(map, ivec2(c.lo.x, c.hi.y), 0).rgb, k3 = texelFetch(map, c.hi, 0).rgb;
    // One part's texel: the heaviest; the other's: the one of the sheet furthest from it.
    float wm = max4(w);
    vec3 a = w.x == wm ? k0 : (w.y == wm ? k1 : (w.z == wm ? k2 : k3));
    vec4 from_a = on * vec4(color_step(k0, a), color_step(k1, a), color_step(k2, a), color_step(k3, a));
    float far = max4(from_a);
    if (far <= PART_STEP) return vec3(0.0);
    vec3 b = from_a.x == far ? k0 : (from_a.y == far ? k1 : (from_a.z == far ? k2 : k3));
    vec4 from_b = vec4(color_step(k0, b), color_step(k1, b), color_step(k2, b), color_step(k3, b));
    vec4 in_a = on * step(from_a, from_b);
    vec4 side = dot(w, in_a) >= 0.5 * dot(w, on) ? in_a : on - in_a;
    vec4 ws = w * side;
    parted = true;
    return (ws.x * k0 + ws.y * k1 + ws.z * k2 + ws.w * k3) / dot(ws, vec4(1.0));
}
