// Reconstruction of a pre-warped map at a canvas position — one rule for the offset
// map and for the software method's pre-warped images.
// Bilinear where the four neighbours are covered and continuous (|Δd| within the
// joining threshold: the warp's own rule); the nearest texel elsewhere; nothing where
// the nearest texel is uncovered. Never the hardware's filter: filtering source
// coordinates across a discontinuity would point at unrelated texels.

struct Quad4 { vec4 t00; vec4 t10; vec4 t01; vec4 t11; };

// When the CPU warped columns first it stored the canvas transposed; swap to storage
// coordinates once, and every fetch and weight below works in storage order.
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

// Weights of (t00, t10, t01, t11); all zero where nothing is there.
vec4 reconstruction_weights(vec2 pc, vec4 coverage, vec4 depth, float threshold) {
    vec2 f = pc - floor(pc);
    bool covered = min(min(coverage.x, coverage.y), min(coverage.z, coverage.w)) > 0.5;
    float spread = max(max(depth.x, depth.y), max(depth.z, depth.w))
                 - min(min(depth.x, depth.y), min(depth.z, depth.w));
    if (covered && spread <= threshold)
        return vec4((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    vec4 nearest = f.y < 0.5 ? (f.x < 0.5 ? vec4(1, 0, 0, 0) : vec4(0, 1, 0, 0))
                             : (f.x < 0.5 ? vec4(0, 0, 1, 0) : vec4(0, 0, 0, 1));
    return dot(nearest, coverage) > 0.5 ? nearest : vec4(0.0);
}

vec4 blend(Quad4 q, vec4 w) { return q.t00 * w.x + q.t10 * w.y + q.t01 * w.z + q.t11 * w.w; }
