#version 330 core
// Hardware-assisted relief texture mapping (the paper's OFFSET_TEXTURE_2D as a
// dependent read): fetch (u_s, v_s, d) from the offset map, sample the colour there,
// rebuild the 3-D point for per-pixel depth. The point is put on this pixel's own eye
// ray at depth d (warp_plane.glsl) — so it is exact wherever d is, also where
// reconstruction fell back to the nearest texel.
in vec2 v_canvas;
in vec3 v_pos_eye;
in vec3 v_light;

uniform sampler2D u_offset;    // RGBA32F: u_s, v_s (from the top), d, coverage
uniform ivec2 u_canvas_size;
uniform vec2 u_canvas_offset;  // where the pre-warped (view-cut) canvas starts in the drawn one
uniform float u_threshold;
uniform sampler2D u_color;
uniform sampler2D u_normal;    // the normal map: through the same offset map (paper Fig. 7)
uniform vec2 u_texels;         // the source maps' size (W, H)

#include "surface.glsl"
#include "warp_plane.glsl"
#include "reconstruct.glsl"
#include "dependent_read.glsl"
#include "tangent_normal.glsl"
#include "refine.glsl"
#ifdef SHEET_CONTOURS
#include "sheet_refine.glsl"
uniform bool u_colors_level0;  // an object's own colours (no colour texture): read at level 0
#endif

uniform bool u_refine_sheet;   // an object's face: refine only within one sheet (no skins)

// Onto a neighbour's plane (u_cross) the point where a pixel's ray meets the face's plane
// at depth d is ill-conditioned where that plane passes near the eye: a ray that grazes it
// meets it anywhere along the ray, up to the eye itself or behind it. The surface a pixel
// shows lies within its reconstruction's footprint of the sample the offset map holds (its
// source point, exact), so along the ray the point stays within REACH_TEXELS of it.
const float REACH_TEXELS = 2.0;

vec3 sample_point(vec4 s) { return u_origin_eye + u_tex_to_eye * vec3(s.x, 1.0 - s.y, s.z); }

vec3 bounded_surface_point(vec3 q, vec4 s) {
    vec3 p = surface_point(q, s.z);
    if (!u_cross) return p;  // the capture plane's radial scaling is well-conditioned
    vec3 dir = normalize(q);
    float t = dot(p, dir), t0 = dot(sample_point(s), dir);
    vec3 texel = vec3(length(u_tex_to_eye[0]) / u_texels.x, length(u_tex_to_eye[1]) / u_texels.y,
                      length(u_tex_to_eye[2]) / max(u_texels.x, u_texels.y));
    float reach = REACH_TEXELS * length(texel);
    return dir * (isnan(t) ? t0 : clamp(t, t0 - reach, t0 + reach));
}

void main() {
#ifdef SHEET_CONTOURS
    // A pixel's angular size (its ray's screen derivatives, in uniform control flow): the
    // footprint a contour pixel reads a textured object's maps with (sheet_read).
    vec3 ray_dir = normalize(v_pos_eye);
    float pixel_angle = max(length(dFdx(ray_dir)), length(dFdy(ray_dir)));
#endif
    vec2 pc = storage_pos(v_canvas - u_canvas_offset);
    ivec2 size = storage_size(u_canvas_size);
    Quad4 q = fetch4(u_offset, pc, size);
    vec4 w = reconstruction_weights(pc, vec4(q.t00.w, q.t10.w, q.t01.w, q.t11.w),
                                    vec4(q.t00.z, q.t10.z, q.t01.z, q.t11.z), u_threshold);
    bool covered = w != vec4(0.0);
    SourceRead read = source_read(q, pc, v_canvas - u_canvas_offset);
    bool smooth_coords = covered && coords_interpolable(q, w, u_texels);
    // Refined, the point is exact and the maps are read there, once; on a relief quad the
    // ray also decides the silhouette, up to two texels beyond the warp's coverage
    // (covered_near). An object's face (u_refine_sheet) is refined only within one sheet,
    // keeping its coverage: its height field steps across its gaps, which the bilinear one
    // would skin.
    vec3 hit = vec3(-1.0);
    if (u_refine > 0 && (!u_refine_sheet || (covered && one_sheet(q, w)))) {
        vec4 guess = covered ? (smooth_coords ? blend(q, w) : nearest(q, pc))
                             : covered_near(u_offset, q, pc, size);
        Ray ray = pixel_ray(v_pos_eye, u_texels);
        if (guess.w > 0.5) hit = refine_hit(ray, guess.z);
        if (hit.z < 0.0 && !u_refine_sheet && (!covered || ray_misses(ray, guess.z))) discard;
    }
    bool on_sheet = false, skirt = false;
#ifdef SHEET_CONTOURS
    // An object's face (the program's SHEET_CONTOURS variant), where the pixel's four canvas
    // texels are not one covered sheet: its ray decides, against the face's sheets
    // (sheet_refine.glsl) — where it meets none, the pixel is not this face's, whatever the
    // canvas texel's coverage.
    if (!(all(greaterThan(vec4(q.t00.w, q.t10.w, q.t01.w, q.t11.w), vec4(0.5)))
          && one_sheet(q, vec4(1.0)))) {
        Ray ray = pixel_ray(v_pos_eye, u_texels);
        if (ray.deeper) {
            hit = contour_hit(ray, contour_samples(u_offset, q, ray, pc, size), skirt);
            if (hit.z < 0.0) discard;
            on_sheet = true;
        }
    }
#endif
    if (!covered && hit.z < 0.0) discard;
    vec3 p_eye = hit.z >= 0.0 ? u_origin_eye + u_tex_to_eye * hit
                              : bounded_surface_point(v_pos_eye, blend(q, w));
    read.uv = hit.z >= 0.0 ? vec2(hit.x, 1.0 - hit.y) : (smooth_coords ? blend(q, w).xy : vec2(-1.0));
    vec3 n_eye = vec3(0.0, 0.0, 1.0);
    // The normal a depth tie is told by: the sheet's own, before a crease turns the shading's
    // (crease_at) — told by that one, `color` mode's ties moved where two parts meet (the
    // teapot's lone pixels over 50 directions 116 -> 155), with nothing in the picture to gain.
    vec3 n_tie = n_eye;
#ifdef SHEET_CONTOURS
    // Met on a sheet, the maps are read there as the sheet is: no texel of the surface beyond
    // a step blended in (sheet_read). A textured object's at the mip level of the pixel's
    // footprint on the sheet, as its truth reads its textures; the mesh's own normals and
    // colours at level 0 (u_normals_level0, u_colors_level0: what the bake recorded).
    vec2 hit_texel = texel_pos(hit.xy);
    float lod = 0.0;
    // Between texels of the mesh's own that meet at a crease, the side the pixel's point lies
    // on gives its shading normal and its colour (crease_at). The source cell the point lies
    // in is fetched once, for that and for the sheet's reads.
    bool wants_crease = u_normals_level0 && (reads_normal() || u_colors_level0);
    vec2 cell_p = on_sheet ? hit_texel : texel_pos(vec2(read.uv.x, 1.0 - read.uv.y));
    bool in_cell = on_sheet || read.uv.x >= 0.0;
    Cell cell;
    if (on_sheet || ((wants_crease || u_colors_level0) && in_cell)) cell = cell_at(cell_p);
    Crease crease;
    crease.found = false;
    if (wants_crease && in_cell) crease = crease_at(u_normal, cell, cell_p);
    if (on_sheet && (reads_normal() || u_tie_bias > 0.0)) {
        n_eye = eye_normal(sheet_read(u_normal, cell, hit_texel, 0.0).xyz);
        n_tie = n_eye;
        if (crease.found && reads_normal()) n_eye = eye_normal(crease.normal);
        float texel_eye = length(u_tex_to_eye[0]) / u_texels.x;
        float slant = max(abs(dot(n_eye, ray_dir)), 0.2);
        lod = max(log2(length(p_eye) * pixel_angle / (texel_eye * slant)), 0.0);
        if (!u_normals_level0 && reads_normal())
            n_eye = eye_normal(sheet_read(u_normal, cell, hit_texel, lod).xyz);
    }
    else
#endif
    if (reads_normal()) {
        n_eye = eye_normal(dependent_read(u_normal, q, w, normal_read(read)).xyz);
        n_tie = n_eye;
#ifdef SHEET_CONTOURS
        if (crease.found) n_eye = eye_normal(crease.normal);
#endif
    }
    if (hidden_side(p_eye, n_eye)) discard;
    if (u_tie_bias > 0.0) {
        // Read once at level 0 (normal_read) at the pixel's source point, the shading's
        // normal is the tie's already.
        bool read_once = on_sheet || (reads_normal() && u_normals_level0 && read.uv.x >= 0.0);
        vec2 at = read.uv.x >= 0.0 ? read.uv : nearest(q, pc).xy;
        // A sheet's skirt (sheet_refine.glsl) loses every tie: it fills a crack, nothing more.
        if (skirt) write_depth_facing(p_eye, 0.0);
        else write_depth(p_eye, read_once ? n_tie : tie_normal(u_normal, at));
    } else {
        write_depth(p_eye);
    }
    vec3 stored = vec3(1.0);
    SourceRead color_read = read;
#ifdef SHEET_CONTOURS
    // An object's own colours at level 0 everywhere, as its truth has them: mip-mapped, a
    // grazing view's long footprint blended in texels beyond the sheet (the figure's ring
    // top from eye level, read by the top face: specks of the body's brown and the rods'
    // blue; lone pixels over 50 directions 182 -> 159, colour where both cover 35.4 -> 37.7 dB).
    if (u_colors_level0) color_read = level0_read(read);
#endif
    if (u_mode != MODE_REFLECTION || u_reflect_mix < 1.0) {
        bool read_yet = false;
#ifdef SHEET_CONTOURS
        // Where two of the mesh's parts meet within a cell, each side reads its own part's
        // colours (parted_read).
        if (crease.found && u_colors_level0) {
            stored = texelFetch(u_color, crease.texel, 0).rgb;
            read_yet = true;
        } else if (u_colors_level0 && !u_two_sided && in_cell) {
            stored = parted_read(u_color, cell, cell_p, read_yet);
        }
        if (!read_yet && on_sheet) {
            stored = sheet_read(u_color, cell, hit_texel, u_colors_level0 ? 0.0 : lod).rgb;
            read_yet = true;
        }
#endif
        if (!read_yet) stored = dependent_read(u_color, q, w, color_read).rgb;
    }
    f_color = vec4(shade(stored, v_light, p_eye, n_eye), 1.0);
}
