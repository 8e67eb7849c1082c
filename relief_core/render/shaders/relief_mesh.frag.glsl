#version 330 core
// An object's face as its height field's mesh (relief_mesh.vert.glsl): the maps read where
// the mesh is, shaded and depth-tested as the pre-warped faces are (surface.glsl) — the
// same normal map, the same tie between faces, the same sides of a two-sided sheet.
in vec2 v_uv;
in vec3 v_pos_eye;
in vec3 v_light;

uniform sampler2D u_color;
uniform sampler2D u_normal;
uniform bool u_colors_level0;  // an object's own colours (no colour texture): read at level 0

#include "surface.glsl"
#include "tangent_normal.glsl"

void main() {
    // Derivatives first: none is defined after a discard. Here they are the mesh's own,
    // smooth across each sheet, so the hardware's filtered reads serve.
    vec2 dx = dFdx(v_uv), dy = dFdy(v_uv);
    vec3 n_tie = tie_normal(u_normal, v_uv);
    vec3 n_eye = u_normals_level0 ? n_tie : eye_normal(textureGrad(u_normal, v_uv, dx, dy).xyz);
    if (hidden_side(v_pos_eye, n_eye)) discard;
    // The eye within a closed solid sees its surface's inner side: lit as that side, as the
    // truth lights it (mesh.vert.glsl). Short of BACK_SIDE_COS a smooth surface turning
    // away at its silhouette keeps its own normal (the mesh's are its texels', not its
    // vertices').
    if (!u_two_sided && dot(n_eye, normalize(-v_pos_eye)) < BACK_SIDE_COS) n_eye = -n_eye;
    write_depth(v_pos_eye, n_tie);
    vec3 stored = vec3(1.0);
    if (u_mode != MODE_REFLECTION || u_reflect_mix < 1.0) {
        stored = u_colors_level0 ? textureLod(u_color, v_uv, 0.0).rgb
                                 : textureGrad(u_color, v_uv, dx, dy).rgb;
    }
    f_color = vec4(shade(stored, v_light, v_pos_eye, n_eye), 1.0);
}
