#version 330 core
// Tree parts in one buffer (only visible parts are drawn). Lighting is worked out per vertex: tree meshes
// are finely tessellated (a triangle covers a few pixels at 1280x800), so Gouraud shading looks the same as
// per-pixel Phong and leaves the fragment shader one texture fetch.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 4) in int a_part;
uniform mat4 u_view_proj;
uniform vec3 u_light_dir;    // unit, towards the light
uniform vec3 u_light_color;
uniform vec3 u_eye;
uniform float u_ambient;
out vec2 v_uv;
out vec3 v_light;     // multiplies the bark colour
out vec3 v_specular;  // added on top
flat out int v_part;
void main() {
    vec3 n = normalize(a_normal);
    vec3 v = normalize(u_eye - a_position);
    if (dot(n, v) < 0.0) n = -n;  // reconstructed meshes do not always wind consistently: light the side we see
    vec3 l = normalize(u_light_dir);
    vec3 h = normalize(l + v);
    float diffuse = max(dot(n, l), 0.0);
    float specular = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), 24.0) * 0.18 : 0.0;
    float fill = 0.22 * max(dot(n, v), 0.0);  // a weak light from the eye keeps the shadowed side readable
    v_light = u_ambient + fill + 0.9 * diffuse * u_light_color;
    v_specular = specular * u_light_color;
    v_uv = a_uv;
    v_part = a_part;
    gl_Position = u_view_proj * vec4(a_position, 1.0);
}
