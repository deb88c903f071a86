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
  float half_w, half_h;  // tan of the half fields of view
  glm::vec3 top_left;    // direction to the image corner at pixel coordinates (0, 0)
  glm::vec3 horizontal;  // spans the image width, left to right
  glm::vec3 vertical;    // spans the image height, top to bottom
};

CameraBasis camera_basis(const CameraPose& pose, float aspect);

// What keeps camera_basis(pose) from being finite and orthonormal, as the key
// to blame: "look_at" (the view direction cannot be normalised) or "up" (the
// right axis cannot); nullptr when it is. Beyond the zero and parallel cases
// the loaders reject first, a length past about 1e19 (or below 1e-19) does it:
// its square overflows (or underflows) single precision.
const char* camera_basis_fault(const CameraPose& pose);

// Unit direction of the ray through continuous pixel coordinates (px, py), the
// top-left corner being (0, 0) and pixel centres at half-integers.
glm::vec3 ray_direction(const CameraBasis& b, float px, float py, float width, float height);

// Camera-relative view-projection: it maps a point q given relative to the
// camera position (q = P - C, w = 1) to clip space with ndc.x = clip.x / clip.w
// in [-1, 1] left to right and ndc.y top to bottom (Vulkan), clip.w = depth
// along the view axis. Leaving the translation out keeps full float precision
// for cameras far from the origin; the reprojection adds C_new - C_old itself.
// A direction (w = 0) projects to where a point at infinity appears.
glm::mat4 view_projection(const CameraBasis& b);

// Pixel coordinates (top-left corner 0) of a camera-relative point or direction;
// false if it is behind the camera.
bool project(const glm::mat4& view_proj, const glm::vec4& q, float width, float height, glm::vec2& pixel);

}  // namespace ag
