#version 330 core
// colour = lit * texture + specular, alpha = lit.a * texture.a (lighting.glsl), computed per
// vertex and interpolated (default, D3D's Gouraud shading) or here per pixel (PER_PIXEL).
in vec2 v_uv;
#ifdef PER_PIXEL
#include "lighting.glsl"
in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
#else
in vec4 v_lit;
#ifdef SPECULAR
in vec3 v_spec;
#endif
#endif

uniform bool u_textured;
uniform bool u_flat;          // overlay mode: draw u_flat_color
uniform vec4 u_flat_color;
uniform sampler2D u_texture;

out vec4 f_color;

// The texture lookup, with its footprint bounded (kinema issue #10). A sliver triangle under
// multisampling gives the pixels shaded beside it (same 2x2 quad) extrapolated coordinates whose
// differences reach 1e4 texture widths per pixel. llvmpipe's anisotropic filter (Heckbert's EWA)
// picks the mip level from the footprint's minor axis (at least major / max anisotropy, at most
// the last level) and visits every texel of the footprint's bounding box at that level, sized from
// the coordinates' own differences: one frame of skeletalanimblend took 165 s. A footprint whose
// minor axis exceeds one texture width per pixel, or whose major axis exceeds 16 (the largest
// anisotropy), filters to the texture's mean (its last mip level) on any sampler, so such a quad
// samples that level at one coordinate the whole quad shares; every other quad is unchanged.
// Only with anisotropic filtering (FOOTPRINT_GUARD, set by the renderer when anisotropy > 1):
// an isotropic trilinear lookup already reaches the last level for such a footprint, in bounded
// time, and the guard's derivatives and per-pixel bias cost llvmpipe ~10 % of a frame.
#ifdef FOOTPRINT_GUARD
vec4 sample_texture(vec2 uv) {
    vec2 dx = dFdx(uv), dy = dFdy(uv);
    float rx = length(dx), ry = length(dy);
    bool wide = !(max(rx, ry) <= 16.0 && min(rx, ry) <= 1.0);  // NaN too
    // One lookup (both sides of a ?: would run): its coordinates are what llvmpipe differentiates;
    // a wide quad's are all equal, and its LOD bias reaches the last level.
    return texture(u_texture, wide ? vec2(0.5) : uv, wide ? 64.0 : 0.0);
}
#else
vec4 sample_texture(vec2 uv) {
    return texture(u_texture, uv);
}
#endif

void main() {
    if (u_flat) {
        f_color = u_flat_color;
        return;
    }
    vec4 tex = u_textured ? sample_texture(v_uv) : vec4(1.0);
    vec4 lit;
    vec3 spec;
#ifdef PER_PIXEL
    d3d_light(v_world, v_normal, v_color, lit, spec);
#else
    lit = v_lit;
#ifdef SPECULAR
    spec = v_spec;
#else
    spec = vec3(0.0);  // specular off (D3D's default): no varying for it
#endif
#endif
    f_color = vec4(min(lit.rgb * tex.rgb + spec, vec3(1.0)), lit.a * tex.a);
}
