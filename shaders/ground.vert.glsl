#version 330 core
// A square of ground at the tree's ground height, made from gl_VertexID (triangle strip of 4).
uniform mat4 u_view_proj;
uniform vec3 u_center;
uniform float u_half;
out vec3 v_world;
void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1)) * 2.0 - 1.0;
    v_world = u_center + vec3(corner * u_half, 0.0);
    gl_Position = u_view_proj * vec4(v_world, 1.0);
}
