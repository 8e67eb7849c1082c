#version 330 core
// The (enlarged) relief quad on its capture plane, already in eye space.
// Per-vertex (Gouraud) lighting of the quad, as in the paper's Gouraud row.
in vec3 in_pos_eye;     // a canvas corner, eye space (computed in float64 on the CPU)
in vec2 in_canvas;      // the same corner in canvas texel units (texel centres at integers)

uniform mat4 u_proj;
uniform vec3 u_normal_eye;    // the quad's normal on the viewer side, eye space
uniform vec3 u_light_eye;     // unit direction toward the light, eye space
uniform vec3 u_light_color;
uniform float u_ambient;

out vec2 v_canvas;
out vec3 v_pos_eye;
out vec3 v_light;

void main() {
    v_canvas = in_canvas;
    v_pos_eye = in_pos_eye;
    float lambert = max(dot(u_normal_eye, u_light_eye), 0.0);
    v_light = vec3(u_ambient) + (1.0 - u_ambient) * lambert * u_light_color;
    gl_Position = u_proj * vec4(in_pos_eye, 1.0);
}
