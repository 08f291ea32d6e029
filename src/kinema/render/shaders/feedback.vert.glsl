#version 330 core
// GPU skinning without drawing: transform feedback captures the skinned model-space vertices
// (used by tests to compare with the CPU path, and by overlays that need posed positions).
in vec3 in_position;
in vec3 in_normal;

#include "skin.glsl"

out vec3 out_position;
out vec3 out_normal;

void main() {
    vec3 p = in_position;
    vec3 n = in_normal;
    skin(p, n);
    out_position = p;
    out_normal = n;
}
