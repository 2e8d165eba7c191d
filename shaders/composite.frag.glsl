#version 330 core
// Copies the scene and draws every branch contour at once from the ID buffer: a pixel next to a
// part with an outline colour (within u_radius pixels) takes the colour of the highest priority.
in vec2 v_ndc;
uniform sampler2D u_scene_color;
uniform isampler2D u_ids;      // part index + 1; 0 for background and ground
uniform sampler2D u_parts;     // row 1: outline (r, g, b, priority), priority 0 = none
uniform int u_radius;
out vec4 o_color;
const ivec2 DIRS[8] = ivec2[8](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1),
                               ivec2(1, 1), ivec2(-1, 1), ivec2(1, -1), ivec2(-1, -1));
void main() {
    ivec2 size = textureSize(u_ids, 0);
    ivec2 p = clamp(ivec2(gl_FragCoord.xy), ivec2(0), size - 1);
    int c = texelFetch(u_ids, p, 0).r;
    vec3 color = texelFetch(u_scene_color, p, 0).rgb;
    float best = 0.0;
    vec3 outline = vec3(0.0);
    for (int r = 1; r <= u_radius; ++r) {
        for (int k = 0; k < 8; ++k) {
            int n = texelFetch(u_ids, clamp(p + DIRS[k] * r, ivec2(0), size - 1), 0).r;
            if (n != c && n > 0) {
                vec4 o = texelFetch(u_parts, ivec2(n - 1, 1), 0);
                if (o.a > best) {
                    best = o.a;
                    outline = o.rgb;
                }
            }
        }
    }
    o_color = vec4(best > 0.0 ? outline : color, 1.0);
}
