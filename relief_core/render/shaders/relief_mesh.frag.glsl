#version 330 core
// An object's face as its height field's mesh (relief_mesh.vert.glsl): the maps read where
// the mesh is, shaded and depth-tested as the pre-warped faces are (surface.glsl) — the
// same normal map, the same tie between faces, the same sides of a two-sided sheet.
in vec2 v_uv;
in vec3 v_pos_eye;
in vec3 v_light;
in float v_d;         // the mesh's depth here, on the sheet it draws
in float v_edge;      // over 0 in a triangle by its sheet's edge

uniform sampler2D u_color;
uniform sampler2D u_normal;
uniform sampler2D u_depth;     // the face's depth texture (relief_gpu.depth_texture)
uniform float u_sheet_join;    // how far from v_d a texel's depth is still this sheet's
uniform bool u_colors_level0;  // an object's own colours (no colour texture): read at level 0

#include "surface.glsl"
#include "tangent_normal.glsl"
#include "sheet_read.glsl"

void main() {
    // Derivatives first: none is defined after a discard. Here they are the mesh's own,
    // smooth across each sheet, so the hardware's filtered reads serve — but at a sheet's
    // edge, where they would blend in the texels beyond it (sheet_read.glsl).
    vec2 dx = dFdx(v_uv), dy = dFdy(v_uv);
    // (Only a triangle by a sheet's edge can read beyond it: within a sheet the four taps
    // are its own, and the branch is the same for the whole triangle.)
    SheetTaps taps;
    taps.whole = true;
    if (v_edge > 0.0) taps = sheet_taps(u_depth, v_uv, v_d, u_sheet_join);
    bool own = !taps.whole;
    vec3 n_tie = own ? eye_normal(sheet_fetch(u_normal, taps).xyz) : tie_normal(u_normal, v_uv);
    // (A normal texture's own normals are mip-mapped in the truth too: read so here.)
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
        bool same_grid = textureSize(u_color, 0) == textureSize(u_depth, 0);
        stored = own && same_grid ? sheet_fetch(u_color, taps).rgb
                 : u_colors_level0 ? textureLod(u_color, v_uv, 0.0).rgb
                                   : textureGrad(u_color, v_uv, dx, dy).rgb;
    }
    f_color = vec4(shade(stored, v_light, v_pos_eye, n_eye), 1.0);
}
