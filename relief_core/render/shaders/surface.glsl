// Per-pixel depth and shading, shared by the relief methods and the polygon meshes, so a
// difference between a method and the ground truth is the method's alone.

uniform mat4 u_proj;
uniform int u_mode;            // MODES: 0 color, 1 gouraud, 2 normal, 3 reflection, 4 lightmap
uniform bool u_color_linear;   // float colour images are linear; integer ones are sRGB
uniform vec3 u_light_eye;      // unit direction toward the light, eye space
uniform vec3 u_light_color;
uniform float u_ambient;
uniform float u_shininess;     // normal mode: Blinn-Phong exponent
uniform float u_specular;      // normal mode: highlight strength
uniform bool u_constant_eye;   // the paper's constant eye vector instead of the per-pixel one
uniform float u_reflect_mix;   // reflection mode: 1 the environment alone, 0 the lit colour
uniform mat3 u_eye_to_world;   // cube maps are indexed by world directions
uniform samplerCube u_environment;
uniform samplerCube u_light_diffuse;   // the light map (paper §4.5), by the normal
uniform samplerCube u_light_specular;  // and by the reflection vector

layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_eye_depth;

// MODE_COLOR, MODE_GOURAUD, ...: u_mode's codes, #defined from shading.MODES (constants.py).

uniform bool u_lit_by_normal;  // gouraud: an object's face, lit per pixel by its baked normal
uniform bool u_two_sided;      // an object's face that may show a surface's back side

// An object's normal map baked from its mesh's own normals (u_normals_level0: the bake
// recorded `normals = "geometry"`, no normal texture went in) is read at full resolution,
// bilinear, however far the face: those normals are geometry — the mesh interpolates its
// vertex normals per pixel and never averages them — and averaged over a mip level they
// bent the light. Over the figure's 50 directions in `normal` mode: colour PSNR against
// the mesh 27.69 → 28.21 dB, lone pixels 845 → 565; at 640×360 from 1, 2, 4 and 8 times
// its default camera's distance 27.6 / 26.9 / 25.7 / 24.5 → 27.7 / 27.4 / 27.0 / 26.5 dB,
// and the flicker on a slow orbit no higher (1.11 / 0.98 / 1.01 / 1.23 → 1.08 / 0.86 /
// 0.89 / 0.97 of 255). A model's own normal texture stays mip-mapped, as the mesh reads it
// (read unfiltered, the crate of tools/textured.py lost 0.9–1.3 dB at 2–8× and flickered
// more).
uniform bool u_normals_level0;

uniform float u_tie_bias;      // an object's face: see write_depth (0 elsewhere)

bool mode_needs_normal() { return u_mode >= MODE_NORMAL || (u_mode == MODE_GOURAUD && u_lit_by_normal); }

// Whether the normal map is read: to shade, or to tell a two-sided face's sides apart.
bool reads_normal() { return mode_needs_normal() || u_two_sided; }

vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(0.04045, c));
}

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

uniform vec3 u_normal_eye;     // a relief's capture plane's unit normal, viewer side, eye space

// Both sides of a two-sided sheet lie at one depth, each held by the face that saw it:
// a two-sided face's sample whose normal faces away from the eye beyond this cosine shows
// the side the eye cannot see, and is dropped (the other side is there, from another face).
// Short of it, where a smooth surface turns away at its silhouette, it stays.
const float BACK_SIDE_COS = -0.2;

bool hidden_side(vec3 p_eye, vec3 n_eye) {
    return u_two_sided && dot(n_eye, normalize(-p_eye)) < BACK_SIDE_COS;
}

// The depth buffer gets the rebuilt surface point's depth, not the quad's. Where an
// object's faces overlap they rebuild the same surface within a fraction of a texel, and
// which one wins would flicker pixel by pixel (in gouraud mode, where each face is lit by
// its own quad's normal, a speckle); so for the depth test each face's point is pushed
// back along its ray by u_tie_bias (a texel) times 1/|cos| − 1 of the angle between the
// surface and the face, at most TIE_MAX_TEXELS: the face that sees the surface most
// frontally — the best sampled — wins, with a clean seam. A face that sees the surface
// steeply samples it that many times more coarsely, so its point may lie that much off.
// The surface's normal is the face's normal map at the pixel's source point, one
// unfiltered read in every mode (tie_normal), so the same face wins in every mode; before,
// the push was 1 − |cos| from the rebuilt points' screen derivatives — noisy where the
// surface is steep in the face, which is where it matters (docs/objects.md, "One surface,
// one look", for the figures). `software`, whose warped images carry no source
// coordinates, still takes the derivatives where it has no normals.
// The eye depth written for measurements is the point's own.
const float TIE_MAX_TEXELS = 8.0;

void write_depth_facing(vec3 p_eye, float facing) {
    float push = min(1.0 / max(facing, 1e-3) - 1.0, TIE_MAX_TEXELS);
    vec3 p = p_eye + normalize(p_eye) * (u_tie_bias * push);
    vec4 clip = u_proj * vec4(p, 1.0);
    gl_FragDepth = clamp(0.5 * clip.z / clip.w + 0.5, 0.0, 1.0);
    f_eye_depth = -p_eye.z;
}

void write_depth(vec3 p_eye) {
    vec3 n = cross(dFdx(p_eye), dFdy(p_eye));
    float facing = dot(n, n) > 0.0 ? abs(dot(normalize(n), u_normal_eye)) : 1.0;
    // (Derivatives next to a discarded or degenerate neighbour can be anything: no bias.)
    if (!(facing >= 0.0 && facing <= 1.0)) facing = 1.0;
    write_depth_facing(p_eye, facing);
}

// n_eye: the surface's unit normal, eye space, as the face read it (its normal map).
void write_depth(vec3 p_eye, vec3 n_eye) {
    float facing = abs(dot(n_eye, u_normal_eye));
    write_depth_facing(p_eye, facing >= 0.0 && facing <= 1.0 ? facing : 1.0);
}

// The ambient and diffuse light of a surface of normal n (unit, eye space).
vec3 diffuse_light(vec3 n) {
    return vec3(u_ambient) + (1.0 - u_ambient) * max(dot(n, u_light_eye), 0.0) * u_light_color;
}

// stored: the colour as stored; gouraud_light: the per-vertex lighting (gouraud mode);
// p_eye: the surface point; n_eye: its normal (modes from normal on, and gouraud with
// u_lit_by_normal), eye space.
vec3 shade(vec3 stored, vec3 gouraud_light, vec3 p_eye, vec3 n_eye) {
    if (u_mode == MODE_COLOR) return stored;
    vec3 albedo = u_color_linear ? stored : srgb_to_linear(stored);
    vec3 n = normalize(n_eye);
    if (u_mode == MODE_GOURAUD)
        return linear_to_srgb(albedo * (u_lit_by_normal ? diffuse_light(n) : gouraud_light));
    vec3 v = u_constant_eye ? vec3(0.0, 0.0, 1.0) : normalize(-p_eye);
    float lambert = max(dot(n, u_light_eye), 0.0);
    vec3 diffuse = albedo * diffuse_light(n);
    if (u_mode == MODE_NORMAL) {
        vec3 h = normalize(u_light_eye + v);
        float spec = lambert > 0.0 ? pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
        return linear_to_srgb(diffuse + u_specular * spec * u_light_color);
    }
    vec3 r_world = u_eye_to_world * reflect(-v, n);
    if (u_mode == MODE_REFLECTION)
        return linear_to_srgb(mix(diffuse, texture(u_environment, r_world).rgb, u_reflect_mix));
    vec3 n_world = u_eye_to_world * n;
    return linear_to_srgb(albedo * texture(u_light_diffuse, n_world).rgb
                          + texture(u_light_specular, r_world).rgb);
}
