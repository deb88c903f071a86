#include "render/frame_resources.h"

#include <cmath>
#include <glm/packing.hpp>
#include <cstring>
#include <string>

#include "shared.h"
#include "util/error.h"
#include "vk/context.h"
#include "vk/memory_budget.h"

namespace ag {
namespace {

template <typename T>
void copy_out(const vk::Buffer& b, std::vector<T>& out, size_t count) {
  out.resize(count);
  std::memcpy(out.data(), b.mapped, count * sizeof(T));
}

}  // namespace

ResourcePlan plan_resources(const RenderSettings& s, bool chain) {
  ResourcePlan p;
  p.accumulate = s.accumulate != 0;
  p.debug = p.accumulate && s.debug_outputs;
  p.chain = chain;
  p.colour_tests = s.accumulate == gpu::kAccumReproject ? s.reproject_flags & gpu::kReprojColourTests : 0u;
  p.fast = (p.colour_tests & (gpu::kReprojClip | gpu::kReprojClamp)) != 0;
  p.extra = s.accumulate == gpu::kAccumReproject && s.extra_spp > 0;
  p.tonemap = s.tonemap;
  p.denoise = p.accumulate && s.denoise != gpu::kDenoiseOff;
  p.denoise_half = p.denoise && s.denoise_half;
  return p;
}

void create_frame_resources(const vk::Context& ctx, FrameResources& r, uint32_t w, uint32_t h,
                            const ResourcePlan& plan, const std::string& what) {
  const uint32_t limit = ctx.properties.limits.maxImageDimension2D;
  if (w == 0 || h == 0 || w > limit || h > limit)
    throw InputError("--size: " + std::to_string(w) + "x" + std::to_string(h) +
                     " is outside this device's image limit 1.." + std::to_string(limit));
  r.width = w;
  r.height = h;
  r.plan = plan;
  const bool acc = plan.accumulate, dbg = plan.debug, chain = plan.chain, dn = plan.denoise;

  // Where a frame does not use one (no chains, no debug outputs), a 1x1
  // stand-in keeps the descriptors valid.
  struct ImagePlan {
    vk::Image* image;
    const char* name;
    bool full;  // full size, else a 1x1 stand-in
    VkFormat format;
  };
  struct BufferPlan {
    vk::Buffer* buffer;
    const char* name;
    VkDeviceSize size;
    VkBufferUsageFlags usage;
    bool host;  // host-visible (read-back), else device-local
  };
  constexpr VkFormat kRgba32f = VK_FORMAT_R32G32B32A32_SFLOAT, kR32f = VK_FORMAT_R32_SFLOAT,
                     kR32ui = VK_FORMAT_R32_UINT;
  std::vector<ImagePlan> images = {{&r.target[0], "the specular chain's target", chain, kRgba32f},
                                   {&r.chain[0], "the specular chain", chain, kR32ui}};
  if (acc) {
    // History stays fp32: at alpha 0.01 an fp16 running blend stalls (the
    // increment falls below half an ulp) and biases the mean.
    for (int i = 0; i < 2; ++i) {
      images.push_back({&r.history.colour[i], "the history colour and count", true, kRgba32f});
      images.push_back({&r.history.fast[i], "the short history", plan.fast, kRgba32f});
      images.push_back({&r.history.features[i], "the history's albedo and moment", dn, kRgba32f});
    }
    // The raytrace outputs' second copy (the history's view of what its pixels showed).
    images.push_back({&r.target[1], "the specular chain's second target", chain, kRgba32f});
    images.push_back({&r.chain[1], "the second specular chain", chain, kR32ui});
    images.push_back({&r.mask, "the accumulate mask", true, kR32ui});
    // Written only for the frame dump.
    images.push_back({&r.debug_colour, "the dump's history colour", dbg, kRgba32f});
    images.push_back({&r.debug_distance, "the dump's history distance", dbg, kR32f});
    images.push_back({&r.debug_position, "the dump's history position", dbg, kRgba32f});
  }
  // A stand-in without tonemap: the denoise stage's last pass binds it (its fused tonemap).
  images.push_back({&r.ldr, "the tonemapped image", plan.tonemap, VK_FORMAT_R8G8B8A8_UNORM});

  const VkBufferUsageFlags dst = VK_BUFFER_USAGE_TRANSFER_DST_BIT, src = VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                           storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                           // The denoise passes read and write through the addresses.
                           addressed = storage | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
  const VkDeviceSize n = VkDeviceSize(w) * h, dn_n = dn ? n : 1,
                     coarse_n = plan.denoise_half ? VkDeviceSize(denoise_grid(w, true)) * denoise_grid(h, true) : 1;
  std::vector<BufferPlan> buffers = {
      {&r.raw[0], "the raw colour", n * 16, storage | src, false},
      // The extra-sample list: its header, then an entry for every pixel at most
      // (a 1-entry stand-in without extra samples).
      {&r.extra_list, "the extra-sample list",
       sizeof(gpu::ExtraListHeader) + (plan.extra ? n : 1) * 4 * sizeof(uint32_t),
       storage | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT | dst, false},
      {&r.denoise.guide, "the denoise guide", dn_n * 16, addressed | src | dst, false},
      {&r.denoise.aux, "the denoise stage's per-pixel data", dn_n * 16, addressed, false},
      {&r.denoise.geometry, "the denoise stage's normals and depths", dn_n * 16, addressed, false},
      {&r.denoise.illum[0], "the denoise stage's illumination", dn_n * 16, addressed, false},
      {&r.denoise.illum[1], "the denoise stage's second illumination", dn_n * 16, addressed, false},
      {&r.denoise.denoised, "the denoised colour", dn_n * 16, addressed | src, false},
      {&r.denoise.coarse_before, "the denoise stage's coarse illumination", coarse_n * 16, addressed, false},
      {&r.denoise.coarse_illum[0], "the denoise stage's filtered coarse illumination", coarse_n * 16, addressed, false},
      {&r.denoise.coarse_illum[1], "the denoise stage's second filtered coarse illumination", coarse_n * 16, addressed,
       false},
      {&r.denoise.coarse_geometry, "the denoise stage's coarse normals and depths", coarse_n * 16, addressed, false},
      {&r.denoise.coarse_aux, "the denoise stage's coarse depth gradients", coarse_n * 16, addressed, false},
      {&r.readback_raw, "the raw colour's read-back", n * 16, dst, true}};
  if (acc) {
    buffers.push_back({&r.raw[1], "the second raw colour", n * 16, storage | src, false});
    buffers.push_back({&r.readback_colour, "the colour's read-back", n * 16, dst, true});
    buffers.push_back({&r.readback_mask, "the mask's read-back", n * 4, dst, true});
  }
  if (dbg) {
    buffers.push_back({&r.readback_debug_colour, "the dump's colour read-back", n * 16, dst, true});
    buffers.push_back({&r.readback_debug_distance, "the dump's distance read-back", n * 4, dst, true});
    buffers.push_back({&r.readback_debug_position, "the dump's position read-back", n * 16, dst, true});
  }
  if (dn) {
    buffers.push_back({&r.readback_denoised, "the denoised colour's read-back", n * 16, dst, true});
    buffers.push_back({&r.readback_guide, "the denoise guide's read-back", n * 16, dst, true});
  }
  if (plan.tonemap) buffers.push_back({&r.readback_ldr, "the tonemapped read-back", n * 4, dst, true});

  vk::MemoryNeed need;
  for (const auto& p : images) need.device_local += (p.full ? n : 1) * vk::format_bytes(p.format);
  for (const auto& b : buffers) (b.host ? need.host_visible : need.device_local) += b.size;
  // A read-back frame's host copies (FrameImages: raw, distance, colour,
  // count, mask, ldr; the dump's three more; the denoise stage's five and
  // the guide's copy while it is unpacked, 64 bytes a pixel) and
  // the outputs' own buffers.
  need.host_copies = n * ((dbg ? 112 : 64) + (dn ? 64 : 0));
  vk::check_memory(ctx, need, "--size " + std::to_string(w) + "x" + std::to_string(h) + " (" + what + ")");
  // Listed as they are made: the layout change and destroy_frame_resources
  // walk these lists, so a resource is named in one place.
  for (const auto& p : images) {
    r.images.push_back(p.image);
    *p.image = vk::create_storage_image(ctx, p.full ? w : 1, p.full ? h : 1, p.format, p.name);
  }
  for (const auto& b : buffers) {
    r.buffers.push_back(b.buffer);
    *b.buffer = b.host ? vk::create_host_buffer(ctx, b.size, b.usage, b.name)
                       : vk::create_device_buffer(ctx, b.size, b.usage, b.name);
  }
}

void destroy_frame_resources(const vk::Context& ctx, FrameResources& r) {
  // In reverse order of creation.
  for (auto b = r.buffers.rbegin(); b != r.buffers.rend(); ++b) vk::destroy(ctx, **b);
  for (auto img = r.images.rbegin(); img != r.images.rend(); ++img) vk::destroy(ctx, **img);
  r.buffers.clear();
  r.images.clear();
}

FrameImages copy_frame_images(const FrameResources& r, bool accumulated, bool debug, bool denoised) {
  FrameImages out;
  out.width = r.width;
  out.height = r.height;
  const size_t n = size_t(out.width) * out.height;
  copy_out(r.readback_raw, out.raw, 4 * n);
  // The raw colour's alpha is the first-hit distance, negated where the pixel
  // has a specular chain (shared.h); the raw output is an opaque image.
  out.distance.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out.distance[i] = std::abs(out.raw[4 * i + 3]);
    out.raw[4 * i + 3] = 1.0f;
  }
  if (accumulated) {
    copy_out(r.readback_colour, out.colour, 4 * n);
    // The history keeps its frames in alpha; the output is an opaque image.
    out.count.resize(n);
    for (size_t i = 0; i < n; ++i) {
      out.count[i] = out.colour[4 * i + 3];
      out.colour[4 * i + 3] = 1.0f;
    }
    copy_out(r.readback_mask, out.mask, n);
    if (debug) {  // only a dump frame copied them: otherwise they are stale
      copy_out(r.readback_debug_colour, out.history, 4 * n);
      copy_out(r.readback_debug_distance, out.history_distance, n);
      copy_out(r.readback_debug_position, out.history_position, 4 * n);
    }
    if (denoised) {
      // The output is the denoised colour; its alpha held the variance.
      out.accumulated.swap(out.colour);
      copy_out(r.readback_denoised, out.colour, 4 * n);
      out.variance.resize(n);
      out.albedo.resize(3 * n);
      out.normal.resize(3 * n);
      out.guide_depth.resize(n);
      std::vector<uint32_t> guide;
      copy_out(r.readback_guide, guide, 4 * n);
      for (size_t i = 0; i < n; ++i) {
        out.variance[i] = out.colour[4 * i + 3];
        out.colour[4 * i + 3] = 1.0f;
        const uint32_t* g = &guide[4 * i];
        const glm::vec2 rg = glm::unpackHalf2x16(g[0]), b = glm::unpackHalf2x16(g[1]);
        out.albedo[3 * i] = rg.x;
        out.albedo[3 * i + 1] = rg.y;
        out.albedo[3 * i + 2] = b.x;
        // Octahedral (shaders/guide.glsl).
        const glm::vec2 e = glm::unpackSnorm2x16(g[2]);
        glm::vec3 nv(e.x, e.y, 1.0f - std::abs(e.x) - std::abs(e.y));
        if (nv.z < 0.0f)
          nv = glm::vec3((1.0f - std::abs(e.y)) * (e.x >= 0.0f ? 1.0f : -1.0f),
                         (1.0f - std::abs(e.x)) * (e.y >= 0.0f ? 1.0f : -1.0f), nv.z);
        nv = glm::normalize(nv);
        for (int c = 0; c < 3; ++c) out.normal[3 * i + c] = nv[c];
        std::memcpy(&out.guide_depth[i], &g[3], 4);
      }
    }
  } else {
    out.colour = out.raw;
  }
  if (r.plan.tonemap) copy_out(r.readback_ldr, out.ldr, 4 * n);
  return out;
}

}  // namespace ag
