#version 330 core
// A crowd in one draw call: linear-blend skinning as skinned.vert, each instance's joint matrices
// read from a buffer texture (four RGBA32F texels, the columns, per matrix; u_joints_per_instance
// matrices per instance). Joint 0's bottom row carries the character's number in its x (a
// skinning matrix's bottom row is 0 0 0 1 otherwise): it tints the character.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in ivec4 a_joints;
layout(location = 3) in vec4 a_weights;

uniform mat4 u_view_proj;
uniform samplerBuffer u_joint_tex;
uniform int u_joints_per_instance;

out vec3 v_normal;
out vec3 v_world;
flat out float v_tint;

mat4 Joint(int j) {
  int base = (gl_InstanceID * u_joints_per_instance + j) * 4;
  mat4 m = mat4(texelFetch(u_joint_tex, base), texelFetch(u_joint_tex, base + 1),
                texelFetch(u_joint_tex, base + 2), texelFetch(u_joint_tex, base + 3));
  m[0][3] = 0.0;  // the character's number (joint 0), and 0 for every other joint
  return m;
}

void main() {
  v_tint = texelFetch(u_joint_tex, gl_InstanceID * u_joints_per_instance * 4).w;
  mat4 skin = a_weights.x * Joint(a_joints.x) + a_weights.y * Joint(a_joints.y) +
              a_weights.z * Joint(a_joints.z) + a_weights.w * Joint(a_joints.w);
  vec4 world = skin * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = normalize(mat3(skin) * a_normal);
  gl_Position = u_view_proj * world;
}
