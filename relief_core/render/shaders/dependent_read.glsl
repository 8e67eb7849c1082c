// The dependent texture read of hardware-assisted relief texture mapping: sample a source
// map (colour, later normals, ...) where the reconstructed offset map points.
//
// Where the four canvas neighbours point at source texels close together (a magnified or
// mildly warped surface), interpolating their coordinates and reading once is exact
// bilinear texture mapping. Where they point far apart — an occlusion fold, where the
// texels in between are hidden, or a strongly compressed surface — interpolated
// coordinates would land on texels nobody sees; there each neighbour's own texel is read
// and the results blended with the same weights.

const float COORD_SPAN = 1.5;  // texels; beyond this, neighbours are not interpolated

bool coords_interpolable(Quad4 q, vec4 w, vec2 texels) {
    vec2 lo = vec2(1e9), hi = vec2(-1e9);
    if (w.x > 0.0) { lo = min(lo, q.t00.xy); hi = max(hi, q.t00.xy); }
    if (w.y > 0.0) { lo = min(lo, q.t10.xy); hi = max(hi, q.t10.xy); }
    if (w.z > 0.0) { lo = min(lo, q.t01.xy); hi = max(hi, q.t01.xy); }
    if (w.w > 0.0) { lo = min(lo, q.t11.xy); hi = max(hi, q.t11.xy); }
    vec2 span = (hi - lo) * texels;
    return max(span.x, span.y) <= COORD_SPAN;
}

vec4 dependent_read(sampler2D map, Quad4 q, vec4 w, bool interpolable) {
    if (interpolable) return texture(map, blend(q, w).xy);
    vec4 r = vec4(0.0);
    if (w.x > 0.0) r += w.x * texture(map, q.t00.xy);
    if (w.y > 0.0) r += w.y * texture(map, q.t10.xy);
    if (w.z > 0.0) r += w.z * texture(map, q.t01.xy);
    if (w.w > 0.0) r += w.w * texture(map, q.t11.xy);
    return r;
}
