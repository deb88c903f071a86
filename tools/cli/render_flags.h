// render_flags.h: the flags shared by render, dump (and later bench): scene
// overrides, accumulation and the camera path, turned into RenderSettings.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "camera/camera_path.h"
#include "cli_common.h"
#include "render/settings.h"
#include "scene/scene.h"

namespace ag::cli {

struct RenderFlags {
  std::string scene;
  std::string size;
  std::optional<uint32_t> spp, max_depth, seed;
  std::optional<float> exposure;
  std::optional<uint32_t> frames;
  std::string camera_path = "static";
  std::string accumulate;  // "" = default: reproject for sequences, none for one frame
  std::optional<std::string> alpha;  // default 0.1
  float reject_threshold = 0.05f;
  float cut_threshold = 0.5f;
  bool generic = false;
  std::string scene_layout = "auto";
  bool inject_nonfinite = false;
  std::string watchdog = "auto";
  std::string fuse_tonemap = "on";
  std::optional<uint32_t> debug_hang;
  std::string light_sampling = "on";
  uint32_t samples_per_pass = 0;
  std::string trace_fraction;  // "" = default: a capture's recorded value, else 1
  std::string reproject = "chain";
  float clip_gamma = 1.5f, clamp_k = 8.0f;
  // The engine's defaults, so the two cannot drift.
  uint32_t extra_spp = RenderSettings{}.extra_spp;
  float extra_budget = RenderSettings{}.extra_budget;
  float extra_agree = RenderSettings{}.extra_agree;
  std::string tile_order = "spread";
  std::string denoise;  // "" = default: a capture's recorded value, else off (the window's default is svgf)
  uint32_t denoise_passes = RenderSettings{}.denoise_passes;
  float denoise_sigma_luma = RenderSettings{}.denoise_sigma_luma;
  float denoise_firefly_k = RenderSettings{}.denoise_firefly_k;
  std::string denoise_feedback = "off";
  std::string denoise_resolution;  // "" = default: a capture's recorded value, else full (half: 2x2 blocks)
  DeviceFlags device;
};

void add_render_flags(CLI::App* cmd, RenderFlags& flags);

// What the window runs with unless told otherwise, and `render --realtime`
// too: the denoise stage on, with reprojection through chains and extra
// samples as every sequence has, and every pixel traced: on lavapipe, where
// the denoise stage takes most of the frame, tracing a quarter of the pixels
// made the window 10-15 % faster and its error at equal time 1.7-1.9x higher
// (docs/performance.md, "Real time"); where tracing dominates the frame (a GPU,
// a large scene) --trace-fraction 0.25 is the faster choice.
inline constexpr const char* kWindowDenoise = "svgf";
inline constexpr const char* kWindowTraceFraction = "1";
// Fills the flags the user left at their defaults with the window's
// (accumulate reproject; with --accumulate none, no denoise and every pixel).
void window_defaults(RenderFlags& flags);

struct Job {
  Scene scene;
  RenderSettings settings;
  CameraPath path;
  uint32_t frames = 1;
  CameraPose pose(uint32_t frame) const { return path.pose(pose_from(scene.camera), frame); }
};

// Loads the scene and checks every flag; throws InputError naming the flag.
Job make_job(const RenderFlags& flags);

uint32_t parse_accumulate(const std::string& flag, const std::string& value);
const char* accumulate_name(uint32_t mode);
// "paper" -> 0, "chain" -> kReprojChain.
uint32_t parse_reproject(const std::string& flag, const std::string& value);
// "off" -> kDenoiseOff, "svgf" -> kDenoiseSvgf.
uint32_t parse_denoise(const std::string& flag, const std::string& value);
const char* denoise_name(uint32_t denoise);
// "1" -> kTraceAll, "0.5" -> kTraceHalf, "0.25" -> kTraceQuarter.
uint32_t parse_trace_fraction(const std::string& flag, const std::string& value);
const char* trace_fraction_name(uint32_t divisor);
// "auto" -> 0, else a number in (0, 1].
float parse_alpha(const std::string& flag, const std::string& value);

}  // namespace ag::cli
