#version 330 core
// GPU skinning without drawing: transform feedback captures the skinned model-space vertices
// (used by tests to compare with the CPU path, and by overlays that need posed positions).
// With MORPH_TEXTURE / MORPH_STREAMS the morph targets are added first (render/morph.py).
in vec3 in_position;
in vec3 in_normal;

#if defined(MORPH_TEXTURE) || defined(MORPH_STREAMS)
#include "morph.glsl"
#endif
#ifdef SKINNING
#include "skin.glsl"
#endif

out vec3 out_position;
out vec3 out_normal;

void main() {
    vec3 p = in_position;
    vec3 n = in_normal;
#if defined(MORPH_TEXTURE) || defined(MORPH_STREAMS)
    morph(p, n);
#endif
#ifdef SKINNING
    skin(p, n);
#endif
    out_position = p;
    out_normal = n;
}
