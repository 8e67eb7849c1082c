#version 330 core
// One layer of one face of the bake. Layer 1 is the first surface along each texel's line;
// a later layer (u_peel) the first front-facing one — its triangle facing the box face —
// deeper than the layer before it (depth peeling), so each holds the next surface that the
// face could have seen had the ones before it not hidden it.
in vec3 v_color;
in vec3 v_normal;
in float v_depth;
flat in float v_facing;
uniform bool u_peel;
uniform sampler2D u_previous;  // the layer before's d per texel (2: nothing there)
uniform float u_gap;           // a later layer lies at least this much deeper (d units)
layout(location = 0) out vec4 f_color;    // alpha 1: this texel holds surface
layout(location = 1) out float f_depth;   // d in [0, 1]
layout(location = 2) out vec4 f_normal;   // tangent space, z toward the face
void main() {
    if (u_peel) {
        float previous = texelFetch(u_previous, ivec2(gl_FragCoord.xy), 0).r;
        if (v_depth <= previous + u_gap || v_facing <= 0.0) discard;
    }
    vec3 n = normalize(v_normal);
    if (n.z < 0.0) n = -n;   // the side seen from the face
    f_color = vec4(v_color, 1.0);
    f_depth = v_depth;
    f_normal = vec4(n, 1.0);
}
