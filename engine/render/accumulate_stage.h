// accumulate_stage.h: the reprojection-accumulate pipelines (plain and
// reproject, specialised), their descriptor sets and their dispatch. History is
// ping-ponged: frame parity p reads history[p] and writes history[1 - p].
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <vector>

#include "render/scene_buffers.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

namespace ag {

// What each pixel of a history showed (its distance and chain) is not here:
// it is the raytrace output of the frame that wrote it (FrameResources: raw,
// target and chain, double-buffered like these).
struct HistoryImages {
  std::array<vk::Image, 2> colour;  // rgba32f: rgb accumulated, a = frames accumulated
  std::array<vk::Image, 2> fast;    // rgba32f: the short history, rgb mean, a mean luma^2 (1x1 without colour tests)
  std::array<vk::Image, 2> features;// rgba32f: the denoise stage's albedo and mean luma^2 (1x1 without it)
};

// What the pipelines are specialised to.
struct AccumulateVariant {
  uint32_t mode = 0;          // shared.h kAccum*: reproject also makes the reproject pipelines
  bool debug = false;         // the debug images are full size, so the kAccumWithDebug variant exists
  bool chain = false;         // the specular chains (shared.h kChain*)
  uint32_t colour_tests = 0;  // shared.h kReprojClip | kReprojClamp | kReprojNeighbourhood
  bool extra = false;         // the reproject pipeline appends to the extra-sample list
  bool large_scene = false;   // the scene in buffers read through their addresses, with a BVH
  bool denoise = false;       // also the denoise stage's albedo and moment (shared.h kSpecAccumDenoise)
};

// The raytrace outputs by copy: parity p reads copy p as this frame's and
// copy 1 - p as the history's (what its pixels showed).
struct AccumulateInputs {
  std::array<const vk::Buffer*, 2> raw;  // the raw colour buffer: rgb colour, a first-hit distance (shared.h kRtBindingColour)
  const HistoryImages* history;
  const vk::Image* mask;
  const vk::Image* debug_colour;  // may be the same as a real target when debug is off (never written)
  const vk::Image* debug_distance;
  const vk::Image* debug_position;  // where the history was fetched (frame dump)
  const SceneBuffers* scene = nullptr;  // the raytrace stage's
  // The specular chains' images (shared.h kChain*); 1x1 stand-ins without them.
  std::array<const vk::Image*, 2> target;
  std::array<const vk::Image*, 2> chain_image;
  const vk::Buffer* extra_list;  // shared.h ExtraListHeader (a stand-in without extra samples)
  const vk::Buffer* guide;       // shared.h kRtBindingGuide (a stand-in without the denoise stage)
  const vk::Image* ldr;          // the displayed rgba8 image (kAcBindingLdr; a stand-in without tonemap)
};

// What a frame's accumulate writes besides the history: the mask and the
// reprojected history are stored only on frames that read them back.
enum AccumulateOutputs : uint32_t { kAccumHistoryOnly = 0, kAccumWithMask = 1, kAccumWithDebug = 2 };

struct AccumulateStage {
  std::array<vk::ComputePipeline, 3> plain;      // indexed by AccumulateOutputs
  std::array<vk::ComputePipeline, 3> reproject;  // absent for mode plain
  // sets[slot * 2 + parity]; both pipelines share one set layout
  std::vector<VkDescriptorSet> sets;
};

// The pipelines first, the sets once the images exist.
AccumulateStage create_accumulate_stage(const vk::Context& ctx, const AccumulateVariant& v);
void write_accumulate_sets(const vk::Context& ctx, AccumulateStage& st, VkDescriptorPool pool,
                           const std::vector<VkBuffer>& frame_uniforms, const AccumulateInputs& in);
// still: the camera did not move, so the history of a pixel is the same pixel:
// the plain pipeline takes it without the reprojection arithmetic (reprojecting
// would resample it between this and the last frame's jitter, a slight blur).
void record_accumulate(VkCommandBuffer cmd, const AccumulateStage& st, uint32_t slot, uint32_t parity, bool still,
                       AccumulateOutputs outputs, uint32_t width, uint32_t height);
void destroy(const vk::Context& ctx, AccumulateStage& st);

}  // namespace ag
