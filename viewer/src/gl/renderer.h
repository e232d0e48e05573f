// The viewer's only door to OpenGL: sky, lit grid ground, GPU-skinned meshes, colored lines and
// points, and reading the frame back. GL types stay inside renderer.cc.
#ifndef STRIDE_VIEWER_GL_RENDERER_H_
#define STRIDE_VIEWER_GL_RENDERER_H_

#include <Eigen/Core>
#include <glm/glm.hpp>
#include <memory>
#include <string>
#include <vector>

#include "stride/engine/mannequin.h"

namespace stride::viewer {

struct ColorVertex {
  glm::vec3 position;
  glm::vec4 color;
};

// Loads the OpenGL 3.3 core functions through the window system's loader (glfwGetProcAddress).
using GlProcLoader = void (*(*)(const char*))();
bool LoadGlFunctions(GlProcLoader loader);

class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Compiles the shaders found in `shader_dir`. A pass whose shader is missing or does not compile
  // is switched off and its error (naming the file) is added to `errors`; the rest still draws.
  // Returns true when every pass is available.
  bool Init(const std::string& shader_dir, std::vector<std::string>* errors);
  bool mesh_pass() const;  // false: draw the skeleton instead of the mesh

  // Uploads a skinned mesh into slot 0 (the mannequin), 1 (a mocap clip played beside it), 2
  // (the user's character), 3 and 4 (the crowd's near and far mannequins). Joint indices address
  // DrawSkinned's matrices (128 at most).
  void SetMesh(int slot, const SkinnedMesh& mesh);

  // Clears the window and sets the 3D view's rectangle (x, y from the bottom-left, pixels).
  void BeginFrame(int width, int height, int vx, int vy, int vw, int vh);
  // Back to the whole window (for the UI).
  void EndScene(int width, int height);
  void DrawSky();
  void DrawGround(const glm::mat4& view_proj, const glm::vec3& eye, const glm::vec3& shadow);
  void DrawSkinned(int slot, const glm::mat4& view_proj, const glm::vec3& eye,
                   const Eigen::Matrix4f* joints, int joint_count, const glm::vec3& color);
  // `instances` characters of mesh `slot` in one instanced draw: `joints` holds each one's
  // `joints_per_instance` skinning matrices in turn; joint 0's (3, 0) entry carries the
  // character's number (it tints it; the shader puts the 0 back). False when the crowd pass is
  // off (its shader did not compile).
  bool DrawCrowd(int slot, const glm::mat4& view_proj, const glm::vec3& eye,
                 const Eigen::Matrix4f* joints, int instances, int joints_per_instance,
                 const glm::vec3& color);
  bool crowd_pass() const;
  void DrawLines(const std::vector<ColorVertex>& vertices, const glm::mat4& view_proj,
                 bool depth_test);
  void DrawPoints(const std::vector<ColorVertex>& vertices, const glm::mat4& view_proj, float size);
  // Times this frame's draws set the fixed-function state: once per run of draws of one pass
  // (sky, ground, meshes, lines, points), not once per draw.
  int state_changes() const;
  int draws() const;  // this frame's draw calls of the 3D view
  // Waits until the GPU has drawn everything submitted (for timings).
  void Finish();
  // The back buffer as RGB rows, top row first.
  void ReadPixels(int width, int height, std::vector<unsigned char>* rgb);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_GL_RENDERER_H_
