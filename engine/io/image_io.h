// image_io.h: EXR (linear float R, G, B and the distance as Z) and PNG (the
// tonemapped sRGB image) writers, and an EXR reader for tests and tools.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ag::io {

// OpenEXR's compressions offered: ZIP (16 lines a block, lossless, the
// default), ZIPS (one line a block), PIZ (wavelet, lossless), DWAA (lossy, for
// previews), none.
enum class ExrCompression { kZip, kZips, kPiz, kDwaa, kNone };
// "zip" -> kZip, ...; nullopt-like false for an unknown name.
bool parse_exr_compression(const std::string& name, ExrCompression& out);

// rgba: 4 floats per pixel (alpha is ignored); z: one float per pixel, or empty.
void write_exr(const std::string& path, uint32_t width, uint32_t height, const std::vector<float>& rgba,
               const std::vector<float>& z, ExrCompression compression = ExrCompression::kZip);
// A multi-layer EXR (one part, channels named LAYER.C), the frame dump's format.
struct ExrLayer {
  std::string name;                 // e.g. "raw"; channels become raw.R, raw.G, ... ("" : R, G, ...)
  std::vector<std::string> channels;  // e.g. {"R", "G", "B"} or {"Z"}
  const float* data;                // interleaved, stride floats per pixel
  uint32_t stride;                  // floats per pixel in data
};
void write_exr_layers(const std::string& path, uint32_t width, uint32_t height, const std::vector<ExrLayer>& layers,
                      ExrCompression compression = ExrCompression::kZip);
// Reads one channel by its full name ("mask.Y"); throws if absent.
std::vector<float> read_exr_channel(const std::string& path, const std::string& channel, uint32_t& width,
                                    uint32_t& height);

// rgba8: 4 bytes per pixel, written as RGB.
void write_png(const std::string& path, uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba8);

struct ExrImage {
  uint32_t width = 0, height = 0;
  std::vector<float> rgb;  // 3 floats per pixel
  std::vector<float> z;    // empty without a Z channel
};
ExrImage read_exr(const std::string& path);

}  // namespace ag::io
