#version 330 core
// Draws every branch contour at once from the part-ID buffer: a pixel within two pixels of a part
// that has an outline colour (and is not that part) takes that colour; where several outlined parts
// meet, the highest priority wins (hover > current > selected > rank). Elsewhere it copies the scene
// (u_copy = 1) or leaves the target alone (u_copy = 0, after a blit of the scene).
in vec2 v_ndc;
uniform sampler2D u_scene_color;
uniform isampler2D u_ids;      // part index + 1; 0 for background and ground
uniform sampler2D u_parts;     // row 1: outline (r, g, b, priority), priority 0 = none
uniform vec4 u_rect;           // (x0, y0, x1, y1) pixels holding every outlined part
uniform int u_copy;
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

#define ID(dx, dy) texelFetchOffset(u_ids, p, 0, ivec2(dx, dy)).r
#define TAP(dx, dy) tap(ID(dx, dy))

void main() {
    p = ivec2(gl_FragCoord.xy);
    if (gl_FragCoord.x >= u_rect.x && gl_FragCoord.y >= u_rect.y && gl_FragCoord.x <= u_rect.z &&
        gl_FragCoord.y <= u_rect.w) {
        c = texelFetch(u_ids, p, 0).r;
        // branch-free test first: all twelve neighbours equal c exactly when their OR and AND both equal c
        int n1 = ID(1, 0), n2 = ID(-1, 0), n3 = ID(0, 1), n4 = ID(0, -1);
        int n5 = ID(2, 0), n6 = ID(-2, 0), n7 = ID(0, 2), n8 = ID(0, -2);
        int n9 = ID(2, 2), n10 = ID(-2, 2), n11 = ID(2, -2), n12 = ID(-2, -2);
        int any_bits = n1 | n2 | n3 | n4 | n5 | n6 | n7 | n8 | n9 | n10 | n11 | n12;
        int all_bits = n1 & n2 & n3 & n4 & n5 & n6 & n7 & n8 & n9 & n10 & n11 & n12;
        if (any_bits != c || all_bits != c) {
            tap(n1); tap(n2); tap(n3); tap(n4); tap(n5); tap(n6);
            tap(n7); tap(n8); tap(n9); tap(n10); tap(n11); tap(n12);
        }
    }
    if (best > 0.0) {
        o_color = vec4(outline, 1.0);
    } else if (u_copy == 1) {
        o_color = vec4(texelFetch(u_scene_color, p, 0).rgb, 1.0);
    } else {
        discard;
    }
}
