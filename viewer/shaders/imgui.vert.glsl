#version 330 core
// Dear ImGui's vertices: position in display pixels, uv, packed RGBA colour.
in vec2 in_pos;
in vec2 in_uv;
in vec4 in_color;
uniform mat4 u_proj;
out vec2 v_uv;
out vec4 v_color;
void main() {
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = u_proj * vec4(in_pos, 0.0, 1.0);
}
