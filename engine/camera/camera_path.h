// camera_path.h: the camera pose of each frame of a sequence.
//   static           the scene's camera every frame
//   orbit:DEG        circles the look-at point about the world up axis (+y) by
//                    DEG per frame, counter-clockwise seen from above
//   pan:DEG          turns the camera about its own position (about +y) by DEG
//                    per frame, counter-clockwise seen from above (to the left)
//   dolly:METRES     moves camera and look-at along the view direction
//   truck:METRES     moves camera and look-at along the camera's right axis
//   FILE             a camera-path file (docs/camera-path.md): one pose per frame
#pragma once

#include <string>
#include <vector>

#include "camera/camera.h"

namespace ag {

struct CameraPath {
  enum class Kind { kStatic, kOrbit, kPan, kDolly, kTruck, kFile } kind = Kind::kStatic;
  float amount = 0.0f;             // degrees or metres per frame
  std::vector<CameraPose> poses;   // kFile
  std::string spec;                // as given, for messages and reports
  // kFile: the render settings recorded with the poses (a capture), as the
  // file's "settings" object; flags given on the command line override them.
  struct Recorded {
    uint32_t width = 0, height = 0, spp = 0, max_depth = 0, seed = 0;
    bool has_seed = false;
    std::string accumulate, alpha;
    float exposure = 0;
    bool has_exposure = false;
    std::string denoise;  // "off" or "svgf" (checked by the flags' parser); empty: not recorded
    std::string trace_fraction;  // "1", "0.5" or "0.25" (checked by the flags' parser); empty: not recorded
    std::string denoise_resolution;  // "full" or "half" (checked by the flags' parser); empty: not recorded
  } recorded;

  CameraPose pose(const CameraPose& base, uint32_t frame) const;
  bool is_static() const { return kind == Kind::kStatic || (amount == 0.0f && kind != Kind::kFile); }
};

// Throws InputError naming flag (e.g. "--camera-path") on a bad spec or file.
CameraPath parse_camera_path(const std::string& spec, const std::string& flag = "--camera-path");

// The text of a camera-path file (what parse_camera_path reads from FILE): its
// poses, and its "settings" into recorded. Throws InputError naming path.
std::vector<CameraPose> parse_camera_path_file(const std::string& text, const std::string& path,
                                               CameraPath::Recorded& recorded);

// Writes poses (and, for a capture, the settings) as a camera-path file, atomically.
void write_camera_path(const std::string& path, const std::vector<CameraPose>& poses,
                       const CameraPath::Recorded* settings = nullptr, const std::string& scene = "");

// True when the step from a to b is a cut that should reset history: the
// camera moves by more than threshold times its focus distance in one frame,
// or the field of view changes.
bool is_camera_cut(const CameraPose& a, const CameraPose& b, float threshold);

}  // namespace ag
