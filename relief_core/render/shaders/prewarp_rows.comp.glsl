#version 430
// GPU pre-warp, pass 1: each padded source line → the same line of the intermediate image,
// every sample moved to its pre-warped position along this pass' axis; the position along
// the other axis travels as a channel for pass 2. (Offset map: channels u_s, v_s, d.)
layout(local_size_x = 64) in;

layout(std430, binding = BIND_SAMPLES) readonly buffer Samples { float samples[]; };  // (u_s, v_s, d)
layout(std430, binding = BIND_INTER) writeonly buffer Inter { float inter[]; };     // u, v, d, pos2, cov

uniform int u_lines;          // source lines walked (rows, or columns when transposed)
uniform int u_line0;          // the first of them (the view may need only some)
uniform int u_n;              // samples per line
uniform int u_length;         // canvas positions along this pass
uniform ivec2 u_stride;       // samples[] index step per line, per sample
uniform int u_texels;         // W (H when transposed): this axis' texture size
uniform int u_texels2;        // the other axis' size
uniform vec2 u_k;             // (k_this, k3): ax = texels·k_this − k3·(x + ½) (sign folded in)
uniform vec2 u_k2;            // the same for the other axis
uniform vec2 u_origin;        // the drawn canvas' origin (this axis, the other), texel units
uniform float u_shift;        // where the view-cut canvas starts along this axis (whole texels)
uniform int u_along;          // the sample's channel of this axis: 0 (u_s), 1 (v_s: transposed)
uniform float u_inv_pitch;
uniform float u_k3;
uniform float u_base;         // the depth of the plane warped onto (prewarp.Coefficients.base)
uniform float u_min_den;      // samples with 1 + k3 (d − base) at most this are dropped
// Onto a neighbouring face's plane (prewarp.CrossPlane): per padded source line (α, β, γ, δ),
// a sample at in-line position p goes to α p + β, its carried position is γ d + δ; samples
// at d ≤ u_d_min are dropped.
uniform bool u_cross;
uniform float u_d_min;
layout(std430, binding = BIND_LINES) readonly buffer Lines { float lines[]; };

#include "prewarp_line.glsl"

float padded(int a, int texels) { return a == 0 ? -0.5 : (a == texels + 1 ? float(texels) - 0.5 : float(a - 1)); }
// A sample's position in texels: its grid one, or half a texel off it for a contour sample
// (kernels.Contour), as its u_s, v_s say — rounded to the half texel, so exactly the CPU's.
float moved(float grid, float coord, int texels) {
    return grid + 0.5 * round(2.0 * (coord * float(texels) - 0.5 - grid));
}
float sample_x(int line, int a) {  // along this pass' axis
    return moved(padded(a, u_texels), samples[(line * u_stride.x + a * u_stride.y) * 3 + u_along], u_texels);
}
float sample_y(int line, int a) {  // across it
    return moved(padded(line, u_texels2), samples[(line * u_stride.x + a * u_stride.y) * 3 + 1 - u_along], u_texels2);
}

float depth_of(Line l, int a) { return samples[(l.index * u_stride.x + a * u_stride.y) * 3 + 2]; }
float den_of(float d) { return 1.0 + u_k3 * (d - u_base); }
bool kept(float d) { return d >= 0.0 && den_of(d) > u_min_den; }  // surface, in front of the eye
float ratio(float d) { return (d - u_base) / den_of(d); }
bool line_ok(Line l, int a) {
    float d = depth_of(l, a);
    return u_cross ? d >= 0.0 && d > u_d_min : kept(d);
}
float line_key(Line l, int a) { return depth_of(l, a); }
float line_pos(Line l, int a) {
    float x = sample_x(l.index, a);
    if (u_cross) return x * lines[4 * l.index] + lines[4 * l.index + 1] - u_shift;
    float ax = float(u_texels) * u_k.x - u_k.y * (x + 0.5);
    float dr = line_ok(l, a) ? ratio(depth_of(l, a)) : 0.0;
    return (x + ax * dr - u_origin.x) * u_inv_pitch - u_shift;
}
vec4 line_vals(Line l, int a) {
    int s = (l.index * u_stride.x + a * u_stride.y) * 3;
    if (u_cross)
        return vec4(samples[s], samples[s + 1], samples[s + 2],
                    samples[s + 2] * lines[4 * l.index + 2] + lines[4 * l.index + 3]);
    float y = sample_y(l.index, a);
    float ay = float(u_texels2) * u_k2.x - u_k2.y * (y + 0.5);
    float dr = line_ok(l, a) ? ratio(samples[s + 2]) : 0.0;
    return vec4(samples[s], samples[s + 1], samples[s + 2], (y + ay * dr - u_origin.y) * u_inv_pitch);
}
void line_write(Line l, int i, vec4 v) {
    int o = ((l.index - u_line0) * u_length + i) * 5;
    inter[o] = v.x; inter[o + 1] = v.y; inter[o + 2] = v.z; inter[o + 3] = v.w;
    inter[o + 4] = 1.0;
}
layout(std430, binding = BIND_WHO) buffer Who { int who[]; };  // per walked line and position
void line_who(Line l, int i, int seg) { who[(l.index - u_line0) * u_length + i] = seg; }
int line_who_at(Line l, int i) { return who[(l.index - u_line0) * u_length + i]; }

#include "prewarp_walk.glsl"
#include "prewarp_lost.glsl"

uniform bool u_rescue;  // an object's face: list what the walk lost

void main() {
    int index = int(gl_GlobalInvocationID.x);
    if (index >= u_lines) return;
    Line l = Line(u_line0 + index, u_n, u_length);
    for (int i = 0; i < u_length; ++i) {
        inter[(index * u_length + i) * 5 + 4] = 0.0;
        who[index * u_length + i] = -1;
    }
    walk_line(l);
    // Where the line runs on from i to i + 1 (one sheet), coverage 3: pass 2 reads > ½ as
    // covered, > 1½ as "runs on to the next line" (the CPU kernel's _mark_joins).
    for (int i = 0; i + 1 < u_length; ++i)
        if (one_sheet(l, i)) inter[(index * u_length + i) * 5 + 4] = 3.0;
    if (u_rescue) list_lost(l);
}
