#version 330 core
// A screen-space textured rectangle: background images and text overlays.
uniform vec4 u_rect;  // x0, y0, x1, y1 in normalised device coordinates
in vec2 in_corner;    // (0,0) top-left ... (1,1) bottom-right
out vec2 v_uv;

void main() {
    v_uv = in_corner;
    gl_Position = vec4(mix(u_rect.x, u_rect.z, in_corner.x), mix(u_rect.y, u_rect.w, in_corner.y), 0.0, 1.0);
}
