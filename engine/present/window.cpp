#include "present/window.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#include <map>

#include "util/error.h"
#include "vk/check.h"

namespace ag::present {

Window::Window(const std::string& title, int width, int height) {
  if (!glfwInit()) throw DeviceError("cannot open a window (no display? run under Xvfb or set DISPLAY)");
  if (!glfwVulkanSupported()) {
    glfwTerminate();
    throw DeviceError("GLFW finds no Vulkan loader for windows");
  }
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!window_) {
    glfwTerminate();
    throw DeviceError("cannot create a window");
  }
  glfwSetWindowUserPointer(window_, this);
  glfwSetKeyCallback(window_, &Window::key_callback);
  glfwSetCursorPosCallback(window_, &Window::cursor_callback);
  glfwSetMouseButtonCallback(window_, &Window::button_callback);
  glfwSetScrollCallback(window_, &Window::scroll_callback);
}

Window::~Window() {
  if (window_) glfwDestroyWindow(window_);
  glfwTerminate();
}

std::vector<std::string> Window::required_instance_extensions() const {
  uint32_t n = 0;
  const char** names = glfwGetRequiredInstanceExtensions(&n);
  return std::vector<std::string>(names, names + n);
}

VkSurfaceKHR Window::create_surface(VkInstance instance) const {
  VkSurfaceKHR surface = VK_NULL_HANDLE;
  VK_CHECK(glfwCreateWindowSurface(instance, window_, nullptr, &surface));
  return surface;
}

void Window::framebuffer_size(int& width, int& height) const { glfwGetFramebufferSize(window_, &width, &height); }
bool Window::should_close() const { return glfwWindowShouldClose(window_); }
void Window::set_title(const std::string& title) { glfwSetWindowTitle(window_, title.c_str()); }
void Window::set_size(int width, int height) { glfwSetWindowSize(window_, width, height); }
void Window::poll() { glfwPollEvents(); }
void Window::wait(double seconds) { glfwWaitEventsTimeout(seconds); }

void Window::key_callback(GLFWwindow* w, int key, int, int action, int) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(w));
  if (!self->on_input || action == GLFW_REPEAT) return;
  self->on_input({action == GLFW_PRESS ? InputEvent::kKeyDown : InputEvent::kKeyUp, key});
}

void Window::cursor_callback(GLFWwindow* w, double x, double y) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(w));
  if (self->looking_ && self->on_input)
    self->on_input({InputEvent::kLook, 0, x - self->last_x_, y - self->last_y_});
  self->last_x_ = x;
  self->last_y_ = y;
}

void Window::button_callback(GLFWwindow* w, int button, int action, int) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(w));
  if (button != GLFW_MOUSE_BUTTON_RIGHT) return;
  self->looking_ = action == GLFW_PRESS;
  glfwGetCursorPos(w, &self->last_x_, &self->last_y_);
}

void Window::scroll_callback(GLFWwindow* w, double, double dy) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(w));
  if (self->on_input) self->on_input({InputEvent::kScroll, 0, 0, dy});
}

int key_from_name(const std::string& name) {
  static const std::map<std::string, int> named = {
      {"PLUS", GLFW_KEY_EQUAL},        {"EQUAL", GLFW_KEY_EQUAL},
      {"MINUS", GLFW_KEY_MINUS},       {"KP_ADD", GLFW_KEY_KP_ADD},
      {"KP_SUBTRACT", GLFW_KEY_KP_SUBTRACT},
      {"LEFT_BRACKET", GLFW_KEY_LEFT_BRACKET}, {"RIGHT_BRACKET", GLFW_KEY_RIGHT_BRACKET},
      {"ESCAPE", GLFW_KEY_ESCAPE},     {"SPACE", GLFW_KEY_SPACE},
      {"F9", GLFW_KEY_F9},             {"F12", GLFW_KEY_F12},
  };
  if (auto it = named.find(name); it != named.end()) return it->second;
  if (name.size() == 1 && name[0] >= 'A' && name[0] <= 'Z') return GLFW_KEY_A + (name[0] - 'A');
  if (name.size() == 1 && name[0] >= '0' && name[0] <= '9') return GLFW_KEY_0 + (name[0] - '0');
  return -1;
}

}  // namespace ag::present
