#version 430
// GPU pre-warp, after the rescue on an object's face: fill each uncovered texel whose two
// neighbours along a canvas axis are covered, joined and one of them rescued with their
// mean — the pinholes left where the rescue drew a region of lost samples one texel each
// (the CPU kernel's close_pinholes). Filled texels get coverage 0.75: covered for the
// fragment shader, but never a neighbour that lets another be filled, so every invocation
// reads what the passes and the rescue wrote, whatever the order.
layout(local_size_x = 8, local_size_y = 8) in;

layout(rgba32f, binding = IMAGE_OFFSET_MAP) uniform image2D u_offset_map;  // u_s, v_s, d, coverage
layout(std430, binding = BIND_NEAREST) readonly buffer Nearest { uint nearest[]; };  // all ones: not rescued

uniform ivec2 u_size;        // (positions along each pass-2 line, pass-2 lines)
uniform float u_threshold;   // |Δd| beyond which neighbours are not joined

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= u_size.x || p.y >= u_size.y) return;
    if (imageLoad(u_offset_map, p).w > 0.5) return;
    float best = 1e38;
    vec4 fill = vec4(0.0);
    for (int axis = 0; axis < 2; ++axis) {  // along the line first, as the CPU does
        ivec2 step = axis == 0 ? ivec2(1, 0) : ivec2(0, 1);
        ivec2 a = p - step, b = p + step;
        if (any(lessThan(a, ivec2(0))) || any(greaterThanEqual(b, u_size))) continue;
        vec4 ta = imageLoad(u_offset_map, a), tb = imageLoad(u_offset_map, b);
        if (ta.w != 1.0 || tb.w != 1.0) continue;
        // (texel (i, line) is nearest[line * positions + i], as the rescue numbers them)
        bool rescued_a = nearest[a.y * u_size.x + a.x] != 0xffffffffu;
        bool rescued_b = nearest[b.y * u_size.x + b.x] != 0xffffffffu;
        if (!rescued_a && !rescued_b) continue;
        float gap = abs(ta.z - tb.z);
        if (gap <= u_threshold && gap < best) {
            best = gap;
            fill = 0.5 * (ta + tb);
        }
    }
    if (best < 1e38) imageStore(u_offset_map, p, vec4(fill.xyz, 0.75));
}
