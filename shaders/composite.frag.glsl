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

#ifndef RADIUS
#define RADIUS 2
#endif
#define ID(dx, dy) texelFetchOffset(u_ids, p, 0, ivec2(dx, dy)).r
// the neighbourhood searched: a cross out to RADIUS pixels plus diagonals (RADIUS is set by the renderer)
#if RADIUS <= 1
#define TAPS(F) F(1, 0) F(-1, 0) F(0, 1) F(0, -1) F(1, 1) F(-1, 1) F(1, -1) F(-1, -1)
#elif RADIUS == 2
#define TAPS(F) F(1, 0) F(-1, 0) F(0, 1) F(0, -1) F(2, 0) F(-2, 0) F(0, 2) F(0, -2) \
                F(2, 2) F(-2, 2) F(2, -2) F(-2, -2)
#else
#define TAPS(F) F(1, 0) F(-1, 0) F(0, 1) F(0, -1) F(2, 0) F(-2, 0) F(0, 2) F(0, -2) \
                F(3, 0) F(-3, 0) F(0, 3) F(0, -3) F(2, 2) F(-2, 2) F(2, -2) F(-2, -2)
#endif
#define ACCUMULATE(dx, dy) { int n_ = ID(dx, dy); any_bits |= n_; all_bits &= n_; }
#define TAP(dx, dy) tap(ID(dx, dy));

void main() {
    p = ivec2(gl_FragCoord.xy);
    c = texelFetch(u_ids, p, 0).r;
    // branch-free test first: all neighbours equal c exactly when their OR and AND both equal c
    int any_bits = c;
    int all_bits = c;
    TAPS(ACCUMULATE)
    bool edge = (any_bits != c || all_bits != c) && gl_FragCoord.x >= u_rect.x && gl_FragCoord.y >= u_rect.y &&
                gl_FragCoord.x <= u_rect.z && gl_FragCoord.y <= u_rect.w;
    if (!edge && u_copy == 0) discard;  // most pixels: a block with no edge in it skips the rest
    if (edge) {
        TAPS(TAP)
    }
    if (best > 0.0) {
        o_color = vec4(outline, 1.0);
    } else if (u_copy == 1) {
        o_color = vec4(texelFetch(u_scene_color, p, 0).rgb, 1.0);
    } else {
        discard;
    }
}
