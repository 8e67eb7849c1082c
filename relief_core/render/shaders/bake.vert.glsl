#version 330 core
// Orthographic view from one face of the box: x, y span the face (u, v), z runs along
// depth_axis, so NDC z = 2 d - 1 and the depth test keeps the surface nearest the face.
in vec3 in_pos;       // relative to the face's origin
in vec3 in_normal;
in vec3 in_color;
in vec3 in_face_normal;   // the triangle's own normal (by its winding): which side faces out
uniform mat3 u_to_face;   // rows: u/|u|², v/|v|², D/|D|²  → (s, t, d)
uniform mat3 u_tangent;   // rows: unit u, unit v, unit −D  → tangent space
out vec3 v_color;
out vec3 v_normal;
out float v_depth;
flat out float v_facing;  // > 0: the triangle faces the box face (front-facing for it)
void main() {
    vec3 std = u_to_face * in_pos;
    v_color = in_color;
    v_normal = u_tangent * in_normal;
    v_depth = std.z;
    v_facing = (u_tangent * in_face_normal).z;
    gl_Position = vec4(std.xy * 2.0 - 1.0, std.z * 2.0 - 1.0, 1.0);
}
