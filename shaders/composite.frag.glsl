#version 330 core
// Copies the scene and draws every branch contour at once from the part-ID buffer: a pixel within
// two pixels of a part that has an outline colour (and is not that part) takes that colour; where
// several outlined parts meet, the highest priority wins (hover > current > selected > rank).
in vec2 v_ndc;
uniform sampler2D u_scene_color;
uniform isampler2D u_ids;      // part index + 1; 0 for background and ground
uniform sampler2D u_parts;     // row 1: outline (r, g, b, priority), priority 0 = none
uniform vec4 u_rect;           // (x0, y0, x1, y1) pixels holding every outlined part; elsewhere a plain copy
out vec4 o_color;

ivec2 p;
int c;
float best = 0.0;
vec3 outline = vec3(0.0);

void tap(int n) {
    if (n != c && n > 0) {
        vec4 o = texelFetch(u_parts, ivec2(n - 1, 1), 0);
        if (o.a > best) {
            best = o.a;
            outline = o.rgb;
        }
    }
}

#define TAP(dx, dy) tap(texelFetchOffset(u_ids, p, 0, ivec2(dx, dy)).r)

void main() {
    p = ivec2(gl_FragCoord.xy);
    if (gl_FragCoord.x < u_rect.x || gl_FragCoord.y < u_rect.y || gl_FragCoord.x > u_rect.z ||
        gl_FragCoord.y > u_rect.w) {
        o_color = vec4(texelFetch(u_scene_color, p, 0).rgb, 1.0);
        return;
    }
    c = texelFetch(u_ids, p, 0).r;
    TAP(1, 0); TAP(-1, 0); TAP(0, 1); TAP(0, -1);
    TAP(2, 0); TAP(-2, 0); TAP(0, 2); TAP(0, -2);
    TAP(2, 2); TAP(-2, 2); TAP(2, -2); TAP(-2, -2);
    o_color = vec4(best > 0.0 ? outline : texelFetch(u_scene_color, p, 0).rgb, 1.0);
}
