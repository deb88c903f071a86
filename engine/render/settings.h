// settings.h: what one render needs besides the scene, and the stage indices
// used for timing.
#pragma once

#include <cstdint>

namespace ag {

// How the scene reaches the shaders (render/scene_buffers.h): auto by its size,
// the uniform block (small scenes only), or buffers read through their device addresses and a BVH.
enum class SceneLayout : uint32_t { kAuto = 0, kBlock = 1, kBvh = 2 };

struct RenderSettings {
  uint32_t width = 1280, height = 720;
  uint32_t spp = 1;        // samples per pixel per frame, looped inside the shader
  uint32_t max_depth = 8;  // path segments, the camera ray included
  uint32_t seed = 0;
  float exposure = 0.0f;   // stops
  bool tonemap = true;     // record the tonemap stage (only needed for PNG / display)
  bool fuse_tonemap = true; // with accumulation the last stage writing a pixel tonemaps (no tonemap dispatch)
  bool generic = false;    // the all-features raytrace pipeline instead of the scene's specialisation
  SceneLayout scene_layout = SceneLayout::kAuto;

  // Temporal accumulation (shared.h kAccum*): none, plain or reproject.
  uint32_t accumulate = 0;
  float alpha = 0.1f;            // weight of the new frame; 0 = auto (running mean while still)
  float alpha_floor = 0.1f;      // auto: the smallest weight while the camera moves
  float reject_threshold = 0.05f;// relative distance difference that rejects history
  float cut_threshold = 0.5f;    // a move of more than this times the focus distance resets history
  bool debug_outputs = false;    // keep the reprojected history for the frame dump
  bool inject_nonfinite = false; // debug: raytrace writes NaN / Inf at a pattern of pixels
  // The fence wait's limit, seconds: 0 derives it (watchdog_limit_s), < 0 waits for ever.
  double watchdog_s = 0.0;
  uint32_t debug_hang_frame = UINT32_MAX;  // debug: this frame's raytrace dispatch loops for a very long time
  bool count_rays = false;       // measurement: raytrace counts the rays it casts (Renderer::ray_counts)
  bool light_sampling = true;    // next-event estimation with MIS; false: the paper's tracer
  uint32_t reproject_flags = 1;  // shared.h kReproj*: 0 the paper's method, kReprojChain through mirrors and glass
  float clip_gamma = 1.5f;       // kReprojClip: the box's half-width in sigmas of the short history
  float clamp_k = 8.0f;          // kReprojClamp: a new sample's luma at most k times the short history's
  float fast_alpha = 0.2f;       // the short history's blend weight (about 5 frames)
  float fast_trusted = 4.0f;     // frames of history before the short history's statistics are used
  // The fraction of pixels the raytrace stage traces a frame, as its divisor
  // (shared.h kTrace*: 1 every pixel, 2 half, 4 a quarter); below 1 needs accumulation.
  uint32_t trace_divisor = 1;
  uint32_t samples_per_pass = 0; // raytrace samples per dispatch; 0 = automatic (shared.h kLoopBudgetPerPass)
  bool spread_rows = true;       // raytrace workgroups visit the tile rows in a strided order (see raytrace_stage.cpp)
  // Extra samples (extra.comp) for pixels that lose their history, or have
  // little, while the camera moves: at most extra_spp a pixel a frame, and in
  // all at most extra_budget times the frame's own samples. 0: none.
  uint32_t extra_spp = 4;
  float extra_budget = 0.15f;
  // A history of which only part of the footprint matched is kept when its
  // luma and that of the pixel's fresh samples agree within this factor.
  float extra_agree = 1.5f;
  // The denoise stage (denoise_stage.h, docs/denoise.md): shared.h
  // kDenoiseOff or kDenoiseSvgf, after accumulate (and the extra stage),
  // before tonemap. Needs accumulation (the history's moments).
  uint32_t denoise = 0;
  uint32_t denoise_passes = 4;        // a-trous passes, steps 1, 2, 4, ... (1..kDenoiseMaxPasses)
  float denoise_sigma_luma = 4.0f;    // the luminance test's width, in standard deviations of the mean
  float denoise_sigma_normal = 128.0f;// the normal test's exponent
  float denoise_sigma_depth = 1.0f;   // the depth test's width, in depth gradients
  float denoise_firefly_k = 2.0f;     // the firefly clamp: neighbours' mean + k sigma (0: off)
  bool denoise_feedback = false;      // the first a-trous pass's output replaces the colour history (SVGF)
  // The a-trous passes on a grid of 2x2 blocks, between a down and an up pass
  // (shared.h DenoisePass): a quarter of their work. Not with feedback.
  bool denoise_half = false;
};

// In the order of their indices, not of the frame (extra and denoise run
// between accumulate and tonemap, in that order).
enum Stage : uint32_t {
  kStageRaytrace = 0,
  kStageAccumulate = 1,
  kStageTonemap = 2,
  kStageExtra = 3,
  kStageDenoise = 4,
  kStageCount = 5
};
inline const char* stage_name(uint32_t s) {
  static const char* names[] = {"raytrace", "accumulate", "tonemap", "extra", "denoise"};
  return s < kStageCount ? names[s] : "?";
}

}  // namespace ag
