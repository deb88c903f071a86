// The scene loader: shipped scenes load, and every kind of bad input gives one
// InputError naming the file and the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <limits>

#include "render/scene_buffers.h"
#include "scene/bvh.h"
#include "scene/features.h"
#include "scene/loader.h"
#include "shared.h"
#include "util/error.h"

namespace ag {
namespace {

const std::string kValid = R"({
  "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40},
  "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "s": {"dielectric": {"ior": 1.5}}},
  "objects": [{"type": "plane", "normal": [0, 2, 0], "offset": 0, "material": "g"},
              {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "s"}],
  "lights": [{"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [20, 20, 20]}],
  "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]},
  "render": {"width": 320, "height": 180, "spp": 2, "max_depth": 8}
})";

std::string replaced(const std::string& from, const std::string& to) {
  std::string s = kValid;
  auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

// Expects an InputError whose message has each of the parts.
void expect_error(const std::string& json, std::initializer_list<const char*> parts) {
  try {
    parse_scene(json, "bad.json");
    ADD_FAILURE() << "no error for: " << json;
  } catch (const InputError& e) {
    std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.json", 0), 0u) << msg;
    for (const char* p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

TEST(SceneLoader, ValidSceneLoads) {
  Scene s = parse_scene(kValid, "ok.json");
  EXPECT_EQ(s.spheres.size(), 2u);  // the light is a sphere too
  EXPECT_EQ(s.planes.size(), 1u);
  EXPECT_FLOAT_EQ(s.planes[0].normal.y, 1.0f) << "normals are normalised";
  EXPECT_EQ(s.render.width, 320u);
  EXPECT_TRUE(s.materials[s.spheres[1].material].emissive);
}

TEST(SceneLoader, ShippedScenesLoad) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(AFTERGLOW_SOURCE_DIR "/scenes")) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW(load_scene(e.path().string())) << e.path();
    ++n;
  }
  EXPECT_GE(n, 5);
}

TEST(SceneLoader, PaperSceneIsThePapers) {
  Scene s = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  ASSERT_EQ(s.spheres.size(), 4u);
  EXPECT_EQ(s.spheres[0].center, glm::vec3(-1.1f, 0.5f, 0.0f));
  EXPECT_EQ(s.materials[s.spheres[0].material].diffuse_albedo, glm::vec3(0.7f, 0.2f, 0.2f));
  EXPECT_FLOAT_EQ(s.materials[s.spheres[1].material].ior, 1.5f);
  EXPECT_EQ(s.materials[s.spheres[2].material].metal_albedo, glm::vec3(0.8f));
  const Material& light = s.materials[s.spheres[3].material];
  EXPECT_TRUE(light.emissive);
  EXPECT_EQ(light.emission, glm::vec3(20.0f));
  EXPECT_EQ(s.spheres[3].center, glm::vec3(0.0f, 3.0f, 1.0f));
  EXPECT_EQ(s.sky.a, glm::vec3(0.10f, 0.12f, 0.15f));
  EXPECT_EQ(s.camera.position, glm::vec3(0, 1, 4));
  EXPECT_FLOAT_EQ(s.camera.vfov_deg, 40.0f);
  EXPECT_EQ(s.render.max_depth, 8u);
  EXPECT_EQ(s.render.width, 1280u);
  EXPECT_EQ(s.render.height, 720u);
}

TEST(SceneLoader, MalformedJsonNamesLineAndColumn) {
  expect_error("{\n  \"camera\": {,\n}", {"bad.json:2:", "malformed JSON"});
}

TEST(SceneLoader, MissingField) { expect_error(replaced(R"("radius": 0.5, "material": "s")", R"("material": "s")"), {"objects[1].radius", "missing"}); }
TEST(SceneLoader, UnknownField) { expect_error(replaced(R"("vfov": 40)", R"("vfov": 40, "fov": 3)"), {"camera.fov", "unknown"}); }
TEST(SceneLoader, UnknownTopLevelField) { expect_error(replaced(R"("sky":)", R"("skies": 1, "sky":)"), {"skies", "unknown"}); }
TEST(SceneLoader, WrongType) { expect_error(replaced(R"("radius": 0.5)", R"("radius": "big")"), {"objects[1].radius", "number"}); }
TEST(SceneLoader, InfiniteNumber) { expect_error(replaced(R"("radius": 0.5)", R"("radius": 1e999)"), {"1e999", "finite"}); }
TEST(SceneLoader, FloatOverflow) { expect_error(replaced(R"([0, 3, 1])", R"([0, 1e300, 1])"), {"lights[0].center[1]", "finite"}); }
TEST(SceneLoader, NanLiteralIsMalformed) { expect_error(replaced(R"("radius": 0.5)", R"("radius": NaN)"), {"malformed JSON"}); }
TEST(SceneLoader, NegativeRadius) { expect_error(replaced(R"("radius": 0.5, "material")", R"("radius": -0.5, "material")"), {"objects[1].radius", "> 0"}); }
TEST(SceneLoader, LightRadius) { expect_error(replaced(R"("radius": 0.5, "radiance")", R"("radius": 0, "radiance")"), {"lights[0].radius"}); }
TEST(SceneLoader, IorNotPositive) { expect_error(replaced(R"("ior": 1.5)", R"("ior": 0)"), {"materials.s.dielectric.ior", "> 0"}); }
TEST(SceneLoader, AbsorptionOutOfRange) {
  expect_error(replaced(R"("ior": 1.5}})", R"("ior": 1.5}, "absorption": [0.5, 1.2, 1]})"), {"materials.s.absorption", "[0, 1]"});
  expect_error(replaced(R"("ior": 1.5}})", R"("ior": 1.5}, "absorption": [-0.1, 1, 1]})"), {"materials.s.absorption"});
}
TEST(SceneLoader, FieldOfView) {
  expect_error(replaced(R"("vfov": 40)", R"("vfov": 180)"), {"camera.vfov", "(0, 180)"});
  expect_error(replaced(R"("vfov": 40)", R"("vfov": 0)"), {"camera.vfov"});
}
TEST(SceneLoader, MaxDepth) { expect_error(replaced(R"("max_depth": 8)", R"("max_depth": 0)"), {"render.max_depth"}); }
TEST(SceneLoader, SppZero) { expect_error(replaced(R"("spp": 2)", R"("spp": 0)"), {"render.spp"}); }
TEST(SceneLoader, SizeZero) { expect_error(replaced(R"("width": 320)", R"("width": 0)"), {"render.width"}); }
TEST(SceneLoader, UnknownMaterial) { expect_error(replaced(R"("material": "s")", R"("material": "gold")"), {"objects[1].material", "gold"}); }
TEST(SceneLoader, UpParallelToView) {
  expect_error(replaced(R"("up": [0, 1, 0])", R"("up": [0, -0.5, -4])"), {"camera.up", "parallel"});
}
TEST(SceneLoader, AlbedoAboveOne) { expect_error(replaced(R"([0.5, 0.5, 0.5])", R"([0.5, 1.5, 0.5])"), {"materials.g.diffuse.albedo"}); }
TEST(SceneLoader, NoLobe) { expect_error(replaced(R"({"dielectric": {"ior": 1.5}})", R"({"absorption": [1, 1, 1]})"), {"materials.s", "at least one"}); }
TEST(SceneLoader, MissingFile) {
  try {
    load_scene("no/such/scene.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/scene.json"), std::string::npos);
  }
}

TEST(SceneFeatures, ShippedScenes) {
  using namespace gpu;
  auto f = [](const char* name) { return scene_features(load_scene(std::string(AFTERGLOW_SOURCE_DIR "/scenes/") + name)); };
  EXPECT_EQ(f("paper.json"), kFeatureDiffuse | kFeatureMetal | kFeatureDielectric | kFeatureEmitter);
  EXPECT_EQ(f("paper-tinted.json"),
            kFeatureDiffuse | kFeatureMetal | kFeatureDielectric | kFeatureEmitter | kFeatureAbsorption);
  EXPECT_EQ(f("glass-checker.json"), kFeatureDiffuse | kFeatureChecker | kFeatureDielectric | kFeatureAbsorption |
                                         kFeatureEmitter | kFeatureSkyGradient);
  EXPECT_EQ(f("furnace.json"), kFeatureDiffuse);
  EXPECT_EQ(f("diffuse.json"), kFeatureDiffuse | kFeatureEmitter);
  EXPECT_EQ(f("two-lights.json"), kFeatureDiffuse | kFeatureMetal | kFeatureDielectric | kFeatureEmitter);
  EXPECT_EQ(f("all-features.json"), kFeatureAll);
  EXPECT_EQ(f("furnace-glass.json"), kFeatureDielectric);
}

TEST(SceneFeatures, UnusedMaterialsDoNotCount) {
  Scene s = parse_scene(replaced(R"("s": {"dielectric")", R"("x": {"metal": {"albedo": [1, 1, 1], "fuzz": 0.5}}, "s": {"dielectric")"), "x.json");
  EXPECT_EQ(scene_features(s) & gpu::kFeatureMetal, 0u);
}

// Past the limits: the field, and for spheres and materials the memory the
// scene would need (a real 2^25-sphere file would be gigabytes of JSON, so the
// counts go to the check the loader applies).
TEST(SceneLoader, CountsPastTheLimitsNameTheFieldAndTheMemory) {
  try {
    check_scene_counts("big.json", 40000000, 1, 10, 1);
    ADD_FAILURE() << "no error for 4e7 spheres";
  } catch (const InputError& e) {
    std::string msg = e.what();
    EXPECT_EQ(msg.rfind("big.json: objects: 40000000 spheres would need about 7.2 GiB", 0), 0u) << msg;
  }
  try {
    check_scene_counts("big.json", 10, 1, 20000000, 1);
    ADD_FAILURE() << "no error for 2e7 materials";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.json: materials: 20000000 materials would need about 1.8 GiB"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(check_scene_counts("ok.json", kMaxSceneSpheres, 16, kMaxSceneMaterials, kMaxSceneLights));
}

// 257 lights and 17 planes in a real file.
TEST(SceneLoader, TooManyLightsOrPlanes) {
  std::string lights;
  for (int i = 0; i < 257; ++i)
    lights += std::string(i ? ", " : "") + R"({"type": "sphere", "center": [0, 3, 1], "radius": 0.1, "radiance": [1, 1, 1]})";
  expect_error(replaced(R"("lights": [{"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [20, 20, 20]}])",
                        "\"lights\": [" + lights + "]"),
               {"lights", "at most 256"});
  std::string planes;
  for (int i = 0; i < 17; ++i)
    planes += R"({"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "s"}, )";
  expect_error(replaced(R"("objects": [)", "\"objects\": [" + planes), {"objects", "at most 16 planes"});
}

// Caught by the scene fuzz target's checks (docs/reliability.md, "Fuzzing"):
// lengths whose squares overflow a float gave the renderer a NaN camera basis,
// or a zero plane normal, from a scene the loader had accepted.
TEST(SceneLoader, LengthsPastSinglePrecisionAreRefused) {
  expect_error(replaced(R"("position": [0, 1, 4], "look_at": [0, 0.5, 0])", R"("position": [3e38, 0, 0], "look_at": [-3e38, 0, 0])"),
               {"camera.look_at", "single precision"});
  expect_error(replaced(R"("look_at": [0, 0.5, 0])", R"("look_at": [0, 0.5, 1e20])"), {"camera.look_at", "single precision"});
  expect_error(replaced(R"("up": [0, 1, 0])", R"("up": [0, 1e-22, 0])"), {"camera.up", "single precision"});
  expect_error(replaced(R"("normal": [0, 2, 0])", R"("normal": [3e38, 3e38, 0])"), {"objects[0].normal", "single precision"});
  // Far, but within range.
  Scene far = parse_scene(replaced(R"("look_at": [0, 0.5, 0])", R"("look_at": [0, 0.5, -1e15])"), "far.json");
  EXPECT_EQ(far.camera.look_at.z, -1e15f);
  Scene big = parse_scene(replaced(R"("normal": [0, 2, 0])", R"("normal": [0, 1e18, 0])"), "big.json");
  EXPECT_FLOAT_EQ(big.planes[0].normal.y, 1.0f);
}

// Found by the scene fuzz target's tree check: a scene with no sphere under
// --scene-layout bvh had a BVH whose root (count 0) read as an interior node
// with children 0 and 1: past the end of the node array, and on the device a
// traversal that never ended.
TEST(SceneLoader, NoSphereBvhIsARootNoRayEnters) {
  Scene s = parse_scene(R"({"camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}})", "planes.json");
  ASSERT_TRUE(s.spheres.empty());
  EXPECT_TRUE(uses_bvh(s, SceneLayout::kBvh));
  Bvh bvh = build_bvh(s.spheres);
  ASSERT_EQ(bvh.nodes.size(), 1u);
  EXPECT_EQ(bvh.depth, 1u);
  for (glm::vec3 d : {glm::vec3(0, 0, -1), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0), glm::normalize(glm::vec3(1, 1, 1)),
                      glm::normalize(glm::vec3(-1, -2, 3))})
    for (float t_max : {1e30f, std::numeric_limits<float>::infinity()})
      EXPECT_EQ(closest_sphere_bvh(bvh, s.spheres, s.camera.position, d, t_max).sphere, -1);
}

// Caught by the scene fuzz target under UBSan: centres at +-3e38 made the
// centroid extent overflow, and the SAH bin of a centroid (0 * inf = NaN) an
// undefined cast to int that indexed far outside the bins. The tree is still
// built, and finds what brute force does.
TEST(SceneLoader, BvhOfCentresAtTheEdgeOfFloat) {
  std::string objects;
  for (int i = 0; i < 20; ++i) {
    const char* x = i % 3 == 0 ? "3e38" : i % 3 == 1 ? "-3e38" : "0";
    objects += std::string(i ? ", " : "") + R"({"type": "sphere", "center": [)" + x + ", " + std::to_string(i) +
               R"(, -2], "radius": 0.4, "material": "g"})";
  }
  Scene s = parse_scene(replaced(R"("objects": [{"type": "plane", "normal": [0, 2, 0], "offset": 0, "material": "g"},
              {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "s"}])",
                                 "\"objects\": [" + objects + "]"),
                        "edge.json");
  Bvh bvh = build_bvh(s.spheres);
  EXPECT_LE(bvh.binary_depth, gpu::kBvhMaxDepth);
  EXPECT_LE(bvh.depth, std::max(1u, bvh.binary_depth / 2));
  std::vector<uint32_t> order = bvh.order;
  std::sort(order.begin(), order.end());
  for (uint32_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
  for (int y = 0; y < 21; ++y) {
    const glm::vec3 o(0, float(y), 4), d(0, 0, -1);
    EXPECT_EQ(closest_sphere_bvh(bvh, s.spheres, o, d, 1e30f).sphere, closest_sphere_brute(s.spheres, o, d, 1e30f).sphere) << y;
  }
}

}  // namespace
}  // namespace ag
