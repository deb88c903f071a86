#include "render_flags.h"

#include <cmath>

#include "scene/loader.h"
#include "shared.h"
#include "util/error.h"

namespace ag::cli {

void add_render_flags(CLI::App* cmd, RenderFlags& f) {
  cmd->add_option("scene", f.scene, "scene file (JSON, see docs/scene-format.md)")->required();
  cmd->add_option("--size", f.size, "image size WIDTHxHEIGHT (default: the scene's)");
  cmd->add_option("--spp", f.spp, "samples per pixel per frame (default: the scene's)");
  cmd->add_option("--max-depth", f.max_depth, "path segments, the camera ray included (default: the scene's)");
  cmd->add_option("--seed", f.seed, "random seed (default: the scene's)");
  cmd->add_option("--exposure", f.exposure, "exposure in stops for PNG output (default: the scene's)");
  cmd->add_option("--frames", f.frames, "frames to render (default 1, or the camera-path file's length)");
  cmd->add_option("--camera-path", f.camera_path,
                  "static | orbit:DEG | pan:DEG | dolly:METRES | truck:METRES | FILE (docs/camera-path.md)");
  cmd->add_option("--accumulate", f.accumulate,
                  "none | plain | reproject (default: reproject for sequences, none for one frame)");
  cmd->add_option("--alpha", f.alpha, "weight of the new frame in the blend, or auto (default 0.1)");
  cmd->add_option("--reject-threshold", f.reject_threshold,
                  "relative distance difference that rejects history (default 0.05)");
  cmd->add_option("--cut-threshold", f.cut_threshold,
                  "a camera move above this fraction of the focus distance resets history (default 0.5)");
  cmd->add_flag("--generic", f.generic, "use the all-features raytrace pipeline instead of the scene's specialisation");
  cmd->add_option("--scene-layout", f.scene_layout,
                  "auto: by the scene's size (default); block: the scene in one uniform block, every sphere tested "
                  "(at most 128 spheres, 64 materials, 16 lights); bvh: buffers and a BVH");
  cmd->add_option("--light-sampling", f.light_sampling,
                  "on: next-event estimation with multiple importance sampling (default); off: the paper's tracer");
  cmd->add_option("--reproject", f.reproject,
                  "paper: the paper's reprojection by the first hit; chain: mirror and glass pixels are reprojected "
                  "by what they show, through their specular chain (default; docs/reprojection.md)");
  cmd->add_option("--clip-gamma", f.clip_gamma, "+clip: the box's half-width in sigmas of the short history (default 1.5)");
  cmd->add_option("--clamp-k", f.clamp_k, "+clamp: a new sample's luma at most k times the short history's (default 8)");
  cmd->add_option("--extra-spp", f.extra_spp,
                  "while the camera moves, pixels that lost their history (or have little) get up to this many extra "
                  "samples in the same frame (default 4; 0: none; docs/reprojection.md)");
  cmd->add_option("--extra-budget", f.extra_budget,
                  "the extra samples of a frame in all, as a fraction of its own samples (default 0.15)");
  cmd->add_option("--extra-agree", f.extra_agree,
                  "with extra samples: a history of which only part of the footprint matched is kept when its luma "
                  "and the fresh samples' agree within this factor (default 1.5)");
  cmd->add_option("--trace-fraction", f.trace_fraction,
                  "1: trace every pixel every frame (default); 0.5 or 0.25: trace that fraction, every pixel of a 2x2 "
                  "block within 4 frames, the rest reprojected from the history (needs accumulation; docs/reprojection.md)");
  cmd->add_option("--samples-per-pass", f.samples_per_pass,
                  "raytrace samples per dispatch (default 0: automatic, at most 32768 loop iterations per pixel)");
  cmd->add_option("--tile-order", f.tile_order,
                  "spread: raytrace workgroups take the tile rows in a strided order (default); linear: in image order");
  cmd->add_option("--denoise", f.denoise,
                  "off: the accumulated colour as it is (default; the window's default is svgf); svgf: "
                  "spatiotemporal variance-guided filtering after accumulation (docs/denoise.md)");
  cmd->add_option("--denoise-passes", f.denoise_passes, "svgf: a-trous passes, steps 1, 2, 4, ... (default 4, at most 8)");
  cmd->add_option("--denoise-sigma-luma", f.denoise_sigma_luma,
                  "svgf: the luminance test's width in standard deviations of the pixel's mean (default 4)");
  cmd->add_option("--denoise-firefly-k", f.denoise_firefly_k,
                  "svgf: where the history is short, a pixel's luminance at most its neighbours' mean + k sigma "
                  "(default 2; 0: no clamp)");
  cmd->add_option("--denoise-feedback", f.denoise_feedback,
                  "svgf: on: the first a-trous pass's output replaces the colour history, as SVGF does; off (default)");
  cmd->add_option("--denoise-resolution", f.denoise_resolution,
                  "svgf: full: the a-trous passes filter every pixel (default); half: they filter 2x2 blocks, a "
                  "quarter of the work, and an up pass gives each pixel the filtered light of its own surface and "
                  "its own detail above the noise (docs/denoise.md)");
  cmd->add_option("--fuse-tonemap", f.fuse_tonemap,
                  "on: with accumulation the last stage that writes a pixel also tonemaps it (the denoise stage's "
                  "last pass, else accumulate and the extra stage), and no tonemap dispatch is recorded (default); "
                  "off: the separate tonemap stage (to measure the difference; the same bytes)");
  cmd->add_option("--watchdog", f.watchdog,
                  "seconds a frame may take before the run ends with exit 75 naming it (a hung dispatch); auto "
                  "(default): 20 times the longest frame so far, at least 10 s, and for the first frame 300 s or 1 us a "
                  "sample; off: wait for ever");
  cmd->add_option("--debug-hang", f.debug_hang, "debug: frame N's raytrace dispatch loops for a very long time (minutes)");
  cmd->add_flag("--debug-inject-nonfinite", f.inject_nonfinite,
                "debug: the raytrace stage writes NaN and Inf samples at a fixed pattern of pixels");
  add_device_flags(cmd, f.device);
}

uint32_t parse_accumulate(const std::string& flag, const std::string& v) {
  if (v == "none") return gpu::kAccumNone;
  if (v == "plain") return gpu::kAccumPlain;
  if (v == "reproject") return gpu::kAccumReproject;
  throw InputError(flag + ": expected none, plain or reproject, got \"" + v + "\"");
}

const char* accumulate_name(uint32_t mode) {
  return mode == gpu::kAccumPlain ? "plain" : mode == gpu::kAccumReproject ? "reproject" : "none";
}

uint32_t parse_reproject(const std::string& flag, const std::string& v) {
  const std::string expected = ": expected paper or chain, then any of +clip, +clamp, +nclip (e.g. chain+clip+clamp), got \"";
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    size_t plus = v.find('+', start);
    parts.push_back(v.substr(start, plus == std::string::npos ? std::string::npos : plus - start));
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  uint32_t flags = 0;
  if (parts[0] == "chain")
    flags = gpu::kReprojChain;
  else if (parts[0] != "paper")
    throw InputError(flag + expected + v + "\"");
  for (size_t i = 1; i < parts.size(); ++i) {
    const uint32_t bit = parts[i] == "clip" ? gpu::kReprojClip : parts[i] == "clamp" ? gpu::kReprojClamp
                         : parts[i] == "nclip" ? gpu::kReprojNeighbourhood : 0u;
    if (!bit || (flags & bit)) throw InputError(flag + expected + v + "\"");
    flags |= bit;
  }
  return flags;
}

uint32_t parse_denoise(const std::string& flag, const std::string& v) {
  if (v == "off") return gpu::kDenoiseOff;
  if (v == "svgf") return gpu::kDenoiseSvgf;
  throw InputError(flag + ": expected off or svgf, got \"" + v + "\"");
}

const char* denoise_name(uint32_t denoise) { return denoise == gpu::kDenoiseSvgf ? "svgf" : "off"; }

void window_defaults(RenderFlags& f) {
  if (f.accumulate.empty()) f.accumulate = "reproject";
  // Without accumulation (asked for) there is no history to filter or to fill untraced pixels from.
  const bool none = f.accumulate == "none";
  if (f.denoise.empty()) f.denoise = none ? "off" : kWindowDenoise;
  if (f.trace_fraction.empty()) f.trace_fraction = none ? "1" : kWindowTraceFraction;
}

uint32_t parse_trace_fraction(const std::string& flag, const std::string& v) {
  if (v == "1") return gpu::kTraceAll;
  if (v == "0.5") return gpu::kTraceHalf;
  if (v == "0.25") return gpu::kTraceQuarter;
  throw InputError(flag + ": expected 1, 0.5 or 0.25, got \"" + v + "\"");
}

const char* trace_fraction_name(uint32_t divisor) {
  return divisor == gpu::kTraceQuarter ? "0.25" : divisor == gpu::kTraceHalf ? "0.5" : "1";
}

float parse_alpha(const std::string& flag, const std::string& v) {
  if (v == "auto") return 0.0f;
  char* end = nullptr;
  double a = std::strtod(v.c_str(), &end);
  // The float must be > 0 too: 1e-50 would round to 0, which is auto. A file's
  // settings.alpha may hold a NUL ("0.5\u0000x"), which strtod stops at.
  if (v.empty() || end != v.c_str() + v.size() || !(a > 0.0 && a <= 1.0) || !(float(a) > 0.0f))
    throw InputError(flag + ": expected auto or a number in (0, 1], got \"" + v + "\"");
  return float(a);
}

Job make_job(const RenderFlags& f) {
  Job job;
  job.scene = load_scene(f.scene);
  RenderSettings& s = job.settings;
  const RenderDefaults& d = job.scene.render;
  s.width = d.width;
  s.height = d.height;
  s.spp = d.spp;
  s.max_depth = d.max_depth;
  s.seed = d.seed;
  s.exposure = d.exposure;
  job.path = parse_camera_path(f.camera_path);
  // A capture's recorded settings come before the scene's, flags after both.
  const CameraPath::Recorded& rec = job.path.recorded;
  if (rec.width) s.width = rec.width;
  if (rec.height) s.height = rec.height;
  if (rec.spp) s.spp = rec.spp;
  if (rec.max_depth) s.max_depth = rec.max_depth;
  if (rec.has_seed) s.seed = rec.seed;
  if (rec.has_exposure) s.exposure = rec.exposure;
  if (!f.size.empty()) parse_size("--size", f.size, s.width, s.height);
  if (f.spp) {
    if (*f.spp < 1 || *f.spp > (1u << 20)) throw InputError("--spp: must be in [1, 1048576]");
    s.spp = *f.spp;
  }
  if (f.max_depth) {
    if (*f.max_depth < 1 || *f.max_depth > 1024) throw InputError("--max-depth: must be in [1, 1024]");
    s.max_depth = *f.max_depth;
  }
  if (f.seed) s.seed = *f.seed;
  if (f.exposure) {
    if (!std::isfinite(*f.exposure) || std::fabs(*f.exposure) > 64.0f)
      throw InputError("--exposure: must be a finite number of stops in [-64, 64]");
    s.exposure = *f.exposure;
  }
  if (f.frames) {
    if (*f.frames < 1) throw InputError("--frames: must be at least 1");
    job.frames = *f.frames;
    if (job.path.kind == CameraPath::Kind::kFile && job.frames > job.path.poses.size())
      throw InputError("--frames: " + std::to_string(job.frames) + " is more than the " +
                       std::to_string(job.path.poses.size()) + " poses of " + f.camera_path);
  } else if (job.path.kind == CameraPath::Kind::kFile) {
    job.frames = uint32_t(job.path.poses.size());
  }
  if (!f.denoise.empty())
    s.denoise = parse_denoise("--denoise", f.denoise);
  else if (!rec.denoise.empty())
    s.denoise = parse_denoise(f.camera_path + ": settings.denoise", rec.denoise);
  if (!f.accumulate.empty())
    s.accumulate = parse_accumulate("--accumulate", f.accumulate);
  else if (!rec.accumulate.empty())
    s.accumulate = parse_accumulate(f.camera_path + ": settings.accumulate", rec.accumulate);
  else
    s.accumulate = job.frames > 1 || s.denoise != gpu::kDenoiseOff ? gpu::kAccumReproject : gpu::kAccumNone;
  // The filter's variance comes from the history's moments.
  if (s.denoise != gpu::kDenoiseOff && s.accumulate == gpu::kAccumNone)
    throw InputError("--denoise: svgf filters the accumulated history; it needs --accumulate plain or reproject");
  if (f.denoise_passes < 1 || f.denoise_passes > gpu::kDenoiseMaxPasses)
    throw InputError("--denoise-passes: must be in [1, " + std::to_string(gpu::kDenoiseMaxPasses) + "]");
  s.denoise_passes = f.denoise_passes;
  if (!(f.denoise_sigma_luma > 0.0f) || !std::isfinite(f.denoise_sigma_luma))
    throw InputError("--denoise-sigma-luma: must be a positive number");
  s.denoise_sigma_luma = f.denoise_sigma_luma;
  if (!(f.denoise_firefly_k >= 0.0f) || !std::isfinite(f.denoise_firefly_k))
    throw InputError("--denoise-firefly-k: must be a number >= 0");
  s.denoise_firefly_k = f.denoise_firefly_k;
  if (f.denoise_feedback != "on" && f.denoise_feedback != "off")
    throw InputError("--denoise-feedback: expected on or off, got \"" + f.denoise_feedback + "\"");
  s.denoise_feedback = f.denoise_feedback == "on";
  auto parse_resolution = [](const std::string& flag, const std::string& v) {
    if (v != "full" && v != "half") throw InputError(flag + ": expected full or half, got \"" + v + "\"");
    return v == "half";
  };
  if (!f.denoise_resolution.empty())
    s.denoise_half = parse_resolution("--denoise-resolution", f.denoise_resolution);
  else if (!rec.denoise_resolution.empty())
    s.denoise_half = parse_resolution(f.camera_path + ": settings.denoise_resolution", rec.denoise_resolution);
  if (s.denoise_half && s.denoise_feedback)
    throw InputError("--denoise-feedback on: needs --denoise-resolution full (the history is every pixel's)");
  if (f.alpha)
    s.alpha = parse_alpha("--alpha", *f.alpha);
  else
    s.alpha = rec.alpha.empty() ? 0.1f : parse_alpha(f.camera_path + ": settings.alpha", rec.alpha);
  if (!(f.reject_threshold > 0.0f) || !std::isfinite(f.reject_threshold))
    throw InputError("--reject-threshold: must be a positive number");
  s.reject_threshold = f.reject_threshold;
  if (!(f.cut_threshold > 0.0f) || !std::isfinite(f.cut_threshold))
    throw InputError("--cut-threshold: must be a positive number");
  s.cut_threshold = f.cut_threshold;
  s.generic = f.generic;
  if (f.scene_layout == "auto") s.scene_layout = SceneLayout::kAuto;
  else if (f.scene_layout == "block") s.scene_layout = SceneLayout::kBlock;
  else if (f.scene_layout == "bvh") s.scene_layout = SceneLayout::kBvh;
  else throw InputError("--scene-layout: expected auto, block or bvh, got \"" + f.scene_layout + "\"");
  s.inject_nonfinite = f.inject_nonfinite;
  if (f.light_sampling != "on" && f.light_sampling != "off")
    throw InputError("--light-sampling: expected on or off, got \"" + f.light_sampling + "\"");
  s.light_sampling = f.light_sampling == "on";
  s.samples_per_pass = f.samples_per_pass;
  s.reproject_flags = parse_reproject("--reproject", f.reproject);
  if (!(f.clip_gamma > 0.0f) || !std::isfinite(f.clip_gamma)) throw InputError("--clip-gamma: must be a positive number");
  if (!(f.clamp_k >= 1.0f) || !std::isfinite(f.clamp_k)) throw InputError("--clamp-k: must be a number >= 1");
  s.clip_gamma = f.clip_gamma;
  s.clamp_k = f.clamp_k;
  if (f.extra_spp > 255) throw InputError("--extra-spp: at most 255");
  if (!(f.extra_budget >= 0.0f) || !std::isfinite(f.extra_budget))
    throw InputError("--extra-budget: must be a number >= 0");
  s.extra_spp = f.extra_spp;
  s.extra_budget = f.extra_budget;
  if (!(f.extra_agree >= 1.0f) || !std::isfinite(f.extra_agree)) throw InputError("--extra-agree: must be a number >= 1");
  s.extra_agree = f.extra_agree;
  if (f.tile_order != "spread" && f.tile_order != "linear")
    throw InputError("--tile-order: expected spread or linear, got \"" + f.tile_order + "\"");
  s.spread_rows = f.tile_order == "spread";
  if (f.watchdog == "off") {
    s.watchdog_s = -1.0;
  } else if (f.watchdog != "auto") {
    char* end = nullptr;
    const double v = std::strtod(f.watchdog.c_str(), &end);
    if (f.watchdog.empty() || *end || !(v > 0.0) || !std::isfinite(v) || v > 1e6)
      throw InputError("--watchdog: expected auto, off or a number of seconds in (0, 1e6], got \"" + f.watchdog + "\"");
    s.watchdog_s = v;
  }
  if (f.debug_hang) s.debug_hang_frame = *f.debug_hang;
  if (f.fuse_tonemap != "on" && f.fuse_tonemap != "off")
    throw InputError("--fuse-tonemap: expected on or off, got \"" + f.fuse_tonemap + "\"");
  s.fuse_tonemap = f.fuse_tonemap == "on";
  if (!f.trace_fraction.empty())
    s.trace_divisor = parse_trace_fraction("--trace-fraction", f.trace_fraction);
  else if (!rec.trace_fraction.empty())
    s.trace_divisor = parse_trace_fraction(f.camera_path + ": settings.trace_fraction", rec.trace_fraction);
  if (s.trace_divisor != gpu::kTraceAll) {
    // The pixels not traced come from the history, and from traced neighbours.
    if (s.accumulate == gpu::kAccumNone)
      throw InputError("--trace-fraction: below 1 the untraced pixels come from the history; it needs --accumulate "
                       "plain or reproject");
    if (s.width < 2 || s.height < 2)
      throw InputError("--trace-fraction: below 1 the image must be at least 2x2");
  }
  return job;
}

}  // namespace ag::cli
