#version 330 core
// skinned.frag's lighting, the color varied per character (its number, from crowd.vert).
in vec3 v_normal;
in vec3 v_world;
flat in float v_tint;

uniform vec3 u_color;
uniform vec3 u_eye;

out vec4 frag_color;

void main() {
  // A warm or cool shift and a lightness per character, stable as it walks.
  float a = fract(sin(v_tint * 12.9898 + 1.0) * 43758.5453);
  float b = fract(sin(v_tint * 78.233 + 2.0) * 24634.6345);
  vec3 base = u_color * (0.75 + 0.4 * b) + vec3(0.18, 0.06, -0.14) * (a - 0.5) * 2.0;
  vec3 n = normalize(v_normal);
  vec3 l = normalize(vec3(0.4, 0.85, 0.35));
  vec3 v = normalize(u_eye - v_world);
  float key = max(dot(n, l), 0.0);
  float hemi = 0.5 + 0.5 * n.y;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);
  vec3 h = normalize(l + v);
  float spec = pow(max(dot(n, h), 0.0), 32.0) * 0.15;
  vec3 c = clamp(base, 0.0, 1.0) * (0.25 + 0.45 * hemi + 0.55 * key) + vec3(spec) + 0.12 * rim;
  frag_color = vec4(c, 1.0);
}
