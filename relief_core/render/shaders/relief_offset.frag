#version 330 core
// Hardware-assisted relief texture mapping (the paper's OFFSET_TEXTURE_2D as a
// dependent read): fetch (u_s, v_s, d) from the offset map, sample the colour there,
// rebuild the 3-D point for per-pixel depth.
in vec2 v_canvas;
in vec3 v_pos_eye;
in vec3 v_light;

uniform sampler2D u_offset;    // RGBA32F: u_s, v_s (from the top), d, coverage
uniform ivec2 u_canvas_size;
uniform float u_threshold;
uniform sampler2D u_color;
uniform vec3 u_origin_eye;     // the relief's axes in eye space
uniform vec3 u_uaxis_eye;
uniform vec3 u_vaxis_eye;
uniform vec3 u_daxis_eye;

#include "surface.glsl"
#include "reconstruct.glsl"

void main() {
    vec2 pc = storage_pos(v_canvas);
    ivec2 size = storage_size(u_canvas_size);
    Quad4 q = fetch4(u_offset, pc, size);
    vec4 w = reconstruction_weights(pc, vec4(q.t00.w, q.t10.w, q.t01.w, q.t11.w),
                                    vec4(q.t00.z, q.t10.z, q.t01.z, q.t11.z), u_threshold);
    if (w == vec4(0.0)) discard;
    vec4 o = blend(q, w);
    vec3 p = u_origin_eye + o.x * u_uaxis_eye + (1.0 - o.y) * u_vaxis_eye + o.z * u_daxis_eye;
    write_depth(p);
    f_color = vec4(shade(texture(u_color, o.xy).rgb, v_light), 1.0);
}
