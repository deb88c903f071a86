// swapchain.h: the window's swapchain and the commands that bring the
// tonemapped rgba8 image onto a swapchain image (a blit: it also converts
// RGBA to the BGRA most surfaces want). The headless path never includes this.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <string>
#include <vector>

namespace ag::vk {
class Context;
struct Image;
}  // namespace ag::vk

namespace ag::present {

struct Swapchain {
  VkSwapchainKHR swapchain = VK_NULL_HANDLE;
  VkFormat format = VK_FORMAT_UNDEFINED;
  VkExtent2D extent{0, 0};
  VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;
  std::vector<VkImage> images;
  // One per image: signalled by the frame that drew it, waited for by its
  // present. Per image, not per frame slot, so a semaphore is never signalled
  // again while a present may still wait on it.
  std::vector<VkSemaphore> rendered;
  // One per frame slot: signalled by the acquire, waited for by the frame.
  std::array<VkSemaphore, 2> acquired{};
};

// "fifo", "mailbox" or "immediate"; throws InputError for anything else.
VkPresentModeKHR parse_present_mode(const std::string& name);

// Creates (or recreates, passing the old one) a swapchain of the window's size.
// A UNORM format is chosen: the tonemap already wrote sRGB-encoded values.
Swapchain create_swapchain(const vk::Context& ctx, VkExtent2D size, VkPresentModeKHR wanted, Swapchain* old);
void destroy(const vk::Context& ctx, Swapchain& sc);

// Blits ldr (GENERAL, written by the tonemap) onto image and leaves image in
// PRESENT_SRC and ldr in GENERAL. The frame's submit waits for the acquire at
// the blit stage.
void record_present_blit(const vk::Context& ctx, VkCommandBuffer cmd, const vk::Image& ldr, VkImage image,
                         VkExtent2D extent);

}  // namespace ag::present
