#version 330 core
// One triangle covering the viewport, made from gl_VertexID (no vertex buffer).
out vec2 v_ndc;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
    v_ndc = p;
    gl_Position = vec4(p, 1.0, 1.0);  // at the far plane: drawn last, only where nothing else is
}
