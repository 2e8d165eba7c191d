#version 330 core
// Depth only: the shadow map seen from the light (only visible parts are drawn: hidden ones cast no shadow).
layout(location = 0) in vec3 a_position;
uniform mat4 u_light_view_proj;
void main() {
    gl_Position = u_light_view_proj * vec4(a_position, 1.0);
}
