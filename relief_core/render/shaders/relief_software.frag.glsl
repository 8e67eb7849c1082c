#version 330 core
// Software relief texture mapping: the CPU warped the colour itself into a pre-warped
// image (coverage in alpha); the GPU only texture-maps it. Depth d is warped beside it,
// and the 3-D point is rebuilt on the eye ray through the capture-plane point:
// p = q (1 + k3 d), the inverse of the pre-warp's radial scaling.
in vec2 v_canvas;
in vec3 v_pos_eye;
in vec3 v_light;

uniform sampler2D u_image;     // RGBA32F: r, g, b, coverage
uniform sampler2D u_depth;     // R32F: d
uniform ivec2 u_canvas_size;
uniform float u_threshold;
uniform float u_k3;

#include "surface.glsl"
#include "reconstruct.glsl"

void main() {
    vec2 pc = storage_pos(v_canvas);
    ivec2 size = storage_size(u_canvas_size);
    Quad4 qi = fetch4(u_image, pc, size);
    Quad4 qd = fetch4(u_depth, pc, size);
    vec4 w = reconstruction_weights(pc, vec4(qi.t00.w, qi.t10.w, qi.t01.w, qi.t11.w),
                                    vec4(qd.t00.x, qd.t10.x, qd.t01.x, qd.t11.x), u_threshold);
    if (w == vec4(0.0)) discard;
    write_depth(v_pos_eye * (1.0 + u_k3 * blend(qd, w).x));
    f_color = vec4(shade(blend(qi, w).rgb, v_light), 1.0);
}
