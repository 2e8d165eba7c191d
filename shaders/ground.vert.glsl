#version 330 core
// A rectangle of ground at the tree's ground height, made from gl_VertexID (triangle strip of 4): the whole
// ground square, or the part of it the tree's shadow can fall on (drawn first, with the shadow lookups).
uniform mat4 u_view_proj;
uniform mat4 u_light_view_proj;  // orthographic: light-space positions interpolate exactly across the plane
uniform vec3 u_center;           // ground centre (its z is the ground height)
uniform float u_half;            // half the square's side, metres
uniform vec4 u_rect;             // (x0, y0, x1, y1) metres: the rectangle drawn
out vec2 v_rim;    // offset from the centre in units of u_half (the rim fades by its length)
out vec3 v_light;  // shadow-map coordinates (0..1)
void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
    vec3 world = vec3(mix(u_rect.xy, u_rect.zw, corner), u_center.z);
    v_rim = (world.xy - u_center.xy) / u_half;
    vec4 l = u_light_view_proj * vec4(world, 1.0);
    v_light = l.xyz / l.w * 0.5 + 0.5;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
