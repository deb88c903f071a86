#include "vk/resources.h"

#include <cstdio>

#include "vk/check.h"
#include "vk/context.h"

namespace ag::vk {
namespace {

const char* format_name(VkFormat f) {
  switch (f) {
    case VK_FORMAT_R32G32B32A32_SFLOAT: return "rgba32f";
    case VK_FORMAT_R32_SFLOAT: return "r32f";
    case VK_FORMAT_R32_UINT: return "r32ui";
    case VK_FORMAT_R8G8B8A8_UNORM: return "rgba8";
    default: return "image";
  }
}

// One allocation per resource: the engine has a few dozen, all long-lived. A
// failure names the resource (what) and its size: out of memory is exit 75.
VkDeviceMemory allocate(const Context& ctx, const VkMemoryRequirements& req, VkMemoryPropertyFlags props,
                        bool device_address, const std::string& what) {
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  alloc.allocationSize = req.size;
  // A buffer the shaders read through its address needs memory that has one.
  VkMemoryAllocateFlagsInfo flags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
  if (device_address) alloc.pNext = &flags;
  alloc.memoryTypeIndex = ctx.find_memory_type(req.memoryTypeBits, props);
  VkDeviceMemory memory = VK_NULL_HANDLE;
  const bool host = (props & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) != 0;
  VkResult r = ctx.inject(host ? Fault::kHostAlloc : Fault::kDeviceAlloc)
                  ? (host ? VK_ERROR_OUT_OF_HOST_MEMORY : VK_ERROR_OUT_OF_DEVICE_MEMORY)
                  : vkAllocateMemory(ctx.device, &alloc, nullptr, &memory);
  if (r != VK_SUCCESS) fail_while(r, "allocating " + what);
  return memory;
}

Buffer create_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, VkMemoryPropertyFlags props,
                     const std::string& what) {
  Buffer b;
  b.size = size;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = size;
  info.usage = usage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VK_CHECK(vkCreateBuffer(ctx.device, &info, nullptr, &b.buffer));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device, b.buffer, &req);
  try {
    b.memory = allocate(ctx, req, props, (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) != 0,
                        what + " (" + byte_size(size) + ")");
  } catch (...) {
    vkDestroyBuffer(ctx.device, b.buffer, nullptr);
    throw;
  }
  VK_CHECK(vkBindBufferMemory(ctx.device, b.buffer, b.memory, 0));
  if (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) {
    VkBufferDeviceAddressInfo address{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
    address.buffer = b.buffer;
    b.address = vkGetBufferDeviceAddress(ctx.device, &address);
  }
  return b;
}

}  // namespace

Buffer create_host_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, const std::string& what) {
  Buffer b = create_buffer(ctx, size, usage, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                           what);
  VK_CHECK(vkMapMemory(ctx.device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
  return b;
}

Buffer create_device_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, const std::string& what) {
  return create_buffer(ctx, size, usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, what);
}

void destroy(const Context& ctx, Buffer& b) {
  if (b.mapped) vkUnmapMemory(ctx.device, b.memory);
  if (b.buffer) vkDestroyBuffer(ctx.device, b.buffer, nullptr);
  if (b.memory) vkFreeMemory(ctx.device, b.memory, nullptr);
  b = Buffer{};
}

uint32_t format_bytes(VkFormat f) {
  return f == VK_FORMAT_R32G32B32A32_SFLOAT ? 16 : 4;  // else r32f, r32ui, rgba8
}

std::string byte_size(uint64_t bytes) {
  char buf[32];
  if (bytes < (1u << 20))
    std::snprintf(buf, sizeof buf, "%.1f KiB", double(bytes) / 1024.0);
  else if (bytes < (1ull << 30))
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / double(1u << 20));
  else
    std::snprintf(buf, sizeof buf, "%.2f GiB", double(bytes) / double(1ull << 30));
  return buf;
}

Image create_storage_image(const Context& ctx, uint32_t width, uint32_t height, VkFormat format,
                           const std::string& what) {
  Image img;
  img.format = format;
  img.width = width;
  img.height = height;
  VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  info.imageType = VK_IMAGE_TYPE_2D;
  info.format = format;
  info.extent = {width, height, 1};
  info.mipLevels = 1;
  info.arrayLayers = 1;
  info.samples = VK_SAMPLE_COUNT_1_BIT;
  info.tiling = VK_IMAGE_TILING_OPTIMAL;
  info.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  VK_CHECK(vkCreateImage(ctx.device, &info, nullptr, &img.image));
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(ctx.device, img.image, &req);
  try {
    img.memory = allocate(ctx, req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, false,
                          what + " (" + std::to_string(width) + "x" + std::to_string(height) + " " +
                              format_name(format) + ", " + byte_size(req.size) + ")");
  } catch (...) {
    vkDestroyImage(ctx.device, img.image, nullptr);
    throw;
  }
  VK_CHECK(vkBindImageMemory(ctx.device, img.image, img.memory, 0));
  VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  view.image = img.image;
  view.viewType = VK_IMAGE_VIEW_TYPE_2D;
  view.format = format;
  view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  VK_CHECK(vkCreateImageView(ctx.device, &view, nullptr, &img.view));
  return img;
}

void destroy(const Context& ctx, Image& img) {
  if (img.view) vkDestroyImageView(ctx.device, img.view, nullptr);
  if (img.image) vkDestroyImage(ctx.device, img.image, nullptr);
  if (img.memory) vkFreeMemory(ctx.device, img.memory, nullptr);
  img = Image{};
}

}  // namespace ag::vk
