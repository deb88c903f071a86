#include "present/swapchain.h"

#include <algorithm>

#include "util/error.h"
#include "vk/barrier.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/resources.h"

namespace ag::present {

VkPresentModeKHR parse_present_mode(const std::string& name) {
  if (name == "fifo") return VK_PRESENT_MODE_FIFO_KHR;
  if (name == "mailbox") return VK_PRESENT_MODE_MAILBOX_KHR;
  if (name == "immediate") return VK_PRESENT_MODE_IMMEDIATE_KHR;
  throw InputError("--present: expected fifo, mailbox or immediate, got \"" + name + "\"");
}

Swapchain create_swapchain(const vk::Context& ctx, VkExtent2D size, VkPresentModeKHR wanted, Swapchain* old) {
  Swapchain sc;
  VkSurfaceCapabilitiesKHR caps;
  VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(ctx.physical, ctx.surface, &caps));
  uint32_t n = 0;
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physical, ctx.surface, &n, nullptr));
  std::vector<VkSurfaceFormatKHR> formats(n);
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physical, ctx.surface, &n, formats.data()));
  sc.format = VK_FORMAT_UNDEFINED;
  for (VkFormat f : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM})
    for (const auto& sf : formats)
      if (sf.format == f && sc.format == VK_FORMAT_UNDEFINED) sc.format = f;
  if (sc.format == VK_FORMAT_UNDEFINED) throw DeviceError("the window surface offers no 8-bit UNORM format");

  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physical, ctx.surface, &n, nullptr));
  std::vector<VkPresentModeKHR> modes(n);
  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physical, ctx.surface, &n, modes.data()));
  // FIFO is always there; the others only where the surface offers them.
  sc.mode = std::find(modes.begin(), modes.end(), wanted) != modes.end() ? wanted : VK_PRESENT_MODE_FIFO_KHR;

  sc.extent = caps.currentExtent.width != UINT32_MAX ? caps.currentExtent : size;
  sc.extent.width = std::clamp(sc.extent.width, caps.minImageExtent.width, caps.maxImageExtent.width);
  sc.extent.height = std::clamp(sc.extent.height, caps.minImageExtent.height, caps.maxImageExtent.height);
  uint32_t count = std::max(caps.minImageCount + 1, 3u);
  if (caps.maxImageCount) count = std::min(count, caps.maxImageCount);
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    throw DeviceError("the window surface cannot be a transfer destination");

  VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  info.surface = ctx.surface;
  info.minImageCount = count;
  info.imageFormat = sc.format;
  info.imageColorSpace = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
  info.imageExtent = sc.extent;
  info.imageArrayLayers = 1;
  info.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  info.preTransform = caps.currentTransform;
  info.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  info.presentMode = sc.mode;
  info.clipped = VK_TRUE;
  info.oldSwapchain = old ? old->swapchain : VK_NULL_HANDLE;
  VK_CHECK(vkCreateSwapchainKHR(ctx.device, &info, nullptr, &sc.swapchain));
  if (old) destroy(ctx, *old);

  VK_CHECK(vkGetSwapchainImagesKHR(ctx.device, sc.swapchain, &n, nullptr));
  sc.images.resize(n);
  VK_CHECK(vkGetSwapchainImagesKHR(ctx.device, sc.swapchain, &n, sc.images.data()));
  VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  sc.rendered.resize(n);
  for (auto& s : sc.rendered) VK_CHECK(vkCreateSemaphore(ctx.device, &si, nullptr, &s));
  for (auto& s : sc.acquired) VK_CHECK(vkCreateSemaphore(ctx.device, &si, nullptr, &s));
  return sc;
}

void destroy(const vk::Context& ctx, Swapchain& sc) {
  for (auto s : sc.rendered) vkDestroySemaphore(ctx.device, s, nullptr);
  for (auto s : sc.acquired)
    if (s) vkDestroySemaphore(ctx.device, s, nullptr);
  if (sc.swapchain) vkDestroySwapchainKHR(ctx.device, sc.swapchain, nullptr);
  sc = Swapchain{};
}

void record_present_blit(const vk::Context& ctx, VkCommandBuffer cmd, const vk::Image& ldr, VkImage image,
                         VkExtent2D extent) {
  const auto blit = VK_PIPELINE_STAGE_2_BLIT_BIT;
  // ldr: the tonemap's writes become the blit's source. image: its old
  // contents do not matter (UNDEFINED); the acquire semaphore's wait at the
  // blit stage orders the write after the presentation engine let it go.
  vk::ImageBarrier before[] = {
      {ldr.image, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, blit,
       VK_ACCESS_2_TRANSFER_READ_BIT, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL},
      {image, blit, VK_ACCESS_2_NONE, blit, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
       VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL},
  };
  vk::image_barriers(ctx, cmd, before, 2);
  VkImageBlit region{};
  region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.srcOffsets[1] = {int32_t(ldr.width), int32_t(ldr.height), 1};
  region.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.dstOffsets[1] = {int32_t(extent.width), int32_t(extent.height), 1};
  vkCmdBlitImage(cmd, ldr.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                 &region, VK_FILTER_NEAREST);
  // image to the presentation engine (the semaphore signal makes the write
  // available); ldr back to GENERAL for the next frame's tonemap.
  vk::ImageBarrier after[] = {
      {image, blit, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE,
       VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR},
      {ldr.image, blit, VK_ACCESS_2_TRANSFER_READ_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL},
  };
  vk::image_barriers(ctx, cmd, after, 2);
}

}  // namespace ag::present
