// afterglow dump SCENE --frames LIST --out DIR: the debugging view of the
// pipeline. For each chosen frame of the run, one multi-layer EXR with every
// image the stages produced (docs/frame-dump.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>

#include "commands.h"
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

void write_dump(const std::string& path, const FrameImages& img) {
  const size_t n = size_t(img.width) * img.height;
  std::vector<float> mask(n, 0.0f), nan_replaced(n, 0.0f), ldr(3 * n);
  for (size_t i = 0; i < img.mask.size(); ++i) {
    mask[i] = (img.mask[i] & gpu::kMaskAccepted) ? 1.0f : 0.0f;
    nan_replaced[i] = (img.mask[i] & gpu::kMaskNanReplaced) ? 1.0f : 0.0f;
  }
  std::vector<float> reason(n, 0.0f);  // 0 accepted, 1 off screen, 2 distance, 3 reset
  for (size_t i = 0; i < img.mask.size(); ++i) {
    uint32_t m = img.mask[i];
    reason[i] = (m & gpu::kMaskOffscreen) ? 1.0f : (m & gpu::kMaskDistance) ? 2.0f : (m & gpu::kMaskReset) ? 3.0f : 0.0f;
  }
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) ldr[3 * i + c] = img.ldr.empty() ? 0.0f : img.ldr[4 * i + c] / 255.0f;
  std::vector<io::ExrLayer> layers = {
      {"raw", {"R", "G", "B"}, img.raw.data(), 4},
      {"distance", {"Z"}, img.distance.data(), 1},
      {"history", {"R", "G", "B", "A"}, img.history.data(), 4},
      {"history_distance", {"Z"}, img.history_distance.data(), 1},
      {"mask", {"Y"}, mask.data(), 1},
      {"reject_reason", {"Y"}, reason.data(), 1},
      {"nan_replaced", {"Y"}, nan_replaced.data(), 1},
      {"accumulated", {"R", "G", "B", "A"}, img.colour.data(), 4},
      {"tonemapped", {"R", "G", "B"}, ldr.data(), 3},
  };
  io::write_exr_layers(path, img.width, img.height, layers);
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
    if (!dump) continue;
    renderer.finish();
    FrameImages img = renderer.read_back();
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%04u.exr", f);
    std::string path = (std::filesystem::path(c.out_dir) / name).string();
    write_dump(path, img);
    size_t replaced = 0, rejected = 0;
    for (uint32_t m : img.mask) {
      replaced += (m & gpu::kMaskNanReplaced) != 0;
      rejected += (m & gpu::kMaskAccepted) == 0;
    }
    std::printf("%s: %zu of %zu pixels rejected history, %zu non-finite samples replaced\n", path.c_str(),
                rejected, img.mask.size(), replaced);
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
