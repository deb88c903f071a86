#include "frame_dump.h"

#include <cmath>

#include "io/image_io.h"
#include "shared.h"

namespace ag::cli {

void write_frame_dump(const std::string& path, const FrameImages& img) {
  const size_t n = size_t(img.width) * img.height;
  std::vector<float> mask(n, 0.0f), nan_replaced(n, 0.0f), partial(n, 0.0f), ldr(3 * n);
  for (size_t i = 0; i < img.mask.size(); ++i) {
    mask[i] = (img.mask[i] & gpu::kMaskAccepted) ? 1.0f : 0.0f;
    nan_replaced[i] = (img.mask[i] & gpu::kMaskNanReplaced) ? 1.0f : 0.0f;
    partial[i] = (img.mask[i] & gpu::kMaskPartial) ? 1.0f : 0.0f;
  }
  // 0 accepted, 1 off screen, 2 distance, 3 reset, 4 another chain, 5 chain solve failed,
  // 6 only part of the footprint matched and its colour disagreed with the extra samples
  std::vector<float> reason(n, 0.0f), chain(n, 0.0f), extra(n, 0.0f);
  for (size_t i = 0; i < img.mask.size(); ++i) {
    uint32_t m = img.mask[i];
    reason[i] = (m & gpu::kMaskOffscreen)       ? 1.0f
                : (m & gpu::kMaskDistance)      ? 2.0f
                : (m & gpu::kMaskReset)         ? 3.0f
                : (m & gpu::kMaskChainMismatch) ? 4.0f
                : (m & gpu::kMaskSolveFailed)   ? 5.0f
                : (m & gpu::kMaskAccepted)      ? 0.0f
                : (m & gpu::kMaskPartial)       ? 6.0f
                                                : 0.0f;
    chain[i] = (m & gpu::kMaskChain) ? 1.0f : 0.0f;
    extra[i] = float((m >> gpu::kMaskExtraShift) & 255u);
  }
  // Where the history was fetched, as an offset from the pixel (NaN where nothing was reprojected).
  std::vector<float> moved(2 * n, std::nanf("")), solver(2 * n, 0.0f);
  if (!img.history_position.empty())
    for (size_t i = 0; i < n; ++i) {
      const float* p = &img.history_position[4 * i];
      if (p[0] < 0.0f) continue;
      moved[2 * i] = p[0] - (float(i % img.width) + 0.5f);
      moved[2 * i + 1] = p[1] - (float(i / img.width) + 0.5f);
      solver[2 * i] = std::max(p[2], 0.0f);
      solver[2 * i + 1] = std::max(p[3], 0.0f);
    }
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) ldr[3 * i + c] = img.ldr.empty() ? 0.0f : img.ldr[4 * i + c] / 255.0f;
  std::vector<io::ExrLayer> layers = {
      {"raw", {"R", "G", "B"}, img.raw.data(), 4},
      {"distance", {"Z"}, img.distance.data(), 1},
      {"history", {"R", "G", "B", "A"}, img.history.data(), 4},
      {"history_distance", {"Z"}, img.history_distance.data(), 1},
      {"mask", {"Y"}, mask.data(), 1},
      {"reject_reason", {"Y"}, reason.data(), 1},
      {"chain", {"Y"}, chain.data(), 1},
      {"extra_samples", {"Y"}, extra.data(), 1},
      {"partial_footprint", {"Y"}, partial.data(), 1},
      {"reprojected_offset", {"X", "Y"}, moved.data(), 2},
      {"chain_solver", {"iterations", "residual"}, solver.data(), 2},
      {"nan_replaced", {"Y"}, nan_replaced.data(), 1},
      {"accumulated", {"R", "G", "B"}, (img.accumulated.empty() ? img.colour : img.accumulated).data(), 4},
      {"count", {"Y"}, img.count.data(), 1},
      {"tonemapped", {"R", "G", "B"}, ldr.data(), 3},
  };
  if (!img.accumulated.empty()) {
    // The denoise stage: its output, the variance it started from, the
    // history length it saw (the count), and the guide of sample 0.
    layers.push_back({"denoised", {"R", "G", "B"}, img.colour.data(), 4});
    layers.push_back({"variance", {"Y"}, img.variance.data(), 1});
    layers.push_back({"history_length", {"Y"}, img.count.data(), 1});
    layers.push_back({"albedo", {"R", "G", "B"}, img.albedo.data(), 3});
    layers.push_back({"normal", {"X", "Y", "Z"}, img.normal.data(), 3});
    layers.push_back({"guide_depth", {"Z"}, img.guide_depth.data(), 1});
  }
  io::write_exr_layers(path, img.width, img.height, layers);
}

}  // namespace ag::cli
