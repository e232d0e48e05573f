#version 330 core
// Lit ground with a 1 m grid (major lines every 5 m), anti-aliased with screen-space derivatives,
// fading into the distance; a soft blob shadow under the character.
in vec3 v_world;
uniform vec3 u_eye;
uniform vec3 u_shadow;  // x, z of the pelvis; radius
out vec4 frag_color;

float grid_line(vec2 p, float spacing, float width) {
  vec2 g = abs(fract(p / spacing - 0.5) - 0.5) * spacing;
  vec2 w = fwidth(p) * width;
  vec2 a = 1.0 - smoothstep(vec2(0.0), w, g);
  return max(a.x, a.y);
}

void main() {
  vec2 p = v_world.xz;
  vec3 base = vec3(0.62, 0.60, 0.55);
  float minor = grid_line(p, 1.0, 1.2);
  float major = grid_line(p, 5.0, 2.0);
  vec3 c = mix(base, vec3(0.38, 0.37, 0.34), max(minor * 0.6, major));
  float d = length(p - u_shadow.xy) / u_shadow.z;
  c *= 1.0 - 0.45 * exp(-d * d * 2.0);
  float dist = length(u_eye - v_world);
  vec3 fog = vec3(0.80, 0.80, 0.78);
  c = mix(c, fog, smoothstep(25.0, 70.0, dist));
  frag_color = vec4(c, 1.0);
}
