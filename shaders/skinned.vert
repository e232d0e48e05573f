#version 330 core
// Linear-blend skinning on the GPU: the same sum as engine's SkinVertices.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in ivec4 a_joints;
layout(location = 3) in vec4 a_weights;

uniform mat4 u_view_proj;
uniform mat4 u_joints[128];  // the mannequin uses 23; a character up to 128 (kMaxDrawnJoints)

out vec3 v_normal;
out vec3 v_world;

void main() {
  mat4 skin = a_weights.x * u_joints[a_joints.x] + a_weights.y * u_joints[a_joints.y] +
              a_weights.z * u_joints[a_joints.z] + a_weights.w * u_joints[a_joints.w];
  vec4 world = skin * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = normalize(mat3(skin) * a_normal);
  gl_Position = u_view_proj * world;
}
