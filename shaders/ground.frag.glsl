#version 330 core
// Lit ground with the tree's shadow (shadow map, 4 bilinear PCF taps), fading into the sky at its rim.
in vec3 v_world;
uniform vec3 u_center;
uniform float u_half;
uniform vec3 u_color;
uniform vec3 u_light_dir;
uniform vec3 u_light_color;
uniform vec3 u_eye;
uniform float u_ambient;
uniform int u_shadow;
uniform float u_shadow_strength;
uniform mat4 u_light_view_proj;
uniform sampler2DShadow u_shadow_map;
uniform samplerCube u_sky;
layout(location = 0) out vec4 o_color;
layout(location = 1) out int o_id;

float lit_fraction() {
    if (u_shadow == 0) return 1.0;
    vec4 p = u_light_view_proj * vec4(v_world, 1.0);
    vec3 q = p.xyz / p.w * 0.5 + 0.5;
    if (q.x <= 0.0 || q.x >= 1.0 || q.y <= 0.0 || q.y >= 1.0) return 1.0;
    q.z = min(q.z, 0.9999) - 0.002;
    vec2 texel = 1.0 / vec2(textureSize(u_shadow_map, 0));
    float sum = 0.0;
    sum += texture(u_shadow_map, vec3(q.xy + vec2(-1.0, -1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(1.0, -1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(-1.0, 1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(1.0, 1.0) * texel, q.z));
    return sum * 0.25;
}

void main() {
    vec3 l = normalize(u_light_dir);
    float diffuse = max(l.z, 0.0);
    float lit = lit_fraction();
    float light = u_ambient + 0.9 * diffuse * (1.0 - u_shadow_strength * (1.0 - lit));
    vec3 ground = u_color * light * u_light_color;
    float r = length(v_world.xy - u_center.xy) / u_half;
    vec3 sky = texture(u_sky, normalize(v_world - u_eye)).rgb;
    o_color = vec4(mix(ground, sky, smoothstep(0.55, 1.0, r)), 1.0);
    o_id = 0;
}
