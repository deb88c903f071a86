// resources.h: buffers and storage images. Plain structs with a create and a
// destroy function; the owner (the Renderer) destroys them in reverse order
// after the device is idle, so nothing is freed while a frame may use it.
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <string>

namespace ag::vk {

class Context;

struct Buffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;  // non-null for host-visible buffers (persistently mapped)
  VkDeviceAddress address = 0;  // with VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT: where the shaders read it
};

// Host-visible, coherent: used for uniforms, scene data and read-back. lavapipe
// has only such memory, and on a GPU these buffers are small or read once.
// what names the buffer in the message when its memory cannot be had
// ("out of device memory allocating WHAT (12.0 MiB)", exit 75).
Buffer create_host_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage,
                          const std::string& what = "a host buffer");
void destroy(const Context& ctx, Buffer& b);
// Device-local, for data the shaders alone read and write (copied out when read back).
Buffer create_device_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage,
                            const std::string& what = "a device buffer");

struct Image {
  VkImage image = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkFormat format = VK_FORMAT_UNDEFINED;
  uint32_t width = 0, height = 0;
};

// A device-local 2D storage image that can also be copied from (for read-back).
Image create_storage_image(const Context& ctx, uint32_t width, uint32_t height, VkFormat format,
                           const std::string& what = "an image");
// Bytes a pixel of the formats the engine uses (for the memory check and messages).
uint32_t format_bytes(VkFormat format);
// A size for messages: "36.0 KiB", "14.1 MiB", "3.50 GiB".
std::string byte_size(uint64_t bytes);
void destroy(const Context& ctx, Image& img);

}  // namespace ag::vk
