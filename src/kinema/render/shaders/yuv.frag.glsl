#version 330 core
// A yuv420p video frame to RGBA, one output texel per fragment (kinema.render.animtex): Y at
// full size, U and V at half size, each a one-channel texture. Texel row r of the target is image
// row r (row 0 = the top row = D3D's v = 0), so nothing is flipped. No integer division: llvmpipe
// runs it per lane.
uniform sampler2D u_y;
uniform sampler2D u_u;
uniform sampler2D u_v;
uniform mat3 u_yuv_to_rgb;     // column-major: rgb = M * (yuv - offset)
uniform vec3 u_offset;         // (16, 128, 128) / 255 limited range, (0, 128, 128) / 255 full
out vec4 f_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 c = p >> 1;  // nearest chroma sample
    vec3 yuv = vec3(texelFetch(u_y, p, 0).r, texelFetch(u_u, c, 0).r, texelFetch(u_v, c, 0).r);
    f_color = vec4(clamp(u_yuv_to_rgb * (yuv - u_offset), 0.0, 1.0), 1.0);
}
