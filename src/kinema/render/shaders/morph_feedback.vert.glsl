#version 330 core
// GPU morphing (and skinning, with SKINNING) without drawing: transform feedback captures the
// model-space vertices, so tests compare the very shader code the drawing path uses with the CPU.
in vec3 in_position;
in vec3 in_normal;

#include "morph.glsl"
#ifdef SKINNING
#include "skin.glsl"
#endif

out vec3 out_position;
out vec3 out_normal;

void main() {
    vec3 p = in_position;
    vec3 n = in_normal;
    morph(p, n);
#ifdef SKINNING
    skin(p, n);
#endif
    out_position = p;
    out_normal = n;
}
