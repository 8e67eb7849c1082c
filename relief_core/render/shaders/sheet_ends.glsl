// Where a sheet ends between texel centres, as the depth texture's A holds it for an
// object's face (edge_reach.packed): read by the contour rays and the GPU pre-warp's brims.
const float REACH_FAR = 1.0;  // edge_reach.FAR: no end within it

// Texel distance k (0 +x, 1 -x, 2 +y, 3 -y) of a packed code: 6 bits each (edge_reach.packed).
float reach_of(float code, int k) {
    return mod(floor(code / exp2(6.0 * float(k))), 64.0) * (REACH_FAR / 63.0);
}
