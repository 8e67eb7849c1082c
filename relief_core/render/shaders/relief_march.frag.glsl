#version 330 core
// The per-pixel peers, for comparison: the eye ray through this pixel is marched through
// the relief's slab in texture space until it meets the height field.
//   u_peer PEER_RELIEF_MAPPING — relief mapping (Policarpo, Oliveira & Comba 2005): a linear
//          search of fixed steps, then a binary search between the last two samples.
//   u_peer PEER_POM — parallax occlusion mapping (Tatarchuk 2006): the step count mixed by
//          N·V, then the linear intersection of the last two samples.
// Both correct the depth: the hit point is written to gl_FragDepth. The drawn quad is the
// same enlarged canvas the pre-warp uses, so surface seen beyond the quad's edge is reached.
in vec2 v_canvas;
in vec3 v_pos_eye;
in vec3 v_light;

uniform sampler2D u_depth;     // R32F depth, LINEAR: docs/design.md's bilinear surface; 8 where empty
uniform sampler2D u_color;
uniform sampler2D u_normal;
uniform mat3 u_eye_to_tex;     // eye-space vector → (s, t, d) along (u_axis, v_axis, depth_axis)
uniform vec3 u_origin_eye;     // the capture plane's origin, eye space
uniform bool u_from_eye;       // the plane drawn lies beyond the eye's depth (an object's face
                               // seen from inside its slab): march from the eye's own depth
uniform mat3 u_tex_to_eye;
uniform int u_peer;
uniform int u_steps;           // linear search steps (POM: the most, at grazing angles)
uniform int u_min_steps;       // POM: the fewest, looking straight down
uniform int u_binary_steps;    // relief mapping: binary search steps

#include "surface.glsl"
#include "tangent_normal.glsl"

// Depth of the surface below (s, t); none (1e9: never crossed) off the quad — it has no
// side walls — nor over an object face's empty texels (stored as 8, blended up past 1).
float surface_depth(vec2 st) {
    if (any(lessThan(st, vec2(0.0))) || any(greaterThan(st, vec2(1.0)))) return 1e9;
    float h = texture(u_depth, vec2(st.x, 1.0 - st.y)).r;
    return h > 1.0 ? 1e9 : h;
}

void main() {
    vec3 start = u_eye_to_tex * (v_pos_eye - u_origin_eye);  // on the plane drawn: d = base
    vec3 dir = u_eye_to_tex * v_pos_eye;                     // the eye ray, eye at 0
    if (dir.z <= 0.0) discard;
    vec2 slope = dir.xy / dir.z;                             // (s, t) per unit of d
    float d_start = 0.0;
    if (u_from_eye) {
        vec3 eye = u_eye_to_tex * (-u_origin_eye);
        d_start = max(eye.z, 0.0);
        start = vec3(eye.xy + (d_start - eye.z) * slope, d_start);
    }
    int steps = u_steps;
    if (u_peer == PEER_POM) {
        float ndotv = clamp(dot(u_normal_eye, -normalize(v_pos_eye)), 0.0, 1.0);
        steps = int(mix(float(u_steps), float(u_min_steps), ndotv) + 0.5);
    }
    float step_d = (1.0 - d_start) / float(steps);
    // The surface is where h(s, t) − d changes sign between two samples over the quad —
    // either way: a ray that entered the quad's column below the surface (through a side
    // wall, which docs/design.md's surface does not have) sees its underside, as the ground
    // truth mesh and the pre-warp do.
    float d_prev = d_start, f_prev = surface_depth(start.xy) - d_start;  // f = h − d: > 0 above
    float d_hit = (f_prev == 0.0) ? d_start : -1.0;
    for (int i = 1; i <= steps && d_hit < 0.0; ++i) {
        float d = d_start + float(i) * step_d;
        float h = surface_depth(start.xy + (d - d_start) * slope);
        float f = h - d;
        bool both_on = h < 1e8 && f_prev + d_prev < 1e8;
        if (both_on && (f <= 0.0) != (f_prev <= 0.0)) {
            if (u_peer == PEER_RELIEF_MAPPING) {  // binary search of the sign change in (d_prev, d]
                float lo = d_prev, hi = d;
                bool below_hi = f <= 0.0;
                for (int k = 0; k < u_binary_steps; ++k) {
                    float mid = 0.5 * (lo + hi);
                    bool below = surface_depth(start.xy + (mid - d_start) * slope) <= mid;
                    if (below == below_hi) hi = mid; else lo = mid;
                }
                d_hit = hi;
            } else {            // where the ray crosses the line between the two samples
                d_hit = d_prev + (d - d_prev) * f_prev / (f_prev - f);
            }
        }
        d_prev = d;
        f_prev = f;
    }
    if (d_hit < 0.0) discard;
    vec2 st = start.xy + (d_hit - d_start) * slope;
    if (surface_depth(st) >= 1e8) discard;
    vec3 p_eye = u_origin_eye + u_tex_to_eye * vec3(st, d_hit);
    vec2 uv = vec2(st.x, 1.0 - st.y);
    // Filtered reads: the hit's own screen derivatives, which explode where the pixels of
    // a 2×2 block hit different surfaces, held to four times those of the quad's plain
    // texture mapping (the plane's point under the pixel, a smooth varying).
    vec2 plain = (u_eye_to_tex * (v_pos_eye - u_origin_eye)).xy;
    vec2 gx = dFdx(uv), gy = dFdy(uv);
    float limit = 4.0 * max(length(dFdx(plain)), length(dFdy(plain)));
    gx *= min(1.0, limit / max(length(gx), 1e-12));
    gy *= min(1.0, limit / max(length(gy), 1e-12));
    vec3 n_eye = vec3(0.0, 0.0, 1.0);
    // An object's normals at full resolution, as the offset method's (dependent_read.glsl).
    if (reads_normal())
        n_eye = eye_normal(u_normals_level0 ? textureLod(u_normal, uv, 0.0).xyz
                                            : textureGrad(u_normal, uv, gx, gy).xyz);
    if (hidden_side(p_eye, n_eye)) discard;
    if (u_tie_bias > 0.0) {
        // (Read at level 0 above, the shading's normal is the tie's already.)
        write_depth(p_eye, reads_normal() && u_normals_level0 ? n_eye : tie_normal(u_normal, uv));
    } else {
        write_depth(p_eye);
    }
    vec3 stored = vec3(1.0);
    if (u_mode != MODE_REFLECTION || u_reflect_mix < 1.0)
        stored = textureGrad(u_color, uv, gx, gy).rgb;
    f_color = vec4(shade(stored, v_light, p_eye, n_eye), 1.0);
}
