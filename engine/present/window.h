// window.h: the GLFW window and its input, for `afterglow view`. Real input
// and scripted input (--script) go through the same InputEvent handler.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

struct GLFWwindow;

namespace ag::present {

struct InputEvent {
  enum Kind { kKeyDown, kKeyUp, kLook, kScroll, kResize, kQuit } kind;
  int key = 0;              // GLFW key code
  double dx = 0, dy = 0;    // kLook: pixels; kScroll: steps; kResize: width, height
};

class Window {
 public:
  Window(const std::string& title, int width, int height);  // throws DeviceError without a display
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  std::vector<std::string> required_instance_extensions() const;
  VkSurfaceKHR create_surface(VkInstance instance) const;
  void framebuffer_size(int& width, int& height) const;
  bool should_close() const;
  void set_title(const std::string& title);
  void set_size(int width, int height);
  void poll();
  void wait(double seconds);

  std::function<void(const InputEvent&)> on_input;

 private:
  static void key_callback(GLFWwindow* w, int key, int scancode, int action, int mods);
  static void cursor_callback(GLFWwindow* w, double x, double y);
  static void button_callback(GLFWwindow* w, int button, int action, int mods);
  static void scroll_callback(GLFWwindow* w, double dx, double dy);
  GLFWwindow* window_ = nullptr;
  bool looking_ = false;
  double last_x_ = 0, last_y_ = 0;
};

// "W", "F12", "1", "PLUS", "LEFT_BRACKET", "ESCAPE", ... -> GLFW key code, or -1.
int key_from_name(const std::string& name);

}  // namespace ag::present
