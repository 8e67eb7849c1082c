// Pass 1's lost samples on an object's face, the CPU kernel's _overrun (kernels.py) written
// for a compute invocation: after walking its line, the invocation lists the samples the
// walk lost though pass 2 could need them — those a later sample of the walk lands on or
// behind (a fold), and those squeezed between two integer positions while their joined
// neighbours lie apart along pass 2's axis — keeping those whose surface faces the eye
// (the warped grid keeps the source grid's orientation there). The rescue shader draws
// them after pass 2. Included by prewarp_rows.comp.glsl, after prewarp_walk.glsl.

layout(std430, binding = BIND_LOST) writeonly buffer Lost { float lost[]; };  // u_s, v_s, d, pos, row
layout(std430, binding = BIND_LOST_COUNT) buffer LostCount { uint lost_count; };

uniform int u_lost_capacity;  // entries Lost holds

float depth_at(int line, int a) { return samples[(line * u_stride.x + a * u_stride.y) * 3 + 2]; }

// A contour sample (kernels.Contour) is not rescued: its half-texel rim is flat, so it faces
// the eye even where it borders the far side of an object. (Nor does one tell a sample's
// orientation below.)
bool on_contour(int line, int a) {
    return sample_x(line, a) != padded(a, u_texels) || sample_y(line, a) != padded(line, u_texels2);
}

// Whether sample a's warped grid cell, spanned by a neighbour b along the line and the same
// sample on a neighbouring line, keeps the source grid's orientation (seen from the front).
bool faces_the_eye(Line l, int a, float pa, float ya) {
    int n = l.n;
    int b = (a + 1 < n && line_ok(l, a + 1) && !on_contour(l.index, a + 1)) ? a + 1 : a - 1;
    float sb = b > a ? 1.0 : -1.0;
    // (no neighbour along the line: keep it)
    if (b < 0 || !line_ok(l, b) || on_contour(l.index, b)) return true;
    float r = 0.0;
    bool found = false;
    int jn = l.index;
    float sj = 1.0;
    for (int side = 0; side < 2; ++side) {  // the next line, else the previous one
        jn = side == 0 ? l.index + 1 : l.index - 1;
        sj = side == 0 ? 1.0 : -1.0;
        if (jn >= u_line0 && jn < u_line0 + u_lines) {
            float d = depth_at(jn, a);
            found = kept(d) && !on_contour(jn, a);
            if (found) r = ratio(d);
        }
        if (found) break;
    }
    if (!found) return true;
    float x = padded(a, u_texels);
    float ax = float(u_texels) * u_k.x - u_k.y * (x + 0.5);
    float xn = (x + ax * r - u_origin.x) * u_inv_pitch - u_shift;
    float y = padded(jn, u_texels2);
    float ay = float(u_texels2) * u_k2.x - u_k2.y * (y + 0.5);
    float yn = (y + ay * r - u_origin.y) * u_inv_pitch;
    float det = (line_pos(l, b) - pa) * (yn - ya) - (line_vals(l, b).w - ya) * (xn - pa);
    return det * sb * sj > 0.0;
}

void list_lost(Line l) {
    int n = l.n, split = u_split;
    float extreme_lo = 1e30;   // left sheet, walked 0 → split−1: later = higher index
    float extreme_hi = -1e30;  // right sheet, walked n−1 → split: later = lower index
    for (int step = 0; step < n; ++step) {
        bool left = step < split;
        int a = left ? split - 1 - step : step;
        if (!line_ok(l, a)) continue;
        float pa = line_pos(l, a);
        bool overrun = left ? extreme_lo <= pa : extreme_hi >= pa;
        if (left) extreme_lo = min(extreme_lo, pa); else extreme_hi = max(extreme_hi, pa);
        vec4 va = line_vals(l, a);
        bool jl = joined(l, a - 1), jr = joined(l, a);
        bool squeezed = false;
        if (jl || jr) {
            float lo = jl ? 0.5 * (line_pos(l, a - 1) + pa) : pa;
            float hi = jr ? 0.5 * (pa + line_pos(l, a + 1)) : pa;
            float spread = 0.0;
            if (jl) spread = abs(line_vals(l, a - 1).w - va.w);
            if (jr) spread = max(spread, abs(line_vals(l, a + 1).w - va.w));
            squeezed = ceil(min(lo, hi)) > floor(max(lo, hi)) && spread >= 0.5;
        }
        if (!(overrun || squeezed) || on_contour(l.index, a) || !faces_the_eye(l, a, pa, va.w)) continue;
        uint m = atomicAdd(lost_count, 1u);
        if (int(m) >= u_lost_capacity) continue;
        int o = int(m) * 5;
        lost[o] = va.x; lost[o + 1] = va.y; lost[o + 2] = va.z; lost[o + 3] = pa; lost[o + 4] = va.w;
    }
}
