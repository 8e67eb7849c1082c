#version 430
// GPU pre-warp, after pass 2 on an object's face: draw the samples pass 1 lost (listed by
// prewarp_lost.glsl), each at its nearest texel of the offset map where the two passes left
// that uncovered, the nearest (smallest d) winning — the CPU kernel's _rescue. Two
// dispatches: stage 0 keeps each free texel's smallest d (atomicMin on its bits: d ≥ 0, so
// they order as the floats do), stage 1 writes the sample that holds it.
layout(local_size_x = 64) in;

layout(std430, binding = BIND_LOST) readonly buffer Lost { float lost[]; };  // u_s, v_s, d, pos, row
layout(std430, binding = BIND_LOST_COUNT) readonly buffer LostCount { uint lost_count; };
layout(std430, binding = BIND_NEAREST) buffer Nearest { uint nearest[]; };       // per texel, all ones
layout(rgba32f, binding = IMAGE_OFFSET_MAP) uniform image2D u_offset_map;

uniform int u_stage;
uniform int u_lines;           // canvas lines (pass 1's positions): the texture's rows
uniform int u_length;          // positions along each (pass 2's)
uniform float u_shift;         // where the view-cut canvas starts along pass 2's axis
uniform int u_lost_capacity;

void main() {
    uint count = min(lost_count, uint(u_lost_capacity));
    uint stride = gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    for (uint m = gl_GlobalInvocationID.x; m < count; m += stride) {
        int o = int(m) * 5;
        int x = int(floor(lost[o + 3] + 0.5));
        int y = int(floor(lost[o + 4] - u_shift + 0.5));
        if (x < 0 || x >= u_lines || y < 0 || y >= u_length) continue;
        uint key = floatBitsToUint(lost[o + 2]);
        int t = x * u_length + y;
        if (u_stage == 0) {
            if (imageLoad(u_offset_map, ivec2(y, x)).w > 0.5) continue;  // the passes covered it
            atomicMin(nearest[t], key);
        } else if (nearest[t] == key) {
            imageStore(u_offset_map, ivec2(y, x), vec4(lost[o], lost[o + 1], lost[o + 2], 1.0));
        }
    }
}
