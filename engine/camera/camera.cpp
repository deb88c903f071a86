#include "camera/camera.h"

#include <cmath>

namespace ag {

CameraBasis camera_basis(const CameraPose& pose, float aspect) {
  CameraBasis b;
  b.origin = pose.position;
  b.forward = glm::normalize(pose.look_at - pose.position);
  b.right = glm::normalize(glm::cross(b.forward, pose.up));
  b.up = glm::cross(b.right, b.forward);
  b.half_h = std::tan(glm::radians(pose.vfov_deg) * 0.5f);
  b.half_w = aspect * b.half_h;
  b.top_left = b.forward - b.half_w * b.right + b.half_h * b.up;
  b.horizontal = 2.0f * b.half_w * b.right;
  b.vertical = -2.0f * b.half_h * b.up;
  return b;
}

const char* camera_basis_fault(const CameraPose& pose) {
  const CameraBasis b = camera_basis(pose, 1.0f);
  auto unit = [](glm::vec3 v) { return std::fabs(glm::length(v) - 1.0f) < 1e-3f; };  // false for NaN
  if (!unit(b.forward)) return "look_at";
  if (!unit(b.right) || !unit(b.up)) return "up";
  return nullptr;
}

glm::vec3 ray_direction(const CameraBasis& b, float px, float py, float width, float height) {
  return glm::normalize(b.top_left + (px / width) * b.horizontal + (py / height) * b.vertical);
}

glm::mat4 view_projection(const CameraBasis& b) {
  // Rows: x = right / half_w, y = -up / half_h (image rows go down), z = w of
  // the input (1 for points, 0 for directions; unused by the reprojection but
  // it keeps the matrix invertible), w = depth along forward.
  glm::mat4 rows(0.0f);
  rows[0] = glm::vec4(b.right / b.half_w, 0.0f);
  rows[1] = glm::vec4(-b.up / b.half_h, 0.0f);
  rows[2] = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  rows[3] = glm::vec4(b.forward, 0.0f);
  return glm::transpose(rows);  // glm is column-major: rows[i] above is row i
}

bool project(const glm::mat4& view_proj, const glm::vec4& q, float width, float height, glm::vec2& pixel) {
  glm::vec4 clip = view_proj * q;
  if (!(clip.w > 0.0f)) return false;
  glm::vec2 ndc = glm::vec2(clip) / clip.w;
  pixel = (ndc * 0.5f + 0.5f) * glm::vec2(width, height);
  return true;
}

}  // namespace ag
