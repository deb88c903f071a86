// Analytic scenes rendered on the device, checked against known radiance, in
// the manner of pbrt's tests. Small images keep the suite fast on lavapipe.
#include <gtest/gtest.h>

#include <cmath>

#include "render_helpers.h"

namespace ag::test {
namespace {

std::string furnace_scene(const std::string& material) {
  return R"({
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "vfov": 40},
    "materials": {"m": )" + material + R"(},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}
  })";
}

TEST(Furnace, LambertianSphereOfAlbedoOneIsInvisible) {
  auto r = render_json(furnace_scene(R"({"diffuse": {"albedo": [1, 1, 1]}})"), 64, 64, 16, 64);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean_channel(r.images, c, 0, 0, 64, 64), 1.0, 0.01);
  // Over the sphere alone too (the centre of the image is all sphere).
  EXPECT_NEAR(mean_channel(r.images, 1, 24, 24, 40, 40), 1.0, 0.01);
}

TEST(Furnace, ClearGlassSphereConservesEnergy) {
  auto r = render_json(furnace_scene(R"({"dielectric": {"ior": 1.5}})"), 64, 64, 64, 64);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean_channel(r.images, c, 0, 0, 64, 64), 1.0, 0.01);
  EXPECT_NEAR(mean_channel(r.images, 0, 24, 24, 40, 40), 1.0, 0.01);
}

TEST(Furnace, PartiallyRefractiveMixtureConservesEnergy) {
  auto r = render_json(
      furnace_scene(R"({"diffuse": {"albedo": [1, 1, 1], "weight": 1}, "metal": {"albedo": [1, 1, 1], "weight": 1},
                        "dielectric": {"ior": 1.33, "weight": 2}})"),
      64, 64, 64, 64);
  EXPECT_NEAR(mean_channel(r.images, 1, 0, 0, 64, 64), 1.0, 0.01);
}

// A camera looking down at a Lambertian plane: every bounce leaves for the sky.
std::string plane_scene(const std::string& albedo, const std::string& sky) {
  return R"({
    "camera": {"position": [0, 2, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "vfov": 60},
    "materials": {"ground": {"diffuse": {"albedo": )" + albedo + R"(}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"}],
    "sky": )" + sky + "}";
}

TEST(LambertianPlane, UniformSkyGivesAlbedoTimesRadiance) {
  auto r = render_json(plane_scene("[0.3, 0.5, 0.8]", R"({"type": "constant", "radiance": [2, 1, 0.5]})"), 32, 32,
                       4, 2);
  EXPECT_NEAR(mean_channel(r.images, 0, 0, 0, 32, 32), 0.3 * 2.0, 1e-4);
  EXPECT_NEAR(mean_channel(r.images, 1, 0, 0, 32, 32), 0.5 * 1.0, 1e-4);
  EXPECT_NEAR(mean_channel(r.images, 2, 0, 0, 32, 32), 0.8 * 0.5, 1e-4);
}

// Under a sky of radiance y (zenith 1, horizon 0) a cosine-weighted bounce sees
// E[cos(theta)] = 2/3: checks the sampling density, not just energy.
TEST(LambertianPlane, GradientSkyChecksCosineSampling) {
  auto r = render_json(plane_scene("[1, 1, 1]", R"({"type": "gradient", "horizon": [0, 0, 0], "zenith": [1, 1, 1]})"),
                       64, 64, 64, 2);
  EXPECT_NEAR(mean_channel(r.images, 0, 0, 0, 64, 64), 2.0 / 3.0, 0.003);
}

// The irradiance of a sphere light on a plane: test_light_sampling.cpp, with
// light sampling on and off.

// Through the centre of a sphere of ior 1 the ray goes straight: sky * alpha^(2r).
TEST(Absorption, BeerLawThroughSphereCentre) {
  const std::string json = R"({
    "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "vfov": 1},
    "materials": {"m": {"dielectric": {"ior": 1.0}, "absorption": [0.5, 0.9, 1.0]}},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.75, "material": "m"}],
    "sky": {"type": "constant", "radiance": [1, 2, 3]}
  })";
  auto r = render_json(json, 8, 8, 4, 8);
  const double d = 2 * 0.75;
  EXPECT_NEAR(mean_channel(r.images, 0, 3, 3, 5, 5), 1.0 * std::pow(0.5, d), 1e-4);
  EXPECT_NEAR(mean_channel(r.images, 1, 3, 3, 5, 5), 2.0 * std::pow(0.9, d), 1e-4);
  EXPECT_NEAR(mean_channel(r.images, 2, 3, 3, 5, 5), 3.0, 1e-4);
}

TEST(Distance, FirstHitDistanceOfSphereAndSky) {
  const std::string json = R"({
    "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "vfov": 30},
    "materials": {"m": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}
  })";
  const uint32_t n = 65;  // odd: a pixel centred on the sphere
  auto r = render_json(json, n, n, 1, 1);
  // Within one pixel of the centre, the distance varies by < 1e-5 relative.
  EXPECT_NEAR(r.images.distance[(n / 2) * n + n / 2] / 4.0, 1.0, 1e-4);
  EXPECT_TRUE(std::isinf(r.images.distance[0]) && r.images.distance[0] > 0) << "sky is +infinity";
  // Every pixel inside the silhouette against the analytic distance: the
  // sample is jittered inside its pixel, so the distance lies between the
  // analytic distances at the pixel's corners (t is monotone across a pixel
  // that does not contain the sphere's centre direction), within 1e-4.
  CameraBasis b = camera_basis(pose_from(r.scene.camera), 1.0f);
  auto analytic = [&](double px, double py) {
    glm::dvec3 o(b.origin), dir(ray_direction(b, float(px), float(py), float(n), float(n)));
    double bb = glm::dot(o, dir), c = glm::dot(o, o) - 1.0, disc = bb * bb - c;
    return disc < 0 ? INFINITY : -bb - std::sqrt(disc);
  };
  int checked = 0;
  for (uint32_t y = 0; y < n; ++y)
    for (uint32_t x = 0; x < n; ++x) {
      double lo = INFINITY, hi = 0;
      for (int cy = 0; cy < 2; ++cy)
        for (int cx = 0; cx < 2; ++cx) {
          double t = analytic(x + cx, y + cy);
          lo = std::min(lo, t);
          hi = std::max(hi, t);
        }
      if (!std::isfinite(hi)) continue;  // the pixel touches the silhouette
      if (x == n / 2 || y == n / 2) hi = std::max(hi, 4.0), lo = std::min(lo, 4.0);
      float t = r.images.distance[y * n + x];
      EXPECT_GE(t, lo * (1 - 1e-4)) << x << "," << y;
      EXPECT_LE(t, hi * (1 + 1e-4)) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 500);
}

TEST(Orientation, SphereOnTheCameraLeftShowsInTheLeftHalf) {
  const std::string json = R"({
    "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "vfov": 40},
    "materials": {"m": {"diffuse": {"albedo": [0, 0, 0]}}},
    "objects": [{"type": "sphere", "center": [-1, 0.5, 0], "radius": 0.5, "material": "m"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}
  })";
  auto r = render_json(json, 64, 64, 1, 2);
  // The black sphere darkens the left half and the top half only.
  EXPECT_LT(mean_channel(r.images, 0, 0, 0, 32, 64), 0.95);
  EXPECT_DOUBLE_EQ(mean_channel(r.images, 0, 32, 0, 64, 64), 1.0);
  EXPECT_DOUBLE_EQ(mean_channel(r.images, 0, 0, 40, 64, 64), 1.0);
}

TEST(Determinism, SameSeedSameBytesOtherSeedOtherNoise) {
  const std::string json = R"({
    "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "m": {"metal": {"albedo": [0.9, 0.9, 0.9], "fuzz": 0.3}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"},
                {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "m"}],
    "lights": [{"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [20, 20, 20]}],
    "sky": {"type": "constant", "radiance": [0.1, 0.1, 0.1]}
  })";
  auto a = render_json(json, 48, 32, 2, 8, 7);
  auto b = render_json(json, 48, 32, 2, 8, 7);
  auto c = render_json(json, 48, 32, 2, 8, 8);
  EXPECT_EQ(a.images.colour, b.images.colour);
  EXPECT_EQ(a.images.distance, b.images.distance);
  size_t differing = 0;
  for (size_t i = 0; i < a.images.colour.size(); ++i) differing += a.images.colour[i] != c.images.colour[i];
  // Paths that bounce to the sky give the same value for any seed; those that
  // meet the light or the fuzzy mirror differ.
  EXPECT_GT(differing, a.images.colour.size() / 20);
}

}  // namespace
}  // namespace ag::test
