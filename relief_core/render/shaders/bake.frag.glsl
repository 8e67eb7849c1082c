#version 330 core
// One layer of one face of the bake. Layer 1 is the first surface along each texel's line;
// a later layer (u_peel) the first one deeper than the layer before it that faces the box
// face — its triangle front-facing from here — or, on a double-sided or open surface,
// either side of it (depth peeling): each holds the next surface the face could have seen
// had the ones before it not hidden it. Texels an alpha mask cuts away are no surface: the
// line goes on through them.
in vec3 v_normal;
in vec4 v_tangent;
in vec4 v_color;
in vec2 v_uv;
in float v_depth;
uniform bool u_peel;
uniform sampler2D u_previous;  // the layer before's d per texel (2: nothing there)
uniform float u_gap;           // a later layer lies at least this much deeper (d units)
uniform bool u_double_sided;   // this part's surface is seen from both sides
layout(location = 0) out vec4 f_color;    // linear RGB; alpha 1: this texel holds surface
layout(location = 1) out float f_depth;   // d in [0, 1]
layout(location = 2) out vec4 f_normal;   // tangent space, z toward the face

#include "material.glsl"

void main() {
    // Derivatives first: none is defined after a discard. Across one texel of the face,
    // they are the texel's footprint on the surface.
    vec2 dx = dFdx(v_uv), dy = dFdy(v_uv);
    vec4 base = material_base(v_color, v_uv, dx, dy);
    if (material_discards(base.a)) discard;
    if (u_peel) {
        float previous = texelFetch(u_previous, ivec2(gl_FragCoord.xy), 0).r;
        if (v_depth <= previous + u_gap || (!u_double_sided && !gl_FrontFacing)) discard;
    }
    vec3 n = normalize(v_normal);
    float side = seen_side(n, vec3(0.0, 0.0, 1.0));   // the side seen from the face
    f_color = vec4(base.rgb, 1.0);
    f_depth = v_depth;
    f_normal = vec4(side * material_normal(n, v_tangent, v_uv, dx, dy), 1.0);
}
