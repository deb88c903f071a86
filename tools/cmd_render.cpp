// afterglow render SCENE: a headless batch render, one frame or a sequence,
// to EXR and/or PNG.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "io/atomic_file.h"
#include "render/renderer.h"
#include "render_flags.h"
#include "sequence.h"
#include "util/error.h"

namespace ag::cli {
namespace {

struct RenderCommand {
  RenderFlags flags;
  std::vector<std::string> outputs;
  bool stats = false;
  bool resume = false;
  bool layers = false;
  std::string frame_log;
};

void print_stats(const vk::Context& ctx, const Job& job, const SceneBuffers& scene,
                 const std::vector<FrameStats>& all) {
  const RenderSettings& s = job.settings;
  std::printf("device: %s (%s)\n", ctx.properties.deviceName, ctx.driver_info.c_str());
  std::printf("size: %ux%u, spp %u, max depth %u, accumulate %s, frames %u\n", s.width, s.height, s.spp,
              s.max_depth, accumulate_name(s.accumulate), job.frames);
  if (scene.large)
    std::printf("scene: %zu spheres in a BVH of %u nodes, depth %u, built in %.1f ms; %.1f MiB of scene buffers\n",
                job.scene.spheres.size(), scene.bvh_nodes, scene.bvh_depth, scene.bvh_build_ms,
                double(scene.bytes) / double(1u << 20));
  else
    std::printf("scene: %zu spheres in the uniform block (every sphere tested)\n", job.scene.spheres.size());
  // The first frame pays one-off costs (first touch of the images, lazy driver
  // work): with more than one frame it is left out of the median.
  size_t first = all.size() > 1 ? 1 : 0;
  std::printf("GPU ms per stage, median of %zu frame(s):\n", all.size() - first);
  for (uint32_t st = 0; st < kStageCount; ++st) {
    std::vector<double> ms;
    for (size_t i = first; i < all.size(); ++i)
      if (all[i].stage_ms[st] >= 0) ms.push_back(all[i].stage_ms[st]);
    if (ms.empty()) continue;
    std::sort(ms.begin(), ms.end());
    double med = ms[ms.size() / 2];
    std::printf("%-10s %9.3f ms", stage_name(st), med);
    if (st == kStageRaytrace) std::printf("  %.2f Msamples/s", double(s.width) * s.height * s.spp / (med * 1e3));
    std::printf("\n");
  }
}

// Every frame's GPU ms per stage, for the report.
void write_frame_log(const std::string& path, const vk::Context& ctx, const Job& job, const std::vector<FrameStats>& all) {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& st : all)
    frames.push_back({{"frame", st.frame},
                      {"raytrace_ms", st.stage_ms[kStageRaytrace]},
                      {"accumulate_ms", st.stage_ms[kStageAccumulate]},
                      {"tonemap_ms", st.stage_ms[kStageTonemap]},
                      {"extra_ms", st.stage_ms[kStageExtra]}});
  nlohmann::json root = {{"device", ctx.properties.deviceName}, {"driver", ctx.driver_info},
                         {"size", {job.settings.width, job.settings.height}},
                         {"spp", job.settings.spp},
                         {"accumulate", accumulate_name(job.settings.accumulate)},
                         {"frames", frames}};
  io::write_atomically(path, [&](const std::string& temp) {
    std::ofstream f(temp);
    f << root.dump(1) << "\n";
    if (!f) throw InputError(path + ": cannot write");
  });
}

// With --resume, the first frame whose outputs are not all on disk.
uint32_t first_missing_frame(const RenderCommand& c, uint32_t frames) {
  for (uint32_t f = 0; f < frames; ++f)
    for (const auto& out : c.outputs)
      if (!std::filesystem::exists(frame_name(out, f))) return f;
  return frames;
}

int run_render(RenderCommand& c) {
  Job job = make_job(c.flags);
  std::string stem = std::filesystem::path(c.flags.scene).stem().string();
  if (c.outputs.empty()) c.outputs = {"out/" + stem + ".exr", "out/" + stem + ".png"};
  bool every_frame = false;
  for (const auto& out : c.outputs) every_frame |= has_frame_pattern(out);
  job.settings.tonemap = check_outputs(c.outputs);  // the tonemap stage runs only for PNG

  uint32_t start = 0;  // first frame written
  if (c.resume) {
    if (!every_frame) throw InputError("--resume: needs an --out name with a frame number (e.g. frame_%04d.png)");
    start = first_missing_frame(c, job.frames);
    if (start == job.frames) {
      std::fprintf(stderr, "afterglow: --resume: all %u frames are on disk; nothing to render\n", job.frames);
      return kExitOk;
    }
  }

  vk::Context ctx(c.flags.device.options());
  Renderer renderer(ctx, job.scene, job.settings);
  install_interrupt_handler();
  Progress progress(job.frames);
  std::vector<FrameStats> all;
  uint32_t done = 0;
  bool stopped = false;
  // Frames before `start` only rebuild the history (--resume): not written.
  for (uint32_t f = 0; f < job.frames; ++f) {
    stopped = interrupted();
    const bool last = f + 1 == job.frames || stopped;
    const bool write = f >= start && (every_frame || last);
    renderer.submit_frame(job.pose(f), f, write);
    if (write) {
      // The read-back buffers are single: wait for this frame before the next.
      renderer.finish();
      write_outputs(c.outputs, f, renderer.read_back(), c.layers);
    }
    for (const auto& st : renderer.take_finished()) all.push_back(st);
    ++done;
    progress.frame_done(uint32_t(all.size()));
    if (last) break;
  }
  renderer.finish();
  for (const auto& st : renderer.take_finished()) all.push_back(st);
  progress.finish(done);
  if (c.stats) print_stats(ctx, job, renderer.scene_buffers(), all);
  if (!c.frame_log.empty()) write_frame_log(c.frame_log, ctx, job, all);
  int status = validation_status(ctx);
  if (stopped) {
    std::fprintf(stderr, "afterglow: interrupted after frame %u\n", done - 1);
    return kExitInterrupted;
  }
  return status;
}

}  // namespace

void add_render_command(CLI::App& app, std::function<int()>& action) {
  auto c = std::make_shared<RenderCommand>();
  CLI::App* cmd = app.add_subcommand("render", "render a scene headless to EXR and/or PNG, one frame or a sequence");
  add_render_flags(cmd, c->flags);
  cmd->add_option("--out", c->outputs,
                  "output file, .exr (linear RGB + Z distance) or .png (tonemapped sRGB); repeatable; a frame "
                  "number such as frame_%04d.png writes every frame, else only the last "
                  "(default: out/SCENE.exr and out/SCENE.png)");
  cmd->add_flag("--stats", c->stats, "print each stage's GPU time and the raytrace stage's Msamples/s");
  cmd->add_flag("--layers", c->layers,
                "EXR outputs also carry mask (1 where history was accepted) and count (frames accumulated)");
  cmd->add_option("--frame-log", c->frame_log, "write every frame's GPU ms per stage as JSON");
  cmd->add_flag("--resume", c->resume,
                "skip frames whose outputs exist; the frames before the first missing one are rendered again, "
                "unwritten, to rebuild the history");
  cmd->callback([c, &action] {
    action = [c] { return run_guarded([&] { return run_render(*c); }); };
  });
}

}  // namespace ag::cli
