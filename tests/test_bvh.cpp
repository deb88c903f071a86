// Scenes of any size: the BVH against brute force on the CPU, the two scene
// layouts against each other on the device, and large scenes end to end.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

#include "render/scene_buffers.h"
#include "bvh_check.h"
#include "render_helpers.h"
#include "scene/bvh.h"
#include "util/error.h"
#include "shared.h"

namespace ag::test {
namespace {

std::vector<SphereObject> random_spheres(std::mt19937& rng, size_t n, float extent, float rmin, float rmax) {
  std::uniform_real_distribution<float> pos(-extent, extent), rad(rmin, rmax);
  std::vector<SphereObject> s(n);
  for (auto& sp : s) {
    sp.center = {pos(rng), pos(rng), pos(rng)};
    sp.radius = rad(rng);
  }
  return s;
}

// The wide tree is at most half as deep as the binary one (every interior
// child at least two binary levels down), so within the traversal's stack.
void expect_half_depth(const Bvh& bvh, const char* what) {
  EXPECT_LE(bvh.binary_depth, gpu::kBvhMaxDepth) << what;
  EXPECT_LE(bvh.depth, std::max(1u, bvh.binary_depth / 2)) << what;
}

// Every ray's closest hit through the BVH is brute force's: the same sphere
// at the same distance (the same intersection code), or both miss; and the
// shadow rays' any-hit traversal finds a sphere exactly when brute force
// does. Every third ray ends at a finite t_max.
void expect_same_hits(const std::vector<SphereObject>& spheres, std::mt19937& rng, int rays, float origin_extent,
                      const char* what) {
  Bvh bvh = build_bvh(spheres);
  expect_half_depth(bvh, what);
  std::uniform_real_distribution<float> reach(0.0f, 3.0f * origin_extent);
  int blocked_mismatches = 0;
  std::uniform_real_distribution<float> pos(-origin_extent, origin_extent);
  int hits = 0, mismatches = 0;
  std::uniform_int_distribution<size_t> pick(0, spheres.size() - 1);
  for (int i = 0; i < rays; ++i) {
    glm::vec3 o(pos(rng), pos(rng), pos(rng)), d = random_direction(rng);
    // Every other ray aimed at a sphere (near its rim, or its centre), so that small ones are hit too.
    if (i % 2) {
      const SphereObject& s = spheres[pick(rng)];
      glm::vec3 to = s.center + random_direction(rng) * s.radius * float(i % 4 == 1 ? 0.99 : 0.0) - o;
      if (glm::dot(to, to) > 0.0f) d = glm::normalize(to);
    }
    const float t_max = i % 3 == 2 ? reach(rng) : INFINITY;
    CpuHit a = closest_sphere_brute(spheres, o, d, t_max);
    CpuHit b = closest_sphere_bvh(bvh, spheres, o, d, t_max);
    hits += a.sphere >= 0;
    if (any_sphere_bvh(bvh, spheres, o, d, t_max) != (a.sphere >= 0) && ++blocked_mismatches <= 5)
      ADD_FAILURE() << what << ": ray " << i << ": brute " << a.sphere << ", any-hit traversal disagrees";
    if (a.sphere != b.sphere || a.t != b.t) {
      // Two spheres at exactly the same distance may come in either order.
      if (a.sphere >= 0 && b.sphere >= 0 && a.t == b.t) continue;
      if (++mismatches <= 5)
        ADD_FAILURE() << what << ": ray " << i << ": brute " << a.sphere << " at " << a.t << ", bvh " << b.sphere
                      << " at " << b.t;
    }
  }
  EXPECT_EQ(mismatches, 0) << what;
  EXPECT_EQ(blocked_mismatches, 0) << what;
  EXPECT_GT(hits, rays / 20) << what << ": the rays must hit something for the test to mean anything";
}

TEST(Bvh, SameClosestHitAsBruteForce) {
  std::mt19937 rng(7);
  // 10^5 rays on random scenes: uniform, mixed sizes, rays from inside the cloud and from afar.
  expect_same_hits(random_spheres(rng, 2000, 10.0f, 0.05f, 0.5f), rng, 50000, 12.0f, "uniform, 2000 spheres");
  expect_same_hits(random_spheres(rng, 300, 50.0f, 0.01f, 20.0f), rng, 30000, 60.0f, "mixed sizes, 300 spheres");
  auto big = random_spheres(rng, 5000, 1.0f, 0.001f, 0.01f);
  big.push_back({glm::vec3(0, -1000, 0), 999.0f, 0});  // a ground sphere, as in the cover scene
  expect_same_hits(big, rng, 20000, 1.5f, "dense cloud over a ground sphere");
}

TEST(Bvh, DegenerateScenesStayWithinTheStack) {
  std::mt19937 rng(11);
  // Every sphere at one centre: no SAH split exists; median splits keep it balanced.
  std::vector<SphereObject> same(100000, SphereObject{glm::vec3(1, 2, 3), 0.5f, 0});
  Bvh a = build_bvh(same);
  expect_half_depth(a, "one centre");
  // Spheres on a line with geometrically growing gaps: the SAH alone would
  // peel one sphere a level.
  std::vector<SphereObject> line;
  for (int i = 0; i < 20000; ++i) line.push_back({glm::vec3(std::pow(1.003f, float(i)), 0, 0), 0.001f, 0});
  Bvh b = build_bvh(line);
  expect_half_depth(b, "a line of growing gaps");
  EXPECT_GE(b.binary_depth, 30u) << "the line is meant to reach near the binary depth limit";
  expect_same_hits(line, rng, 4000, 3.0f, "a line of growing gaps");
  // One sphere, and none.
  Bvh one = build_bvh({SphereObject{glm::vec3(0), 1.0f, 0}});
  EXPECT_EQ(one.nodes.size(), 1u);
  EXPECT_EQ(closest_sphere_bvh(one, {SphereObject{glm::vec3(0), 1.0f, 0}}, glm::vec3(0, 0, 5), glm::vec3(0, 0, -1),
                               INFINITY)
                .sphere,
            0);
}

// The compressed nodes (shared.h BvhNode): every child slot's box as the
// shader decodes it contains every primitive box below it, on scenes whose
// coordinates and sizes span many orders of magnitude, far from the origin and
// flat in one axis (a zero extent); and an empty slot is child 0.
glm::vec3 lo_of(const SphereObject& s) { return s.center - glm::vec3(s.radius); }
glm::vec3 hi_of(const SphereObject& s) { return s.center + glm::vec3(s.radius); }
TEST(Bvh, CompressedBoxesContainTheirChildren) {
  std::mt19937 rng(23);
  std::vector<std::pair<const char*, std::vector<SphereObject>>> scenes;
  scenes.push_back({"uniform", random_spheres(rng, 3000, 10.0f, 0.05f, 0.5f)});
  // Sizes from 1e-6 to 1e4 in one scene, and a cloud of tiny spheres far from the origin.
  auto mixed = random_spheres(rng, 2000, 1000.0f, 1e-6f, 1e4f);
  for (auto& sp : mixed) sp.radius = std::pow(10.0f, std::uniform_real_distribution<float>(-6.0f, 4.0f)(rng));
  scenes.push_back({"radii 1e-6 to 1e4", mixed});
  auto far = random_spheres(rng, 2000, 1.0f, 1e-4f, 1e-3f);
  for (auto& sp : far) sp.center += glm::vec3(3e7f, -2e7f, 1e6f);
  scenes.push_back({"far from the origin", far});
  // A flat layer: every centre at y = 2 with one radius, so the y extent of a node is one sphere's.
  auto flat = random_spheres(rng, 2000, 50.0f, 0.25f, 0.25f);
  for (auto& sp : flat) sp.center.y = 2.0f;
  scenes.push_back({"a flat layer", flat});
  scenes.push_back({"huge and tiny", {{glm::vec3(0), 1e30f, 0}, {glm::vec3(1e-20f), 1e-30f, 0}, {glm::vec3(-5), 1.0f, 0}}});
  for (auto& [what, spheres] : scenes) {
    Bvh bvh = build_bvh(spheres);
    const BoxCheck check = check_boxes(bvh, [&](uint32_t k, glm::vec3& lo, glm::vec3& hi) {
      lo = lo_of(spheres[k]);
      hi = hi_of(spheres[k]);
    });
    EXPECT_EQ(check.primitives, spheres.size()) << what << ": every sphere in one leaf";
    EXPECT_TRUE(check.uncontained.empty()) << what << ": " << check.uncontained.size() << " slots, the first node "
                                           << check.uncontained[0].first << " slot " << check.uncontained[0].second;
    // The tree's exact bounds (the union of the spheres' boxes), and hits as
    // brute force's where rays can be aimed (not the 1e30 sphere).
    EXPECT_EQ(bvh.lo, check.lo) << what;
    EXPECT_EQ(bvh.hi, check.hi) << what;
  }
  expect_same_hits(scenes[1].second, rng, 20000, 1200.0f, "radii 1e-6 to 1e4");
  expect_same_hits(scenes[3].second, rng, 20000, 60.0f, "a flat layer");
  Bvh none = build_bvh(std::vector<SphereObject>{});
  for (int i = 0; i < 4; ++i) EXPECT_EQ(none.nodes[0].child[i], 0u) << "no primitive: every slot empty";
}

// A scene of n spheres in the JSON format, with a light and a ground plane.
std::string sphere_field_json(size_t n, uint32_t seed, size_t materials, size_t lights) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::ostringstream j;
  j << R"({"camera": {"position": [0, 3, 9], "look_at": [0, 0.5, 0], "vfov": 40}, "materials": {)";
  j << R"("ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "mirror": {"metal": {"albedo": [0.9, 0.9, 0.9]}},)";
  j << R"("glass": {"dielectric": {"ior": 1.5}})";
  for (size_t m = 0; m < materials; ++m)
    j << ", \"m" << m << "\": {\"diffuse\": {\"albedo\": [" << u(rng) << ", " << u(rng) << ", " << u(rng) << "]}}";
  j << R"(}, "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"})";
  const float side = 4.0f * std::sqrt(float(n) / 100.0f);
  for (size_t i = 0; i < n; ++i) {
    float r = 0.05f + 0.1f * u(rng);
    size_t m = size_t(u(rng) * float(materials + 2));
    std::string name = m == materials ? "mirror" : m == materials + 1 ? "glass" : "m" + std::to_string(m);
    j << ", {\"type\": \"sphere\", \"center\": [" << (u(rng) - 0.5f) * side << ", " << r + 0.5f * u(rng) << ", "
      << (u(rng) - 0.5f) * side << "], \"radius\": " << r << ", \"material\": \"" << name << "\"}";
  }
  j << R"(], "lights": [)";
  for (size_t l = 0; l < lights; ++l)
    j << (l ? ", " : "") << "{\"type\": \"sphere\", \"center\": [" << (u(rng) - 0.5f) * 8.0f << ", " << 3.0f + u(rng)
      << ", " << (u(rng) - 0.5f) * 8.0f << "], \"radius\": 0.2, \"radiance\": [" << 40.0f / float(lights) << ", "
      << 40.0f / float(lights) << ", " << 40.0f / float(lights) << "]}";
  j << R"(], "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]}})";
  return j.str();
}

// The device's traversal against its brute force: a scene that fits the
// uniform block renders to the same bytes through the BVH (the same sphere
// tests, the same random numbers), camera rays, bounces, shadow rays and all.
TEST(Bvh, BothLayoutsGiveTheSameBytes) {
  for (uint32_t seed : {1u, 2u}) {
    Scene scene = parse_scene(sphere_field_json(100, seed, 20, 3), "field.json");
    FrameImages img[2];
    for (int large = 0; large < 2; ++large) {
      RenderSettings s = make_settings(64, 36, 4, 8);
      s.seed = seed;
      s.scene_layout = large ? SceneLayout::kBvh : SceneLayout::kBlock;
      img[large] = render_frame(scene, s);
    }
    EXPECT_EQ(img[0].colour, img[1].colour) << "seed " << seed;
    EXPECT_EQ(img[0].distance, img[1].distance) << "seed " << seed;
  }
  Scene paper = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  FrameImages p[2];
  for (int large = 0; large < 2; ++large) {
    RenderSettings s = make_settings(64, 36, 4, 8);
    s.scene_layout = large ? SceneLayout::kBvh : SceneLayout::kBlock;
    p[large] = render_frame(paper, s);
  }
  EXPECT_EQ(p[0].colour, p[1].colour) << "paper";
}

TEST(Bvh, AutoLayoutFollowsTheScenesSize) {
  Scene small = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  EXPECT_FALSE(uses_bvh(small, SceneLayout::kAuto));
  EXPECT_TRUE(uses_bvh(small, SceneLayout::kBvh));
  Scene cover = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/cover.json");
  EXPECT_GT(cover.spheres.size(), gpu::kMaxSpheres);
  EXPECT_GT(cover.materials.size(), gpu::kMaxMaterials);
  EXPECT_TRUE(uses_bvh(cover, SceneLayout::kAuto));
  EXPECT_THROW(uses_bvh(cover, SceneLayout::kBlock), InputError);
  // Fields that fit the block (the light is a sphere too): below the switch
  // point the block, from it the BVH.
  const Scene below = parse_scene(sphere_field_json(kBvhSwitchSpheres - 2, 3, 8, 1), "below.json");
  const Scene at = parse_scene(sphere_field_json(kBvhSwitchSpheres - 1, 3, 8, 1), "at.json");
  ASSERT_EQ(below.spheres.size(), kBvhSwitchSpheres - 1);
  ASSERT_EQ(at.spheres.size(), kBvhSwitchSpheres);
  ASSERT_LE(at.spheres.size(), gpu::kMaxSpheres);
  EXPECT_FALSE(uses_bvh(below, SceneLayout::kAuto)) << below.spheres.size() << " spheres";
  EXPECT_TRUE(uses_bvh(at, SceneLayout::kAuto)) << at.spheres.size() << " spheres";
}

// 64 lights (four times the uniform block's, so the shader's binary search
// chooses among them): light sampling and the paper's tracer estimate the
// same image, as a whole and block by block (the lights lie at random over
// the field, so a search that chose some lights too often would show as
// regions too bright and others too dark, even where the whole image's mean
// held).
TEST(Bvh, SixtyFourLightsSampledAsTheyShine) {
  Scene scene = parse_scene(sphere_field_json(40, 5, 8, 64), "lights.json");
  constexpr int kW = 32, kH = 18, kBx = 4, kBy = 3;  // 8x6-pixel blocks
  double mean[2], block[2][kBx * kBy];
  for (int ls = 0; ls < 2; ++ls) {
    RenderSettings s = make_settings(kW, kH, 2048, 8);
    s.light_sampling = ls == 1;
    FrameImages img = render_frame(scene, s);
    mean[ls] = 0;
    for (int c = 0; c < 3; ++c) mean[ls] += mean_channel(img, c, 0, 0, kW, kH) / 3;
    for (int b = 0; b < kBx * kBy; ++b) {
      const int x = (b % kBx) * (kW / kBx), y = (b / kBx) * (kH / kBy);
      block[ls][b] = 0;
      for (int c = 0; c < 3; ++c) block[ls][b] += mean_channel(img, c, x, y, x + kW / kBx, y + kH / kBy) / 3;
    }
  }
  EXPECT_NEAR(mean[1] / mean[0], 1.0, 0.03) << "with light sampling " << mean[1] << ", without " << mean[0];
  for (int b = 0; b < kBx * kBy; ++b)
    EXPECT_NEAR(block[1][b] / block[0][b], 1.0, 0.03) << "block " << b << ": with light sampling " << block[1][b]
                                                      << ", without " << block[0][b];
}

// The cover scene renders: finite, the sky where no sphere is, and the
// three large spheres in the middle of the view.
TEST(Bvh, CoverSceneRenders) {
  Scene scene = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/cover.json");
  RenderSettings s = make_settings(64, 36, 16, 8);
  FrameImages img = render_frame(scene, s);
  size_t sky = 0, finite = 0;
  for (size_t i = 0; i < img.distance.size(); ++i) {
    sky += std::isinf(img.distance[i]);
    finite += std::isfinite(img.colour[4 * i]) && std::isfinite(img.colour[4 * i + 1]) &&
              std::isfinite(img.colour[4 * i + 2]);
  }
  EXPECT_EQ(finite, img.distance.size());
  EXPECT_GT(sky, 0u) << "the sky above the horizon";
  EXPECT_LT(sky, img.distance.size() / 3);
  // The centre pixel sees the glass sphere at (0, 1, 0), 12.4 away, or a small one in front of it.
  const float centre = img.distance[18 * 64 + 32];
  EXPECT_GT(centre, 5.0f);
  EXPECT_LT(centre, 12.5f);
  EXPECT_GT(mean_channel(img, 2, 0, 0, 64, 36), 0.1) << "lit by the sky";
}

// 10^5 spheres load, build and render.
TEST(Bvh, HundredThousandSpheresLoadAndRender) {
  const std::string json = sphere_field_json(100000, 9, 50, 2);
  const auto t0 = std::chrono::steady_clock::now();
  Scene scene = parse_scene(json, "field.json");
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(scene.spheres.size(), 100002u);
  RenderSettings s = make_settings(48, 27, 2, 8);
  FrameImages img = render_frame(scene, s);
  double sum = 0;
  size_t hit = 0;
  for (size_t i = 0; i < img.colour.size(); i += 4) {
    ASSERT_TRUE(std::isfinite(img.colour[i]) && std::isfinite(img.colour[i + 1]) && std::isfinite(img.colour[i + 2]));
    sum += img.colour[i];
  }
  for (float d : img.distance) hit += std::isfinite(d);
  EXPECT_GT(sum, 0.0);
  EXPECT_GT(hit, img.distance.size() / 2) << "the field and the ground fill most of the view";
  std::printf("10^5 spheres: parsed in %.2f s\n", load_s);
}

}  // namespace
}  // namespace ag::test
