#version 330 core
// Cube-map background: the view ray of each pixel looks up a smooth sky gradient. Drawn into the sky
// image, which the renderer keeps while only the azimuth, distance or target change (the gradient runs
// along world z, so it does not change when the camera turns about z).
in vec3 v_dir;
uniform samplerCube u_sky;
out vec4 o_color;
void main() {
    o_color = vec4(texture(u_sky, v_dir).rgb, 1.0);
}
