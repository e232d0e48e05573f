// Orbit camera around a target on the ground: orbit (yaw, pitch), pan, zoom, and follow mode.
#ifndef STRIDE_VIEWER_CAMERA_H_
#define STRIDE_VIEWER_CAMERA_H_

#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace stride::viewer {

struct Camera {
  glm::vec3 target{0.0f, 0.9f, 3.0f};
  float yaw = 0.9f;     // radians about +y (0: looking along -z... see Eye)
  float pitch = 0.45f;  // radians above the horizon
  float distance = 9.0f;
  float fov_y = 0.8f;  // radians
  bool follow = false;

  glm::vec3 Eye() const {
    const float c = std::cos(pitch);
    return target + distance * glm::vec3(c * std::sin(yaw), std::sin(pitch), c * std::cos(yaw));
  }
  glm::mat4 View() const { return glm::lookAt(Eye(), target, glm::vec3(0, 1, 0)); }
  glm::mat4 Projection(float aspect) const {
    return glm::perspective(fov_y, std::max(aspect, 1e-3f), 0.05f, 300.0f);
  }
  void Orbit(float dx, float dy) {
    yaw -= dx * 0.008f;
    pitch = std::clamp(pitch + dy * 0.008f, 0.05f, 1.5f);
  }
  void Pan(float dx, float dy, float viewport_height) {
    const float scale = 2.0f * distance * std::tan(0.5f * fov_y) / std::max(viewport_height, 1.0f);
    const glm::vec3 right(std::cos(yaw), 0.0f, -std::sin(yaw));
    const glm::vec3 fwd(-std::sin(yaw), 0.0f, -std::cos(yaw));
    target += (-dx * right + dy * fwd) * scale;
  }
  void Zoom(float wheel) { distance = std::clamp(distance * std::pow(0.88f, wheel), 1.0f, 120.0f); }
};

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_CAMERA_H_
