#version 330 core
// Bark (texture coordinates settled on the CPU, see render/geometry.py) times the per-vertex light.
in vec2 v_uv;
in vec3 v_light;
in vec3 v_specular;
flat in int v_part;
uniform sampler2D u_bark;
uniform vec4 u_tint;  // rgb multiplier, a = opacity (the overlay ghost)
layout(location = 0) out vec4 o_color;
layout(location = 1) out int o_id;
void main() {
    vec3 color = texture(u_bark, v_uv).rgb * v_light + v_specular;
    o_color = vec4(color * u_tint.rgb, u_tint.a);
    o_id = v_part + 1;
}
