#version 330 core
// Particles: colour x texture, the book's alpha test (ALPHAREF 8, GREATEREQUAL), soft depth.
uniform sampler2D u_texture;
uniform bool u_textured;
uniform float u_alpha_ref;
uniform float u_soft_depth;     // 0: off; else the view-space distance over which particles fade into the scene
uniform sampler2D u_depth;      // the scene's depth (window depth, D3D-style [0, 1])
uniform vec2 u_near_far;

in vec2 v_uv;
in vec4 v_color;
in vec2 v_rot;
out vec4 f_color;

float view_z(float d) {        // D3D LH perspective: d = f/(f-n) - f n / ((f-n) z)
    float n = u_near_far.x, f = u_near_far.y;
    return f * n / (f - d * (f - n));
}

void main() {
    vec2 uv = v_uv;
#if defined(POINTS)
    // gl_PointCoord runs 0..1 from the top left; undo the point's enlargement and rotate about the centre.
    vec2 q = (gl_PointCoord - 0.5) * (abs(v_rot.x) + abs(v_rot.y));
    q = vec2(v_rot.x * q.x - v_rot.y * q.y, v_rot.y * q.x + v_rot.x * q.y);
    if (abs(q.x) > 0.5 || abs(q.y) > 0.5) discard;
    uv = q + 0.5;
#endif
    vec4 c = v_color;
    if (u_textured) c *= texture(u_texture, uv);
    if (c.a < u_alpha_ref) discard;
    if (u_soft_depth > 0.0) {
        float scene = view_z(texelFetch(u_depth, ivec2(gl_FragCoord.xy), 0).r);
        float mine = 1.0 / gl_FragCoord.w;
        c.a *= clamp((scene - mine) / u_soft_depth, 0.0, 1.0);
    }
    f_color = c;
}
