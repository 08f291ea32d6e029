// Linear blend skinning with a row-vector bone palette (included by mesh.vert and feedback.vert).
//
// u_palette is an RGBA32F texture, one row per bone, 7 texels wide: texels 0..3 are the rows
// of the row-vector bone matrix B = offset @ combined (kinema/D3DX convention, p' = p @ B), and
// texels 4..6 the rows of its normal matrix inv(B3x3)^T. Up to 8 influences per vertex arrive in
// two ivec4/vec4 pairs; zero weights are skipped. The CPU path computes exactly the same sums.
uniform sampler2D u_palette;
in ivec4 in_bones0;
in vec4 in_weights0;
in ivec4 in_bones1;
in vec4 in_weights1;

void skin_add(int b, float w, vec3 p, vec3 n, inout vec3 sp, inout vec3 sn) {
    if (w == 0.0) return;
    vec4 r0 = texelFetch(u_palette, ivec2(0, b), 0);
    vec4 r1 = texelFetch(u_palette, ivec2(1, b), 0);
    vec4 r2 = texelFetch(u_palette, ivec2(2, b), 0);
    vec4 r3 = texelFetch(u_palette, ivec2(3, b), 0);
    sp += w * (p.x * r0.xyz + p.y * r1.xyz + p.z * r2.xyz + r3.xyz);
    vec3 n0 = texelFetch(u_palette, ivec2(4, b), 0).xyz;
    vec3 n1 = texelFetch(u_palette, ivec2(5, b), 0).xyz;
    vec3 n2 = texelFetch(u_palette, ivec2(6, b), 0).xyz;
    sn += w * (n.x * n0 + n.y * n1 + n.z * n2);
}

void skin(inout vec3 p, inout vec3 n) {
    vec3 sp = vec3(0.0);
    vec3 sn = vec3(0.0);
    for (int i = 0; i < 4; i++) skin_add(in_bones0[i], in_weights0[i], p, n, sp, sn);
    for (int i = 0; i < 4; i++) skin_add(in_bones1[i], in_weights1[i], p, n, sp, sn);
    p = sp;
    float len = length(sn);
    n = len > 0.0 ? sn / len : n;
}
