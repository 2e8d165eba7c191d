#version 330 core
// Every branch contour at once from the part-ID buffer: a pixel within RADIUS pixels of a part that has an
// outline colour (and is not that part) takes that colour; where several outlined parts meet, the highest
// priority wins (hover > current > selected > rank). Three passes (PASS, set by the renderer):
//   0: mark the pixels with a different part within reach (ID taps only; the rest are discarded, and the
//      renderer marks the survivors in the stencil);
//   1: on the marked pixels only (stencil test, no discard here so it runs before shading): the outline
//      colour, alpha 0 where no outlined part is in reach (blended over the scene);
//   2: copy the scene (for a multisampled target, which cannot take a blit).
uniform sampler2D u_scene_color;
uniform isampler2D u_ids;      // part index + 1; 0 for background and ground
uniform sampler2D u_parts;     // row 1: outline (r, g, b, priority), priority 0 = none
out vec4 o_color;

#ifndef RADIUS
#define RADIUS 2
#endif
#ifndef PASS
#define PASS 1
#endif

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
// the neighbourhood searched: a cross out to RADIUS pixels plus diagonals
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
#if PASS == 2
    o_color = vec4(texelFetch(u_scene_color, p, 0).rgb, 1.0);
#else
    c = texelFetch(u_ids, p, 0).r;
#if PASS == 0
    // branch-free: all neighbours equal c exactly when their OR and AND both equal c
    int any_bits = c;
    int all_bits = c;
    TAPS(ACCUMULATE)
    if (any_bits == c && all_bits == c) discard;
    o_color = vec4(0.0);
#else
    TAPS(TAP)
    o_color = vec4(outline, best > 0.0 ? 1.0 : 0.0);
#endif
#endif
}
