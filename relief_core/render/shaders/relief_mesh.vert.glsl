#version 330 core
// An object's face seen from inside its box, drawn as its height field's mesh
// (height_field.py): each vertex one texel's sample, in the relief's own (s, t, d).
in vec3 in_std;
in vec2 in_read;      // where it reads the maps (u_s, v_s from the top): a step's brim, its sheet's last sample
in float in_edge;     // 1 where its sample has a neighbour off its sheet (height_field._at_sheet_edges)

uniform mat4 u_proj;
uniform vec3 u_origin_eye;    // the relief's origin relative to the eye, eye space (float64 on the CPU)
uniform mat3 u_tex_to_eye;    // (s, t, d) → eye space, about the origin: columns u, v, depth axis
uniform vec3 u_normal_eye;    // the face's normal on the viewer side, eye space
uniform vec3 u_light_eye;
uniform vec3 u_light_color;
uniform float u_ambient;

out vec2 v_uv;        // the sample's source coordinates, v from the top row (as the offset map's)
out vec3 v_pos_eye;
out vec3 v_light;
out float v_d;        // the sample's depth: the sheet its texels are read from (sheet_read.glsl)
out float v_edge;     // over 0 in a triangle with a vertex at its sheet's edge

void main() {
    v_uv = in_read;
    v_d = in_std.z;
    v_edge = in_edge;
    v_pos_eye = u_origin_eye + u_tex_to_eye * in_std;
    float lambert = max(dot(u_normal_eye, u_light_eye), 0.0);
    v_light = vec3(u_ambient) + (1.0 - u_ambient) * lambert * u_light_color;
    gl_Position = u_proj * vec4(v_pos_eye, 1.0);
}
