// One occlusion-compatible 1-D forward warp of a line, the CPU kernel's walker
// (relief_core/kernels.py: walk_line) written for a compute invocation. The including
// shader defines:
//   int   LINE_N;                       the samples on the line
//   float line_pos(int a);              a sample's target position
//   bool  line_ok(int a);               whether it holds surface
//   float line_key(int a);              its depth, the joining key
//   vec4  line_vals(int a);             the channels carried (up to four)
//   void  line_write(int i, vec4 v);    write position i (coverage is implied)
//   void  line_who(int i, int seg);     record what wrote it: a segment's lower sample, −2 alone
//   int   line_who_at(int i);           what last wrote position i (−1: nothing)
//   int   LINE_LENGTH;                  the positions on the output line
// and the walk is for k3 > 0 (the eye on the capture side), as the renderer only draws.

uniform float u_threshold;   // |Δd| beyond which neighbours are not joined
uniform int u_split;         // samples before the epipole (walked first → toward it)

bool joined(int a) {
    return a >= 0 && a + 1 < LINE_N && line_ok(a) && line_ok(a + 1)
        && abs(line_key(a) - line_key(a + 1)) <= u_threshold;
}

void fill(int a, int b) {
    float pa = line_pos(a), pb = line_pos(b);
    float lo = min(pa, pb), hi = max(pa, pb);
    float last = float(LINE_LENGTH - 1);
    if (hi < 0.0 || lo > last) return;
    int i0 = lo > 0.0 ? int(ceil(lo)) : 0;
    int i1 = hi < last ? int(floor(hi)) : LINE_LENGTH - 1;
    float span = pb - pa;
    float inv = span != 0.0 ? 1.0 / span : 0.0;
    vec4 va = line_vals(a), vb = line_vals(b);
    for (int i = i0; i <= i1; ++i) {
        line_write(i, va + ((float(i) - pa) * inv) * (vb - va));
        line_who(i, min(a, b));
    }
}

void splat(int a) {
    float p = line_pos(a);
    if (p < -0.5 || p >= float(LINE_LENGTH) - 0.5) return;
    int i = int(floor(p + 0.5));
    line_write(i, line_vals(a));
    line_who(i, -2);
}

bool lone(int a) { return line_ok(a) && !joined(a) && !(a > 0 && joined(a - 1)); }

void walk_line() {
    int n = LINE_N, split = u_split;
    for (int a = 0; a < split; ++a) {
        if (lone(a)) splat(a);
        if (a + 1 < split && joined(a)) fill(a, a + 1);
    }
    for (int a = n - 1; a >= split; --a) {
        if (lone(a)) splat(a);
        if (a - 1 >= split && joined(a - 1)) fill(a, a - 1);
    }
    if (split >= 1 && split <= n - 1 && joined(split - 1)) fill(split - 1, split);
}

// After the walk: whether positions i and i + 1 show one sheet of surface — both written
// by segments of one joined chain whose samples between them all land within [i, i + 1]
// (the CPU kernel's _one_sheet): compressed surface passes, a fold or a tear does not.
bool one_sheet(int i) {
    int wa = line_who_at(i), wb = line_who_at(i + 1);
    if (wa < 0 || wb < 0) return false;
    int lo = min(wa, wb), hi = max(wa, wb);
    for (int s = lo + 1; s <= hi; ++s) {
        float p = line_pos(s);
        if (!joined(s - 1) || p < float(i) || p > float(i + 1)) return false;
    }
    return true;
}
