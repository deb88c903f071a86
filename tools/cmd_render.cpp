// afterglow render SCENE: a headless batch render to EXR and/or PNG.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>

#include "camera/camera.h"
#include "cli_common.h"
#include "commands.h"
#include "io/atomic_file.h"
#include "io/image_io.h"
#include "render/renderer.h"
#include "scene/loader.h"
#include "util/error.h"

namespace ag::cli {
namespace {

struct RenderFlags {
  std::string scene;
  std::string size;
  std::optional<uint32_t> spp, max_depth, seed;
  std::optional<float> exposure;
  uint32_t frames = 1;
  std::vector<std::string> outputs;
  bool stats = false;
  DeviceFlags device;
};

RenderSettings settings_from(const Scene& scene, const RenderFlags& f) {
  RenderSettings s;
  s.width = scene.render.width;
  s.height = scene.render.height;
  s.spp = scene.render.spp;
  s.max_depth = scene.render.max_depth;
  s.seed = scene.render.seed;
  s.exposure = scene.render.exposure;
  if (!f.size.empty()) parse_size("--size", f.size, s.width, s.height);
  if (f.spp) {
    if (*f.spp < 1) throw InputError("--spp: must be at least 1");
    s.spp = *f.spp;
  }
  if (f.max_depth) {
    if (*f.max_depth < 1) throw InputError("--max-depth: must be at least 1");
    s.max_depth = *f.max_depth;
  }
  if (f.seed) s.seed = *f.seed;
  if (f.exposure) {
    if (!std::isfinite(*f.exposure) || std::fabs(*f.exposure) > 64.0f)
      throw InputError("--exposure: must be a finite number of stops in [-64, 64]");
    s.exposure = *f.exposure;
  }
  return s;
}

std::string stem(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  return name.substr(0, name.find_last_of('.'));
}

int run_render(RenderFlags& f) {
  Scene scene = load_scene(f.scene);
  RenderSettings settings = settings_from(scene, f);
  if (f.outputs.empty()) f.outputs = {"out/" + stem(f.scene) + ".exr", "out/" + stem(f.scene) + ".png"};
  bool want_png = false;
  for (const auto& out : f.outputs) {
    std::string ext = io::extension(out);
    if (ext != ".exr" && ext != ".png") throw InputError("--out: " + out + ": the name must end in .exr or .png");
    want_png |= ext == ".png";
    io::prepare_output(out);  // fail now, before rendering, if it cannot be written
  }
  // The tonemap stage runs only when a PNG is wanted.
  settings.tonemap = want_png;

  vk::Context ctx(f.device.options());
  Renderer renderer(ctx, scene, settings);
  auto t0 = std::chrono::steady_clock::now();
  std::vector<FrameStats> all;
  for (uint32_t i = 0; i < f.frames; ++i) {
    renderer.submit_frame(pose_from(scene.camera), i, i + 1 == f.frames);
    for (const auto& st : renderer.take_finished()) all.push_back(st);
  }
  renderer.finish();
  for (const auto& st : renderer.take_finished()) all.push_back(st);
  double wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  FrameImages images = renderer.read_back();

  for (const auto& out : f.outputs) {
    if (io::extension(out) == ".exr")
      io::write_exr(out, images.width, images.height, images.colour, images.distance);
    else
      io::write_png(out, images.width, images.height, images.ldr);
  }

  if (f.stats) {
    std::printf("device: %s (%s)\n", ctx.properties.deviceName, ctx.driver_info.c_str());
    std::printf("size: %ux%u, spp %u, max depth %u\n", settings.width, settings.height, settings.spp,
                settings.max_depth);
    // The first frame pays one-off costs (first touch of the images, lazy
    // driver work): with more than one frame it is left out of the median.
    size_t first = all.size() > 1 ? 1 : 0;
    std::printf("GPU ms per stage, median of %zu frame(s):\n", all.size() - first);
    for (uint32_t s = 0; s < kStageCount; ++s) {
      std::vector<double> ms;
      for (size_t i = first; i < all.size(); ++i)
        if (all[i].stage_ms[s] >= 0) ms.push_back(all[i].stage_ms[s]);
      if (ms.empty()) continue;
      std::sort(ms.begin(), ms.end());
      double med = ms[ms.size() / 2];
      std::printf("%-10s %9.3f ms", stage_name(s), med);
      if (s == kStageRaytrace)
        std::printf("  %.2f Msamples/s", double(settings.width) * settings.height * settings.spp / (med * 1e3));
      std::printf("\n");
    }
    std::printf("frame wall %9.3f ms\n", wall_ms);
  }
  return validation_status(ctx);
}

}  // namespace

void add_render_command(CLI::App& app, std::function<int()>& action) {
  auto flags = std::make_shared<RenderFlags>();
  CLI::App* cmd = app.add_subcommand("render", "render a scene headless to EXR and/or PNG");
  cmd->add_option("scene", flags->scene, "scene file (JSON, see docs/scene-format.md)")->required();
  cmd->add_option("--size", flags->size, "image size WIDTHxHEIGHT (default: the scene's)");
  cmd->add_option("--spp", flags->spp, "samples per pixel (default: the scene's)");
  cmd->add_option("--max-depth", flags->max_depth, "path segments, the camera ray included (default: the scene's)");
  cmd->add_option("--seed", flags->seed, "random seed (default: the scene's)");
  cmd->add_option("--exposure", flags->exposure, "exposure in stops for PNG output (default: the scene's)");
  cmd->add_option("--out", flags->outputs,
                  "output file, .exr (linear RGB + Z distance) or .png (tonemapped sRGB); repeatable "
                  "(default: out/SCENE.exr and out/SCENE.png)");
  cmd->add_option("--frames", flags->frames, "frames to render; the last one is written")->check(CLI::Range(1u, 1u << 30));
  cmd->add_flag("--stats", flags->stats, "print each stage's GPU time and the raytrace stage's Msamples/s");
  add_device_flags(cmd, flags->device);
  cmd->callback([flags, &action] {
    action = [flags] { return run_guarded([&] { return run_render(*flags); }); };
  });
}

}  // namespace ag::cli
