#version 330 core
// A square of ground at the tree's ground height, made from gl_VertexID (triangle strip of 4).
uniform mat4 u_view_proj;
uniform mat4 u_light_view_proj;  // orthographic: light-space positions interpolate exactly across the plane
uniform vec3 u_center;
uniform float u_half;
out vec3 v_world;
out vec3 v_light;  // shadow-map coordinates (0..1)
void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1)) * 2.0 - 1.0;
    v_world = u_center + vec3(corner * u_half, 0.0);
    vec4 l = u_light_view_proj * vec4(v_world, 1.0);
    v_light = l.xyz / l.w * 0.5 + 0.5;
    gl_Position = u_view_proj * vec4(v_world, 1.0);
}
