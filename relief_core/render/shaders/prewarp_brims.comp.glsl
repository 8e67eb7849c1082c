#version 430
// GPU pre-warp, last on an object's face: a sheet's half-texel brim at a step (the CPU
// kernel step_brims.brims, whose docstring says why and when). Stage 0: each canvas texel,
// covered by a deeper sheet or by none, whose source point, extrapolated from the two texels
// before it along a canvas axis, lies past a nearer sheet's last texel but before its known
// end records that point;
// stage 1 writes it, joined to nothing, and drops the links into it.
layout(local_size_x = 8, local_size_y = 8) in;

layout(rgba32f, binding = IMAGE_OFFSET_MAP) uniform image2D u_offset_map;  // u_s, v_s, d, coverage
layout(std430, binding = BIND_BRIMS) buffer Brims { vec4 brims[]; };  // (u_s, v_s, d, found)

uniform ivec2 u_size;        // (positions along each pass-2 line, pass-2 lines)
uniform float u_threshold;   // |Δd| beyond which neighbours are not joined
uniform int u_stage;
uniform sampler2D u_source;  // the face's depth texture: R depth (8: empty), A its sheets' ends

const float LONE_COVERAGE = 0.625;  // covered, joined to neither neighbour
const float EMPTY_DEPTH = 4.0;
const float STILL = 0.1;

#include "coverage_links.glsl"
#include "sheet_ends.glsl"

// step_brims._known_end.
bool known_end(ivec2 n, float o, float g, int axis, bool leading, ivec2 texels) {
    if (abs(g) <= STILL) return !leading;
    int side = g >= 0.0 ? 1 : -1;
    ivec2 s = n + (axis == 0 ? ivec2(side, 0) : ivec2(0, side));
    vec4 here = texelFetch(u_source, n, 0);
    if (all(greaterThanEqual(s, ivec2(0))) && all(lessThan(s, texels))) {
        float dn = texelFetch(u_source, s, 0).r;
        if (dn <= EMPTY_DEPTH && abs(dn - here.r) <= u_threshold) return !leading;
    }
    float e = reach_of(here.a, axis == 0 ? (side > 0 ? 0 : 1) : (side > 0 ? 2 : 3));
    return e < REACH_FAR - 1e-3 && max(o * float(side), 0.0) <= e;
}

// step_brims._on_sheet.
bool on_sheet(ivec2 n, float de, ivec2 texels) {
    if (any(lessThan(n, ivec2(0))) || any(greaterThanEqual(n, texels))) return false;
    float dn = texelFetch(u_source, n, 0).r;
    return dn <= EMPTY_DEPTH && abs(dn - de) <= u_threshold;
}

// step_brims._brim_of: (u_s, v_s, d, 1), or w = 0 where there is none.
vec4 brim_of(ivec2 p, vec4 t) {
    ivec2 texels = textureSize(u_source, 0);
    vec4 best = vec4(0.0, 0.0, 1e30, 0.0);
    bool covered = t.w > 0.5;
    float db = covered ? t.z : 1e30;  // (an empty texel lies behind any sheet)
    // Linked to the texel before it that way (the link kept by the one first along the
    // axis): one sheet with it, not past its end.
    ivec2 mine = links_of(t.w);
    bool up = p.y > 0 && links_of(imageLoad(u_offset_map, p - ivec2(0, 1)).w).y == 1;
    bool left = p.x > 0 && links_of(imageLoad(u_offset_map, p - ivec2(1, 0)).w).x == 1;
    bvec4 joined = bvec4(covered && up, mine.y == 1, covered && left, mine.x == 1);
    if (all(joined)) return best;
    for (int k = 0; k < 4; ++k) {  // from the line before, the line after, the position before, after
        if (joined[k]) continue;
        ivec2 step = k == 0 ? ivec2(0, 1) : (k == 1 ? ivec2(0, -1) : (k == 2 ? ivec2(1, 0) : ivec2(-1, 0)));
        ivec2 a = p - step, b = p - 2 * step;
        if (any(lessThan(b, ivec2(0))) || any(greaterThanEqual(b, u_size))) continue;
        vec4 ta = imageLoad(u_offset_map, a), tb = imageLoad(u_offset_map, b);
        if (ta.w <= 0.5 || !(db > ta.z + u_threshold)) continue;  // a step: deeper by over the threshold
        if (tb.w <= 0.5 || abs(ta.z - tb.z) > u_threshold) continue;
        float de = 2.0 * ta.z - tb.z;
        if (!(db > de + u_threshold) || de >= best.z) continue;
        vec2 ia = ta.xy * vec2(texels) - 0.5;
        vec2 ie = 2.0 * ia - (tb.xy * vec2(texels) - 0.5);
        vec2 g = ie - ia;
        bool lead_x = abs(g.x) >= abs(g.y);
        // step_brims._sheet_texel: the texel it is nearest, or the one before it that way.
        ivec2 n = ivec2(floor(ie + 0.5));
        if (!on_sheet(n, de, texels)) {
            n -= lead_x ? ivec2(g.x >= 0.0 ? 1 : -1, 0) : ivec2(0, g.y >= 0.0 ? 1 : -1);
            if (!on_sheet(n, de, texels)) continue;
        }
        vec2 o = ie - vec2(n);
        if (!known_end(n, o.x, g.x, 0, lead_x, texels) || !known_end(n, o.y, g.y, 1, !lead_x, texels))
            continue;
        best = vec4((ie + 0.5) / vec2(texels), de, 1.0);
    }
    return best;
}

// A covered texel's coverage with one of its links (x along, y across) dropped.
float without_link(float c, ivec2 drop) {
    ivec2 l = links_of(c) * (ivec2(1) - drop);
    return 0.5 + float(1 + l.x + 2 * l.y) / 8.0;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= u_size.x || p.y >= u_size.y) return;
    int at = p.y * u_size.x + p.x;
    vec4 t = imageLoad(u_offset_map, p);
    if (u_stage == 0) {
        brims[at] = brim_of(p, t);
        return;
    }
    if (brims[at].w > 0.5) {
        imageStore(u_offset_map, p, vec4(brims[at].xyz, LONE_COVERAGE));
        return;
    }
    // The links into a brim: this texel's along bit (the next position), across bit (the
    // next line).
    if (t.w <= 0.5) return;
    float c = t.w;
    if (p.x + 1 < u_size.x && brims[at + 1].w > 0.5) c = without_link(c, ivec2(1, 0));
    if (p.y + 1 < u_size.y && brims[at + u_size.x].w > 0.5) c = without_link(c, ivec2(0, 1));
    if (c != t.w) imageStore(u_offset_map, p, vec4(t.xyz, c));
}
