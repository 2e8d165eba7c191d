#version 330 core
// Depth only: the shadow map seen from the light; hidden parts cast no shadow.
layout(location = 0) in vec3 a_position;
layout(location = 4) in int a_part;
uniform mat4 u_light_view_proj;
uniform sampler2D u_parts;
void main() {
    float visible = texelFetch(u_parts, ivec2(a_part, 0), 0).r;
    gl_Position = visible > 0.5 ? u_light_view_proj * vec4(a_position, 1.0) : vec4(0.0, 0.0, -2.0, 1.0);
}
