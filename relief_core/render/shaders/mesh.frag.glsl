#version 330 core
// Shaded with the reliefs' own code (surface.glsl), its material read as the bake reads it
// (material.glsl): a difference between a relief method and this ground truth is the
// method's alone.
in vec3 v_pos_eye;
in vec4 v_color;
in vec2 v_uv;
in vec3 v_normal_eye;
in vec4 v_tangent_eye;
in vec3 v_light;

#include "surface.glsl"
#include "material.glsl"

void main() {
    // Derivatives first: none is defined after a discard.
    vec2 dx = dFdx(v_uv), dy = dFdy(v_uv);
    vec4 base = material_base(v_color, v_uv, dx, dy);
    if (material_discards(base.a)) discard;
    vec3 n = material_normal(normalize(v_normal_eye), v_tangent_eye, v_uv, dx, dy);
    write_depth(v_pos_eye);
    vec3 stored = u_color_linear ? base.rgb : linear_to_srgb(base.rgb);
    f_color = vec4(shade(stored, v_light, v_pos_eye, n), 1.0);
}
