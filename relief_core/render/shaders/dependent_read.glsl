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

// Filtered reads (mip-maps, anisotropy) need the source coordinates' screen derivatives.
// The hardware's, of a dependent coordinate, explode wherever the pixels of a 2×2 block see
// different sheets; these come from the pixel's own offset-map texels instead: the source
// coordinates per canvas texel along each stored axis where a link says the texels are one
// sheet (else one canvas texel's footprint, u_canvas_texel), times the canvas position's
// own derivatives, which are smooth (it is a varying of the drawn quad).
uniform vec2 u_canvas_texel;   // one canvas texel in (u_s, v_s), along the canvas' axes

vec2 GRAD_X, GRAD_Y;  // d(u_s, v_s)/d(screen x, y) for this pixel (set by source_gradients)

void source_gradients(Quad4 q, vec2 pc) {
    ivec2 l00 = links_of(q.t00.w), l01 = links_of(q.t01.w), l10 = links_of(q.t10.w);
    // A canvas texel along canvas x moves u_s, along canvas y v_s; the stored axes are
    // those, or swapped (u_transposed).
    vec2 along_u = vec2(u_canvas_texel.x, 0.0), along_v = vec2(0.0, u_canvas_texel.y);
    vec2 fx = u_transposed ? along_v : along_u, fy = u_transposed ? along_u : along_v;
    vec2 jx = l00.x == 1 ? q.t10.xy - q.t00.xy : (l01.x == 1 ? q.t11.xy - q.t01.xy : fx);
    vec2 jy = l00.y == 1 ? q.t01.xy - q.t00.xy : (l10.y == 1 ? q.t11.xy - q.t10.xy : fy);
    vec2 px = dFdx(pc), py = dFdy(pc);
    GRAD_X = jx * px.x + jy * px.y;
    GRAD_Y = jx * py.x + jy * py.y;
}

vec4 read_at(sampler2D map, vec2 uv) { return textureGrad(map, uv, GRAD_X, GRAD_Y); }

// The source coordinates a pixel reads at once — the refined hit, or the interpolated
// offset map where its neighbours are one sheet — or none (x < 0): a fold, read per
// neighbour.
vec2 READ_UV;

// Where the pixel's canvas position lies on the source grid: a coordinate continuous over
// the drawn quad, read (and thrown away) where READ_UV has none. llvmpipe filters each
// 2×2 block from its pixels' coordinates, whatever gradients it is given: a helper pixel
// beyond the surface's edge reading at (0, 0) blurred the edge pixels beside it.
uniform vec4 u_canvas_source;  // (u_s, v_s) of canvas texel (0, 0); per canvas texel
vec2 PLAIN_UV;

void plain_coordinates(vec2 canvas_pos) {
    PLAIN_UV = u_canvas_source.xy + canvas_pos * u_canvas_source.zw;
}

vec4 dependent_read(sampler2D map, Quad4 q, vec4 w) {
    // One filtered read in uniform control flow, every pixel of a block taking part; a
    // fold then reads each neighbour's own texel instead.
    bool once = READ_UV.x >= 0.0;
    vec4 r = read_at(map, once ? READ_UV : PLAIN_UV);
    if (!once) {
        r = w.x * read_at(map, q.t00.xy) + w.y * read_at(map, q.t10.xy)
          + w.z * read_at(map, q.t01.xy) + w.w * read_at(map, q.t11.xy);
    }
    return r;
}
