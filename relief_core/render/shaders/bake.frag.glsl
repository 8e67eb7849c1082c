#version 330 core
in vec3 v_color;
in vec3 v_normal;
in float v_depth;
layout(location = 0) out vec4 f_color;    // alpha 1: this texel holds surface
layout(location = 1) out float f_depth;   // d in [0, 1]
layout(location = 2) out vec4 f_normal;   // tangent space, z toward the face
void main() {
    vec3 n = normalize(v_normal);
    if (n.z < 0.0) n = -n;   // the side seen from the face
    f_color = vec4(v_color, 1.0);
    f_depth = v_depth;
    f_normal = vec4(n, 1.0);
}
