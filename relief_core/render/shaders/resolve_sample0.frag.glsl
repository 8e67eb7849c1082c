#version 330 core
// A multisampled target's eye depth, resolved to one sample's exact value — sample 0 of
// each pixel, +inf (a huge value, read back as inf) where sample 0 saw no surface — never
// an average of a near and a far surface at an edge.
uniform sampler2DMS u_eye_depth;
uniform sampler2DMS u_depth;   // the depth buffer: 1 where nothing was drawn
out float f_eye;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    float z = texelFetch(u_depth, p, 0).r;
    f_eye = z >= 1.0 ? 1.0 / 0.0 : texelFetch(u_eye_depth, p, 0).r;
}
