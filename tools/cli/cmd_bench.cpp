// afterglow bench SCENE: the timing harness. For each configuration (spp x
// accumulate x alpha), GPU ms per stage from timestamp queries and the whole
// frame's wall time, as median, min and max over the repeats; a table on
// stdout and the same data as JSON.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "io/atomic_file.h"
#include "render/renderer.h"
#include "render_flags.h"
#include "scene/features.h"
#include "shared.h"
#include "util/error.h"
#include "vk/oneshot.h"

namespace ag::cli {
namespace {

struct BenchCommand {
  RenderFlags flags;
  std::string spp_list = "1", accumulate_list = "none", alpha_list = "0.1", denoise_list = "off";
  std::string trace_list = "1";
  uint32_t warmup = 3, repeat = 10;
  std::string json_out;
  bool count_rays = false, fma_ceiling = false, steady = false;
};

std::vector<std::string> split(const std::string& flag, const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  if (out.empty()) throw InputError(flag + ": empty list");
  return out;
}

struct Summary {
  double median = 0, min = 0, max = 0;
};

Summary summarise(std::vector<double> v) {
  if (v.empty()) return {-1, -1, -1};
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  double med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {med, v.front(), v.back()};
}

nlohmann::json to_json(const Summary& s) { return {{"median", s.median}, {"min", s.min}, {"max", s.max}}; }

int run_bench(BenchCommand& c) {
  if (c.repeat < 1) throw InputError("--repeat: must be at least 1");
  // Validate everything before the first measurement.
  std::vector<uint32_t> spps;
  for (const auto& s : split("--spp", c.spp_list)) {
    char* end = nullptr;
    unsigned long v = std::strtoul(s.c_str(), &end, 10);
    if (*end || v < 1 || v > (1u << 20)) throw InputError("--spp: \"" + s + "\" is not a whole number >= 1");
    spps.push_back(uint32_t(v));
  }
  std::vector<uint32_t> modes;
  for (const auto& m : split("--accumulate", c.accumulate_list)) modes.push_back(parse_accumulate("--accumulate", m));
  std::vector<uint32_t> denoisers;
  for (const auto& d : split("--denoise", c.denoise_list)) denoisers.push_back(parse_denoise("--denoise", d));
  std::vector<uint32_t> fractions;
  for (const auto& t : split("--trace-fraction", c.trace_list))
    fractions.push_back(parse_trace_fraction("--trace-fraction", t));
  std::vector<std::string> alphas = split("--alpha", c.alpha_list);
  for (const auto& a : alphas) parse_alpha("--alpha", a);
  if (!c.json_out.empty()) io::prepare_output(c.json_out);

  RenderFlags base = c.flags;
  base.accumulate = "none";
  base.denoise = "off";
  base.trace_fraction = "1";
  Job job = make_job(base);
  const uint32_t frames = c.flags.frames.value_or(job.path.kind == CameraPath::Kind::kFile ? job.frames : 30);
  job.settings.tonemap = true;  // a displayed frame has all three stages
  if (c.steady && job.path.kind == CameraPath::Kind::kFile && c.warmup + frames > job.frames)
    throw InputError("--steady: the camera-path file " + c.flags.camera_path + " has " + std::to_string(job.frames) +
                     " frames, fewer than --warmup + --frames (" + std::to_string(c.warmup + frames) + ")");

  vk::Context ctx(c.flags.device.options());
  nlohmann::json out = {
      {"device", ctx.properties.deviceName},
      {"driver", ctx.driver_info},
      {"scene", c.flags.scene},
      {"size", {job.settings.width, job.settings.height}},
      {"max_depth", job.settings.max_depth},
      {"camera_path", job.path.spec},
      {"frames", frames},
      {"warmup", c.warmup},
      {"repeat", c.repeat},
      {"steady", c.steady},
      {"features", describe_features(scene_features(job.scene))},
      {"generic", job.settings.generic},
      {"light_sampling", job.settings.light_sampling},
      {"tile_order", job.settings.spread_rows ? "spread" : "linear"},
      {"lp_num_threads", std::getenv("LP_NUM_THREADS") ? std::getenv("LP_NUM_THREADS") : "unset (one per core)"},
      {"configs", nlohmann::json::array()},
  };
  std::printf("device: %s (%s)\nscene: %s  size %ux%u  max depth %u  path %s  frames %u x %u repeats (+%u warm-up)\n",
              ctx.properties.deviceName, ctx.driver_info.c_str(), c.flags.scene.c_str(), job.settings.width,
              job.settings.height, job.settings.max_depth, job.path.spec.c_str(), frames, c.repeat, c.warmup);
  double fma_rate = 0;
  if (c.fma_ceiling) {
    fma_rate = vk::measure_fma_rate(ctx);
    out["fma_per_s"] = fma_rate;
    std::printf("FMA ceiling: %.1f G fused multiply-adds/s (shaders/fma_ceiling.comp, best of 3)\n", fma_rate * 1e-9);
  }
  const bool extra = job.settings.extra_spp > 0;
  bool denoising = false;
  for (uint32_t d : denoisers) denoising |= d != gpu::kDenoiseOff;
  // The denoise stage's passes: prepare, variance and the a-trous passes (and down and up at half resolution).
  const uint32_t denoise_dispatches = job.settings.denoise_passes + (job.settings.denoise_half ? 4 : 2);
  std::printf("%5s %-10s %6s %-7s %5s | %-26s | %-26s | %-26s | %-26s | %9s%s%s\n", "spp", "accumulate", "alpha", "denoise",
              "trace", "raytrace ms (med min max)", "accumulate ms", "tonemap ms", "frame wall ms", "Msamples/s",
              extra ? " | extra ms (med min max)    " : "",
              denoising ? " | denoise ms (med min max)   | per pass" : "");

  for (uint32_t spp : spps)
    for (uint32_t mode : modes)
      for (const auto& alpha_text : alphas)
      for (uint32_t denoise : denoisers)
      for (uint32_t trace : fractions) {
        if (mode == gpu::kAccumNone && alpha_text != alphas.front()) continue;  // alpha means nothing there
        if (mode == gpu::kAccumNone && denoise != gpu::kDenoiseOff) continue;  // svgf filters the history
        if (mode == gpu::kAccumNone && trace != gpu::kTraceAll) continue;  // untraced pixels come from the history
        RenderSettings s = job.settings;
        s.trace_divisor = trace;
        s.spp = spp;
        s.accumulate = mode;
        s.denoise = denoise;
        s.alpha = parse_alpha("--alpha", alpha_text);
        Renderer renderer(ctx, job.scene, s);
        std::array<std::vector<double>, kStageCount> stage;
        std::vector<double> wall;
        uint32_t f = 0;
        if (!c.steady) {
          for (uint32_t i = 0; i < c.warmup; ++i, ++f) renderer.submit_frame(job.pose(i % frames), f, false);
          renderer.finish();
          renderer.take_finished();
        }
        for (uint32_t r = 0; r < c.repeat; ++r) {
          renderer.reset_history();  // each repeat is the same sequence
          // --steady: the warm-up is the path's first frames, and the timed frames go on from them with
          // the history they built, as a long run's frames do (the extra stage's work, for one, shrinks
          // as the history fills).
          const uint32_t start = c.steady ? c.warmup : 0;
          for (uint32_t i = 0; i < start; ++i, ++f) renderer.submit_frame(job.pose(i), f, false);
          renderer.finish();
          renderer.take_finished();
          for (uint32_t i = 0; i < frames; ++i, ++f) {
            // Wall time of a whole frame, submit to finish: the pipelined
            // throughput is what the window sees; this is the latency.
            auto t0 = std::chrono::steady_clock::now();
            renderer.submit_frame(job.pose(start + i), f, false);
            renderer.finish();
            wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
          }
          for (const auto& st : renderer.take_finished())
            for (uint32_t k = 0; k < kStageCount; ++k)
              if (st.stage_ms[k] >= 0) stage[k].push_back(st.stage_ms[k]);
        }
        Summary rt = summarise(stage[kStageRaytrace]), ac = summarise(stage[kStageAccumulate]),
                tm = summarise(stage[kStageTonemap]), ex = summarise(stage[kStageExtra]),
                dn = summarise(stage[kStageDenoise]), wl = summarise(wall);
        double msps = rt.median > 0 ? double(s.width) * s.height * spp / trace / (rt.median * 1e3) : 0.0;
        auto cell = [](const Summary& x) {
          char b[64];
          if (x.median < 0)
            std::snprintf(b, sizeof(b), "%s", "-");
          else
            std::snprintf(b, sizeof(b), "%8.3f %8.3f %8.3f", x.median, x.min, x.max);
          return std::string(b);
        };
        char per_pass[32] = "-";
        if (dn.median >= 0) std::snprintf(per_pass, sizeof(per_pass), "%8.3f", dn.median / denoise_dispatches);
        std::printf("%5u %-10s %6s %-7s %5s | %-26s | %-26s | %-26s | %-26s | %9.2f%s%-26s%s%-26s%s%s\n", spp,
                    accumulate_name(mode), mode == gpu::kAccumNone ? "-" : alpha_text.c_str(), denoise_name(denoise),
                    trace_fraction_name(trace), cell(rt).c_str(), cell(ac).c_str(), cell(tm).c_str(), cell(wl).c_str(), msps, extra ? " | " : "",
                    extra ? cell(ex).c_str() : "", denoising ? " | " : "", denoising ? cell(dn).c_str() : "",
                    denoising ? " | " : "", denoising ? per_pass : "");
        std::fflush(stdout);
        nlohmann::json config = {{"spp", spp},
                                  {"accumulate", accumulate_name(mode)},
                                  {"alpha", mode == gpu::kAccumNone ? std::string("-") : alpha_text},
                                  {"raytrace_ms", to_json(rt)},
                                  {"accumulate_ms", to_json(ac)},
                                  {"tonemap_ms", to_json(tm)},
                                  {"extra_ms", to_json(ex)},
                                  {"denoise", denoise_name(denoise)},
                                  {"denoise_resolution", job.settings.denoise_half ? "half" : "full"},
                                  {"trace_fraction", std::stod(trace_fraction_name(trace))},
                                  {"denoise_ms", to_json(dn)},
                                  {"denoise_dispatches", denoise != gpu::kDenoiseOff ? denoise_dispatches : 0},
                                  {"frame_wall_ms", to_json(wl)},
                                  {"raytrace_msamples_per_s", msps}};
        if (c.count_rays) {
          // The same sequence once more with the counters compiled in, untimed:
          // their atomics would slow the timed frames.
          RenderSettings counted = s;
          counted.count_rays = true;
          Renderer counter(ctx, job.scene, counted);
          for (uint32_t i = 0; i < frames; ++i) counter.submit_frame(job.pose(i), i, false);
          counter.finish();
          auto n = counter.ray_counts();
          double per_frame[gpu::kRayCounts], total = 0;
          for (uint32_t k = 0; k < gpu::kRayCounts; ++k) total += per_frame[k] = double(n[k]) / frames;
          double ns_per_ray = rt.median * 1e6 / total;
          std::printf("      rays a frame: %.0f path segments, %.0f shadow, %.0f chain (%.2f a pixel); %.1f Mrays/s, "
                      "%.1f ns a ray",
                      per_frame[gpu::kRayCountPath], per_frame[gpu::kRayCountShadow], per_frame[gpu::kRayCountChain],
                      total / (double(s.width) * s.height), total / (rt.median * 1e3), ns_per_ray);
          if (fma_rate > 0) std::printf(" = the time of %.0f FMAs at the ceiling", ns_per_ray * 1e-9 * fma_rate);
          std::printf("\n");
          config["rays_per_frame"] = {{"path", per_frame[gpu::kRayCountPath]},
                                      {"shadow", per_frame[gpu::kRayCountShadow]},
                                      {"chain", per_frame[gpu::kRayCountChain]}};
          config["mrays_per_s"] = total / (rt.median * 1e3);
          if (fma_rate > 0) config["fma_per_ray_at_ceiling"] = ns_per_ray * 1e-9 * fma_rate;
        }
        out["configs"].push_back(config);
      }
  if (!c.json_out.empty())
    io::write_atomically(c.json_out, [&](const std::string& temp) {
      std::ofstream f(temp);
      f << out.dump(2) << "\n";
      if (!f) throw InputError(c.json_out + ": cannot write");
    });
  return validation_status(ctx);
}

}  // namespace

void add_bench_command(CLI::App& app, std::function<int()>& action) {
  auto c = std::make_shared<BenchCommand>();
  CLI::App* cmd = app.add_subcommand("bench", "time the stages for a list of configurations (table + JSON)");
  add_render_flags(cmd, c->flags);
  cmd->remove_option(cmd->get_option("--spp"));
  cmd->remove_option(cmd->get_option("--accumulate"));
  cmd->remove_option(cmd->get_option("--alpha"));
  cmd->remove_option(cmd->get_option("--denoise"));
  cmd->remove_option(cmd->get_option("--trace-fraction"));
  cmd->add_option("--trace-fraction", c->trace_list,
                  "comma-separated fractions of the pixels traced a frame: 1,0.5,0.25 (default 1; below 1 only with "
                  "accumulation)");
  cmd->add_option("--spp", c->spp_list, "comma-separated samples per pixel, e.g. 1,4,16 (default 1)");
  cmd->add_option("--accumulate", c->accumulate_list, "comma-separated modes: none,plain,reproject (default none)");
  cmd->add_option("--alpha", c->alpha_list, "comma-separated alphas, numbers or auto (default 0.1)");
  cmd->add_option("--denoise", c->denoise_list,
                  "comma-separated denoisers: off,svgf (default off; svgf only with accumulation)");
  cmd->add_option("--warmup", c->warmup, "frames rendered before timing (default 3)");
  cmd->add_option("--repeat", c->repeat, "times the camera path is rendered and timed (default 10)");
  cmd->add_option("--json", c->json_out, "write the results as JSON");
  cmd->add_flag("--steady", c->steady,
                "time the frames that follow the warm-up along the path, with the history it built (the steady "
                "state), instead of the path's first frames from an empty history");
  cmd->add_flag("--count-rays", c->count_rays,
                "also render each configuration once more, untimed, counting the rays the raytrace stage casts");
  cmd->add_flag("--fma-ceiling", c->fma_ceiling,
                "first measure the device's FMA rate (shaders/fma_ceiling.comp); with --count-rays, each ray's time "
                "is also given in FMAs at that rate");
  cmd->callback([c, &action] {
    action = [c] { return run_guarded([&] { return run_bench(*c); }); };
  });
}

}  // namespace ag::cli
