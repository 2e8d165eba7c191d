#version 330 core
// One triangle covering the viewport, made from gl_VertexID (no vertex buffer). The view ray is worked
// out per vertex: it is linear across the screen, so interpolating it is exact.
uniform mat4 u_inv_view_rot_proj;  // inverse of projection * view without translation
out vec3 v_dir;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
    vec4 q = u_inv_view_rot_proj * vec4(p, 1.0, 1.0);
    v_dir = q.xyz / q.w;
    gl_Position = vec4(p, 1.0, 1.0);
}
