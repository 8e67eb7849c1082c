// One occlusion-compatible 1-D forward warp of a line, the CPU kernel's walker
// (relief_core/kernels.py: walk_line) written for a compute invocation. Every function
// takes the invocation's Line (prewarp_line.glsl); the including shader defines how that
// line's samples are read and its positions written:
//   float line_pos(Line l, int a);              a sample's target position
//   bool  line_ok(Line l, int a);               whether it holds surface
//   float line_key(Line l, int a);              its depth, the joining key
//   vec4  line_vals(Line l, int a);             the channels carried (up to four)
//   void  line_write(Line l, int i, vec4 v);    write position i (coverage is implied)
//   void  line_who(Line l, int i, int seg);     record what wrote it: a segment's lower sample, −2 alone
//   int   line_who_at(Line l, int i);           what last wrote position i (−1: nothing)
// and the walk is for k3 > 0 (the eye on the capture side), as the renderer only draws.

#include "prewarp_line.glsl"

uniform float u_threshold;   // |Δd| beyond which neighbours are not joined
uniform int u_split;         // samples before the epipole (walked first → toward it)

bool joined(Line l, int a) {
    return a >= 0 && a + 1 < l.n && line_ok(l, a) && line_ok(l, a + 1)
        && abs(line_key(l, a) - line_key(l, a + 1)) <= u_threshold;
}

void fill(Line l, int a, int b) {
    float pa = line_pos(l, a), pb = line_pos(l, b);
    float lo = min(pa, pb), hi = max(pa, pb);
    float last = float(l.length - 1);
    if (hi < 0.0 || lo > last) return;
    int i0 = lo > 0.0 ? int(ceil(lo)) : 0;
    int i1 = hi < last ? int(floor(hi)) : l.length - 1;
    float span = pb - pa;
    float inv = span != 0.0 ? 1.0 / span : 0.0;
    vec4 va = line_vals(l, a), vb = line_vals(l, b);
    for (int i = i0; i <= i1; ++i) {
        line_write(l, i, va + ((float(i) - pa) * inv) * (vb - va));
        line_who(l, i, min(a, b));
    }
}

void splat(Line l, int a) {
    float p = line_pos(l, a);
    if (p < -0.5 || p >= float(l.length) - 0.5) return;
    int i = int(floor(p + 0.5));
    line_write(l, i, line_vals(l, a));
    line_who(l, i, -2);
}

bool lone(Line l, int a) { return line_ok(l, a) && !joined(l, a) && !(a > 0 && joined(l, a - 1)); }

void walk_line(Line l) {
    int n = l.n, split = u_split;
    for (int a = 0; a < split; ++a) {
        if (lone(l, a)) splat(l, a);
        if (a + 1 < split && joined(l, a)) fill(l, a, a + 1);
    }
    for (int a = n - 1; a >= split; --a) {
        if (lone(l, a)) splat(l, a);
        if (a - 1 >= split && joined(l, a - 1)) fill(l, a, a - 1);
    }
    if (split >= 1 && split <= n - 1 && joined(l, split - 1)) fill(l, split - 1, split);
}

// After the walk: whether positions i and i + 1 show one sheet of surface — both written
// by segments of one joined chain whose samples between them all land within [i, i + 1]
// (the CPU kernel's _one_sheet): compressed surface passes, a fold or a tear does not.
bool one_sheet(Line l, int i) {
    int wa = line_who_at(l, i), wb = line_who_at(l, i + 1);
    if (wa < 0 || wb < 0) return false;
    int lo = min(wa, wb), hi = max(wa, wb);
    for (int s = lo + 1; s <= hi; ++s) {
        float p = line_pos(l, s);
        if (!joined(l, s - 1) || p < float(i) || p > float(i + 1)) return false;
    }
    return true;
}
