// Light sampling (next-event estimation with multiple importance sampling)
// against the paper's tracer and against the analytic irradiance of a sphere.
#include <gtest/gtest.h>

#include <cmath>

#include "render_helpers.h"

namespace ag::test {
namespace {

FrameImages converged(const Scene& scene, uint32_t w, uint32_t h, uint32_t spp, bool light_sampling) {
  RenderSettings s = make_settings(w, h, spp, 8);
  s.seed = 11;
  s.light_sampling = light_sampling;
  return render_frame(scene, s);
}

// Block means of 8x8 pixels agree within 1 % wherever the image is not black:
// MIS keeps the estimator unbiased, only the noise changes.
void expect_same_converged_image(const Scene& scene) {
  const uint32_t w = 48, h = 24;
  // As many samples on as off: caustics (light through the glass) are found
  // only by following the ray either way, and set the noise.
  FrameImages on = converged(scene, w, h, 32768, true);
  FrameImages off = converged(scene, w, h, 32768, false);
  int blocks = 0;
  double worst = 0;
  for (uint32_t by = 0; by < h / 8; ++by)
    for (uint32_t bx = 0; bx < w / 8; ++bx)
      for (int c = 0; c < 3; ++c) {
        double a = mean_channel(on, c, bx * 8, by * 8, bx * 8 + 8, by * 8 + 8);
        double b = mean_channel(off, c, bx * 8, by * 8, bx * 8 + 8, by * 8 + 8);
        if (b < 1e-3) continue;  // black
        ++blocks;
        worst = std::max(worst, std::abs(a / b - 1));
        EXPECT_NEAR(a / b, 1.0, 0.01) << scene.path << " block " << bx << "," << by << " channel " << c;
      }
  EXPECT_GT(blocks, 30);
  std::cout << "[ measured ] " << scene.path << ": worst 8x8 block difference, light sampling on/off: " << worst
            << std::endl;
}

TEST(LightSampling, ConvergesToThePapersTracerOnThePaperScene) {
  expect_same_converged_image(load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json"));
}

TEST(LightSampling, ConvergesToThePapersTracerWithTwoLights) {
  expect_same_converged_image(load_scene(AFTERGLOW_SOURCE_DIR "/scenes/two-lights.json"));
}

// E = pi L (r/d)^2 below a sphere light straight above; the plane reflects rho/pi.
TEST(LightSampling, LambertianPlaneMatchesTheAnalyticIrradianceOfASphere) {
  const std::string json = R"({
    "camera": {"position": [0, 0.5, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "vfov": 2},
    "materials": {"ground": {"diffuse": {"albedo": [0.8, 0.8, 0.8]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"}],
    "lights": [{"type": "sphere", "center": [0, 2, 0], "radius": 0.5, "radiance": [4, 4, 4]}],
    "sky": {"type": "constant", "radiance": [0, 0, 0]}
  })";
  Scene scene = parse_scene(json, "irradiance.json");
  const double expected = 0.8 * 4.0 * (0.5 / 2.0) * (0.5 / 2.0);
  FrameImages on = converged(scene, 16, 16, 64, true);
  EXPECT_NEAR(mean_channel(on, 0, 0, 0, 16, 16) / expected, 1.0, 0.01);
  FrameImages off = converged(scene, 16, 16, 8192, false);
  EXPECT_NEAR(mean_channel(off, 0, 0, 0, 16, 16) / expected, 1.0, 0.01);
}

// Two lights of unequal size over the same plane: E = pi L (r/d)^2 cos(theta)
// for each, theta between the normal and the sphere's centre (both wholly
// above the horizon). Light 0 is small and far, light 1 large and near (a
// quarter of the sky's solid angle), so BSDF samples find light 1 often, and
// a path that hits it must be weighted by light 1's density (the MIS weight
// of the light it hit): weighted by light 0's, a part of it is lost.
TEST(LightSampling, TwoLightsOfUnequalSizeMatchTheirAnalyticIrradiance) {
  const std::string json = R"({
    "camera": {"position": [0, 0.5, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "vfov": 2},
    "materials": {"ground": {"diffuse": {"albedo": [0.8, 0.8, 0.8]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"}],
    "lights": [{"type": "sphere", "center": [0, 2, 0], "radius": 0.1, "radiance": [40, 40, 40]},
               {"type": "sphere", "center": [1, 1, 0], "radius": 0.95, "radiance": [0.5, 0.5, 0.5]}],
    "sky": {"type": "constant", "radiance": [0, 0, 0]}
  })";
  Scene scene = parse_scene(json, "two-lights-analytic.json");
  const double d1 = std::sqrt(2.0), cos1 = 1.0 / d1;
  const double expected = 0.8 * (40.0 * (0.1 / 2.0) * (0.1 / 2.0) + 0.5 * (0.95 / d1) * (0.95 / d1) * cos1);
  FrameImages on = converged(scene, 16, 16, 256, true);
  EXPECT_NEAR(mean_channel(on, 0, 0, 0, 16, 16) / expected, 1.0, 0.01);
  FrameImages off = converged(scene, 16, 16, 8192, false);
  EXPECT_NEAR(mean_channel(off, 0, 0, 0, 16, 16) / expected, 1.0, 0.01);
}

}  // namespace
}  // namespace ag::test
