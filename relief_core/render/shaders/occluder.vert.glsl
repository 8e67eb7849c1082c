#version 330 core
// An occlusion query's hull (occlusion.py): positions relative to the eye, projected.
in vec3 in_pos_eye;
uniform mat4 u_proj;
void main() { gl_Position = u_proj * vec4(in_pos_eye, 1.0); }
