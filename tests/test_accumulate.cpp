// The reprojection-accumulate stage: convergence, reject masks against
// analytic geometry, and resets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "render_helpers.h"
#include "shared.h"

namespace ag::test {
namespace {

// Diffuse and specular objects under a gradient sky: bounded radiance, so
// error statistics are stable at small sizes.
const char* kSoftScene = R"({
  "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
  "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "r": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}},
                "m": {"metal": {"albedo": [0.8, 0.8, 0.8], "fuzz": 0.2}}},
  "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"},
              {"type": "sphere", "center": [-0.6, 0.5, 0], "radius": 0.5, "material": "r"},
              {"type": "sphere", "center": [0.6, 0.5, 0], "radius": 0.5, "material": "m"}],
  "sky": {"type": "gradient", "horizon": [1.0, 0.9, 0.8], "zenith": [0.2, 0.4, 1.0]}
})";

// A wall facing the camera and spheres in front of it: no grazing surfaces, so
// rejections come from geometry alone.
const char* kWallScene = R"({
  "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "vfov": 40},
  "materials": {"w": {"diffuse": {"albedo": [0.6, 0.6, 0.6]}}, "r": {"diffuse": {"albedo": [0.7, 0.3, 0.2]}}},
  "objects": [{"type": "plane", "normal": [0, 0, 1], "offset": -4, "material": "w"},
              {"type": "sphere", "center": [0.2, 0.1, 1.0], "radius": 0.6, "material": "r"},
              {"type": "sphere", "center": [-1.1, -0.4, 0.0], "radius": 0.4, "material": "r"}],
  "sky": {"type": "constant", "radiance": [1, 1, 1]}
})";

RenderSettings settings(uint32_t w, uint32_t h, uint32_t mode, float alpha) { return make_settings(w, h, 1, 8, mode, alpha); }

double rejected_fraction(const FrameImages& img) {
  size_t n = 0;
  for (uint32_t m : img.mask) n += (m & gpu::kMaskAccepted) == 0;
  return double(n) / double(img.mask.size());
}

TEST(Accumulate, StaticAutoAlphaConvergesAsOneOverN) {
  Scene scene = parse_scene(kSoftScene, "soft.json");
  RenderSettings s = settings(64, 36, gpu::kAccumReproject, 0.0f);
  FrameImages ref = reference(scene, s, pose_from(scene.camera), 4096);
  std::map<uint32_t, double> err;
  std::map<uint32_t, FrameImages> acc;
  render_sequence(scene, s, parse_camera_path("static"), 64, {3, 15, 63}, [&](uint32_t f, const FrameImages& img) {
    err[f + 1] = rel_mse(img.colour, ref.colour);
    acc[f + 1] = img;
  });
  // relMSE ~ 1/N: each quadrupling of N divides it by 4, within a factor 1.5.
  EXPECT_GT(err[4] / err[16], 4.0 / 1.5);
  EXPECT_LT(err[4] / err[16], 4.0 * 1.5);
  EXPECT_GT(err[16] / err[64], 4.0 / 1.5);
  EXPECT_LT(err[16] / err[64], 4.0 * 1.5);
  // In expectation it is an N-spp render: same error level as 16 spp at once.
  FrameImages spp16 = reference(scene, s, pose_from(scene.camera), 16);
  double e16 = rel_mse(spp16.colour, ref.colour);
  EXPECT_NEAR(err[16] / e16, 1.0, 0.25);
  // The exact running mean: every pixel accumulated 16 frames.
  EXPECT_EQ(acc[16].count[0], 16.0f);
  EXPECT_EQ(acc[16].count.back(), 16.0f);
}

// Project each pixel centre of `now` into `before`: the share that falls
// outside the previous image is what newly enters the view.
double entering_fraction(const CameraPose& before, const CameraPose& now, uint32_t w, uint32_t h) {
  float aspect = float(w) / float(h);
  CameraBasis b_now = camera_basis(now, aspect), b_before = camera_basis(before, aspect);
  glm::mat4 vp = view_projection(b_before);
  size_t n = 0;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      glm::vec3 d = ray_direction(b_now, x + 0.5f, y + 0.5f, float(w), float(h));
      glm::vec2 p;
      bool in = project(vp, glm::vec4(d, 0.0f), float(w), float(h), p) && p.x >= 0 && p.y >= 0 && p.x <= w &&
                p.y <= h;
      n += !in;
    }
  return double(n) / double(w * h);
}

TEST(Accumulate, PanRejectsExactlyWhatEntersTheView) {
  Scene scene = parse_scene(kWallScene, "wall.json");
  RenderSettings s = settings(128, 72, gpu::kAccumReproject, 0.1f);
  CameraPath pan = parse_camera_path("pan:1.5");
  CameraPose base = pose_from(scene.camera);
  render_sequence(scene, s, pan, 6, {2, 5}, [&](uint32_t f, const FrameImages& img) {
    double expected = entering_fraction(pan.pose(base, f - 1), pan.pose(base, f), 128, 72);
    EXPECT_GT(expected, 0.02);
    EXPECT_NEAR(rejected_fraction(img), expected, 0.01) << "frame " << f;
  });
}

// First-hit distance of the wall scene along a ray, in double.
double analytic_distance(const Scene& scene, glm::dvec3 o, glm::dvec3 d) {
  double best = INFINITY;
  for (const auto& sp : scene.spheres) {
    glm::dvec3 f = o - glm::dvec3(sp.center);
    double b = glm::dot(f, d), c = glm::dot(f, f) - double(sp.radius) * sp.radius, disc = b * b - c;
    if (disc >= 0) {
      double t = -b - std::sqrt(disc);
      if (t > 0) best = std::min(best, t);
    }
  }
  for (const auto& pl : scene.planes) {
    double t = (pl.offset - glm::dot(glm::dvec3(pl.normal), o)) / glm::dot(glm::dvec3(pl.normal), d);
    if (t > 0) best = std::min(best, t);
  }
  return best;
}

// The reject test on exact geometry, in double: rebuild the point that sample
// 0 of each pixel of the new frame hit, project it into the old frame, and
// compare its distance from the old camera with the old frame's exact
// distances at its four neighbouring sample positions (interpolated first,
// then tap by tap, as docs/reprojection.md describes).
std::vector<bool> analytic_rejects(const Scene& scene, const CameraPose& before, uint32_t frame_before,
                                   const CameraPose& now, uint32_t frame_now, uint32_t w, uint32_t h,
                                   double threshold) {
  float aspect = float(w) / float(h);
  CameraBasis bn = camera_basis(now, aspect), bb = camera_basis(before, aspect);
  glm::vec2 jn = frame_jitter(0, frame_now), jb = frame_jitter(0, frame_before);
  glm::mat4 vp = view_projection(bb);
  std::vector<bool> rejected(size_t(w) * h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      glm::dvec3 d(ray_direction(bn, x + jn.x, y + jn.y, float(w), float(h)));
      double t = analytic_distance(scene, glm::dvec3(now.position), d);
      glm::dvec3 q = d * t + glm::dvec3(now.position) - glm::dvec3(before.position);
      double expected = glm::length(q);
      glm::vec2 p;
      bool reject = true;
      if (project(vp, glm::vec4(glm::vec3(q), 1.0f), float(w), float(h), p) && p.x >= 0 && p.y >= 0 && p.x <= w &&
          p.y <= h) {
        glm::vec2 c = p - jb;
        glm::vec2 fl = glm::floor(c), fr = c - fl;
        double inv = 0, tap_t[4], tap_w[4];
        for (int k = 0; k < 4; ++k) {
          int tx = std::clamp(int(fl.x) + (k & 1), 0, int(w) - 1);
          int ty = std::clamp(int(fl.y) + (k >> 1), 0, int(h) - 1);
          glm::dvec3 dt(ray_direction(bb, tx + jb.x, ty + jb.y, float(w), float(h)));
          tap_t[k] = analytic_distance(scene, glm::dvec3(before.position), dt);
          tap_w[k] = ((k & 1) ? fr.x : 1 - fr.x) * ((k >> 1) ? fr.y : 1 - fr.y);
          inv += tap_w[k] / tap_t[k];
        }
        bool continuous = std::abs(inv * expected - 1.0) <= threshold;
        double weight = 0;
        for (int k = 0; k < 4; ++k)
          if (continuous || std::abs(tap_t[k] - expected) <= threshold * expected) weight += tap_w[k];
        reject = weight < 1e-3;
      }
      rejected[size_t(y) * w + x] = reject;
    }
  return rejected;
}

TEST(Accumulate, SidewaysDollyMaskMatchesAnalyticDisocclusion) {
  Scene scene = parse_scene(kWallScene, "wall.json");
  const uint32_t w = 160, h = 90;
  RenderSettings s = settings(w, h, gpu::kAccumReproject, 0.1f);
  CameraPath truck = parse_camera_path("truck:0.15");
  CameraPose base = pose_from(scene.camera);
  render_sequence(scene, s, truck, 4, {3}, [&](uint32_t f, const FrameImages& img) {
    auto expected = analytic_rejects(scene, truck.pose(base, f - 1), f - 1, truck.pose(base, f), f, w, h, 0.05);
    size_t both = 0, either = 0, revealed = 0;
    for (size_t i = 0; i < expected.size(); ++i) {
      bool got = (img.mask[i] & gpu::kMaskAccepted) == 0;
      both += got && expected[i];
      either += got || expected[i];
      revealed += expected[i];
    }
    EXPECT_GT(revealed, 200u) << "the move must reveal something";
    EXPECT_GE(double(both) / double(either), 0.9) << "IoU of the reject masks";
  });
}

TEST(Accumulate, OrbitReprojectionBeatsPlainAndNone) {
  Scene scene = parse_scene(kSoftScene, "soft.json");
  const uint32_t w = 96, h = 54;
  CameraPath orbit = parse_camera_path("orbit:2");
  CameraPose base = pose_from(scene.camera);
  std::vector<uint32_t> last10;
  for (uint32_t f = 20; f < 30; ++f) last10.push_back(f);
  std::map<uint32_t, FrameImages> refs;
  for (uint32_t f : last10) refs[f] = reference(scene, settings(w, h, 0, 0.1f), orbit.pose(base, f), 512);
  std::map<uint32_t, double> total;
  for (uint32_t mode : {gpu::kAccumNone, gpu::kAccumPlain, gpu::kAccumReproject})
    render_sequence(scene, settings(w, h, mode, 0.1f), orbit, 30, last10, [&](uint32_t f, const FrameImages& img) {
      total[mode] += rel_mse(img.colour, refs[f].colour);
    });
  EXPECT_LT(total[gpu::kAccumReproject], total[gpu::kAccumPlain]);
  EXPECT_LT(total[gpu::kAccumReproject], total[gpu::kAccumNone]);
}

TEST(Accumulate, CutResetsHistory) {
  Scene scene = parse_scene(kSoftScene, "soft.json");
  // A camera-path file whose fourth pose jumps far away.
  std::vector<CameraPose> poses(5, pose_from(scene.camera));
  for (int i = 3; i < 5; ++i) poses[i].position += glm::vec3(3.0f, 0.0f, 0.0f);
  std::string file = ::testing::TempDir() + "cut-path.json";
  write_camera_path(file, poses);
  render_sequence(scene, settings(32, 18, gpu::kAccumReproject, 0.1f), parse_camera_path(file), 5, {2, 3, 4},
                  [&](uint32_t f, const FrameImages& img) {
                    if (f == 3) {
                      EXPECT_EQ(img.colour, img.raw) << "the frame after the cut is the raw output";
                      for (uint32_t m : img.mask) EXPECT_TRUE(m & gpu::kMaskReset);
                    } else {
                      EXPECT_NE(img.colour, img.raw) << "history is used on frame " << f;
                    }
                  });
}

TEST(Accumulate, ResizeResetsHistory) {
  Scene scene = parse_scene(kSoftScene, "soft.json");
  Renderer r(context(), scene, settings(32, 18, gpu::kAccumReproject, 0.0f));
  for (uint32_t f = 0; f < 4; ++f) r.submit_frame(pose_from(scene.camera), f, false);
  r.resize(40, 24);
  r.submit_frame(pose_from(scene.camera), 4, true);
  r.finish();
  FrameImages img = r.read_back();
  EXPECT_EQ(img.width, 40u);
  EXPECT_EQ(img.colour, img.raw);
  r.submit_frame(pose_from(scene.camera), 5, true);
  r.finish();
  EXPECT_NE(r.read_back().colour, r.read_back().raw) << "and accumulates again after";
}

TEST(Accumulate, NoneRecordsNoAccumulateDispatch) {
  Scene scene = parse_scene(kSoftScene, "soft.json");
  Renderer r(context(), scene, settings(32, 18, gpu::kAccumNone, 0.1f));
  r.submit_frame(pose_from(scene.camera), 0, true);
  FrameStats st = r.finish();
  EXPECT_LT(st.stage_ms[kStageAccumulate], 0.0) << "not recorded";
  EXPECT_LT(st.stage_ms[kStageTonemap], 0.0) << "no PNG wanted: not recorded";
}

}  // namespace
}  // namespace ag::test
