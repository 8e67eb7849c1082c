#version 330 core
// How many of the mesh's closed volumes each texel's line is inside just before a layer's
// surface: the triangles in front of it, summed by additive blending, +1 for each that the
// line enters a volume through (front-facing: its outside faces the box face) and -1 for
// each it leaves one through. Above 0, the layer's surface there lies inside a volume
// (the part of an arm that runs through the body) and no eye outside can see it.
in float v_depth;
uniform sampler2D u_layer;  // the layer's d per texel
uniform float u_gap;        // a surface this close in front is the layer's own
layout(location = 0) out float f_winding;

void main() {
    float layer = texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0).r;
    if (v_depth >= layer - 0.5 * u_gap) discard;
    f_winding = gl_FrontFacing ? 1.0 : -1.0;
}
