// render_helpers.h: render a scene given as JSON text on lavapipe (or the
// automatic device) through the engine, for the analytic tests.
#pragma once

#include <memory>
#include <string>

#include "render/renderer.h"
#include "scene/loader.h"
#include "vk/context.h"

namespace ag::test {

// One context per test process; validation on when AFTERGLOW_TEST_VALIDATION is set.
vk::Context& context();

struct Rendered {
  Scene scene;
  FrameImages images;
};

// Settings default to the scene's render block; override what the test needs.
Rendered render_json(const std::string& json, uint32_t width, uint32_t height, uint32_t spp, uint32_t max_depth,
                     uint32_t seed = 0, uint32_t frames = 1);

// Mean of one channel (0..2) of the colour image over a pixel rectangle.
double mean_channel(const FrameImages& img, int channel, uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1);

}  // namespace ag::test
