// Numerical stability on stiff and extreme cases (docs/stability.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "render_helpers.h"
#include "shared.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/oneshot.h"
#include "vk/pipeline.h"
#include "vk/resources.h"
#include "util/error.h"
#include <glm/gtc/packing.hpp>
#include <iostream>

namespace ag::test {
namespace {

struct Query {
  glm::vec4 origin, dir, center_radius;
};

// Runs tests/shaders/intersect_test.comp: the renderer's intersect_sphere on the device.
std::vector<float> device_intersections(const std::vector<Query>& queries) {
  vk::Context& ctx = context();
  vk::Buffer in = vk::create_host_buffer(ctx, queries.size() * sizeof(Query), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  vk::Buffer out = vk::create_host_buffer(ctx, queries.size() * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  std::memcpy(in.mapped, queries.data(), queries.size() * sizeof(Query));
  vk::ComputePipeline p = vk::create_compute_pipeline(
      ctx, "intersect_test.comp.spv", {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}, {});
  vk::run_once(ctx, p, {in.buffer, out.buffer}, uint32_t((queries.size() + 63) / 64));
  std::vector<float> t(queries.size());
  std::memcpy(t.data(), out.mapped, t.size() * sizeof(float));
  vk::destroy(ctx, p);
  vk::destroy(ctx, out);
  vk::destroy(ctx, in);
  return t;
}

// Case 1: hit distances of the shader's ray/sphere code against a double oracle.
TEST(Stability, RaySphereDistancesMatchDoubleOracle) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Query> qs;
  std::vector<double> oracle;
  // Distances up to 1e4 radii (a sphere of radius 1 seen from 1e4, one of
  // 1e-3 from 10): beyond that a float origin cannot resolve the sphere at all.
  for (double radius : {1e-3, 1e-2, 1.0, 1e2}) {
    for (double distance : {3.0 * radius, 10.0 * radius, 1e2 * radius, 1e3 * radius, 1e4 * radius, 10.0, 1e4}) {
      if (distance < 2.0 * radius || distance > 1e4 * radius) continue;
      for (int k = 0; k < 32; ++k) {
        // A float sphere and a float ray aimed at it; the oracle is exact for those floats.
        glm::vec3 c(float(u(rng) * 3), float(u(rng) * 3), float(u(rng) * 3));
        glm::dvec3 off = glm::normalize(glm::dvec3(u(rng), u(rng), u(rng))) * distance;
        glm::vec3 o = glm::vec3(glm::dvec3(c) + off);
        glm::dvec3 target = glm::dvec3(c) + glm::dvec3(u(rng), u(rng), u(rng)) * (0.5 * radius);
        glm::vec3 d = glm::vec3(glm::normalize(target - glm::dvec3(o)));
        glm::dvec3 dd = glm::dvec3(d), f = glm::dvec3(o) - glm::dvec3(c);
        double b = glm::dot(f, dd), cc = glm::dot(f, f) - double(float(radius)) * double(float(radius));
        double a = glm::dot(dd, dd);  // d is a float: not exactly unit
        double disc = b * b - a * cc;
        if (disc <= 0) continue;
        oracle.push_back((-b - std::sqrt(disc)) / a);
        qs.push_back({glm::vec4(o, 0), glm::vec4(d, 0), glm::vec4(c, float(radius))});
      }
    }
  }
  ASSERT_GT(qs.size(), 500u);
  std::vector<float> t = device_intersections(qs);
  double worst = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    double rel = std::abs(double(t[i]) - oracle[i]) / oracle[i];
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e-5) << "query " << i << ": t " << t[i] << " oracle " << oracle[i] << " r "
                         << qs[i].center_radius.w;
  }
  std::cout << "[ measured ] worst relative error of the device ray/sphere distance: " << worst << std::endl;
}

// ---------------------------------------------------------------------------
// Render-based cases.

FrameImages render_once(const Scene& scene, const RenderSettings& s, uint32_t frames);
RenderSettings small(uint32_t w, uint32_t h, uint32_t spp, uint32_t depth, uint32_t mode, float alpha);

RenderSettings small(uint32_t w, uint32_t h, uint32_t spp, uint32_t depth, uint32_t mode = gpu::kAccumNone,
                     float alpha = 0.1f) {
  return make_settings(w, h, spp, depth, mode, alpha);
}

FrameImages render_once(const Scene& scene, const RenderSettings& s, uint32_t frames = 1) {
  FrameImages out;
  std::vector<uint32_t> read = {frames - 1};
  render_sequence(scene, s, parse_camera_path("static"), frames, read,
                  [&](uint32_t, const FrameImages& img) { out = img; });
  return out;
}

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

struct MeanSe {
  double mean, se;
};
// Image mean of the green channel and its standard error (pixels independent).
MeanSe image_mean(const FrameImages& img) {
  double s = 0, s2 = 0;
  size_t n = size_t(img.width) * img.height;
  for (size_t i = 0; i < n; ++i) {
    double v = img.colour[4 * i + 1];
    s += v;
    s2 += v * v;
  }
  double m = s / n;
  return {m, std::sqrt(std::max(0.0, s2 / n - m * m) / n)};
}

// The paper scene with every length multiplied by k.
std::string paper_scaled(double k) {
  auto v = [k](double x, double y, double z) {
    char b[128];
    std::snprintf(b, sizeof(b), "[%.9g, %.9g, %.9g]", x * k, y * k, z * k);
    return std::string(b);
  };
  auto n = [k](double x) {
    char b[64];
    std::snprintf(b, sizeof(b), "%.9g", x * k);
    return std::string(b);
  };
  return R"({"camera": {"position": )" + v(0, 1, 4) + R"(, "look_at": )" + v(0, 0.5, 0) + R"(, "vfov": 40},
    "materials": {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "red": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}},
                  "glass": {"dielectric": {"ior": 1.5}}, "mirror": {"metal": {"albedo": [0.8, 0.8, 0.8]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"},
                {"type": "sphere", "center": )" + v(-1.1, 0.5, 0) + R"(, "radius": )" + n(0.5) + R"(, "material": "red"},
                {"type": "sphere", "center": )" + v(0, 0.5, 0) + R"(, "radius": )" + n(0.5) + R"(, "material": "glass"},
                {"type": "sphere", "center": )" + v(1.1, 0.5, 0) + R"(, "radius": )" + n(0.5) + R"(, "material": "mirror"}],
    "lights": [{"type": "sphere", "center": )" + v(0, 3, 1) + R"(, "radius": )" + n(0.5) + R"(, "radiance": [20, 20, 20]}],
    "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]}})";
}

// Case 1: a sphere of radius 1 seen from 1e4 away and one of radius 1e-3 from
// 10 cover the analytic disc to within a pixel, without speckle.
TEST(Stability, FarAndTinySpheresCoverTheirAnalyticDisc) {
  for (auto [radius, distance] : std::vector<std::pair<double, double>>{{1.0, 1e4}, {1e-3, 10.0}}) {
    const uint32_t n = 64;
    const double disc_px = 20.0;  // the disc's radius in pixels
    double theta = std::asin(radius / distance);
    double fov = 2.0 * std::atan(std::tan(theta) * (n / 2.0) / disc_px) * 180.0 / M_PI;
    char json[1024];
    std::snprintf(json, sizeof(json), R"({"camera": {"position": [3, -2, %.9g], "look_at": [3, -2, 0], "vfov": %.9g},
      "materials": {"m": {"diffuse": {"albedo": [0, 0, 0]}}},
      "objects": [{"type": "sphere", "center": [3, -2, 0], "radius": %.9g, "material": "m"}],
      "sky": {"type": "constant", "radiance": [1, 1, 1]}})", distance, fov, radius);
    FrameImages img = render_once(parse_scene(json, "disc.json"), small(n, n, 1, 1, gpu::kAccumNone, 0.1f), 1);
    // The projected disc: a pixel centre at distance rho from the image
    // centre is inside when rho < disc_px (tan-space, exact for a sphere's
    // silhouette cone seen along its axis).
    int wrong_inside = 0, wrong_outside = 0, black = 0;
    for (uint32_t y = 0; y < n; ++y)
      for (uint32_t x = 0; x < n; ++x) {
        double rho = std::hypot(x + 0.5 - n / 2.0, y + 0.5 - n / 2.0);
        bool is_black = img.colour[4 * (y * n + x)] < 0.5f;
        black += is_black;
        if (rho < disc_px - 1.0 && !is_black) ++wrong_inside;  // speckle inside
        if (rho > disc_px + 1.0 && is_black) ++wrong_outside;  // speckle outside
      }
    EXPECT_EQ(wrong_inside, 0) << "radius " << radius;
    EXPECT_EQ(wrong_outside, 0) << "radius " << radius;
    double area = M_PI * disc_px * disc_px;
    EXPECT_NEAR(black, area, 2.0 * M_PI * disc_px) << "radius " << radius;  // within a pixel of perimeter
  }
}

// Case 2: no acne at any scale: the scaled scene has the same mean radiance.
TEST(Stability, NoSelfIntersectionAtScenesScaledBy1e3And1eMinus3) {
  Scene unit = parse_scene(paper_scaled(1.0), "paper-x1.json");
  MeanSe m1 = image_mean(render_once(unit, small(96, 54, 64, 8)));
  for (double k : {1e-3, 1e3}) {
    Scene scaled = parse_scene(paper_scaled(k), "paper-scaled.json");
    FrameImages img = render_once(scaled, small(96, 54, 64, 8));
    ASSERT_TRUE(all_finite(img.colour));
    MeanSe mk = image_mean(img);
    double tol = 4.0 * std::sqrt(m1.se * m1.se + mk.se * mk.se);
    std::cout << "[ measured ] scale " << k << ": mean " << mk.mean << " against " << m1.mean << " (4 se = " << tol
              << ")" << std::endl;
    EXPECT_NEAR(mk.mean, m1.mean, tol) << "scale " << k;
  }
}

std::string glass_furnace(const std::string& camera, double ior, const std::string& absorption = "[1, 1, 1]",
                          double radius = 1.0) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.9g", ior);
  char r[64];
  std::snprintf(r, sizeof(r), "%.9g", radius);
  return R"({"camera": )" + camera + R"(,
    "materials": {"g": {"dielectric": {"ior": )" + b + R"(}, "absorption": )" + absorption + R"(}},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": )" + r + R"(, "material": "g"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}})";
}
const char* kOutside = R"({"position": [0, 0, 3], "look_at": [0, 0, 0], "vfov": 40})";

// Case 3: dielectric extremes.
TEST(Stability, IorOneMakesTheSphereInvisible) {
  FrameImages img = render_once(parse_scene(glass_furnace(kOutside, 1.0), "ior1.json"), small(32, 32, 4, 8));
  for (size_t i = 0; i < img.colour.size(); ++i)
    if (i % 4 != 3) EXPECT_NEAR(img.colour[i], 1.0f, 1e-5f) << i;
}

TEST(Stability, VeryLargeIorStaysFiniteAndLosesNoEnergyItShouldNot) {
  FrameImages img = render_once(parse_scene(glass_furnace(kOutside, 100.0), "ior100.json"), small(32, 32, 16, 64));
  ASSERT_TRUE(all_finite(img.colour));
  MeanSe m = image_mean(img);
  // Energy can only be lost to paths cut at max depth (light trapped by total
  // internal reflection), never gained.
  EXPECT_LE(m.mean, 1.0 + 4 * m.se + 1e-6);
  EXPECT_GT(m.mean, 0.5);
}

// Inside a dielectric in equilibrium with radiance L outside, radiance is n^2 L:
// the (eta_i / eta_t)^2 factor on refraction.
TEST(Stability, CameraInsideGlassSeesNSquaredTheSky) {
  const char* centre = R"({"position": [0, 0, 0], "look_at": [0, 0, -1], "vfov": 60})";
  FrameImages img = render_once(parse_scene(glass_furnace(centre, 1.5), "inside.json"), small(32, 32, 16, 64));
  ASSERT_TRUE(all_finite(img.colour));
  EXPECT_NEAR(image_mean(img).mean, 2.25, 0.0225);
}

// Total internal reflection at grazing angles, from inside a sphere. A ray
// along +x from height y meets the sphere at sin(i) = y, and a sphere keeps
// that angle at every bounce: below the critical angle (sin 1/1.5) the light
// leaves and the camera sees n^2 L; beyond it the ray is trapped for ever, so
// the path tracer must give exactly 0 (every path reflects until max depth),
// and nothing may turn into NaN on the way.
TEST(Stability, TotalInternalReflectionAtGrazingAngles) {
  const char* below = R"({"position": [0, 0.5, 0], "look_at": [1, 0.5, 0], "vfov": 0.5})";
  FrameImages leaves = render_once(parse_scene(glass_furnace(below, 1.5), "tir.json"), small(8, 8, 64, 256));
  ASSERT_TRUE(all_finite(leaves.colour));
  EXPECT_NEAR(image_mean(leaves).mean, 2.25, 0.05);
  const char* beyond = R"({"position": [0, 0.9, 0], "look_at": [1, 0.9, 0], "vfov": 0.5})";
  FrameImages trapped = render_once(parse_scene(glass_furnace(beyond, 1.5), "tir.json"), small(8, 8, 16, 256));
  ASSERT_TRUE(all_finite(trapped.colour));
  EXPECT_EQ(image_mean(trapped).mean, 0.0);
}

// Case 4: absorption at alpha 0, 1 and tiny over long paths.
TEST(Stability, AbsorptionExtremesFollowBeersLaw) {
  const char* narrow = R"({"position": [0, 0, 200], "look_at": [0, 0, 0], "vfov": 0.5})";
  for (double alpha : {0.0, 1.0, 0.5}) {
    char a[64];
    std::snprintf(a, sizeof(a), "[%.9g, %.9g, %.9g]", alpha, alpha, alpha);
    FrameImages img = render_once(parse_scene(glass_furnace(narrow, 1.0, a, 50.0), "beer.json"), small(8, 8, 4, 8));
    ASSERT_TRUE(all_finite(img.colour)) << "alpha " << alpha;
    double expected = std::pow(alpha, 100.0);  // through the centre: d = 2r = 100
    double got = mean_channel(img, 0, 3, 3, 5, 5);
    if (expected == 0)
      EXPECT_EQ(got, 0.0);
    else
      EXPECT_NEAR(got / expected, 1.0, 2e-3) << "alpha " << alpha << ": " << got << " vs " << expected;
  }
}

// Case 5: fireflies: a light of radiance 1e30 and one of radius 1e-4.
TEST(Stability, ExtremeLightsKeepHistoryFinite) {
  for (const char* light : {R"({"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [1e30, 1e30, 1e30]})",
                            R"({"type": "sphere", "center": [0, 3, 1], "radius": 1e-4, "radiance": [20, 20, 20]})"}) {
    std::string json = paper_scaled(1.0);
    auto at = json.find(R"({"type": "sphere", "center": [0, 3, 1])");
    json.replace(at, json.find('}', at) - at + 1, light);
    Scene scene = parse_scene(json, "fireflies.json");
    RenderSettings s = small(48, 27, 4, 8, gpu::kAccumReproject, 0.1f);
    render_sequence(scene, s, parse_camera_path("orbit:2"), 8, {7}, [&](uint32_t, const FrameImages& img) {
      EXPECT_TRUE(all_finite(img.colour)) << light;
      EXPECT_TRUE(all_finite(img.count));
    });
  }
}

// Case 8: NaN and Inf never enter history.
TEST(Stability, NonFiniteSamplesNeverEnterHistory) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  RenderSettings s = small(48, 27, 1, 8, gpu::kAccumReproject, 0.1f);
  s.inject_nonfinite = true;
  render_sequence(scene, s, parse_camera_path("orbit:1"), 6, {0, 5}, [&](uint32_t f, const FrameImages& img) {
    EXPECT_FALSE(all_finite(img.raw)) << "the switch injects";
    EXPECT_TRUE(all_finite(img.colour)) << "frame " << f;
    size_t replaced = 0;
    for (uint32_t m : img.mask) replaced += (m & gpu::kMaskNanReplaced) != 0;
    // (7x + 13y + frame) mod 17 in {0, 1}: 2 of 17 pixels.
    EXPECT_NEAR(double(replaced) / img.mask.size(), 2.0 / 17.0, 0.02);
  });
}

// Case 8b: with extra samples, the non-finite samples of the raytrace stage
// still never enter history, and the extra stage adds none: the pixels with
// an injected sample have no history to keep on the first moving frames.
TEST(Stability, NonFiniteSamplesNeverEnterHistoryWithExtraSamples) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  RenderSettings s = small(48, 27, 1, 8, gpu::kAccumReproject, 0.1f);
  s.inject_nonfinite = true;
  s.extra_spp = 8;
  s.extra_budget = 1000.0f;
  render_sequence(scene, s, parse_camera_path("truck:0.1"), 6, {1, 5}, [&](uint32_t f, const FrameImages& img) {
    EXPECT_FALSE(all_finite(img.raw)) << "the switch injects";
    EXPECT_TRUE(all_finite(img.colour)) << "frame " << f;
    EXPECT_TRUE(all_finite(img.count)) << "frame " << f;
    size_t extra = 0;
    for (uint32_t m : img.mask) extra += (m >> gpu::kMaskExtraShift) & 255u;
    EXPECT_GT(extra, 0u) << "frame " << f << ": the moving camera takes extra samples";
  });
}

// Case 6: the blend is unbiased for every alpha, and fp32 history is needed.
TEST(Stability, BlendIsUnbiasedForEveryAlpha) {
  const char* plane = R"({
    "camera": {"position": [0, 2, 0], "look_at": [0, 0, 0], "up": [0, 0, -1], "vfov": 60},
    "materials": {"g": {"diffuse": {"albedo": [1, 1, 1]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"}],
    "sky": {"type": "gradient", "horizon": [0, 0, 0], "zenith": [1, 1, 1]}})";
  Scene scene = parse_scene(plane, "plane.json");
  const double exact = 2.0 / 3.0;  // E[cos theta] of a cosine-weighted bounce
  for (float alpha : {1.0f, 0.5f, 0.1f, 0.01f, 0.001f, 0.0f}) {
    // 4 spp at 64x64 over 200 frames: the mean's own noise (about 2e-4
    // relative at alpha 1) stays well inside the 1e-3 bound.
    RenderSettings s = small(64, 64, 4, 2, gpu::kAccumPlain, alpha);
    // Converged: the first frame's weight (1 - alpha)^n has faded (5 / alpha
    // frames); the image mean over the last 200 frames.
    const uint32_t frames = std::max(400u, uint32_t(alpha > 0 ? 5.0f / alpha : 0.0f));
    std::vector<uint32_t> read;
    for (uint32_t f = frames - 200; f < frames; ++f) read.push_back(f);
    double sum = 0;
    render_sequence(scene, s, parse_camera_path("static"), frames, read,
                    [&](uint32_t, const FrameImages& img) { sum += image_mean(img).mean; });
    double mean = sum / read.size();
    std::cout << "[ measured ] alpha " << (alpha > 0 ? std::to_string(alpha) : std::string("auto")) << ": mean "
              << mean << ", bias " << (mean / exact - 1) << std::endl;
    EXPECT_NEAR(mean / exact, 1.0, 1e-3) << "alpha " << alpha;
  }
}

// Why the history is fp32: the same blend stored in fp16 stalls once the
// increment alpha * (x - h) falls below half an ulp of h.
TEST(Stability, Fp16HistoryStallsAtSmallAlpha) {
  auto to_half = [](float x) { return glm::unpackHalf1x16(glm::packHalf1x16(x)); };
  const float target = 0.8f, alpha = 0.01f;
  float h16 = 0.0f, h32 = 0.0f;
  for (int i = 0; i < 5000; ++i) {
    h16 = to_half(h16 + alpha * (target - h16));
    h32 = h32 + alpha * (target - h32);
  }
  double bias16 = h16 / target - 1, bias32 = h32 / target - 1;
  std::cout << "[ measured ] alpha 0.01, 5000 frames of a constant 0.8: fp16 history " << h16 << " (bias " << bias16
            << "), fp32 " << h32 << " (bias " << bias32 << ")" << std::endl;
  EXPECT_LT(bias16, -0.005) << "fp16 stalls below the target";
  EXPECT_LT(std::abs(bias32), 1e-5);
}

// Case 7: a 1e4-frame static run with alpha auto is the exact mean of its samples.
TEST(Stability, TenThousandFrameRunIsTheExactMean) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  RenderSettings s = small(8, 8, 1, 8, gpu::kAccumReproject, 0.0f);
  const uint32_t frames = 10000;
  std::vector<double> sum(8 * 8 * 4, 0.0);
  std::vector<float> last;
  Renderer r(context(), scene, s);
  for (uint32_t f = 0; f < frames; ++f) {
    r.submit_frame(pose_from(scene.camera), f, true);
    r.finish();
    FrameImages img = r.read_back();
    for (size_t i = 0; i < sum.size(); ++i) sum[i] += img.raw[i];
    if (f + 1 == frames) last = img.colour;
  }
  double worst = 0;
  for (size_t i = 0; i < sum.size(); ++i) {
    if (i % 4 == 3) continue;
    double exact = sum[i] / frames;
    double rel = std::abs(last[i] - exact) / std::max(exact, 1e-6);
    worst = std::max(worst, rel);
  }
  std::cout << "[ measured ] 1e4 frames, alpha auto: worst relative difference from the exact mean " << worst
            << std::endl;
  EXPECT_LT(worst, 1e-4);
}

// Mesa 22.3's llvmpipe stops a shader's loops after 65535 iterations per
// invocation and goes on without a word: a white furnace at 65536 spp in one
// dispatch (about 3 loop iterations per sample at depth 64) comes out at 1/3.
// The raytrace stage traces in passes under that budget, so the same render is
// exact on every driver; Mesa 25 has no limit, so there one pass is exact too.
TEST(Stability, LoopsFarPast65535IterationsPerInvocationStayExact) {
  Scene scene = parse_scene(R"({
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "vfov": 40},
    "materials": {"w": {"diffuse": {"albedo": [1, 1, 1]}}},
    "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "w"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}})", "furnace.json");
  RenderSettings s = small(4, 4, 65536, 64);  // depth 64: the bounce loop is not unrolled
  FrameImages passes = render_frame(scene, s);
  for (size_t i = 0; i < passes.raw.size(); ++i)
    if (i % 4 != 3) EXPECT_NEAR(passes.raw[i], 1.0f, 1e-4f) << "value " << i;
  s.samples_per_pass = 65536;
  FrameImages one = render_frame(scene, s);
  double mean = 0;
  for (size_t i = 0; i < one.raw.size(); i += 4) mean += one.raw[i] / (one.raw.size() / 4);
  std::cout << "[ measured ] 65536 spp in one dispatch on " << context().driver_info << ": furnace mean " << mean
            << std::endl;
  // Mesa 25's lavapipe dropped the limiter (22.3: 0.334); GPUs never had one.
  if (vk::outdated_driver_warning(context().driver_id, context().driver_info).empty())
    EXPECT_NEAR(mean, 1.0, 1e-4) << "one dispatch of 65536 samples on a driver without a loop limit";
}

// Case 9: fields of view, a camera far from the origin, a 180-degree turn,
// and a frame without motion.
TEST(Stability, ExtremeFieldsOfViewRenderTheAnalyticDisc) {
  for (double fov : {0.5, 179.0}) {
    // A sphere whose disc covers a known share of the image.
    double half = std::tan(fov * M_PI / 360.0);
    double dist = 10.0, radius = dist * std::sin(std::atan(half * 0.5));
    char json[1024];
    std::snprintf(json, sizeof(json), R"({"camera": {"position": [0, 0, %.9g], "look_at": [0, 0, 0], "vfov": %.9g},
      "materials": {"m": {"diffuse": {"albedo": [0, 0, 0]}}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": %.9g, "material": "m"}],
      "sky": {"type": "constant", "radiance": [1, 1, 1]}})", dist, fov, radius);
    FrameImages img = render_once(parse_scene(json, "fov.json"), small(64, 64, 4, 1));
    ASSERT_TRUE(all_finite(img.colour));
    // The disc's half-width in the image is half the image's half-width along
    // the centre row: 16 of 64 pixels each side of the centre.
    int black = 0;
    for (uint32_t x = 0; x < 64; ++x) black += img.colour[4 * (32 * 64 + x)] < 0.5f;
    EXPECT_NEAR(black, 32, 2) << "fov " << fov;
  }
}

const char* kFarWall = R"({
  "camera": {"position": [100000, 0, 4], "look_at": [100000, 0, 0], "vfov": 40},
  "materials": {"w": {"diffuse": {"albedo": [0.6, 0.6, 0.6]}}, "r": {"diffuse": {"albedo": [0.7, 0.3, 0.2]}}},
  "objects": [{"type": "plane", "normal": [0, 0, 1], "offset": -4, "material": "w"},
              {"type": "sphere", "center": [100000.2, 0.1, 1.0], "radius": 0.6, "material": "r"}],
  "sky": {"type": "constant", "radiance": [1, 1, 1]}})";

TEST(Stability, PanFarFromTheOriginKeepsHistory) {
  Scene scene = parse_scene(kFarWall, "far.json");
  RenderSettings s = small(96, 54, 1, 4, gpu::kAccumReproject, 0.1f);
  render_sequence(scene, s, parse_camera_path("pan:1"), 4, {3}, [&](uint32_t, const FrameImages& img) {
    size_t rejected = 0;
    for (uint32_t m : img.mask) rejected += (m & gpu::kMaskAccepted) == 0;
    // 1 degree of a 71-degree-wide view enters: about 1.4 % of the pixels.
    EXPECT_LT(double(rejected) / img.mask.size(), 0.03) << "static geometry keeps its history";
  });
}

TEST(Stability, HalfTurnInOneFrameRejectsEverythingAndStaysFinite) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  for (uint32_t extra : {0u, 4u}) {
    RenderSettings s = small(48, 27, 1, 8, gpu::kAccumReproject, 0.1f);
    s.extra_spp = extra;
    s.extra_budget = 1000.0f;
    render_sequence(scene, s, parse_camera_path("pan:180"), 3, {1, 2}, [&](uint32_t, const FrameImages& img) {
      EXPECT_TRUE(all_finite(img.colour));
      for (uint32_t m : img.mask) {
        EXPECT_FALSE(m & gpu::kMaskAccepted);
        // With extra samples, every pixel (all rejected) gets all of them.
        EXPECT_EQ(m >> gpu::kMaskExtraShift, extra);
      }
      // Without, the history is the frame's own samples.
      if (extra == 0) EXPECT_EQ(img.colour, img.raw);
      for (float c : img.count) EXPECT_FLOAT_EQ(c, 1.0f + float(extra) / float(s.spp));
    });
  }
}

TEST(Stability, NoMotionReprojectGivesExactlyPlain) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  std::vector<float> a, b;
  render_sequence(scene, small(48, 27, 1, 8, gpu::kAccumReproject, 0.1f), parse_camera_path("static"), 5, {4},
                  [&](uint32_t, const FrameImages& img) { a = img.colour; });
  render_sequence(scene, small(48, 27, 1, 8, gpu::kAccumPlain, 0.1f), parse_camera_path("static"), 5, {4},
                  [&](uint32_t, const FrameImages& img) { b = img.colour; });
  EXPECT_EQ(a, b);
}

// Case 10: the reject mask does not depend on the scene's scale.
TEST(Stability, RejectMaskIsScaleInvariant) {
  auto mask_at = [](double k) {
    char json[2048];
    std::snprintf(json, sizeof(json), R"({
      "camera": {"position": [0, 0, %.9g], "look_at": [0, 0, 0], "vfov": 40},
      "materials": {"w": {"diffuse": {"albedo": [0.6, 0.6, 0.6]}}, "r": {"diffuse": {"albedo": [0.7, 0.3, 0.2]}}},
      "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": %.9g, "material": "w"},
                  {"type": "plane", "normal": [0, 0, 1], "offset": %.9g, "material": "w"},
                  {"type": "sphere", "center": [%.9g, %.9g, %.9g], "radius": %.9g, "material": "r"}],
      "sky": {"type": "constant", "radiance": [1, 1, 1]}})",
                  4 * k, -1 * k, -4 * k, 0.2 * k, 0.1 * k, 1.0 * k, 0.6 * k);
    Scene scene = parse_scene(json, "scaled.json");
    std::vector<uint32_t> mask;
    char truck[64];
    std::snprintf(truck, sizeof(truck), "truck:%.9g", 0.15 * k);
    render_sequence(scene, small(96, 54, 1, 2, gpu::kAccumReproject, 0.1f), parse_camera_path(truck), 3, {2},
                    [&](uint32_t, const FrameImages& img) { mask = img.mask; });
    for (auto& m : mask) m = m & gpu::kMaskAccepted;
    return mask;
  };
  std::vector<uint32_t> unit = mask_at(1.0);
  for (double k : {1e-3, 1e3}) {
    std::vector<uint32_t> m = mask_at(k);
    size_t same = 0;
    for (size_t i = 0; i < m.size(); ++i) same += m[i] == unit[i];
    double share = double(same) / m.size();
    std::cout << "[ measured ] scale " << k << ": " << 100 * share << " % of the mask as at scale 1" << std::endl;
    EXPECT_GE(share, 0.99) << "scale " << k;
  }
}

// Case 11: sizes.
TEST(Stability, TinyOddAndWidestSizes) {
  Scene scene = parse_scene(paper_scaled(1.0), "paper.json");
  const uint32_t widest = context().properties.limits.maxImageDimension2D;
  for (auto [w, h] : std::vector<std::pair<uint32_t, uint32_t>>{{1, 1}, {7, 5}, {widest, 1}}) {
    RenderSettings s = small(w, h, 1, 8, gpu::kAccumReproject, 0.1f);
    s.tonemap = true;
    render_sequence(scene, s, parse_camera_path("orbit:1"), 3, {2}, [&](uint32_t, const FrameImages& img) {
      EXPECT_EQ(img.width, w);
      EXPECT_EQ(img.colour.size(), size_t(w) * h * 4);
      EXPECT_TRUE(all_finite(img.colour)) << w << "x" << h;
      EXPECT_EQ(img.ldr.size(), size_t(w) * h * 4);
    });
  }
  RenderSettings too_wide = small(widest + 1, 1, 1, 8);
  EXPECT_THROW(Renderer(context(), scene, too_wide), InputError);
}

}  // namespace
}  // namespace ag::test
