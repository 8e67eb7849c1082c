// The surface point a pre-warped texel stands for: on this pixel's own eye ray through q
// (the point of the plane the face was warped onto, eye space) at the face's depth d.
// Onto a plane parallel to the face (its capture plane, or one at depth u_base) it is the
// inverse of the pre-warp's radial scaling about the eye, p = q (1 + k3 (d − base));
// onto a neighbouring face's plane (prewarp.CrossPlane) it is where the ray meets the
// face's parallel plane at depth d.

#include "surface.glsl"

uniform float u_k3;
uniform float u_base;          // the depth of the parallel plane warped onto (0: capture)
uniform bool u_cross;          // warped onto a neighbouring face's plane instead
uniform vec2 u_face_plane;     // (o·n, f·n): the face's origin and depth axis along u_normal_eye

vec3 surface_point(vec3 q, float d) {
    if (u_cross) return q * ((u_face_plane.x + d * u_face_plane.y) / dot(q, u_normal_eye));
    return q * (1.0 + u_k3 * (d - u_base));
}
