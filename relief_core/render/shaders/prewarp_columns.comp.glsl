#version 430
// GPU pre-warp, pass 2: each canvas line of the intermediate image → the offset map,
// samples moved along the other axis to the position pass 1 carried; written straight
// into the texture the fragment shader reads (stored as the CPU stores it: line by line,
// texture row = line).
layout(local_size_x = 64) in;

layout(std430, binding = BIND_INTER) readonly buffer Inter { float inter[]; };  // u, v, d, pos2, cov
layout(rgba32f, binding = IMAGE_OFFSET_MAP) writeonly uniform image2D u_offset_map;

uniform int u_lines;    // canvas lines (pass 1's positions)
uniform int u_n;        // pass 1's lines: the samples of each canvas line here
uniform int u_length;   // canvas positions along this pass
uniform float u_shift;  // where the view-cut canvas starts along this axis (whole texels)

#include "prewarp_line.glsl"

int at(Line l, int a) { return (a * u_lines + l.index) * 5; }
bool line_ok(Line l, int a) { return inter[at(l, a) + 4] > 0.5; }
float line_key(Line l, int a) { return inter[at(l, a) + 2]; }
float line_pos(Line l, int a) { return inter[at(l, a) + 3] - u_shift; }  // pass 1 kept the drawn frame
vec4 line_vals(Line l, int a) { int o = at(l, a); return vec4(inter[o], inter[o + 1], inter[o + 2], 1.0); }
void line_write(Line l, int i, vec4 v) { imageStore(u_offset_map, ivec2(i, l.index), vec4(v.xyz, 1.0)); }
// Per canvas texel: the pair of pass-1 lines it came from (−1: none) and whether it runs on
// along its line (1) and to the next (2), for prewarp_links.comp.glsl.
layout(std430, binding = BIND_CAME_FROM) buffer CameFrom { int came_from[]; };
layout(std430, binding = BIND_RUNS_ON) buffer RunsOn { uint runs_on[]; };
void line_who(Line l, int i, int seg) { came_from[l.index * u_length + i] = seg; }
int line_who_at(Line l, int i) { return came_from[l.index * u_length + i]; }

#include "prewarp_walk.glsl"

void main() {
    Line l = Line(int(gl_GlobalInvocationID.x), u_n, u_length);
    if (l.index >= u_lines) return;
    for (int i = 0; i < u_length; ++i) {
        imageStore(u_offset_map, ivec2(i, l.index), vec4(0.0));
        came_from[l.index * u_length + i] = -1;
    }
    walk_line(l);
    for (int i = 0; i < u_length; ++i) {
        int w = line_who_at(l, i);
        uint bits = 0u;
        if (w >= 0) {
            if (i + 1 < u_length && one_sheet(l, i)) bits |= 1u;
            if (inter[at(l, w) + 4] > 1.5 && inter[at(l, w + 1) + 4] > 1.5) bits |= 2u;
        }
        runs_on[l.index * u_length + i] = bits;
    }
}
