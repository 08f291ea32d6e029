// Linear blend skinning with a row-vector bone palette (included by mesh.vert and feedback.vert).
//
// Each bone has 7 vec4s: 0..3 are the rows of the row-vector bone matrix B = offset @ combined
// (kinema/D3DX convention, p' = p @ B), 4..6 the rows of its normal matrix inv(B3x3)^T. They come
// from a uniform block (PALETTE_UBO, up to PALETTE_VEC4 / 7 bones: fast on llvmpipe) or, for any
// number of bones, from an RGBA32F texture 7 texels wide with one row per bone. INFLUENCES
// (1..8, the mesh's largest count) influences per vertex arrive in one or two ivec4/vec4 pairs;
// padding has weight 0 and adds nothing. The CPU path computes exactly the same sums.
#ifndef INFLUENCES
#define INFLUENCES 8
#endif
#ifdef PALETTE_UBO
layout(std140) uniform Palette {
    vec4 u_bones[PALETTE_VEC4];
};
#define BONE_ROW(b, i) u_bones[(b) * 7 + (i)]
#else
uniform sampler2D u_palette;
#define BONE_ROW(b, i) texelFetch(u_palette, ivec2((i), (b)), 0)
#endif
in ivec4 in_bones0;
in vec4 in_weights0;
#if INFLUENCES > 4
in ivec4 in_bones1;
in vec4 in_weights1;
#endif

void skin_add(int b, float w, vec3 p, vec3 n, inout vec3 sp, inout vec3 sn) {
    vec4 r0 = BONE_ROW(b, 0);
    vec4 r1 = BONE_ROW(b, 1);
    vec4 r2 = BONE_ROW(b, 2);
    vec4 r3 = BONE_ROW(b, 3);
    sp += w * (p.x * r0.xyz + p.y * r1.xyz + p.z * r2.xyz + r3.xyz);
    vec3 n0 = BONE_ROW(b, 4).xyz;
    vec3 n1 = BONE_ROW(b, 5).xyz;
    vec3 n2 = BONE_ROW(b, 6).xyz;
    sn += w * (n.x * n0 + n.y * n1 + n.z * n2);
}

void skin(inout vec3 p, inout vec3 n) {
    vec3 sp = vec3(0.0);
    vec3 sn = vec3(0.0);
    for (int i = 0; i < min(INFLUENCES, 4); i++) skin_add(in_bones0[i], in_weights0[i], p, n, sp, sn);
#if INFLUENCES > 4
    for (int i = 0; i < INFLUENCES - 4; i++) skin_add(in_bones1[i], in_weights1[i], p, n, sp, sn);
#endif
    p = sp;
    float len = length(sn);
    n = len > 0.0 ? sn / len : n;
}
