#include "io/image_io.h"

#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfThreading.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <stdexcept>
#include <thread>

#include "io/atomic_file.h"
#include "util/error.h"

namespace ag::io {
namespace {

// OpenEXR compresses a file's blocks of lines on its global thread pool, which has no threads
// unless asked: one thread a core (ZIP of a 320x180 frame with its layers took 85 ms on one).
int exr_threads() {
  static const int n = [] {
    const int t = std::max(1, int(std::thread::hardware_concurrency()));
    Imf::setGlobalThreadCount(t);
    return t;
  }();
  return n;
}

Imf::Compression to_imf(ExrCompression c) {
  switch (c) {
    case ExrCompression::kZips: return Imf::ZIPS_COMPRESSION;
    case ExrCompression::kPiz: return Imf::PIZ_COMPRESSION;
    case ExrCompression::kDwaa: return Imf::DWAA_COMPRESSION;
    case ExrCompression::kNone: return Imf::NO_COMPRESSION;
    case ExrCompression::kZip: break;
  }
  return Imf::ZIP_COMPRESSION;
}

}  // namespace

bool parse_exr_compression(const std::string& name, ExrCompression& out) {
  static const std::pair<const char*, ExrCompression> names[] = {{"zip", ExrCompression::kZip},
                                                                  {"zips", ExrCompression::kZips},
                                                                  {"piz", ExrCompression::kPiz},
                                                                  {"dwaa", ExrCompression::kDwaa},
                                                                  {"none", ExrCompression::kNone}};
  for (const auto& [n, c] : names)
    if (name == n) {
      out = c;
      return true;
    }
  return false;
}

void write_exr(const std::string& path, uint32_t width, uint32_t height, const std::vector<float>& rgba,
               const std::vector<float>& z, ExrCompression compression) {
  write_atomically(path, [&](const std::string& temp) {
    try {
      Imf::Header header(static_cast<int>(width), static_cast<int>(height));
      header.compression() = to_imf(compression);
      const char* names[] = {"R", "G", "B"};
      for (const char* n : names) header.channels().insert(n, Imf::Channel(Imf::FLOAT));
      if (!z.empty()) header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
      Imf::FrameBuffer fb;
      const size_t xs = 4 * sizeof(float), ys = xs * width;
      char* base = const_cast<char*>(reinterpret_cast<const char*>(rgba.data()));
      for (int c = 0; c < 3; ++c) fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
      if (!z.empty())
        fb.insert("Z", Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(z.data())),
                                  sizeof(float), sizeof(float) * width));
      Imf::OutputFile file(temp.c_str(), header, exr_threads());
      file.setFrameBuffer(fb);
      file.writePixels(int(height));
    } catch (const std::exception& e) {
      throw InputError(path + ": cannot write EXR: " + e.what());
    }
  });
}

void write_exr_layers(const std::string& path, uint32_t width, uint32_t height, const std::vector<ExrLayer>& layers,
                      ExrCompression compression) {
  write_atomically(path, [&](const std::string& temp) {
    try {
      Imf::Header header(static_cast<int>(width), static_cast<int>(height));
      header.compression() = to_imf(compression);
      Imf::FrameBuffer fb;
      for (const auto& layer : layers)
        for (size_t c = 0; c < layer.channels.size(); ++c) {
          std::string name = layer.name.empty() ? layer.channels[c] : layer.name + "." + layer.channels[c];
          header.channels().insert(name, Imf::Channel(Imf::FLOAT));
          char* base = const_cast<char*>(reinterpret_cast<const char*>(layer.data + c));
          fb.insert(name, Imf::Slice(Imf::FLOAT, base, layer.stride * sizeof(float),
                                     size_t(layer.stride) * sizeof(float) * width));
        }
      Imf::OutputFile file(temp.c_str(), header, exr_threads());
      file.setFrameBuffer(fb);
      file.writePixels(int(height));
    } catch (const std::exception& e) {
      throw InputError(path + ": cannot write EXR: " + e.what());
    }
  });
}

std::vector<float> read_exr_channel(const std::string& path, const std::string& channel, uint32_t& width,
                                    uint32_t& height) {
  try {
    Imf::InputFile file(path.c_str());
    auto dw = file.header().dataWindow();
    width = uint32_t(dw.max.x - dw.min.x + 1);
    height = uint32_t(dw.max.y - dw.min.y + 1);
    if (!file.header().channels().findChannel(channel)) throw InputError(path + ": no channel " + channel);
    std::vector<float> data(size_t(width) * height);
    Imf::FrameBuffer fb;
    char* base = reinterpret_cast<char*>(data.data()) - (size_t(dw.min.x) + size_t(dw.min.y) * width) * 4;
    fb.insert(channel, Imf::Slice(Imf::FLOAT, base, 4, 4 * size_t(width)));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return data;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path + ": cannot read EXR: " + e.what());
  }
}

void write_png(const std::string& path, uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba8) {
  std::vector<uint8_t> rgb(size_t(width) * height * 3);
  for (size_t i = 0; i < size_t(width) * height; ++i)
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = rgba8[4 * i + c];
  write_atomically(path, [&](const std::string& temp) {
    if (!stbi_write_png(temp.c_str(), int(width), int(height), 3, rgb.data(), int(width * 3)))
      throw InputError(path + ": cannot write PNG");
  });
}

ExrImage read_exr(const std::string& path) {
  ExrImage img;
  try {
    Imf::InputFile file(path.c_str());
    auto dw = file.header().dataWindow();
    img.width = uint32_t(dw.max.x - dw.min.x + 1);
    img.height = uint32_t(dw.max.y - dw.min.y + 1);
    const size_t n = size_t(img.width) * img.height;
    img.rgb.resize(3 * n);
    bool has_z = file.header().channels().findChannel("Z") != nullptr;
    if (has_z) img.z.resize(n);
    Imf::FrameBuffer fb;
    char* base = reinterpret_cast<char*>(img.rgb.data()) - (size_t(dw.min.x) + size_t(dw.min.y) * img.width) * 12;
    const char* names[] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c)
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), 12, 12 * size_t(img.width)));
    if (has_z) {
      char* zb = reinterpret_cast<char*>(img.z.data()) - (size_t(dw.min.x) + size_t(dw.min.y) * img.width) * 4;
      fb.insert("Z", Imf::Slice(Imf::FLOAT, zb, 4, 4 * size_t(img.width)));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const std::exception& e) {
    throw InputError(path + ": cannot read EXR: " + e.what());
  }
  return img;
}

}  // namespace ag::io
