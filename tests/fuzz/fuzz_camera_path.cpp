// The camera-path file on arbitrary text: parse_camera_path_file (what
// --camera-path FILE reads), then what a render does with it: the pose of each
// frame, its camera basis, the cut test between frames, and the recorded
// settings through the same parsers as make_job (--accumulate, --alpha).
#include <cstdint>

#include "camera/camera.h"
#include "camera/camera_path.h"
#include "fuzz_common.h"
#include "render_flags.h"

namespace ag {
namespace {

void check_pose(const CameraPose& p, float aspect) { fuzz::check_basis(camera_basis(p, aspect)); }

void run(const std::string& text) {
  CameraPath path;
  path.kind = CameraPath::Kind::kFile;
  path.poses = parse_camera_path_file(text, "fuzz-path.json", path.recorded);
  const CameraPath::Recorded& r = path.recorded;
  AG_FUZZ_CHECK(!path.poses.empty());
  AG_FUZZ_CHECK(r.width <= (1u << 20) && r.height <= (1u << 20) && r.spp <= (1u << 20) && r.max_depth <= 1024);
  AG_FUZZ_CHECK(!r.has_exposure || (std::isfinite(r.exposure) && std::fabs(r.exposure) <= 64.0f));
  const float aspect = r.width && r.height ? float(r.width) / float(r.height) : 16.0f / 9.0f;
  const CameraPose base;
  CameraPose prev = path.pose(base, 0);
  for (uint32_t frame = 0; frame <= path.poses.size(); ++frame) {  // one past the end: the last pose again
    const CameraPose p = path.pose(base, frame);
    AG_FUZZ_CHECK(fuzz::finite(p.position) && fuzz::finite(p.look_at) && fuzz::finite(p.up));
    AG_FUZZ_CHECK(p.vfov_deg > 0.0f && p.vfov_deg < 180.0f);
    check_pose(p, aspect);
    (void)is_camera_cut(prev, p, 0.5f);
    prev = p;
  }
  if (!r.accumulate.empty())
    fuzz::guarded("parse_accumulate", [&] { (void)cli::parse_accumulate("settings.accumulate", r.accumulate); });
  if (!r.alpha.empty()) fuzz::guarded("parse_alpha", [&] { (void)cli::parse_alpha("settings.alpha", r.alpha); });
}

}  // namespace
}  // namespace ag

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ag::fuzz::guarded("parse_camera_path_file", [&] { ag::run(text); });
  return 0;
}
