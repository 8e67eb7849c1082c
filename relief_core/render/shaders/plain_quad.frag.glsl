#version 330 core
// Plain texture mapping of a quad: the reference a flat relief must match.
in vec2 v_uv;
uniform sampler2D u_color;
out vec4 f_color;
void main() { f_color = vec4(texture(u_color, v_uv).rgb, 1.0); }
