// The links the warp recorded in a covered texel's coverage (kernels.link_coverage:
// ½ + (1 + along + 2·across)/8): whether it shows one sheet of surface with its neighbour
// along the stored row (+x) and with the one in the next stored row (+y).
ivec2 links_of(float coverage) {
    if (!(coverage > 0.5)) return ivec2(0);  // uncovered: no links
    int bits = int(floor((coverage - 0.5) * 8.0 + 0.5)) - 1;
    return ivec2(bits & 1, (bits >> 1) & 1);
}
