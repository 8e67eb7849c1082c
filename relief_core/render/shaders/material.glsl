// A mesh's material (scene.Material), read the same way by the bake and by the `mesh`
// ground truth: base colour = factor × vertex colour × texture in linear light, an alpha
// mask, a tangent-space normal map, and which side of the surface the viewer sees.

uniform vec4 u_base_factor;        // linear RGBA
uniform bool u_has_base_texture;
uniform sampler2D u_base_texture;
uniform bool u_base_decode;        // the texture holds sRGB values as floats: decode them
                                   // after filtering (8-bit ones the sampler decodes)
uniform ivec2 u_base_wrap;         // per axis: WRAP_REPEAT, WRAP_MIRROR, WRAP_CLAMP
uniform bool u_has_normal_texture;
uniform sampler2D u_normal_texture;
uniform ivec2 u_normal_wrap;
uniform float u_normal_scale;      // the normal map's x and y are scaled by this
uniform float u_alpha_cutoff;      // surface where alpha >= this; <= 0: opaque
uniform bool u_footprint;          // filter each read over its footprint explicitly
                                   // (anisotropic, the bake), else by the sampler (the truth)

const int FOOTPRINT_TAPS = 16;     // most reads along a footprint's long axis

vec3 material_srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(0.04045, c));
}

// Repeat and clamp are the sampler's; a mirrored axis folds here (the sampler clamps it).
vec2 wrapped(vec2 uv, ivec2 wrap) {
    vec2 folded = 1.0 - abs(mod(uv, 2.0) - 1.0);
    return vec2(wrap.x == WRAP_MIRROR ? folded.x : uv.x, wrap.y == WRAP_MIRROR ? folded.y : uv.y);
}

// The texture averaged over the footprint (dx, dy: the texture coordinates' change across
// one pixel): up to FOOTPRINT_TAPS trilinear reads spread along the footprint's long axis,
// each from the mip level of its short one; alpha-weighted where alpha masks (by_alpha),
// so that a masked-out texel's colour does not bleed into its neighbours.
vec4 footprint_read(sampler2D tex, ivec2 wrap, vec2 uv, vec2 dx, vec2 dy, bool by_alpha) {
    vec2 size = vec2(textureSize(tex, 0));
    float lx = length(dx * size), ly = length(dy * size);
    vec2 major = lx >= ly ? dx : dy;
    float long_axis = max(lx, ly), short_axis = min(lx, ly);
    int taps = int(clamp(ceil(long_axis / max(short_axis, 1e-6)), 1.0, float(FOOTPRINT_TAPS)));
    float lod = max(log2(max(max(long_axis / float(taps), short_axis), 1e-6)), 0.0);
    vec4 sum = vec4(0.0);
    float alpha = 0.0;
    for (int i = 0; i < taps; ++i) {
        vec2 at = uv + ((float(i) + 0.5) / float(taps) - 0.5) * major;
        vec4 t = textureLod(tex, wrapped(at, wrap), lod);
        float w = by_alpha ? t.a : 1.0;
        sum += vec4(t.rgb * w, w);
        alpha += t.a;
    }
    return vec4(sum.a > 0.0 ? sum.rgb / sum.a : vec3(0.0), alpha / float(taps));
}

vec4 material_read(sampler2D tex, ivec2 wrap, vec2 uv, vec2 dx, vec2 dy) {
    if (u_footprint) return footprint_read(tex, wrap, uv, dx, dy, u_alpha_cutoff > 0.0);
    return textureGrad(tex, wrapped(uv, wrap), dx, dy);
}

// The base colour, linear RGBA; dx, dy: the texture coordinates' derivatives, taken
// before any discard.
vec4 material_base(vec4 vertex_color, vec2 uv, vec2 dx, vec2 dy) {
    vec4 base = u_base_factor * vertex_color;
    if (u_has_base_texture) {
        vec4 t = material_read(u_base_texture, u_base_wrap, uv, dx, dy);
        if (u_base_decode) t.rgb = material_srgb_to_linear(t.rgb);
        base *= t;
    }
    return base;
}

bool material_discards(float alpha) { return u_alpha_cutoff > 0.0 && alpha < u_alpha_cutoff; }

// The shading normal: the interpolated normal n (unit), perturbed by the normal map in the
// frame of the tangent t (xyz along +u, w the bitangent's sign).
vec3 material_normal(vec3 n, vec4 t, vec2 uv, vec2 dx, vec2 dy) {
    if (!u_has_normal_texture) return n;
    vec3 m = material_read(u_normal_texture, u_normal_wrap, uv, dx, dy).xyz * 2.0 - 1.0;
    m.xy *= u_normal_scale;
    vec3 tangent = t.xyz - n * dot(n, t.xyz);
    if (dot(tangent, tangent) < 1e-12) return n;
    tangent = normalize(tangent);
    vec3 bitangent = cross(n, tangent) * (t.w < 0.0 ? -1.0 : 1.0);
    vec3 p = tangent * m.x + bitangent * m.y + n * m.z;
    return dot(p, p) > 0.0 ? normalize(p) : n;
}

// +1 where the viewer (toward: the direction to it) sees the side of the surface that the
// interpolated normal n points to, −1 where it sees the other side (an open or
// double-sided surface from behind): the normal, and the whole tangent frame with it, is
// then turned around.
float seen_side(vec3 n, vec3 toward) { return dot(n, toward) < 0.0 ? -1.0 : 1.0; }
