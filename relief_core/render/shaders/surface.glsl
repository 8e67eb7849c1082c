// Per-pixel depth and shading shared by the relief fragment shaders.

uniform mat4 u_proj;
uniform int u_mode;            // 0 color (unlit, as stored), 1 gouraud
uniform bool u_color_linear;   // float colour images are linear; integer ones are sRGB

layout(location = 0) out vec4 f_color;
layout(location = 1) out float f_eye_depth;

vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(0.04045, c));
}

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

// The depth buffer gets the rebuilt surface point's depth, not the quad's.
void write_depth(vec3 p_eye) {
    vec4 clip = u_proj * vec4(p_eye, 1.0);
    gl_FragDepth = clamp(0.5 * clip.z / clip.w + 0.5, 0.0, 1.0);
    f_eye_depth = -p_eye.z;
}

vec3 shade(vec3 stored, vec3 gouraud_light) {
    if (u_mode == 0) return stored;
    vec3 albedo = u_color_linear ? stored : srgb_to_linear(stored);
    return linear_to_srgb(albedo * gouraud_light);
}
