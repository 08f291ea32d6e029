// Morph targets on the GPU (included by mesh.vert and feedback.vert; runs before skin()).
//
// p = base + sum_k w_k * dP_k and n = normalize(base_n + sum_k w_k * dN_k): the CPU kernels of
// kinema.morph.blend compute the same sums. Two ways to get the deltas:
//  MORPH_STREAMS n (1..4): the active targets' deltas arrive as vertex streams, the book's
//    chapter 8/10 shaders (source and target -- or base and four targets -- bound as streams);
//    weights in u_morph_weights.
//  MORPH_TEXTURE: every target's deltas in RGB32F textures, texel t * u_morph_vertices +
//    gl_VertexID (rows u_morph_width texels wide); the u_morph_count active (target, weight)
//    pairs in the first row of u_morph_active. Any number of targets.
#ifdef MORPH_STREAMS
uniform vec4 u_morph_weights;
in vec3 in_morph_dp0;
in vec3 in_morph_dn0;
#if MORPH_STREAMS > 1
in vec3 in_morph_dp1;
in vec3 in_morph_dn1;
#endif
#if MORPH_STREAMS > 2
in vec3 in_morph_dp2;
in vec3 in_morph_dn2;
#endif
#if MORPH_STREAMS > 3
in vec3 in_morph_dp3;
in vec3 in_morph_dn3;
#endif
#else
uniform sampler2D u_morph_deltas;
uniform sampler2D u_morph_ndeltas;
uniform sampler2D u_morph_active;
uniform int u_morph_count;
uniform int u_morph_vertices;
uniform int u_morph_width;

ivec2 morph_texel(int i) {
    return ivec2(i % u_morph_width, i / u_morph_width);
}
#endif

void morph(inout vec3 p, inout vec3 n) {
    vec3 dp = vec3(0.0);
    vec3 dn = vec3(0.0);
#ifdef MORPH_STREAMS
    dp += u_morph_weights.x * in_morph_dp0;
    dn += u_morph_weights.x * in_morph_dn0;
#if MORPH_STREAMS > 1
    dp += u_morph_weights.y * in_morph_dp1;
    dn += u_morph_weights.y * in_morph_dn1;
#endif
#if MORPH_STREAMS > 2
    dp += u_morph_weights.z * in_morph_dp2;
    dn += u_morph_weights.z * in_morph_dn2;
#endif
#if MORPH_STREAMS > 3
    dp += u_morph_weights.w * in_morph_dp3;
    dn += u_morph_weights.w * in_morph_dn3;
#endif
#else
    for (int i = 0; i < u_morph_count; i++) {
        vec2 a = texelFetch(u_morph_active, ivec2(i, 0), 0).xy;
        ivec2 at = morph_texel(int(a.x) * u_morph_vertices + gl_VertexID);
        dp += a.y * texelFetch(u_morph_deltas, at, 0).xyz;
        dn += a.y * texelFetch(u_morph_ndeltas, at, 0).xyz;
    }
#endif
    p += dp;
    vec3 nn = n + dn;
    float len = length(nn);
    n = len > 0.0 ? nn / len : n;
}
