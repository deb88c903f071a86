// The feature-specialised raytrace pipeline against the generic one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "render_helpers.h"
#include "scene/features.h"
#include "shared.h"

namespace ag::test {
namespace {

FrameImages render_scene(const std::string& name, bool generic) {
  Scene scene = load_scene(std::string(AFTERGLOW_SOURCE_DIR "/scenes/") + name);
  RenderSettings s = make_settings(96, 54, 4, 8);
  s.seed = 3;
  s.generic = generic;
  s.tonemap = true;
  return render_frame(scene, s);
}

// Identical bytes: the specialisation removes code whose branches a scene
// never takes, so no float operation of a taken path changes (the compiler is
// not allowed to reassociate float arithmetic without fast-math).
TEST(Specialisation, SameImageAsTheGenericPipeline) {
  for (const char* name : {"paper.json", "glass-checker.json", "diffuse.json", "all-features.json", "furnace.json"}) {
    FrameImages a = render_scene(name, false), b = render_scene(name, true);
    EXPECT_EQ(a.colour, b.colour) << name;
    EXPECT_EQ(a.distance, b.distance) << name;
    EXPECT_EQ(a.ldr, b.ldr) << name;
  }
}

// The raytrace stage's spread tile order (raytrace_stage.cpp tile_row_stride)
// only reorders workgroups: every pixel gets the same samples, so the same bytes.
// Odd sizes too, where the last tile row is partial and the stride must still
// be a permutation of the rows.
TEST(Specialisation, TileOrderDoesNotChangeTheImage) {
  Scene scene = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  for (auto [w, h] : {std::pair{96u, 54u}, std::pair{37u, 61u}, std::pair{8u, 24u}, std::pair{5u, 3u}}) {
    RenderSettings s = make_settings(w, h, 2, 8);
    s.seed = 5;
    s.spread_rows = true;
    FrameImages spread = render_frame(scene, s);
    s.spread_rows = false;
    FrameImages linear = render_frame(scene, s);
    EXPECT_EQ(spread.colour, linear.colour) << w << "x" << h;
    EXPECT_EQ(spread.distance, linear.distance) << w << "x" << h;
  }
}

TEST(Specialisation, EveryFeatureSceneRendersCorrectly) {
  Scene scene = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/all-features.json");
  EXPECT_EQ(scene_features(scene), gpu::kFeatureAll) << describe_features(scene_features(scene));
  FrameImages img = render_scene("all-features.json", false);
  double sum = 0;
  for (float v : img.colour) {
    ASSERT_TRUE(std::isfinite(v));
    ASSERT_GE(v, 0.0f);
    sum += v;
  }
  EXPECT_GT(sum / img.colour.size(), 0.05) << "lit, not black";
  // The checker (albedo 0.8 and 0.2) shows along the bottom row of the ground:
  // its lightest cells at least 2.5 times the radiance of its darkest.
  float lo = 1e30f, hi = 0.0f;
  for (uint32_t x = 0; x < img.width; ++x) {
    float g = img.colour[4 * ((img.height - 1) * img.width + x) + 1];
    lo = std::min(lo, g);
    hi = std::max(hi, g);
  }
  EXPECT_GT(hi, 2.5f * lo) << lo << " " << hi;
}

}  // namespace
}  // namespace ag::test
