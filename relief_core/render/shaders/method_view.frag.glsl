#version 330 core
// Pictures of the pre-warp for students (the paper's Figures 5-7), one canvas texel per
// output texel, canvas row 0 first: 0 the offset map — (u_s, v_s) as red and green,
// d as blue, uncovered texels dark; 1 the colour read through it (the pre-warped image);
// (or any other map read through it: the normals, Figure 7); 2 the software method's
// pre-warped image itself; 3 its warped depth; 4 its warped normals beside the depth.
uniform sampler2D u_map;
uniform sampler2D u_color;
uniform bool u_transposed;
uniform int u_kind;
uniform int u_depth_channel;  // where d is in a software method's second plane
out vec4 f_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    if (u_transposed) p = p.yx;
    vec4 t = texelFetch(u_map, p, 0);
    vec3 empty = vec3(0.08, 0.08, 0.1);
    vec3 rgb;
    if (u_kind == 0) rgb = t.w > 0.5 ? t.xyz : empty;
    else if (u_kind == 1) rgb = t.w > 0.5 ? texture(u_color, t.xy).rgb : empty;
    else if (u_kind == 2) rgb = t.w > 0.5 ? t.rgb : empty;
    else if (u_kind == 4) rgb = t.rgb;  // normals beside d: uncovered texels are zero
    else rgb = vec3(t[u_depth_channel]);
    f_color = vec4(rgb, 1.0);
}
