// A fraction of the pixels traced a frame (--trace-fraction): the pattern
// covers every pixel, an untraced pixel keeps its history or takes its traced
// neighbours' mean, and the result converges to the same image.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "render_helpers.h"
#include "shared.h"

namespace ag::test {
namespace {

// Diffuse only (no specular chains, so the raw distances carry no sign) under
// a gradient sky, with silhouettes against the sky and the ground.
const char* kScene = R"({
  "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
  "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "r": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}}},
  "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"},
              {"type": "sphere", "center": [-0.6, 0.5, 0], "radius": 0.5, "material": "r"},
              {"type": "sphere", "center": [0.6, 0.5, 0], "radius": 0.5, "material": "r"}],
  "sky": {"type": "gradient", "horizon": [1.0, 0.9, 0.8], "zenith": [0.2, 0.4, 1.0]}
})";

bool traced(const FrameImages& img, size_t i) { return (img.mask[i] & gpu::kMaskUntraced) == 0; }

RenderSettings fraction_settings(uint32_t w, uint32_t h, uint32_t divisor, float alpha = 0.1f) {
  RenderSettings s = make_settings(w, h, 1, 8, gpu::kAccumReproject, alpha);
  s.trace_divisor = divisor;
  return s;
}

TEST(TraceFraction, EveryPixelIsTracedOnceInEachCycle) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 37, h = 21;  // odd: the grid's last column and row lie half outside
  for (uint32_t divisor : {gpu::kTraceHalf, gpu::kTraceQuarter}) {
    std::vector<uint32_t> frames;
    for (uint32_t f = 0; f < 4 * divisor; ++f) frames.push_back(f);
    std::vector<uint32_t> times(w * h, 0);
    std::map<uint32_t, std::vector<bool>> pattern;
    render_sequence(scene, fraction_settings(w, h, divisor), parse_camera_path("orbit:1"), 4 * divisor, frames,
                    [&](uint32_t f, const FrameImages& img) {
                      size_t n = 0;
                      for (size_t i = 0; i < img.mask.size(); ++i) {
                        n += traced(img, i);
                        times[i] += traced(img, i);
                      }
                      // About 1 / divisor of the pixels (exactly, up to the odd edge).
                      EXPECT_NEAR(double(n) / (w * h), 1.0 / divisor, 0.05) << "frame " << f;
                      // Quarter: the same pixel of every 2x2 block; half: a checkerboard.
                      for (uint32_t y = 0; y + 1 < h; ++y)
                        for (uint32_t x = 0; x + 1 < w; ++x) {
                          bool a = traced(img, y * w + x), right = traced(img, y * w + x + 1),
                               below = traced(img, (y + 1) * w + x);
                          if (divisor == gpu::kTraceHalf) {
                            ASSERT_NE(a, right) << x << "," << y;
                            ASSERT_NE(a, below) << x << "," << y;
                          } else if (x >= 2 && y >= 2) {
                            ASSERT_EQ(a, traced(img, (y - 2) * w + x)) << x << "," << y;
                            ASSERT_EQ(a, traced(img, y * w + x - 2)) << x << "," << y;
                          }
                        }
                      // After each cycle every pixel was traced once per cycle so far.
                      if ((f + 1) % divisor == 0)
                        for (size_t i = 0; i < times.size(); ++i)
                          ASSERT_EQ(times[i], (f + 1) / divisor) << "pixel " << i << " frame " << f;
                    });
  }
}

// On the first frame (no history) an untraced pixel is the mean of its traced
// neighbours at its own distance (the geometry pass's first hit), or of all of
// them where none is: a CPU twin of the rule.
TEST(TraceFraction, LostHistoryTakesTheNeighboursMean) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 48, h = 27;
  for (uint32_t divisor : {gpu::kTraceHalf, gpu::kTraceQuarter}) {
    RenderSettings s = fraction_settings(w, h, divisor);
    s.extra_spp = 0;  // the neighbours' mean as it is
    render_sequence(scene, s, parse_camera_path("static"), 1, {0}, [&](uint32_t, const FrameImages& img) {
      size_t checked = 0, alone = 0;
      for (int y = 0; y < int(h); ++y)
        for (int x = 0; x < int(w); ++x) {
          const size_t i = size_t(y) * w + x;
          if (traced(img, i)) continue;
          ASSERT_TRUE(img.mask[i] & gpu::kMaskSpatial) << x << "," << y;
          ASSERT_EQ(img.count[i], 0.25f);
          // The traced neighbours: those of the 8 around it the mask says were traced,
          // weighted by exp(-(x^2 - x_min^2)), x their distance's difference in thresholds.
          const float t0 = img.distance[i];
          std::vector<std::pair<double, size_t>> nb;  // (x, pixel)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              int qx = x + dx, qy = y + dy;
              if (!(dx || dy) || qx < 0 || qy < 0 || qx >= int(w) || qy >= int(h)) continue;
              const size_t q = size_t(qy) * w + qx;
              if (!traced(img, q)) continue;
              const float t = img.distance[q];
              double mismatch = (std::isinf(t0) || std::isinf(t))
                                    ? (std::isinf(t0) && std::isinf(t) ? 0.0 : INFINITY)
                                    : std::fabs(double(t) - t0) / (double(s.reject_threshold) * t0);
              nb.push_back({mismatch, q});
            }
          ASSERT_FALSE(nb.empty());
          double x_min = INFINITY;
          for (const auto& [m, q] : nb) x_min = std::min(x_min, m);
          alone += std::isinf(x_min);
          double sum[3] = {0, 0, 0}, weights = 0;
          for (const auto& [m, q] : nb) {
            double wgt = std::isinf(x_min) ? 1.0 : std::isinf(m) ? 0.0 : std::exp(-(m * m - x_min * x_min));
            for (int c = 0; c < 3; ++c) sum[c] += wgt * img.raw[4 * q + c];
            weights += wgt;
          }
          for (int c = 0; c < 3; ++c) {
            const double want = sum[c] / weights;
            ASSERT_NEAR(img.colour[4 * i + c], want, 1e-4 * (1.0 + want)) << x << "," << y << " c" << c;
          }
          ++checked;
        }
      EXPECT_GT(checked, (w * h) / 3);
      EXPECT_LT(alone, checked / 20) << "most untraced pixels have a neighbour on a surface like theirs";
    });
  }
}

// The geometry pass gives an untraced pixel sample 0's first hit and, with
// the denoise stage, its guide (what the filter's edge tests read): exactly
// those of tracing every pixel.
TEST(TraceFraction, UntracedPixelsHaveTheirOwnDistanceAndGuide) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 48, h = 27;
  std::map<uint32_t, FrameImages> got;
  for (uint32_t divisor : {gpu::kTraceAll, gpu::kTraceQuarter}) {
    RenderSettings s = fraction_settings(w, h, divisor);
    s.denoise = gpu::kDenoiseSvgf;
    render_sequence(scene, s, parse_camera_path("orbit:1"), 3, {2},
                    [&](uint32_t, const FrameImages& img) { got[divisor] = img; });
  }
  const FrameImages &all = got[gpu::kTraceAll], &quarter = got[gpu::kTraceQuarter];
  ASSERT_EQ(quarter.guide_depth.size(), size_t(w) * h);
  size_t untraced = 0;
  for (size_t i = 0; i < size_t(w) * h; ++i) untraced += !traced(quarter, i);
  EXPECT_NEAR(double(untraced), 0.75 * w * h, w);
  EXPECT_EQ(quarter.distance, all.distance);
  EXPECT_EQ(quarter.guide_depth, all.guide_depth);
  EXPECT_EQ(quarter.albedo, all.albedo);
  EXPECT_EQ(quarter.normal, all.normal);
}

// Non-finite samples (injected at 2 of every 17 pixels) reach neither the
// history nor the output when a quarter of the pixels is traced: an untraced
// pixel's spatial estimate takes only its neighbours' finite colours.
TEST(TraceFraction, NonFiniteSamplesStayOut) {
  Scene scene = parse_scene(kScene, "scene.json");
  RenderSettings s = fraction_settings(40, 24, gpu::kTraceQuarter);
  s.inject_nonfinite = true;
  size_t frames = 0;
  render_sequence(scene, s, parse_camera_path("orbit:2"), 8, {0, 1, 7}, [&](uint32_t f, const FrameImages& img) {
    for (size_t i = 0; i < img.colour.size(); ++i) ASSERT_TRUE(std::isfinite(img.colour[i])) << "frame " << f << " " << i;
    for (float c : img.count) ASSERT_TRUE(std::isfinite(c) && c >= 0.0f);
    ++frames;
  });
  EXPECT_EQ(frames, 3u);
}

// A still camera: an untraced pixel keeps its history exactly, and a traced
// one blends its new sample in.
TEST(TraceFraction, StillCameraKeepsTheUntracedHistory) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 40, h = 24;
  std::map<uint32_t, FrameImages> got;
  render_sequence(scene, fraction_settings(w, h, gpu::kTraceQuarter, 0.0f), parse_camera_path("static"), 12, {10, 11},
                  [&](uint32_t f, const FrameImages& img) { got[f] = img; });
  size_t kept = 0, blended = 0;
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    if (traced(got[11], i)) {
      EXPECT_EQ(got[11].count[i], got[10].count[i] + 1.0f);
      ++blended;
    } else {
      for (int c = 0; c < 4; ++c) ASSERT_EQ(got[11].colour[4 * i + c], got[10].colour[4 * i + c]) << i;
      ASSERT_EQ(got[11].count[i], got[10].count[i]);
      ++kept;
    }
  }
  EXPECT_EQ(kept, 3 * blended);
}

// Still, the running mean (alpha auto) of a quarter of the pixels a frame
// converges like tracing every pixel with a quarter of the frames.
TEST(TraceFraction, ConvergesLikeFullTracingWithAQuarterOfTheFrames) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 64, h = 36;
  RenderSettings full = fraction_settings(w, h, gpu::kTraceAll, 0.0f);
  FrameImages ref = reference(scene, full, pose_from(scene.camera), 4096);
  double err_full = 0, err_quarter = 0;
  render_sequence(scene, full, parse_camera_path("static"), 32, {31},
                  [&](uint32_t, const FrameImages& img) { err_full = rel_mse(img.colour, ref.colour); });
  render_sequence(scene, fraction_settings(w, h, gpu::kTraceQuarter, 0.0f), parse_camera_path("static"), 128, {127},
                  [&](uint32_t, const FrameImages& img) {
                    err_quarter = rel_mse(img.colour, ref.colour);
                    // Every pixel traced 32 times: 32 frames less the first frame's spatial estimate's quarter.
                    for (float c : img.count) ASSERT_NEAR(c, 32.0f, 0.25f + 1e-4f);
                  });
  EXPECT_GT(err_full, 0.0);
  EXPECT_NEAR(err_quarter / err_full, 1.0, 0.3);
}

// In motion, at equal frames: a quarter of the rays reprojected beats tracing
// every pixel without accumulation, and stays within a small factor of tracing them all.
TEST(TraceFraction, OrbitErrorStaysNearFullTracing) {
  Scene scene = parse_scene(kScene, "scene.json");
  const uint32_t w = 96, h = 54;
  CameraPath orbit = parse_camera_path("orbit:2");
  CameraPose base = pose_from(scene.camera);
  std::vector<uint32_t> last8;
  for (uint32_t f = 22; f < 30; ++f) last8.push_back(f);
  std::map<uint32_t, FrameImages> refs;
  for (uint32_t f : last8) refs[f] = reference(scene, make_settings(w, h, 1, 8), orbit.pose(base, f), 512);
  std::map<std::string, double> err;
  auto run = [&](const std::string& name, RenderSettings s) {
    render_sequence(scene, s, orbit, 30, last8,
                    [&](uint32_t f, const FrameImages& img) { err[name] += rel_mse(img.colour, refs[f].colour) / 8; });
  };
  run("none", make_settings(w, h, 1, 8, gpu::kAccumNone));
  run("full", fraction_settings(w, h, gpu::kTraceAll));
  run("half", fraction_settings(w, h, gpu::kTraceHalf));
  run("quarter", fraction_settings(w, h, gpu::kTraceQuarter));
  for (const auto& [name, e] : err) std::printf("%s relMSE %.4f\n", name.c_str(), e);
  EXPECT_LT(err["quarter"], 0.5 * err["none"]);
  EXPECT_LT(err["half"], 0.5 * err["none"]);
  EXPECT_LT(err["half"], 1.5 * err["full"]);
  EXPECT_LT(err["quarter"], 2.0 * err["full"]);
}

}  // namespace
}  // namespace ag::test
