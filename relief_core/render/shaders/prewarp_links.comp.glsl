#version 430
// GPU pre-warp, last: write into each covered texel's coverage which neighbours it shows
// one sheet of surface with (the CPU kernel's encode_line): ½ + (1 + along + 2·across)/8,
// along = the next position of its pass-2 line, across = the same position of the next
// line; 0 where uncovered. A texel the rescue drew, or that closes a pinhole, came from no
// chain. Neighbours only change between covered values here, so the order does not matter.
layout(local_size_x = 8, local_size_y = 8) in;

layout(rgba32f, binding = IMAGE_OFFSET_MAP) uniform image2D u_offset_map;  // u_s, v_s, d, coverage
layout(std430, binding = BIND_CAME_FROM) readonly buffer CameFrom { int came_from[]; };
layout(std430, binding = BIND_RUNS_ON) readonly buffer RunsOn { uint runs_on[]; };

uniform ivec2 u_size;  // (positions along each pass-2 line, pass-2 lines)

bool covered(ivec2 p) { return imageLoad(u_offset_map, p).w > 0.5; }

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= u_size.x || p.y >= u_size.y) return;
    vec4 t = imageLoad(u_offset_map, p);
    if (!(t.w > 0.5)) { imageStore(u_offset_map, p, vec4(t.xyz, 0.0)); return; }
    int k = p.y * u_size.x + p.x;
    int from = came_from[k];
    uint bits = from >= 0 ? runs_on[k] : 0u;
    bool along = (bits & 1u) != 0u && p.x + 1 < u_size.x && covered(p + ivec2(1, 0));
    bool across = false;
    if ((bits & 2u) != 0u && p.y + 1 < u_size.y) {
        int next = came_from[k + u_size.x];
        across = covered(p + ivec2(0, 1)) && next >= 0 && abs(next - from) <= 1;
    }
    imageStore(u_offset_map, p, vec4(t.xyz, 0.5 + (1.0 + float(along) + 2.0 * float(across)) / 8.0));
}
