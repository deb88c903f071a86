// The denoise stage (docs/denoise.md): its passes on synthetic inputs written
// straight into the history images and the guide (a constant image, zero
// variance, steps of depth, normal and albedo, a CPU twin of the passes), and
// through the renderer (non-finite samples, the output's own bytes); each at full
// resolution and at half (the a-trous passes on 2x2 blocks, --denoise-resolution).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/packing.hpp>
#include <random>

#include "render/denoise_stage.h"
#include "render/frame_resources.h"
#include "render_helpers.h"
#include "shared.h"
#include "vk/barrier.h"
#include "vk/check.h"

namespace ag::test {
namespace {

// What the history and the guide hold, per pixel.
struct Inputs {
  uint32_t w = 0, h = 0;
  std::vector<glm::vec3> colour, albedo, normal;
  std::vector<float> count, moment, depth;  // moment: the mean luma^2 of the history
  Inputs(uint32_t w_, uint32_t h_)
      : w(w_), h(h_), colour(w * h), albedo(w * h, glm::vec3(0.5f)), normal(w * h, glm::vec3(0, 0, 1)),
        count(w * h, 10.0f), moment(w * h, 0.0f), depth(w * h, 2.0f) {}
  size_t at(uint32_t x, uint32_t y) const { return size_t(y) * w + x; }
};

float luma(glm::vec3 c) { return glm::dot(c, glm::vec3(0.2126f, 0.7152f, 0.0722f)); }

uint32_t pack_normal(glm::vec3 n) {  // shaders/guide.glsl
  n /= std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  glm::vec2 e(n.x, n.y);
  if (n.z < 0.0f)
    e = glm::vec2((1.0f - std::abs(n.y)) * (n.x >= 0 ? 1.0f : -1.0f), (1.0f - std::abs(n.x)) * (n.y >= 0 ? 1.0f : -1.0f));
  return glm::packSnorm2x16(e);
}
glm::vec3 unpack_normal(uint32_t bits) {
  glm::vec2 e = glm::unpackSnorm2x16(bits);
  glm::vec3 n(e, 1.0f - std::abs(e.x) - std::abs(e.y));
  if (n.z < 0.0f)
    n = glm::vec3((1.0f - std::abs(e.y)) * (e.x >= 0 ? 1.0f : -1.0f), (1.0f - std::abs(e.x)) * (e.y >= 0 ? 1.0f : -1.0f), n.z);
  return glm::normalize(n);
}
float half(float x) { return glm::unpackHalf2x16(glm::packHalf2x16(glm::vec2(x, 0.0f))).x; }

// The stage alone on one frame's inputs: the history images and the guide
// uploaded, the passes recorded as the renderer records them, the output read back.
class Harness {
 public:
  Harness(uint32_t w, uint32_t h, const RenderSettings& s) : ctx_(context()), w_(w), h_(h), settings_(s) {
    ResourcePlan plan;
    plan.accumulate = true;
    plan.denoise = true;
    plan.denoise_half = s.denoise_half;
    create_frame_resources(ctx_, res_, w, h, plan, "the denoise test");
    stage_ = create_denoise_stage(ctx_, s);
    VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 4}, {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 12}};
    VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dp.maxSets = 4;
    dp.poolSizeCount = 2;
    dp.pPoolSizes = sizes;
    VK_CHECK(vkCreateDescriptorPool(ctx_.device, &dp, nullptr, &pool_));
    uniforms_ = vk::create_host_buffer(ctx_, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
    write_denoise_sets(ctx_, stage_, pool_, {uniforms_.buffer}, res_.history, res_.ldr);
    const VkDeviceSize n = VkDeviceSize(w) * h;
    staging_ = vk::create_host_buffer(ctx_, n * 17 * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pi.queueFamilyIndex = ctx_.queue_family;
    pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    VK_CHECK(vkCreateCommandPool(ctx_.device, &pi, nullptr, &cmd_pool_));
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = cmd_pool_;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(ctx_.device, &ai, &cmd_));
  }
  ~Harness() {
    vkDeviceWaitIdle(ctx_.device);
    vkDestroyCommandPool(ctx_.device, cmd_pool_, nullptr);
    vk::destroy(ctx_, staging_);
    vk::destroy(ctx_, uniforms_);
    destroy(ctx_, stage_);
    vkDestroyDescriptorPool(ctx_.device, pool_, nullptr);
    destroy_frame_resources(ctx_, res_);
  }

  // The denoised colour (rgb a pixel).
  std::vector<glm::vec3> run(const Inputs& in) {
    const size_t n = size_t(w_) * h_;
    gpu::FrameUniforms u{};
    u.width = w_;
    u.height = h_;
    u.alpha = settings_.alpha;
    u.alpha_floor = settings_.alpha_floor;
    std::memcpy(uniforms_.mapped, &u, sizeof(u));
    // Staging: the history (rgb colour, a count), features (rgba), a word unused, guide (uvec4), then the output's place.
    auto* f = static_cast<float*>(staging_.mapped);
    float* colour = f;
    float* features = f + 4 * n;
    auto* guide = reinterpret_cast<uint32_t*>(f + 9 * n);
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        colour[4 * i + c] = in.colour[i][c];
        features[4 * i + c] = in.albedo[i][c];
      }
      colour[4 * i + 3] = in.count[i];
      features[4 * i + 3] = in.moment[i];
      guide[4 * i] = glm::packHalf2x16(glm::vec2(in.albedo[i].r, in.albedo[i].g));
      guide[4 * i + 1] = glm::packHalf2x16(glm::vec2(in.albedo[i].b, 0.0f));
      guide[4 * i + 2] = pack_normal(in.normal[i]);
      std::memcpy(&guide[4 * i + 3], &in.depth[i], 4);
    }
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(cmd_, &begin));
    // Parity 0 filters history[1] (what that frame's accumulate wrote).
    const vk::Image* images[] = {&res_.history.colour[1], &res_.history.features[1]};
    const VkDeviceSize offsets[] = {0, 16 * n};
    constexpr auto kCopy = VK_PIPELINE_STAGE_2_COPY_BIT, kCompute = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    for (int k = 0; k < 2; ++k) {
      vk::image_barrier(ctx_, cmd_, {images[k]->image, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, kCopy,
                                     VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                                     VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL});
      VkBufferImageCopy region{};
      region.bufferOffset = offsets[k];
      region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.imageExtent = {w_, h_, 1};
      vkCmdCopyBufferToImage(cmd_, staging_.buffer, images[k]->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
      vk::image_barrier(ctx_, cmd_, {images[k]->image, kCopy, VK_ACCESS_2_TRANSFER_WRITE_BIT, kCompute,
                                     VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                                     VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL});
    }
    // The rgba8 image the last pass may tonemap into (a 1x1 stand-in here): GENERAL, as the renderer keeps it.
    vk::image_barrier(ctx_, cmd_, {res_.ldr.image, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, kCompute,
                                   VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                                   VK_IMAGE_LAYOUT_GENERAL});
    VkBufferCopy g{36 * n, 0, 16 * n};
    vkCmdCopyBuffer(cmd_, staging_.buffer, res_.denoise.guide.buffer, 1, &g);
    vk::memory_barrier(ctx_, cmd_, kCopy, VK_ACCESS_2_TRANSFER_WRITE_BIT, kCompute,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    record_denoise(ctx_, cmd_, stage_, 0, 0, res_.denoise, w_, h_);
    vk::memory_barrier(ctx_, cmd_, kCompute, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, kCopy, VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferCopy back{0, 52 * n, 16 * n};
    vkCmdCopyBuffer(cmd_, res_.denoise.denoised.buffer, staging_.buffer, 1, &back);
    vk::memory_barrier(ctx_, cmd_, kCopy, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_HOST_READ_BIT);
    VK_CHECK(vkEndCommandBuffer(cmd_));
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd_;
    VK_CHECK(vkQueueSubmit(ctx_.queue, 1, &submit, VK_NULL_HANDLE));
    VK_CHECK(vkQueueWaitIdle(ctx_.queue));
    EXPECT_EQ(ctx_.validation_messages(), 0u) << "validation messages were logged (see stderr)";
    std::vector<glm::vec3> out(n);
    const float* d = f + 13 * n;  // bytes 52 n on
    for (size_t i = 0; i < n; ++i) out[i] = glm::vec3(d[4 * i], d[4 * i + 1], d[4 * i + 2]);
    return out;
  }

 private:
  vk::Context& ctx_;
  uint32_t w_, h_;
  RenderSettings settings_;
  FrameResources res_;
  DenoiseStage stage_;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkCommandPool cmd_pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  vk::Buffer uniforms_, staging_;
};

// The CPU twin of the stage (prepare, variance, every a-trous pass), step by
// step as shaders/denoise_*.comp do it.
std::vector<glm::vec3> twin(const Inputs& in, const RenderSettings& s) {
  const int w = int(in.w), h = int(in.h);
  const size_t n = size_t(w) * h;
  auto idx = [&](int x, int y) { return size_t(std::clamp(y, 0, h - 1)) * w + size_t(std::clamp(x, 0, w - 1)); };
  auto mean_factor = [&](float cnt) {
    const float a = s.alpha > 0 ? s.alpha : s.alpha_floor;
    return std::max(1.0f / std::max(cnt, 1.0f), a / (2.0f - a));
  };
  std::vector<glm::vec4> illum(n), geo(n);
  std::vector<glm::vec3> albedo(n);
  std::vector<glm::vec2> grad(n);
  std::vector<float> cnt(n);
  auto depth_at = [&](int x, int y) { return in.depth[idx(x, y)]; };
  auto gradient = [](float z, float before, float after) {
    const float a = z - before, b = after - z, g = std::abs(a) < std::abs(b) ? a : b;
    return std::isinf(z) || std::isinf(before) || std::isinf(after) || !(std::abs(g) < 65000.0f) ? 0.0f : g;
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = idx(x, y);
      glm::vec3 a = in.albedo[i];
      for (int c = 0; c < 3; ++c) a[c] = half(a[c] < 1e-3f ? 1.0f : a[c]);
      albedo[i] = a;
      const glm::vec3 c = in.colour[i];
      const float yl = luma(c), ya = luma(a);
      const float var = in.count[i] >= 4.0f ? std::max(0.0f, in.moment[i] - yl * yl) / (ya * ya) : -1.0f;
      illum[i] = glm::vec4(c / a, var);
      const float z = in.depth[i];
      grad[i] = glm::vec2(half(gradient(z, depth_at(x - 1, y), depth_at(x + 1, y))),
                          half(gradient(z, depth_at(x, y - 1), depth_at(x, y + 1))));
      geo[i] = glm::vec4(unpack_normal(pack_normal(in.normal[i])), std::isinf(z) ? 1e30f : z);
      cnt[i] = half(std::min(in.count[i], 65504.0f));
    }
  // Variance (and the firefly clamp).
  std::vector<glm::vec4> cur(n);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = idx(x, y);
      const float sf = mean_factor(cnt[i]);
      float sum = 0, sum2 = 0, k = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if ((dx == 0 && dy == 0) || x + dx < 0 || y + dy < 0 || x + dx >= w || y + dy >= h) continue;
          const float l = luma(glm::vec3(illum[idx(x + dx, y + dy)]));
          sum += l;
          sum2 += l * l;
          k += 1;
        }
      const float lc = luma(glm::vec3(illum[i]));
      const float mean8 = sum / k, var8 = std::max(0.0f, sum2 / k - mean8 * mean8);
      const float mean9 = (sum + lc) / (k + 1), var9 = std::max(0.0f, (sum2 + lc * lc) / (k + 1) - mean9 * mean9);
      float var = (illum[i].a >= 0 ? illum[i].a : var9) * sf;
      glm::vec3 il(illum[i]);
      const float limit = mean8 + s.denoise_firefly_k * std::sqrt(var8);
      if (s.denoise_firefly_k > 0 && sf > 1.0f / 32.0f && lc > limit) {
        il *= limit / lc;
        var = std::min(var, var8 * sf);
      }
      cur[i] = glm::vec4(il, var);
    }
  // The a-trous passes on a gw x gh grid (the image's, or the coarse one).
  auto atrous = [&](std::vector<glm::vec4> c_in, const std::vector<glm::vec4>& geo_g,
                    const std::vector<glm::vec2>& grad_g, int gw, int gh) {
    auto gidx = [&](int x, int y) { return size_t(std::clamp(y, 0, gh - 1)) * gw + size_t(std::clamp(x, 0, gw - 1)); };
    const float kernel[3] = {0.25f, 0.5f, 0.25f};
    for (uint32_t pass = 0; pass < s.denoise_passes; ++pass) {
      const int step = 1 << pass;
      std::vector<glm::vec4> next(c_in.size());
      for (int y = 0; y < gh; ++y)
        for (int x = 0; x < gw; ++x) {
          const size_t i = gidx(x, y);
          const glm::vec4 c = c_in[i], gc = geo_g[i];
          const glm::vec2 g = grad_g[i] * (s.denoise_sigma_depth * float(step));
          const float lc = luma(glm::vec3(c));
          const float inv_l = 1.0f / (s.denoise_sigma_luma * std::sqrt(std::max(c.a, 0.0f)) + 1e-10f);
          const float eps = 2e-3f * gc.w;
          glm::vec3 sum(0.0f);
          float sum_w = 0, sum_v = 0;
          for (int cy = 0; cy < 3; ++cy)
            for (int cx = 0; cx < 3; ++cx) {
              const int qx = x + (cx - 1) * step, qy = y + (cy - 1) * step;
              if (qx < 0 || qy < 0 || qx >= gw || qy >= gh) continue;
              const glm::vec4 t = c_in[gidx(qx, qy)], gq = geo_g[gidx(qx, qy)];
              const float along = std::abs(float(cx - 1) * g.x + float(cy - 1) * g.y);
              const float e = std::abs(gc.w - gq.w) / (along + eps) + std::abs(lc - luma(glm::vec3(t))) * inv_l;
              const float cn = std::pow(std::max(0.0f, glm::dot(glm::vec3(gc), glm::vec3(gq))), 128.0f);
              float wt = (cx == 1 && cy == 1) ? 1.0f : std::exp(-e) * cn;
              wt *= kernel[cx] * kernel[cy];
              sum += wt * glm::vec3(t);
              sum_w += wt;
              sum_v += wt * wt * t.a;
            }
          next[i] = glm::vec4(sum / sum_w, sum_v / (sum_w * sum_w));
        }
      c_in.swap(next);
    }
    return c_in;
  };
  if (!s.denoise_half) {
    const std::vector<glm::vec4> filtered = atrous(cur, geo, grad, w, h);
    std::vector<glm::vec3> out(n);
    for (size_t i = 0; i < n; ++i) out[i] = glm::vec3(filtered[i]) * albedo[i];
    return out;
  }
  // Half resolution: down (each 2x2 block's pixels on its nearest one's
  // surface, averaged), the passes on the blocks, up (bilinear over the
  // coarse pixels of the pixel's surface, plus its own detail by the Wiener gain).
  const int cw = (w + 1) / 2, ch = (h + 1) / 2;
  const size_t cn = size_t(cw) * ch;
  std::vector<glm::vec4> before(cn), cgeo(cn);
  std::vector<glm::vec2> cgrad(cn);
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x) {
      size_t px[4];
      int nearest = 0;
      for (int k = 0; k < 4; ++k) {
        px[k] = idx(std::min(2 * x + (k & 1), w - 1), std::min(2 * y + (k >> 1), h - 1));
        if (k > 0 && geo[px[k]].w < geo[px[nearest]].w) nearest = k;
      }
      const glm::vec4 r = geo[px[nearest]];
      const glm::vec2 g = grad[px[nearest]];
      glm::vec3 sum(0.0f);
      float var = 0, count = 0;
      for (int k = 0; k < 4; ++k) {
        const glm::vec2 o(float((k & 1) - (nearest & 1)), float((k >> 1) - (nearest >> 1)));
        const bool same = std::abs(geo[px[k]].w - r.w) <= 2.0f * std::abs(glm::dot(o, g)) + 2e-3f * r.w &&
                          glm::dot(glm::vec3(geo[px[k]]), glm::vec3(r)) > 0.9f;
        if (!same && k != nearest) continue;
        sum += glm::vec3(cur[px[k]]);
        var += std::max(cur[px[k]].a, 0.0f);
        count += 1;
      }
      const size_t j = size_t(y) * cw + x;
      before[j] = glm::vec4(sum / count, var / (count * count));
      cgeo[j] = r;
      cgrad[j] = glm::vec2(half(2.0f * g.x), half(2.0f * g.y));
    }
  const std::vector<glm::vec4> filtered = atrous(before, cgeo, cgrad, cw, ch);
  std::vector<glm::vec3> out(n);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = idx(x, y);
      const glm::vec4 own = cur[i], gp = geo[i];
      const glm::vec2 g = grad[i] * s.denoise_sigma_depth;
      const glm::vec2 f((float(x) - 0.5f) * 0.5f, (float(y) - 0.5f) * 0.5f);
      const glm::ivec2 c0(int(std::floor(f.x)), int(std::floor(f.y)));
      const glm::vec2 t = f - glm::vec2(c0);
      glm::vec3 sum_f(0.0f), sum_b(0.0f);
      float sum_w = 0;
      for (int k = 0; k < 4; ++k) {
        const glm::ivec2 o(k & 1, k >> 1);
        const glm::ivec2 c = glm::clamp(c0 + o, glm::ivec2(0), glm::ivec2(cw - 1, ch - 1));
        const size_t j = size_t(c.y) * cw + c.x;
        const glm::vec2 d = 2.0f * glm::vec2(c) + 0.5f - glm::vec2(float(x), float(y));
        const float e = std::abs(gp.w - cgeo[j].w) / (std::abs(glm::dot(d, g)) + 2e-3f * gp.w);
        const float wt = (o.x == 1 ? t.x : 1.0f - t.x) * (o.y == 1 ? t.y : 1.0f - t.y) * std::exp(-e) *
                         std::pow(std::max(0.0f, glm::dot(glm::vec3(gp), glm::vec3(cgeo[j]))), 128.0f);
        sum_f += wt * glm::vec3(filtered[j]);
        sum_b += wt * glm::vec3(before[j]);
        sum_w += wt;
      }
      glm::vec3 il(own);
      if (sum_w > 1e-4f) {
        const glm::vec3 detail = glm::vec3(own) - sum_b / sum_w;
        const float d2 = luma(detail) * luma(detail), n2 = 25.0f * std::max(own.a, 0.0f);
        const float gain = d2 + n2 > 0 ? d2 * d2 / (d2 * d2 + n2 * n2) : 1.0f;
        il = glm::max(sum_f / sum_w + gain * detail, glm::vec3(0.0f));
      }
      out[i] = il * albedo[i];
    }
  return out;
}

// The scene of the tests through the renderer: a diffuse ground, a diffuse
// and a mirror sphere (a specular chain), one light.
const char* kRenderScene = R"({
    "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "r": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}},
                  "m": {"metal": {"albedo": [0.8, 0.8, 0.8]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "g"},
                {"type": "sphere", "center": [-0.6, 0.5, 0], "radius": 0.5, "material": "r"},
                {"type": "sphere", "center": [0.6, 0.5, 0], "radius": 0.5, "material": "m"}],
    "lights": [{"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [20, 20, 20]}],
    "sky": {"type": "constant", "radiance": [0.1, 0.1, 0.1]}})";

RenderSettings denoise_settings(uint32_t passes, bool half = false) {
  RenderSettings s;
  s.denoise_half = half;
  s.accumulate = gpu::kAccumReproject;
  s.denoise = gpu::kDenoiseSvgf;
  s.denoise_passes = passes;
  return s;
}

double max_rel_diff(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(double(a[i][c]) - b[i][c]) / (std::abs(double(b[i][c])) + 1e-3));
  return worst;
}

// Noisy inputs over random surfaces: random depths (with slopes), normals,
// albedos and history lengths, each pixel's samples with a variance.
Inputs noisy_inputs(uint32_t w, uint32_t h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  Inputs in(w, h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const size_t i = in.at(x, y);
      // Three surfaces: a slope, a flat one behind, and the sky in a corner.
      const bool far = x > w / 2;
      // Values exact in half precision, as the stage keeps the albedo and the
      // depth gradient (a driver's rounding of packHalf2x16 may differ from glm's).
      in.depth[i] = far ? 5.0f : 1.0f + float(x + y) / 128.0f;
      if (x + y < 4) in.depth[i] = INFINITY;
      in.normal[i] = glm::normalize(far ? glm::vec3(0, 1, 0.2f) : glm::vec3(0.1f * u01(rng), 0.1f * u01(rng), 1));
      in.albedo[i] = glm::vec3(std::round(64 * (0.2f + 0.6f * u01(rng))) / 64, 0.5f, std::round(64 * (0.3f + 0.5f * u01(rng))) / 64);
      const float light = 0.5f + 2.0f * u01(rng) * u01(rng);
      in.colour[i] = in.albedo[i] * light;
      in.count[i] = float(1 + (x * 7 + y * 3) % 30);
      const float yl = luma(in.colour[i]);
      in.moment[i] = yl * yl * (1.0f + 0.5f * u01(rng));
    }
  return in;
}

TEST(Denoise, ConstantImageStaysConstant) {
  // A constant colour over random surfaces, with a variance: every weighted
  // mean of a constant is that constant, whatever the weights.
  Inputs in = noisy_inputs(67, 41, 1);
  const glm::vec3 c(0.3f, 0.5f, 0.2f);
  for (size_t i = 0; i < in.colour.size(); ++i) {
    in.colour[i] = c;
    in.albedo[i] = glm::vec3(0.5f);
  }
  for (bool half : {false, true}) {
    Harness harness(in.w, in.h, denoise_settings(5, half));
    for (const glm::vec3& o : harness.run(in))
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(o[k], c[k], 1e-6f * c[k]) << (half ? "half" : "full") << " resolution";
  }
}

TEST(Denoise, ZeroVariancePassesTheInputThrough) {
  // Noisy colours whose history has no variance (the moment is the mean's
  // luma squared): the luminance test lets no neighbour of another luminance in.
  Inputs in = noisy_inputs(63, 41, 2);  // odd: the coarse grid's last blocks are partial
  for (size_t i = 0; i < in.colour.size(); ++i) {
    in.albedo[i] = glm::vec3(0.5f, 0.25f, 0.75f);  // exact in half precision
    in.count[i] = 20.0f;
    const float yl = luma(in.colour[i]);
    in.moment[i] = yl * yl;
  }
  for (bool half : {false, true}) {
    // At half resolution the up pass's detail is all of the pixel's own.
    RenderSettings s = denoise_settings(5, half);
    s.denoise_firefly_k = 0.0f;
    Harness harness(in.w, in.h, s);
    EXPECT_LT(max_rel_diff(harness.run(in), in.colour), 1e-5) << (half ? "half" : "full") << " resolution";
  }
}

TEST(Denoise, StepsOfDepthNormalAndAlbedoStaySteps) {
  // Two constant regions with a wide variance (the luminance test lets
  // everything in): an edge in depth or in normal stops the filter, and an
  // albedo edge over the same illumination is filtered as one region and
  // multiplied back, so each side keeps its own colour exactly. The edge
  // runs through the middle of 2x2 blocks: at half resolution such a block
  // is the nearer (or first) side's, and the up pass gives the other side's
  // pixel the light of the coarse pixels on its own surface.
  const uint32_t w = 48, h = 32;
  for (bool half : {false, true}) {
  Harness harness(w, h, denoise_settings(5, half));
  for (int kind = 0; kind < 3; ++kind) {
    Inputs in(w, h);
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) {
        const size_t i = in.at(x, y);
        const bool right = x >= w / 2 + 1;
        in.depth[i] = kind == 0 && right ? 3.0f : 2.0f;
        in.normal[i] = kind == 1 && right ? glm::vec3(1, 0, 0) : glm::vec3(0, 0, 1);
        in.albedo[i] = kind == 2 && right ? glm::vec3(0.125f, 0.25f, 0.0625f) : glm::vec3(0.75f, 0.5f, 0.5f);
        const glm::vec3 light = kind == 2 ? glm::vec3(2.0f) : right ? glm::vec3(0.2f) : glm::vec3(1.6f);
        in.colour[i] = in.albedo[i] * light;
        in.moment[i] = 4.0f;  // a variance far above the step's
      }
    const auto out = harness.run(in);
    EXPECT_LT(max_rel_diff(out, in.colour), 1e-5)
        << "edge kind " << kind << " (0 depth, 1 normal, 2 albedo), " << (half ? "half" : "full") << " resolution";
  }
  }
}

// A sloped surface of one albedo whose true illumination is light (x) and
// whose pixels' means scatter about it by sigma (a Gaussian), as their
// histories' moments say (8 frames).
Inputs scattered_light(uint32_t w, uint32_t h, float sigma, float (*light)(uint32_t x), uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  Inputs in(w, h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const size_t i = in.at(x, y);
      in.depth[i] = 2.0f + float(y) / 64.0f;  // exact in half precision, as the gradient is kept
      in.count[i] = 8.0f;
      in.colour[i] = in.albedo[i] * (light(x) + sigma * gauss(rng));
      // The samples' luma variance that makes the mean's (1/8 of it) sigma^2.
      const float yl = luma(in.colour[i]), ya = luma(in.albedo[i]);
      in.moment[i] = yl * yl + 8.0f * sigma * sigma * ya * ya;
    }
  return in;
}

TEST(Denoise, NoiseIsRemovedAtEitherResolution) {
  // Constant light under noise: both resolutions take most of it away (at
  // half resolution the up pass's own detail must not bring it back).
  const uint32_t w = 64, h = 48;
  const float sigma = 0.2f;
  const Inputs in = scattered_light(w, h, sigma, [](uint32_t) { return 1.0f; }, 4);
  for (bool half : {false, true}) {
    Harness harness(w, h, denoise_settings(4, half));
    const auto out = harness.run(in);
    double se = 0;
    for (size_t i = 0; i < out.size(); ++i) se += std::pow(double(out[i].g) / in.albedo[i].g - 1.0, 2.0);
    const double mse = se / double(out.size());
    // Measured: 1/31 of the input's at full resolution, 1/33 at half (1/11
    // with the up pass's gain at 3 sigma instead of 5, which this catches).
    std::printf("%s resolution: 1/%.0f of the input's variance left\n", half ? "half" : "full",
                sigma * sigma / mse);
    EXPECT_LT(mse, sigma * sigma / 16.0) << (half ? "half" : "full") << " resolution";
  }
}

TEST(Denoise, AStepOfLightOnOneSurfaceStaysSharp) {
  // Light that falls from 1 to 0.2 at column 25 (inside a 2x2 block), far
  // above the noise: neither resolution blurs it across (the luminance test,
  // and at half resolution the up pass's detail, which stands out of the noise).
  const uint32_t w = 48, h = 32;
  const float sigma = 0.01f;
  auto light = [](uint32_t x) { return x >= 25 ? 0.2f : 1.0f; };
  const Inputs in = scattered_light(w, h, sigma, light, 5);
  for (bool half : {false, true}) {
    Harness harness(w, h, denoise_settings(4, half));
    const auto out = harness.run(in);
    for (uint32_t x = 23; x <= 26; ++x) {
      double mean = 0;
      for (uint32_t y = 0; y < h; ++y) mean += out[in.at(x, y)].g / in.albedo[in.at(x, y)].g;
      EXPECT_NEAR(mean / h, light(x), 0.03) << "column " << x << ", " << (half ? "half" : "full") << " resolution";
    }
  }
}

TEST(Denoise, PassesMatchTheirCpuTwin) {
  // One a-trous pass and three, with the firefly clamp, on noisy inputs over
  // random surfaces with short and long histories and a corner of sky.
  const Inputs in = noisy_inputs(53, 37, 3);
  for (bool half : {false, true})
    for (uint32_t passes : {1u, 3u}) {
      RenderSettings s = denoise_settings(passes, half);
      s.denoise_firefly_k = 1.0f;
      Harness harness(in.w, in.h, s);
      EXPECT_LT(max_rel_diff(harness.run(in), twin(in, s)), 1e-4)
          << passes << " passes, " << (half ? "half" : "full") << " resolution";
    }
}

TEST(Denoise, NonFiniteSamplesReachNeitherTheHistoryNorTheOutput) {
  Scene scene = parse_scene(kRenderScene, "render.json");
  for (bool half : {false, true}) {
    RenderSettings s = make_settings(64, 36, 1, 8, gpu::kAccumReproject);
    s.denoise = gpu::kDenoiseSvgf;
    s.denoise_half = half;
    s.inject_nonfinite = true;
    size_t checked = 0;
    render_sequence(scene, s, parse_camera_path("orbit:2"), 8, {1, 4, 7}, [&](uint32_t, const FrameImages& img) {
      ASSERT_FALSE(img.accumulated.empty());
      size_t replaced = 0;
      for (uint32_t m : img.mask) replaced += (m & gpu::kMaskNanReplaced) != 0;
      EXPECT_GT(replaced, 0u);  // the injection happened
      for (size_t i = 0; i < img.colour.size(); ++i) {
        ASSERT_TRUE(std::isfinite(img.colour[i])) << "denoised value " << i << (half ? ", half resolution" : "");
        ASSERT_TRUE(std::isfinite(img.accumulated[i])) << "history value " << i;
      }
      for (float v : img.variance) ASSERT_TRUE(std::isfinite(v));
      ++checked;
    });
    EXPECT_EQ(checked, 3u);
  }
}

TEST(Denoise, OffIsTheAccumulatedColourAndOnChangesIt) {
  // The stage reads the history and writes only its own output: the history
  // a render with it holds is, byte for byte, what --denoise off outputs.
  Scene scene = parse_scene(kRenderScene, "render.json");
  RenderSettings s = make_settings(64, 36, 1, 8, gpu::kAccumReproject);
  std::vector<float> off, on, accumulated;
  render_sequence(scene, s, parse_camera_path("truck:0.05"), 6, {5},
                  [&](uint32_t, const FrameImages& img) { off = img.colour; });
  s.denoise = gpu::kDenoiseSvgf;
  render_sequence(scene, s, parse_camera_path("truck:0.05"), 6, {5}, [&](uint32_t, const FrameImages& img) {
    on = img.colour;
    accumulated = img.accumulated;
  });
  ASSERT_EQ(off.size(), accumulated.size());
  EXPECT_EQ(std::memcmp(off.data(), accumulated.data(), off.size() * sizeof(float)), 0);
  EXPECT_GT(rel_mse(on, off), 1e-4);  // and the filter did something at 1 spp in motion
}

TEST(Denoise, OffRecordsNoDenoiseDispatchAndOnDoes) {
  Scene scene = parse_scene(R"({
    "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "g"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}})",
                            "ground.json");
  for (uint32_t denoise : {gpu::kDenoiseOff, gpu::kDenoiseSvgf}) {
    RenderSettings s = make_settings(32, 18, 1, 4, gpu::kAccumReproject);
    s.denoise = denoise;
    Renderer r(context(), scene, s);
    r.submit_frame(pose_from(scene.camera), 0, false);
    r.submit_frame(pose_from(scene.camera), 1, true);
    const FrameStats st = r.finish();
    if (denoise == gpu::kDenoiseOff) {
      EXPECT_LT(st.stage_ms[kStageDenoise], 0.0) << "off: not recorded";
      EXPECT_TRUE(r.read_back().accumulated.empty());
    } else {
      EXPECT_GE(st.stage_ms[kStageDenoise], 0.0) << "svgf: recorded";
      r.set_denoise(false);  // the window's toggle: the next frame records none
      r.submit_frame(pose_from(scene.camera), 2, true);
      EXPECT_LT(r.finish().stage_ms[kStageDenoise], 0.0);
      EXPECT_TRUE(r.read_back().accumulated.empty());
    }
  }
}

}  // namespace
}  // namespace ag::test
