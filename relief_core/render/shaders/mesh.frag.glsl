#version 330 core
// Shaded with the reliefs' own code (surface.glsl): a difference between a relief method
// and this ground truth is the method's alone.
in vec3 v_pos_eye;
in vec3 v_color;
in vec2 v_uv;
in vec3 v_light;
in vec3 v_normal_eye;

uniform bool u_textured;
uniform sampler2D u_texture;

#include "surface.glsl"

void main() {
    vec3 stored = u_textured ? texture(u_texture, v_uv).rgb : v_color;
    write_depth(v_pos_eye);
    f_color = vec4(shade(stored, v_light, v_pos_eye, v_normal_eye), 1.0);
}
