#include "gl/renderer.h"

#include <glad/gl.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>
#include <utility>

namespace stride::viewer {

namespace {

#ifndef NDEBUG
#define GL_CHECK(what)                                                          \
  do {                                                                          \
    for (GLenum e = glGetError(); e != GL_NO_ERROR; e = glGetError())           \
      std::fprintf(stderr, "stride-viewer: GL error 0x%x after %s\n", e, what); \
  } while (0)
#else
#define GL_CHECK(what) \
  do {                 \
  } while (0)
#endif

// Move-only owners of GL names (glDelete* ignores 0).
class Buffer {
 public:
  Buffer() { glGenBuffers(1, &id_); }
  ~Buffer() { glDeleteBuffers(1, &id_); }
  Buffer(Buffer&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  Buffer& operator=(Buffer&& o) noexcept {
    std::swap(id_, o.id_);
    return *this;
  }
  Buffer(const Buffer&) = delete;
  GLuint id() const { return id_; }

 private:
  GLuint id_ = 0;
};

class VertexArray {
 public:
  VertexArray() { glGenVertexArrays(1, &id_); }
  ~VertexArray() { glDeleteVertexArrays(1, &id_); }
  VertexArray(VertexArray&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  VertexArray(const VertexArray&) = delete;
  GLuint id() const { return id_; }

 private:
  GLuint id_ = 0;
};

class Program {
 public:
  Program() = default;
  ~Program() { glDeleteProgram(id_); }
  Program(const Program&) = delete;
  Program& operator=(Program&& o) noexcept {
    std::swap(id_, o.id_);
    return *this;
  }
  GLuint id() const { return id_; }
  bool ok() const { return id_ != 0; }
  GLint Uniform(const char* name) const { return glGetUniformLocation(id_, name); }

  // Compiles `dir/name.vert` and `dir/name.frag`; on failure says which file and why.
  bool Load(const std::string& dir, const std::string& name, std::string* error) {
    GLuint shaders[2] = {0, 0};
    const char* ext[2] = {".vert", ".frag"};
    const GLenum kind[2] = {GL_VERTEX_SHADER, GL_FRAGMENT_SHADER};
    for (int i = 0; i < 2; ++i) {
      const std::string file = dir + "/" + name + ext[i];
      std::ifstream in(file);
      if (!in) {
        *error = file + ": cannot read the shader file";
        Free(shaders);
        return false;
      }
      std::stringstream text;
      text << in.rdbuf();
      const std::string src = text.str();
      const char* p = src.c_str();
      shaders[i] = glCreateShader(kind[i]);
      glShaderSource(shaders[i], 1, &p, nullptr);
      glCompileShader(shaders[i]);
      GLint ok = 0;
      glGetShaderiv(shaders[i], GL_COMPILE_STATUS, &ok);
      if (!ok) {
        char log[2048] = {0};
        glGetShaderInfoLog(shaders[i], sizeof log, nullptr, log);
        *error = file + ": does not compile: " + log;
        Free(shaders);
        return false;
      }
    }
    GLuint prog = glCreateProgram();
    glAttachShader(prog, shaders[0]);
    glAttachShader(prog, shaders[1]);
    glLinkProgram(prog);
    Free(shaders);
    GLint ok = 0;
    glGetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[2048] = {0};
      glGetProgramInfoLog(prog, sizeof log, nullptr, log);
      *error = dir + "/" + name + ".{vert,frag}: do not link: " + log;
      glDeleteProgram(prog);
      return false;
    }
    glDeleteProgram(id_);
    id_ = prog;
    return true;
  }

 private:
  static void Free(GLuint s[2]) {
    for (int i = 0; i < 2; ++i) glDeleteShader(s[i]);
  }
  GLuint id_ = 0;
};

struct GpuMesh {
  VertexArray vao;
  Buffer vbo, ibo;
  GLsizei count = 0;
};

}  // namespace

struct Renderer::Impl {
  Program skinned, ground, color, sky, crowd;
  GpuMesh meshes[5];
  // The crowd's joint matrices, read through a buffer texture each. A ring of them: a draw writes
  // the next one, so that it never waits for the GPU to finish reading one an earlier draw (of
  // this frame or the last) still uses.
  static constexpr int kJointRing = 4;
  Buffer joint_buffers[kJointRing];
  GLuint joint_textures[kJointRing] = {0, 0, 0, 0};
  int joint_next = 0;
  ~Impl() { glDeleteTextures(kJointRing, joint_textures); }
  VertexArray ground_vao, color_vao, empty_vao;
  Buffer ground_vbo, color_vbo;
  // The fixed-function state of a pass, set once when a draw of another pass follows (not by
  // every draw): the sky (no depth), the ground (depth, both faces), lit closed meshes (the
  // walker, the clip, the crowd: depth, back faces culled), lines over or in the scene (blended),
  // points on top. kNone after BeginFrame (the UI changed it all).
  enum class State { kNone, kSky, kGround, kMesh, kLinesDepth, kLinesOver, kPoints };
  State state = State::kNone;
  int state_changes = 0, draws = 0;  // this frame
  void Use(State want) {
    ++draws;
    if (want == state) return;
    state = want;
    ++state_changes;
    const bool depth = want == State::kGround || want == State::kMesh || want == State::kLinesDepth;
    depth ? glEnable(GL_DEPTH_TEST) : glDisable(GL_DEPTH_TEST);
    glDepthFunc(want == State::kLinesDepth ? GL_LEQUAL : GL_LESS);
    if (want == State::kMesh) {
      glEnable(GL_CULL_FACE);
      glCullFace(GL_BACK);
      glFrontFace(GL_CCW);
    } else {
      glDisable(GL_CULL_FACE);
    }
    const bool blend =
        want == State::kLinesDepth || want == State::kLinesOver || want == State::kPoints;
    if (blend) {
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    } else {
      glDisable(GL_BLEND);
    }
    if (want == State::kPoints) glEnable(GL_PROGRAM_POINT_SIZE);
  }
};

bool LoadGlFunctions(GlProcLoader loader) {
  return gladLoadGL(reinterpret_cast<GLADloadfunc>(loader)) != 0;
}

void Renderer::Finish() { glFinish(); }

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;

bool Renderer::Init(const std::string& dir, std::vector<std::string>* errors) {
  bool all = true;
  std::pair<Program*, const char*> passes[] = {{&impl_->skinned, "skinned"},
                                               {&impl_->ground, "ground"},
                                               {&impl_->color, "color"},
                                               {&impl_->sky, "sky"},
                                               {&impl_->crowd, "crowd"}};
  for (auto& [prog, name] : passes) {
    std::string err;
    if (!prog->Load(dir, name, &err)) {
      errors->push_back(err);
      all = false;
    }
  }
  // Ground quad, 400 m across.
  const float s = 200.0f;
  const float quad[] = {-s, 0, -s, s, 0, -s, s, 0, s, -s, 0, -s, s, 0, s, -s, 0, s};
  glBindVertexArray(impl_->ground_vao.id());
  glBindBuffer(GL_ARRAY_BUFFER, impl_->ground_vbo.id());
  glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
  glBindVertexArray(impl_->color_vao.id());
  glBindBuffer(GL_ARRAY_BUFFER, impl_->color_vbo.id());
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(ColorVertex), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(ColorVertex),
                        reinterpret_cast<void*>(sizeof(glm::vec3)));
  glBindVertexArray(0);
  glGenTextures(Impl::kJointRing, impl_->joint_textures);
  for (int i = 0; i < Impl::kJointRing; ++i) {
    glBindTexture(GL_TEXTURE_BUFFER, impl_->joint_textures[i]);
    glBindBuffer(GL_TEXTURE_BUFFER, impl_->joint_buffers[i].id());
    glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, impl_->joint_buffers[i].id());
  }
  glBindTexture(GL_TEXTURE_BUFFER, 0);
  GL_CHECK("Renderer::Init");
  return all;
}

bool Renderer::mesh_pass() const { return impl_->skinned.ok(); }

bool Renderer::crowd_pass() const { return impl_->crowd.ok(); }

bool Renderer::DrawCrowd(int slot, const glm::mat4& vp, const glm::vec3& eye,
                         const Eigen::Matrix4f* joints, int instances, int joints_per_instance,
                         const glm::vec3& color) {
  const GpuMesh& g = impl_->meshes[std::clamp(slot, 0, 4)];
  if (!impl_->crowd.ok()) return false;
  if (g.count == 0 || instances <= 0 || joints_per_instance <= 0) return true;
  // The matrices of this draw, into the ring's next buffer.
  const int ring = impl_->joint_next;
  impl_->joint_next = (ring + 1) % Impl::kJointRing;
  const GLsizeiptr bytes =
      static_cast<GLsizeiptr>(instances) * joints_per_instance * sizeof(Eigen::Matrix4f);
  glBindBuffer(GL_TEXTURE_BUFFER, impl_->joint_buffers[ring].id());
  glBufferData(GL_TEXTURE_BUFFER, bytes, joints[0].data(), GL_STREAM_DRAW);
  impl_->Use(Impl::State::kMesh);
  glUseProgram(impl_->crowd.id());
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_BUFFER, impl_->joint_textures[ring]);
  glUniform1i(impl_->crowd.Uniform("u_joint_tex"), 0);
  glUniform1i(impl_->crowd.Uniform("u_joints_per_instance"), joints_per_instance);
  glUniformMatrix4fv(impl_->crowd.Uniform("u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniform3fv(impl_->crowd.Uniform("u_color"), 1, glm::value_ptr(color));
  glUniform3fv(impl_->crowd.Uniform("u_eye"), 1, glm::value_ptr(eye));
  glBindVertexArray(g.vao.id());
  glDrawElementsInstanced(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr, instances);
  glBindTexture(GL_TEXTURE_BUFFER, 0);
  GL_CHECK("DrawCrowd");
  return true;
}

void Renderer::SetMesh(int slot, const SkinnedMesh& mesh) {
  GpuMesh& g = impl_->meshes[std::clamp(slot, 0, 4)];
  struct Vertex {
    float p[3], n[3];
    int j[4];
    float w[4];
  };
  std::vector<Vertex> v(mesh.vertices());
  for (int i = 0; i < mesh.vertices(); ++i) {
    for (int k = 0; k < 3; ++k) {
      v[i].p[k] = mesh.positions[i][k];
      v[i].n[k] = mesh.normals[i][k];
    }
    for (int k = 0; k < 4; ++k) {
      v[i].j[k] = mesh.joints[i][k];
      v[i].w[k] = mesh.weights[i][k];
    }
  }
  glBindVertexArray(g.vao.id());
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo.id());
  glBufferData(GL_ARRAY_BUFFER, v.size() * sizeof(Vertex), v.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo.id());
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, mesh.indices.size() * sizeof(uint32_t), mesh.indices.data(),
               GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                        reinterpret_cast<void*>(offsetof(Vertex, p)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                        reinterpret_cast<void*>(offsetof(Vertex, n)));
  glEnableVertexAttribArray(2);
  glVertexAttribIPointer(2, 4, GL_INT, sizeof(Vertex),
                         reinterpret_cast<void*>(offsetof(Vertex, j)));
  glEnableVertexAttribArray(3);
  glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                        reinterpret_cast<void*>(offsetof(Vertex, w)));
  glBindVertexArray(0);
  g.count = static_cast<GLsizei>(mesh.indices.size());
  GL_CHECK("Renderer::SetMesh");
}

void Renderer::BeginFrame(int width, int height, int vx, int vy, int vw, int vh) {
  glViewport(0, 0, width, height);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(0.82f, 0.82f, 0.80f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glViewport(vx, vy, std::max(vw, 1), std::max(vh, 1));
  impl_->state = Impl::State::kNone;
  impl_->state_changes = impl_->draws = 0;
}

int Renderer::state_changes() const { return impl_->state_changes; }
int Renderer::draws() const { return impl_->draws; }

void Renderer::EndScene(int width, int height) { glViewport(0, 0, width, height); }

void Renderer::DrawSky() {
  if (!impl_->sky.ok()) return;
  impl_->Use(Impl::State::kSky);
  glUseProgram(impl_->sky.id());
  glBindVertexArray(impl_->empty_vao.id());
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

void Renderer::DrawGround(const glm::mat4& vp, const glm::vec3& eye, const glm::vec3& shadow) {
  if (!impl_->ground.ok()) return;
  impl_->Use(Impl::State::kGround);
  glUseProgram(impl_->ground.id());
  glUniformMatrix4fv(impl_->ground.Uniform("u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniform3fv(impl_->ground.Uniform("u_eye"), 1, glm::value_ptr(eye));
  glUniform3fv(impl_->ground.Uniform("u_shadow"), 1, glm::value_ptr(shadow));
  glBindVertexArray(impl_->ground_vao.id());
  glDrawArrays(GL_TRIANGLES, 0, 6);
  GL_CHECK("DrawGround");
}

void Renderer::DrawSkinned(int slot, const glm::mat4& vp, const glm::vec3& eye,
                           const Eigen::Matrix4f* joints, int joint_count, const glm::vec3& color) {
  const GpuMesh& g = impl_->meshes[std::clamp(slot, 0, 4)];
  if (!impl_->skinned.ok() || g.count == 0) return;
  impl_->Use(Impl::State::kMesh);
  glUseProgram(impl_->skinned.id());
  glUniformMatrix4fv(impl_->skinned.Uniform("u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniformMatrix4fv(impl_->skinned.Uniform("u_joints[0]"), std::min(joint_count, 128), GL_FALSE,
                     joints[0].data());
  glUniform3fv(impl_->skinned.Uniform("u_color"), 1, glm::value_ptr(color));
  glUniform3fv(impl_->skinned.Uniform("u_eye"), 1, glm::value_ptr(eye));
  glBindVertexArray(g.vao.id());
  glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
  GL_CHECK("DrawSkinned");
}

void Renderer::DrawLines(const std::vector<ColorVertex>& v, const glm::mat4& vp, bool depth) {
  if (!impl_->color.ok() || v.empty()) return;
  impl_->Use(depth ? Impl::State::kLinesDepth : Impl::State::kLinesOver);
  glUseProgram(impl_->color.id());
  glUniformMatrix4fv(impl_->color.Uniform("u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniform1f(impl_->color.Uniform("u_point_size"), 1.0f);
  glBindVertexArray(impl_->color_vao.id());
  glBindBuffer(GL_ARRAY_BUFFER, impl_->color_vbo.id());
  glBufferData(GL_ARRAY_BUFFER, v.size() * sizeof(ColorVertex), v.data(), GL_STREAM_DRAW);
  glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(v.size()));
  GL_CHECK("DrawLines");
}

void Renderer::DrawPoints(const std::vector<ColorVertex>& v, const glm::mat4& vp, float size) {
  if (!impl_->color.ok() || v.empty()) return;
  impl_->Use(Impl::State::kPoints);
  glUseProgram(impl_->color.id());
  glUniformMatrix4fv(impl_->color.Uniform("u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniform1f(impl_->color.Uniform("u_point_size"), size);
  glBindVertexArray(impl_->color_vao.id());
  glBindBuffer(GL_ARRAY_BUFFER, impl_->color_vbo.id());
  glBufferData(GL_ARRAY_BUFFER, v.size() * sizeof(ColorVertex), v.data(), GL_STREAM_DRAW);
  glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(v.size()));
  GL_CHECK("DrawPoints");
}

void Renderer::ReadPixels(int width, int height, std::vector<unsigned char>* rgb) {
  rgb->resize(static_cast<size_t>(width) * height * 3);
  std::vector<unsigned char> raw(rgb->size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, raw.data());
  for (int y = 0; y < height; ++y) {
    std::copy(raw.begin() + static_cast<size_t>(height - 1 - y) * width * 3,
              raw.begin() + static_cast<size_t>(height - y) * width * 3,
              rgb->begin() + static_cast<size_t>(y) * width * 3);
  }
}

}  // namespace stride::viewer
