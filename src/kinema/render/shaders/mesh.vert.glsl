#version 330 core
// Meshes in kinema's row-vector convention: matrices are uploaded as stored (row-major bytes),
// GLSL reads them as their transpose, and M^T * v == (v @ M)^T (see kinema.conventions).
// Defines added by the renderer: SKINNING (bone palette, see skin.glsl), PER_PIXEL (lighting in
// mesh.frag instead of here), MORPH_TEXTURE / MORPH_STREAMS n (morph targets, see morph.glsl),
// SPECULAR (specular highlights on: without it no v_spec varying, one less to set up per triangle).
uniform mat4 u_world;         // row-vector world matrix
uniform mat3 u_world_normal;  // row-vector normal matrix inv(world3x3)^T
uniform mat4 u_view_proj;     // view @ projection @ D3D_TO_GL_CLIP
uniform float u_depth_bias;   // pulls overlays (wireframe) toward the viewer, in NDC units
uniform mat3 u_tex_matrix = mat3(1.0);  // 3x3 D3D texture matrix, [u v 1] @ M (kinema.math.texmat)

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_color;

#if defined(MORPH_TEXTURE) || defined(MORPH_STREAMS)
#include "morph.glsl"
#endif
#ifdef SKINNING
#include "skin.glsl"
#endif

out vec2 v_uv;
#ifdef PER_PIXEL
out vec3 v_world;
out vec3 v_normal;
out vec4 v_color;
#else
#include "lighting.glsl"
out vec4 v_lit;
#ifdef SPECULAR
out vec3 v_spec;
#endif
#endif

void main() {
    vec3 p = in_position;
    vec3 n = in_normal;
#if defined(MORPH_TEXTURE) || defined(MORPH_STREAMS)
    morph(p, n);  // morph targets first, then skinning (render/morph.py)
#endif
#ifdef SKINNING
    skin(p, n);
#endif
    vec4 w = u_world * vec4(p, 1.0);
    v_uv = (u_tex_matrix * vec3(in_uv, 1.0)).xy;  // row-major upload: M^T * v == (v @ M)^T
#ifdef PER_PIXEL
    v_world = w.xyz / w.w;
    v_normal = u_world_normal * n;
    v_color = in_color;
#else
#ifdef SPECULAR
    d3d_light(w.xyz / w.w, u_world_normal * n, in_color, v_lit, v_spec);
#else
    vec3 no_spec;  // specular off: the compiler drops its code
    d3d_light(w.xyz / w.w, u_world_normal * n, in_color, v_lit, no_spec);
#endif
#endif
    gl_Position = u_view_proj * w;
    gl_Position.z -= u_depth_bias * gl_Position.w;
}
