#version 330 core
// Particles, three ways (kinema.render.particles): one of INSTANCED, POINTS or CPU is defined.
//   INSTANCED: a unit quad (in_corner) per instance record; the corner is pushed along the camera's
//              right and up axes in the shader (the book's Particle.vsh, one draw for all).
//   POINTS:    one vertex per particle, gl_PointSize from the perspective size; the fragment
//              shader takes uv from gl_PointCoord.
//   CPU:       corners already built on the CPU from the view matrix (the book's method A, batched).
uniform mat4 u_view_proj;
uniform vec3 u_right;
uniform vec3 u_up;
uniform float u_point_scale;   // P[1][1] * viewport_height / 2 (POINTS)

out vec2 v_uv;
out vec4 v_color;
out vec2 v_rot;                // cos, sin of the rotation (POINTS rotates its uv)

#if defined(CPU)
in vec3 in_position;
in vec4 in_color;
in vec2 in_uv;
void main() {
    gl_Position = u_view_proj * vec4(in_position, 1.0);
    v_uv = in_uv;
    v_color = in_color;
    v_rot = vec2(1.0, 0.0);
}
#else
in vec3 in_center;
in float in_size;
in vec4 in_color;
in float in_rotation;
#if defined(INSTANCED)
in vec2 in_corner;             // (+-0.5, +-0.5)
void main() {
    float c = cos(in_rotation), s = sin(in_rotation);
    vec2 o = in_corner * in_size;
    o = vec2(c * o.x - s * o.y, s * o.x + c * o.y);
    vec3 world = in_center + o.x * u_right + o.y * u_up;
    gl_Position = u_view_proj * vec4(world, 1.0);
    v_uv = vec2(in_corner.x + 0.5, 0.5 - in_corner.y);
    v_color = in_color;
    v_rot = vec2(1.0, 0.0);
}
#else  // POINTS
void main() {
    gl_Position = u_view_proj * vec4(in_center, 1.0);
    float c = cos(in_rotation), s = sin(in_rotation);
    // A rotated square needs a bigger point to fit in: (|cos| + |sin|) times its side.
    gl_PointSize = in_size * u_point_scale / gl_Position.w * (abs(c) + abs(s));
    v_uv = vec2(0.0);
    v_color = in_color;
    v_rot = vec2(c, s);
}
#endif
#endif
