#version 330 core
// Orthographic view from one face of the box: x, y span the face (u, v), z runs along
// depth_axis, so NDC z = 2 d - 1 and the depth test keeps the surface nearest the face.
in vec3 in_pos;       // relative to the box's centre
in vec3 in_normal;
in vec4 in_color;     // linear RGBA
in vec2 in_uv;
in vec4 in_tangent;   // xyz along +u of the texture, w the bitangent's sign
uniform vec3 u_face_origin;  // the face's origin, relative to the box's centre
uniform mat3 u_to_face;   // rows: u/|u|², v/|v|², D/|D|²  → (s, t, d)
uniform mat3 u_tangent;   // rows: unit u, unit v, unit −D  → tangent space (z toward the face)
out vec3 v_normal;
out vec4 v_tangent;
out vec4 v_color;
out vec2 v_uv;
out float v_depth;
void main() {
    vec3 rel = in_pos - u_face_origin;
    vec3 std = u_to_face * rel;
    v_normal = u_tangent * in_normal;
    v_tangent = vec4(u_tangent * in_tangent.xyz, in_tangent.w);
    v_color = in_color;
    v_uv = in_uv;
    v_depth = std.z;
    gl_Position = vec4(std.xy * 2.0 - 1.0, std.z * 2.0 - 1.0, 1.0);
}
