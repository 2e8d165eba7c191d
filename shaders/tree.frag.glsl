#version 330 core
// Bark (texture coordinates, or triplanar where a mesh has none) lit by one directional light (Phong).
in vec3 v_world;
in vec3 v_normal;
in vec2 v_ring;
in float v_t;
in float v_has_uv;
flat in int v_part;
uniform sampler2D u_bark;
uniform vec3 u_light_dir;    // unit, towards the light
uniform vec3 u_light_color;
uniform vec3 u_eye;
uniform float u_ambient;
uniform float u_triplanar_scale;  // texture repeats per metre
uniform vec4 u_tint;              // rgb multiplier, a = opacity (the overlay ghost)
layout(location = 0) out vec4 o_color;
layout(location = 1) out int o_id;

vec3 bark_uv() {
    float s1 = atan(v_ring.y, v_ring.x) / 6.28318530718;  // -0.5..0.5, jumps at s = 0.5
    float s2 = fract(s1);                                  // 0..1, jumps at s = 0
    float s = fwidth(s1) <= fwidth(s2) + 1e-6 ? s1 : s2;   // pick the one without a jump here
    vec2 uv = vec2(s, v_t);
    vec2 g = vec2(min(fwidth(s1), fwidth(s2)), fwidth(v_t));
    return textureGrad(u_bark, uv, vec2(g.x, 0.0), vec2(0.0, g.y)).rgb;
}

vec3 bark_triplanar(vec3 n) {
    vec3 a = n * n;
    a *= a;
    vec3 w = a / (a.x + a.y + a.z);   // |n|^4 weights ...
    w = max(w - 0.15, 0.0);           // ... sharpened, so most pixels sample one plane and seams blend two
    w /= (w.x + w.y + w.z);
    vec3 p = v_world * u_triplanar_scale;
    // furrows run along the texture's t: map t to world z on the side planes
    vec3 color = vec3(0.0);
    if (w.x > 0.0) color += w.x * texture(u_bark, p.yz).rgb;
    if (w.y > 0.0) color += w.y * texture(u_bark, p.xz).rgb;
    if (w.z > 0.0) color += w.z * texture(u_bark, p.xy).rgb;
    return color;
}

void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;  // reconstructed meshes do not always wind consistently
    vec3 albedo = v_has_uv > 0.5 ? bark_uv() : bark_triplanar(n);
    vec3 l = normalize(u_light_dir);
    vec3 v = normalize(u_eye - v_world);
    if (dot(n, v) < 0.0) n = -n;
    vec3 h = normalize(l + v);
    float diffuse = max(dot(n, l), 0.0);
    float specular = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), 24.0) * 0.18 : 0.0;
    float fill = 0.22 * max(dot(n, v), 0.0);  // a weak light from the eye keeps the shadowed side readable
    vec3 color = albedo * (u_ambient + fill + 0.9 * diffuse * u_light_color) + specular * u_light_color;
    o_color = vec4(color * u_tint.rgb, u_tint.a);
    o_id = v_part + 1;
}
