#version 330 core
// Tree parts in one buffer; a part hidden in the part table (cut, or not selected in Analyze) is clipped away.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in float a_has_uv;
layout(location = 4) in int a_part;
uniform mat4 u_view_proj;
uniform sampler2D u_parts;  // row 0: (visible, -, -, -) per part; row 1: outline (r, g, b, priority)
out vec3 v_world;
out vec3 v_normal;
out vec2 v_ring;  // (cos, sin) of the texture s coordinate, so interpolation does not run backwards at the seam
out float v_t;
out float v_has_uv;
flat out int v_part;
void main() {
    float visible = texelFetch(u_parts, ivec2(a_part, 0), 0).r;
    v_world = a_position;
    v_normal = a_normal;
    float angle = 6.28318530718 * a_uv.x;
    v_ring = vec2(cos(angle), sin(angle));
    v_t = a_uv.y;
    v_has_uv = a_has_uv;
    v_part = a_part;
    gl_Position = visible > 0.5 ? u_view_proj * vec4(a_position, 1.0) : vec4(0.0, 0.0, -2.0, 1.0);
}
