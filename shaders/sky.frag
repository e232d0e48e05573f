#version 330 core
in vec2 v_uv;
out vec4 frag_color;
void main() {
  vec3 top = vec3(0.86, 0.86, 0.84), bottom = vec3(0.80, 0.80, 0.78);
  frag_color = vec4(mix(bottom, top, clamp(v_uv.y, 0.0, 1.0)), 1.0);
}
