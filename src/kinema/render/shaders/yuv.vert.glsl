#version 330 core
// Full-screen quad for the video-texture conversion pass (kinema.render.animtex).
in vec2 in_corner;  // (0,0) ... (1,1)
void main() {
    gl_Position = vec4(in_corner * 2.0 - 1.0, 0.0, 1.0);
}
