// camera.h: the pinhole camera. A pose (position, look-at, up, vertical field of
// view) gives the ray basis the raytrace shader uses, and the view-projection
// matrices the reprojection stage uses. Both come from the same basis, so a ray
// through pixel (x, y) and the projection of its hit point agree.
#pragma once

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace ag {

struct CameraPose {
  glm::vec3 position{0, 0, 1};
  glm::vec3 look_at{0, 0, 0};
  glm::vec3 up{0, 1, 0};
  float vfov_deg = 40.0f;
};

inline CameraPose pose_from(const CameraDesc& d) { return {d.position, d.look_at, d.up, d.vfov_deg}; }

// Orthonormal basis, right-handed: forward x up = right.
struct CameraBasis {
  glm::vec3 origin, forward, right, up;
  glm::vec3 top_left;    // direction to the image corner at pixel coordinates (0, 0)
  glm::vec3 horizontal;  // spans the image width, left to right
  glm::vec3 vertical;    // spans the image height, top to bottom
};

CameraBasis camera_basis(const CameraPose& pose, float aspect);

// Unit direction of the ray through continuous pixel coordinates (px, py), the
// top-left corner being (0, 0) and pixel centres at half-integers.
glm::vec3 ray_direction(const CameraBasis& b, float px, float py, float width, float height);

}  // namespace ag
