// The flag-value parsers that take free text, each given the whole input:
// --size (parse_size), --alpha (parse_alpha), --accumulate (parse_accumulate),
// --reproject (parse_reproject), --camera-path specs (parse_camera_path, with
// the pose of a few frames) and --out frame patterns (has_frame_pattern,
// frame_name). What each accepts is checked against what its callers rely on.
#include <cstdint>

#include "camera/camera_path.h"
#include "cli_common.h"
#include "fuzz_common.h"
#include "render_flags.h"
#include "sequence.h"
#include "shared.h"

namespace ag {
namespace {

void run(const std::string& v) {
  fuzz::guarded("parse_size", [&] {
    uint32_t w = 0, h = 0;
    cli::parse_size("--size", v, w, h);
    AG_FUZZ_CHECK(w >= 1 && h >= 1 && w < 1000000000u && h < 1000000000u);
  });
  fuzz::guarded("parse_alpha", [&] {
    const float a = cli::parse_alpha("--alpha", v);
    AG_FUZZ_CHECK(v == "auto" ? a == 0.0f : (a > 0.0f && a <= 1.0f));
  });
  fuzz::guarded("parse_accumulate", [&] {
    const uint32_t mode = cli::parse_accumulate("--accumulate", v);
    AG_FUZZ_CHECK(v == cli::accumulate_name(mode));
  });
  fuzz::guarded("parse_reproject", [&] {
    const uint32_t f = cli::parse_reproject("--reproject", v);
    AG_FUZZ_CHECK((f & ~(gpu::kReprojChain | gpu::kReprojClip | gpu::kReprojClamp | gpu::kReprojNeighbourhood)) == 0);
    AG_FUZZ_CHECK(((f & gpu::kReprojChain) != 0) == (v.rfind("chain", 0) == 0));
  });
  // A spec that is not static or KIND:AMOUNT names a file; with no '/' it can
  // only be one in the current folder, which the fuzzer must not read from
  // anywhere else (a device, a fifo). The file's text has its own target.
  if (v.find('/') == std::string::npos) {
    fuzz::guarded("parse_camera_path", [&] {
      const CameraPath p = parse_camera_path(v);
      if (p.kind == CameraPath::Kind::kFile) return;
      AG_FUZZ_CHECK(std::isfinite(p.amount));
      const CameraPose base{{0.3f, 1.2f, 4.0f}, {0.0f, 0.5f, 0.0f}, {0, 1, 0}, 40.0f};
      for (uint32_t frame : {0u, 1u, 7u}) {
        const CameraPose q = p.pose(base, frame);
        AG_FUZZ_CHECK(q.vfov_deg == base.vfov_deg);
        if (frame == 0) AG_FUZZ_CHECK(fuzz::finite(q.position) && fuzz::finite(q.look_at));
      }
    });
  }
  fuzz::guarded("has_frame_pattern", [&] {
    const bool pattern = cli::has_frame_pattern(v);
    for (uint32_t frame : {0u, 42u, 4294967295u}) {
      const std::string name = cli::frame_name(v, frame);
      if (!pattern) AG_FUZZ_CHECK(name == v);
      AG_FUZZ_CHECK(name.size() <= v.size() + 32);
    }
  });
}

}  // namespace
}  // namespace ag

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ag::run(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
