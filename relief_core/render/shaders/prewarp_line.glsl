// The line one compute invocation of the GPU pre-warp walks, handed to every function of
// the walk (prewarp_walk.glsl) and to the accessors its including pass defines.
struct Line {
    int index;   // which line (of the source, or of the intermediate image)
    int n;       // the samples on it
    int length;  // the positions on the output line
};
