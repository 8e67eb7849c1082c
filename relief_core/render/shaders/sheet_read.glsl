// A face's maps read at level 0 from the texels of one sheet only (a height-field mesh's,
// relief_mesh.frag.glsl). Across a sheet's edge the hardware's bilinear read blends in the
// texel beyond it — the surface behind a step, or an empty texel's fill: a rim read along
// a staircase of texels took the base's brown in teeth, and a contour sample at its known
// end, up to a texel out, read the empty texel's black. Here the four taps' weights are
// kept only where the depth texture (R: depth, 8 where empty) holds a sample within
// ``join`` of the fragment's own depth on the mesh, and renormalised.

struct SheetTaps {
    ivec2 corner;  // the lower tap (x, y) in texels
    vec4 w;        // the four taps' weights: (x, y), (x+1, y), (x, y+1), (x+1, y+1)
    bool whole;    // all four on the sheet: the filtered read serves
};

SheetTaps sheet_taps(sampler2D depth, vec2 uv, float d, float join) {
    SheetTaps t;
    t.whole = true;
    ivec2 size = textureSize(depth, 0);
    vec2 p = uv * vec2(size) - 0.5;
    vec2 f = fract(p);
    t.corner = ivec2(floor(p));
    vec4 w = vec4((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    vec4 on = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 q = clamp(t.corner + ivec2(k & 1, k >> 1), ivec2(0), size - 1);
        on[k] = abs(texelFetch(depth, q, 0).r - d) <= join ? 1.0 : 0.0;
    }
    t.whole = all(greaterThan(on, vec4(0.5)));
    float sum = dot(w, on);
    // (No tap on the sheet, as at a brim's far end: the nearest tap alone.)
    if (sum <= 0.0) on = vec4(equal(w, vec4(max(max(w.x, w.y), max(w.z, w.w)))));
    t.w = w * on / dot(w, on);
    return t;
}

vec4 sheet_fetch(sampler2D map, SheetTaps t) {
    ivec2 size = textureSize(map, 0);
    vec4 sum = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 q = clamp(t.corner + ivec2(k & 1, k >> 1), ivec2(0), size - 1);
        sum += t.w[k] * texelFetch(map, q, 0);
    }
    return sum;
}
