// The dependent texture read of hardware-assisted relief texture mapping: sample a source
// map (colour, later normals, ...) where the reconstructed offset map points.
//
// Where the canvas neighbours a pixel reads between show one sheet of surface — the warp
// joined them (reconstruct.glsl: their links), however far apart their source coordinates
// are — interpolating their coordinates and reading once is exact texture mapping of that
// sheet, magnified, compressed or sheared. Across a fold (the texels between two sheets'
// coordinates hidden) or a tear, interpolated coordinates would land on texels nobody
// sees: there each neighbour's own texel is read and the results blended with the same
// weights. u_span_rule: the rule before the warp recorded its links — neighbours count as
// one sheet when their coordinates lie within COORD_SPAN texels (for comparison).

#include "reconstruct.glsl"

uniform bool u_span_rule;
const float COORD_SPAN = 1.5;  // texels; the span rule's limit

bool within_span(Quad4 q, vec4 w, vec2 texels) {
    vec2 lo = vec2(1e9), hi = vec2(-1e9);
    if (w.x > 0.0) { lo = min(lo, q.t00.xy); hi = max(hi, q.t00.xy); }
    if (w.y > 0.0) { lo = min(lo, q.t10.xy); hi = max(hi, q.t10.xy); }
    if (w.z > 0.0) { lo = min(lo, q.t01.xy); hi = max(hi, q.t01.xy); }
    if (w.w > 0.0) { lo = min(lo, q.t11.xy); hi = max(hi, q.t11.xy); }
    vec2 span = (hi - lo) * texels;
    return max(span.x, span.y) <= COORD_SPAN;
}

bool coords_interpolable(Quad4 q, vec4 w, vec2 texels) {
    return u_span_rule ? within_span(q, w, texels) : one_sheet(q, w);
}

// How one pixel reads the source maps, made once (source_read) and handed to every read.
struct SourceRead {
    // The source coordinates read at once — the refined hit, or the interpolated offset map
    // where the pixel's neighbours are one sheet — or none (x < 0): a fold, read per
    // neighbour. The caller sets it once it knows (source_read leaves none).
    vec2 uv;
    // Where the pixel's canvas position lies on the source grid: a coordinate continuous
    // over the drawn quad, read (and thrown away) where uv has none. llvmpipe filters each
    // 2×2 block from its pixels' coordinates, whatever gradients it is given: a helper pixel
    // beyond the surface's edge reading at (0, 0) blurred the edge pixels beside it.
    vec2 plain_uv;
    vec2 grad_x, grad_y;  // d(u_s, v_s)/d(screen x, y) for this pixel
};

// Filtered reads (mip-maps, anisotropy) need the source coordinates' screen derivatives.
// The hardware's, of a dependent coordinate, explode wherever the pixels of a 2×2 block see
// different sheets; these come from the pixel's own offset-map texels instead: the source
// coordinates per canvas texel along each stored axis where a link says the texels are one
// sheet (else one canvas texel's footprint, u_canvas_texel), times the canvas position's
// own derivatives, which are smooth (it is a varying of the drawn quad). Called in uniform
// control flow (it takes derivatives).
uniform vec2 u_canvas_texel;   // one canvas texel in (u_s, v_s), along the canvas' axes
uniform vec4 u_canvas_source;  // (u_s, v_s) of canvas texel (0, 0); per canvas texel

SourceRead source_read(Quad4 q, vec2 pc, vec2 canvas_pos) {
    ivec2 l00 = links_of(q.t00.w), l01 = links_of(q.t01.w), l10 = links_of(q.t10.w);
    // A canvas texel along canvas x moves u_s, along canvas y v_s; the stored axes are
    // those, or swapped (u_transposed).
    vec2 along_u = vec2(u_canvas_texel.x, 0.0), along_v = vec2(0.0, u_canvas_texel.y);
    vec2 fx = u_transposed ? along_v : along_u, fy = u_transposed ? along_u : along_v;
    vec2 jx = l00.x == 1 ? q.t10.xy - q.t00.xy : (l01.x == 1 ? q.t11.xy - q.t01.xy : fx);
    vec2 jy = l00.y == 1 ? q.t01.xy - q.t00.xy : (l10.y == 1 ? q.t11.xy - q.t10.xy : fy);
    vec2 px = dFdx(pc), py = dFdy(pc);
    SourceRead r;
    r.uv = vec2(-1.0);
    r.plain_uv = u_canvas_source.xy + canvas_pos * u_canvas_source.zw;
    r.grad_x = jx * px.x + jy * px.y;
    r.grad_y = jx * py.x + jy * py.y;
    return r;
}

// A read at level 0: what an object's bake recorded, texel by texel, unfiltered.
SourceRead level0_read(SourceRead r) {
    r.grad_x = vec2(0.0);
    r.grad_y = vec2(0.0);
    return r;
}

// The read of an object's normal map: level 0 (u_normals_level0, surface.glsl).
SourceRead normal_read(SourceRead r) { return u_normals_level0 ? level0_read(r) : r; }

vec4 read_at(sampler2D map, vec2 uv, SourceRead r) {
    return textureGrad(map, uv, r.grad_x, r.grad_y);
}

vec4 dependent_read(sampler2D map, Quad4 q, vec4 w, SourceRead r) {
    // One filtered read in uniform control flow, every pixel of a block taking part; a
    // fold then reads each neighbour's own texel instead.
    bool once = r.uv.x >= 0.0;
    vec4 c = read_at(map, once ? r.uv : r.plain_uv, r);
    if (!once) {
        c = w.x * read_at(map, q.t00.xy, r) + w.y * read_at(map, q.t10.xy, r)
          + w.z * read_at(map, q.t01.xy, r) + w.w * read_at(map, q.t11.xy, r);
    }
    return c;
}
