// afterglow dump SCENE --frames LIST --out DIR: the debugging view of the
// pipeline. For each chosen frame of the run, one multi-layer EXR with every
// image the stages produced (docs/frame-dump.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>

#include "commands.h"
#include "frame_dump.h"
#include "io/image_io.h"
#include "render/renderer.h"
#include "render_flags.h"
#include "shared.h"
#include "util/error.h"

namespace ag::cli {
namespace {

struct DumpCommand {
  RenderFlags flags;
  std::string frames_list;
  std::string out_dir = "out/dump";
};

std::set<uint32_t> parse_frame_list(const std::string& text) {
  std::set<uint32_t> frames;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty() || item.find_first_not_of("0123456789") != std::string::npos || item.size() > 9)
      throw InputError("--frames: expected a comma-separated list of frame numbers, got \"" + text + "\"");
    frames.insert(uint32_t(std::stoul(item)));
  }
  if (frames.empty()) throw InputError("--frames: no frame given");
  return frames;
}

int run_dump(DumpCommand& c) {
  std::set<uint32_t> wanted = parse_frame_list(c.frames_list);
  RenderFlags flags = c.flags;
  uint32_t last = *wanted.rbegin();
  flags.frames = last + 1;
  if (flags.accumulate.empty()) flags.accumulate = "reproject";
  Job job = make_job(flags);
  if (job.settings.accumulate == gpu::kAccumNone)
    throw InputError("--accumulate: the frame dump shows the accumulate stage's images; use plain or reproject");
  job.settings.tonemap = true;
  job.settings.debug_outputs = true;
  std::filesystem::create_directories(c.out_dir);

  vk::Context ctx(c.flags.device.options());
  Renderer renderer(ctx, job.scene, job.settings);
  for (uint32_t f = 0; f <= last; ++f) {
    bool dump = wanted.count(f) > 0;
    renderer.submit_frame(job.pose(f), f, dump, dump);
    renderer.take_finished();  // the dump reports no timings: dropped, so a long run holds none
    if (!dump) continue;
    renderer.finish();
    FrameImages img = renderer.read_back();
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%04u.exr", f);
    std::string path = (std::filesystem::path(c.out_dir) / name).string();
    write_frame_dump(path, img);
    size_t replaced = 0, rejected = 0, chain = 0, mismatch = 0, unsolved = 0, extra_pixels = 0, extra_samples = 0;
    for (uint32_t m : img.mask) {
      replaced += (m & gpu::kMaskNanReplaced) != 0;
      rejected += (m & gpu::kMaskAccepted) == 0;
      chain += (m & gpu::kMaskChain) != 0;
      mismatch += (m & gpu::kMaskChainMismatch) != 0;
      unsolved += (m & gpu::kMaskSolveFailed) != 0;
      const uint32_t k = (m >> gpu::kMaskExtraShift) & 255u;
      extra_pixels += k > 0;
      extra_samples += k;
    }
    // What the history holds after this frame (the accumulated colour) and what
    // it reprojected: a non-finite value there would stay for good.
    // The values the dump's file holds: the accumulated colour's rgb (its file
    // layer has no alpha), the reprojected history's rgba and the count.
    auto nonfinite_rgb = [](const std::vector<float>& rgba) {
      size_t k = 0;
      for (size_t i = 0; i < rgba.size(); ++i) k += i % 4 != 3 && !std::isfinite(rgba[i]);
      return k;
    };
    const bool denoised = !img.accumulated.empty();
    size_t history_nonfinite = nonfinite_rgb(denoised ? img.accumulated : img.colour);
    for (const std::vector<float>* v : {&img.history, &img.count})
      for (float x : *v) history_nonfinite += !std::isfinite(x);
    std::printf("%s: %zu of %zu pixels rejected history, %zu non-finite samples replaced; %zu reprojected through "
                "a specular chain, of which %zu found another chain and %zu were not solved; %zu extra samples "
                "on %zu pixels; %zu non-finite values in the history\n",
                path.c_str(), rejected, img.mask.size(), replaced, chain, mismatch, unsolved, extra_samples,
                extra_pixels, history_nonfinite);
    if (denoised) std::printf("%s: %zu non-finite values in the denoised colour\n", path.c_str(), nonfinite_rgb(img.colour));
  }
  renderer.finish();
  return validation_status(ctx);
}

}  // namespace

void add_dump_command(CLI::App& app, std::function<int()>& action) {
  auto c = std::make_shared<DumpCommand>();
  CLI::App* cmd = app.add_subcommand("dump", "write every image of the pipeline for chosen frames (multi-layer EXR)");
  add_render_flags(cmd, c->flags);
  // The list replaces the shared --frames count for this command.
  cmd->remove_option(cmd->get_option("--frames"));
  cmd->add_option("--frames", c->frames_list, "comma-separated frame numbers to dump, e.g. 10,20")->required();
  cmd->add_option("--out", c->out_dir, "folder for frame_NNNN.exr (default out/dump)");
  cmd->callback([c, &action] {
    action = [c] { return run_guarded([&] { return run_dump(*c); }); };
  });
}

}  // namespace ag::cli
