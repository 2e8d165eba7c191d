#version 330 core
// Cube-map background: the view ray of each pixel looks up a smooth sky gradient.
in vec2 v_ndc;
uniform samplerCube u_sky;
uniform mat4 u_inv_view_rot_proj;  // inverse of projection * view without translation
layout(location = 0) out vec4 o_color;
layout(location = 1) out int o_id;
void main() {
    vec4 p = u_inv_view_rot_proj * vec4(v_ndc, 1.0, 1.0);
    vec3 dir = normalize(p.xyz / p.w);
    o_color = vec4(texture(u_sky, dir).rgb, 1.0);
    o_id = 0;
}
