#version 330 core
// Software relief texture mapping: the CPU warped every map the mode needs into pre-warped
// images (coverage in alpha); the GPU only texture-maps them. Depth d is warped beside
// them, and the 3-D point is rebuilt on the eye ray at that depth (warp_plane.glsl).
in vec2 v_canvas;
in vec3 v_pos_eye;
in vec3 v_light;

// u_layout LAYOUT_COLOR:        u_image = (r, g, b, coverage), u_extra = d
//          LAYOUT_COLOR_NORMAL: u_image = (r, g, b, coverage), u_extra = (nx, ny, nz, d)
//          LAYOUT_NORMAL:       u_image = (nx, ny, nz, coverage), u_extra = d (normals alone)
uniform sampler2D u_image;
uniform sampler2D u_extra;
uniform int u_layout;
uniform ivec2 u_canvas_size;
uniform vec2 u_canvas_offset;  // where the pre-warped (view-cut) canvas starts in the drawn one
uniform float u_threshold;

#include "surface.glsl"
#include "warp_plane.glsl"
#include "reconstruct.glsl"
#include "tangent_normal.glsl"
#include "refine.glsl"

uniform bool u_refine_sheet;   // an object's face: refine only within one sheet (no skins)
uniform vec2 u_texels;         // the source maps' size (W, H)

void main() {
    vec2 pc = storage_pos(v_canvas - u_canvas_offset);
    ivec2 size = storage_size(u_canvas_size);
    Quad4 qi = fetch4(u_image, pc, size);
    Quad4 qe = fetch4(u_extra, pc, size);
    vec4 depth = u_layout == LAYOUT_COLOR_NORMAL ? vec4(qe.t00.w, qe.t10.w, qe.t01.w, qe.t11.w)
                               : vec4(qe.t00.x, qe.t10.x, qe.t01.x, qe.t11.x);
    vec4 w = reconstruction_weights(pc, vec4(qi.t00.w, qi.t10.w, qi.t01.w, qi.t11.w), depth,
                                    u_threshold);
    if (w == vec4(0.0)) discard;
    vec4 image = blend(qi, w), extra = blend(qe, w);
    vec3 p_eye = surface_point(v_pos_eye, u_layout == LAYOUT_COLOR_NORMAL ? extra.w : extra.x);
    // The depth refined on the pixel's ray (refine.glsl): the colour is what the CPU warped.
    if (u_refine > 0 && (!u_refine_sheet || one_sheet(qi, w))) {
        vec3 q_eye = v_pos_eye;
        float d0 = u_layout == LAYOUT_COLOR_NORMAL ? extra.w : extra.x;
        vec3 hit = refine_hit(pixel_ray(q_eye, u_texels), d0);
        if (hit.z >= 0.0) p_eye = u_origin_eye + u_tex_to_eye * hit;
    }
    vec3 n_eye = vec3(0.0, 0.0, 1.0);
    if (reads_normal()) n_eye = eye_normal(u_layout == LAYOUT_COLOR_NORMAL ? extra.xyz : image.xyz);
    if (hidden_side(p_eye, n_eye)) discard;
    if (reads_normal()) write_depth(p_eye, n_eye); else write_depth(p_eye);
    vec3 stored = u_layout == LAYOUT_NORMAL ? vec3(1.0) : image.rgb;
    f_color = vec4(shade(stored, v_light, p_eye, n_eye), 1.0);
}
