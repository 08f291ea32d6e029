#version 330 core
// The fixed-function D3D lighting model of the book's demos with one directional light:
//   lit = emissive + ambient * A + light * D * max(N.L, 0)      (A = D, the book's rule), clamped
//   colour = lit * texture + specular * light * pow(max(N.H, 0), power)   (specular only if power > 0)
//   alpha = D.a * texture.a
// D is the material diffuse, or the vertex colour when the mesh has vertex colours (D3D's
// DIFFUSEMATERIALSOURCE = COLOR1 default). Unlit: colour = D * texture.
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;

uniform vec4 u_diffuse;
uniform vec3 u_specular;
uniform float u_power;
uniform vec3 u_emissive;
uniform vec3 u_ambient;       // global ambient light
uniform vec3 u_light_dir;     // direction the light travels (world)
uniform vec3 u_light_color;
uniform vec3 u_eye;
uniform bool u_lighting;
uniform bool u_textured;
uniform bool u_vertex_color;
uniform bool u_flat;          // overlay mode: draw u_flat_color
uniform vec4 u_flat_color;
uniform sampler2D u_texture;

out vec4 f_color;

void main() {
    if (u_flat) {
        f_color = u_flat_color;
        return;
    }
    vec4 diffuse = u_vertex_color ? v_color : u_diffuse;
    vec4 tex = u_textured ? texture(u_texture, v_uv) : vec4(1.0);
    if (!u_lighting) {
        f_color = vec4(diffuse.rgb * tex.rgb, diffuse.a * tex.a);
        return;
    }
    vec3 n = normalize(v_normal);
    vec3 l = -normalize(u_light_dir);
    float ndl = max(dot(n, l), 0.0);
    vec3 lit = clamp(u_emissive + u_ambient * u_diffuse.rgb + u_light_color * diffuse.rgb * ndl, 0.0, 1.0);
    vec3 spec = vec3(0.0);
    if (u_power > 0.0 && ndl > 0.0) {
        vec3 h = normalize(l + normalize(u_eye - v_world));
        spec = u_specular * u_light_color * pow(max(dot(n, h), 0.0), u_power);
    }
    f_color = vec4(min(lit * tex.rgb + spec, vec3(1.0)), diffuse.a * tex.a);
}
