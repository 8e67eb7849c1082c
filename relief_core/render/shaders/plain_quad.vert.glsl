#version 330 core
in vec3 in_pos_eye;
in vec2 in_uv;
uniform mat4 u_proj;
out vec2 v_uv;
void main() { v_uv = in_uv; gl_Position = u_proj * vec4(in_pos_eye, 1.0); }
