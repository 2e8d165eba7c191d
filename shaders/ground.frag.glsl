#version 330 core
// Lit ground with the tree's shadow (shadow map, 4 bilinear PCF taps; SHADOW = 0 leaves the lookups out),
// fading into the sky at its rim: alpha is 1 - fade and the sky already in the colour buffer shows through.
in vec2 v_rim;
in vec3 v_light;
uniform vec3 u_lit;     // ground colour in full light
uniform vec3 u_shaded;  // ground colour in full shadow
uniform sampler2DShadow u_shadow_map;
layout(location = 0) out vec4 o_color;
layout(location = 1) out int o_id;

#ifndef SHADOW
#define SHADOW 1
#endif

float lit_fraction() {
#if SHADOW
    vec3 q = v_light;
    if (q.x <= 0.0 || q.x >= 1.0 || q.y <= 0.0 || q.y >= 1.0) return 1.0;
    q.z = min(q.z, 0.9999) - 0.002;
    vec2 texel = 1.0 / vec2(textureSize(u_shadow_map, 0));
    float sum = texture(u_shadow_map, vec3(q.xy + vec2(-1.0, -1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(1.0, -1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(-1.0, 1.0) * texel, q.z));
    sum += texture(u_shadow_map, vec3(q.xy + vec2(1.0, 1.0) * texel, q.z));
    return sum * 0.25;
#else
    return 1.0;
#endif
}

void main() {
    float fade = smoothstep(0.55, 1.0, length(v_rim));
#if SHADOW
    vec3 color = mix(u_shaded, u_lit, lit_fraction());
#else
    vec3 color = u_lit;
#endif
    o_color = vec4(color, 1.0 - fade);
    o_id = 0;
}
