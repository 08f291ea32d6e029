#version 330 core
// colour = lit * texture + specular, alpha = lit.a * texture.a (lighting.glsl), computed per
// vertex and interpolated (default, D3D's Gouraud shading) or here per pixel (PER_PIXEL).
in vec2 v_uv;
#ifdef PER_PIXEL
#include "lighting.glsl"
in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
#else
in vec4 v_lit;
in vec3 v_spec;
#endif

uniform bool u_textured;
uniform bool u_flat;          // overlay mode: draw u_flat_color
uniform vec4 u_flat_color;
uniform sampler2D u_texture;

out vec4 f_color;

void main() {
    if (u_flat) {
        f_color = u_flat_color;
        return;
    }
    vec4 tex = u_textured ? texture(u_texture, v_uv) : vec4(1.0);
    vec4 lit;
    vec3 spec;
#ifdef PER_PIXEL
    d3d_light(v_world, v_normal, v_color, lit, spec);
#else
    lit = v_lit;
    spec = v_spec;
#endif
    f_color = vec4(min(lit.rgb * tex.rgb + spec, vec3(1.0)), lit.a * tex.a);
}
