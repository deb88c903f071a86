// image_io.h: EXR (linear float R, G, B and the distance as Z) and PNG (the
// tonemapped sRGB image) writers, and an EXR reader for tests and tools.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ag::io {

// rgba: 4 floats per pixel (alpha is ignored); z: one float per pixel, or empty.
void write_exr(const std::string& path, uint32_t width, uint32_t height, const std::vector<float>& rgba,
               const std::vector<float>& z);
// rgba8: 4 bytes per pixel, written as RGB.
void write_png(const std::string& path, uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba8);

struct ExrImage {
  uint32_t width = 0, height = 0;
  std::vector<float> rgb;  // 3 floats per pixel
  std::vector<float> z;    // empty without a Z channel
};
ExrImage read_exr(const std::string& path);

}  // namespace ag::io
