// D3D's fixed-function lighting with one directional light plus global ambient (the book's model):
//   lit  = clamp(emissive + ambient * A + light * D * max(N.L, 0))   with A = D (the book's rule)
//   spec = specular * light * pow(max(N.H, 0), power)   H = half vector (local viewer); only with
//          u_specular_enable (D3DRS_SPECULARENABLE, off by default as in D3D and the book) and power > 0
//   alpha = D.a
// D is the material diffuse, or the vertex colour when the mesh has vertex colours (D3D's
// DIFFUSEMATERIALSOURCE = COLOR1 default). Unlit: lit = D, spec = 0.
// Included by mesh.vert (per-vertex, Gouraud, default) or mesh.frag (PER_PIXEL).
uniform vec4 u_diffuse;
uniform vec3 u_specular;
uniform float u_power;
uniform vec3 u_emissive;
uniform vec3 u_ambient;       // global ambient light
uniform vec3 u_light_dir;     // direction the light travels (world)
uniform vec3 u_light_color;
uniform vec3 u_eye;
uniform bool u_lighting;
uniform bool u_vertex_color;
uniform bool u_specular_enable;

void d3d_light(vec3 p, vec3 n, vec4 vcolor, out vec4 lit, out vec3 spec) {
    vec4 diffuse = u_vertex_color ? vcolor : u_diffuse;
    spec = vec3(0.0);
    if (!u_lighting) {
        lit = diffuse;
        return;
    }
    n = normalize(n);
    vec3 l = -normalize(u_light_dir);
    float ndl = max(dot(n, l), 0.0);
    lit = vec4(clamp(u_emissive + u_ambient * u_diffuse.rgb + u_light_color * diffuse.rgb * ndl, 0.0, 1.0), diffuse.a);
    if (u_specular_enable && u_power > 0.0 && ndl > 0.0) {
        vec3 h = normalize(l + normalize(u_eye - p));
        spec = u_specular * u_light_color * pow(max(dot(n, h), 0.0), u_power);
    }
}
