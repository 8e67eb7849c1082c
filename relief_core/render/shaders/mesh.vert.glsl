#version 330 core
// Polygon geometry in the same depth buffer, with the same lights as the reliefs.
in vec3 in_pos;        // relative to the mesh's anchor (float64 on the CPU, then float32)
in vec3 in_normal;
in vec4 in_color;      // linear RGBA, multiplies the material
in vec2 in_uv;
in vec4 in_tangent;    // xyz along +u of the texture, w the bitangent's sign

uniform mat4 u_proj;
uniform mat4 u_model_view;    // anchor → eye, built in float64
uniform vec3 u_light_eye;
uniform vec3 u_light_color;
uniform float u_ambient;

out vec3 v_pos_eye;
out vec4 v_color;
out vec2 v_uv;
out vec3 v_normal_eye;
out vec4 v_tangent_eye;
out vec3 v_light;

void main() {
    vec4 p = u_model_view * vec4(in_pos, 1.0);
    vec3 n = normalize(mat3(u_model_view) * in_normal);
    // Light the side that faces the eye: the normal and its tangent frame turned around
    // where the eye sees the other side.
    float side = dot(n, -p.xyz) < 0.0 ? -1.0 : 1.0;
    n *= side;
    float lambert = max(dot(n, u_light_eye), 0.0);
    v_light = vec3(u_ambient) + (1.0 - u_ambient) * lambert * u_light_color;
    v_pos_eye = p.xyz;
    v_normal_eye = n;
    v_tangent_eye = side * vec4(mat3(u_model_view) * in_tangent.xyz, in_tangent.w);
    v_color = in_color;
    v_uv = in_uv;
    gl_Position = u_proj * p;
}
