#include "camera/camera.h"

#include <cmath>

namespace ag {

CameraBasis camera_basis(const CameraPose& pose, float aspect) {
  CameraBasis b;
  b.origin = pose.position;
  b.forward = glm::normalize(pose.look_at - pose.position);
  b.right = glm::normalize(glm::cross(b.forward, pose.up));
  b.up = glm::cross(b.right, b.forward);
  float half_h = std::tan(glm::radians(pose.vfov_deg) * 0.5f);
  float half_w = aspect * half_h;
  b.top_left = b.forward - half_w * b.right + half_h * b.up;
  b.horizontal = 2.0f * half_w * b.right;
  b.vertical = -2.0f * half_h * b.up;
  return b;
}

glm::vec3 ray_direction(const CameraBasis& b, float px, float py, float width, float height) {
  return glm::normalize(b.top_left + (px / width) * b.horizontal + (py / height) * b.vertical);
}

}  // namespace ag
