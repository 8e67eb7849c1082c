// A relief's normal map is tangent-space (docs/design.md): x along u_axis, y along v_axis, z
// toward the viewer side, stored as 0.5*n + 0.5. The same frame as relief_core.normals.

uniform mat3 u_tangent_eye;    // tangent space → eye space (columns T, B, N)
uniform float u_depth_scale;   // the viewer's depth scale: a height field's slopes scale with it

vec3 eye_normal(vec3 stored) {
    vec3 t = stored * 2.0 - 1.0;
    t.xy *= u_depth_scale;
    return normalize(u_tangent_eye * t);
}

// The normal at source point uv by one unfiltered read (level 0): what tells which of an
// object's faces wins a depth tie (surface.glsl, write_depth), the same in every mode —
// the shading's read is mip-mapped, and modes without normals have none.
vec3 tie_normal(sampler2D map, vec2 uv) { return eye_normal(textureLod(map, uv, 0.0).xyz); }
