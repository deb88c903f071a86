// afterglow view SCENE: the windowed real-time run. The same Renderer as the
// headless path; only presentation (swapchain, blit, present) is added here.
#include <GLFW/glfw3.h>
#include <dlfcn.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "camera/camera_path.h"
#include "commands.h"
#include "io/image_io.h"
#include "present/swapchain.h"
#include "present/window.h"
#include "render/renderer.h"
#include "render_flags.h"
#include "frame_dump.h"
#include "sequence.h"
#include "shared.h"
#include "util/error.h"
#include "vk/check.h"

#if __has_include(<renderdoc_app.h>)
#include <renderdoc_app.h>
#define AFTERGLOW_HAS_RENDERDOC 1
#endif

namespace ag::cli {
namespace {

struct ViewCommand {
  RenderFlags flags;
  std::string present = "fifo";
  std::string script;
  std::string out_dir = "out";
  std::string capture_file = "out/capture.json";
  int renderdoc_frame = -1;
  uint32_t max_frames = 0;  // 0: until closed
};

const char* kHelp =
    "Afterglow viewer controls:\n"
    "  right mouse button held: look      W A S D: fly   Q E: down, up   scroll: speed\n"
    "  1 / 2 / 3: accumulate none / plain / reproject     + / -: spp     [ / ]: alpha\n"
    "  N: denoise (svgf) on / off   R: reset history   P: pause   F12: screenshot (PNG + EXR)   F9: frame dump (EXR layers)\n"
    "  C: start / stop capturing the camera path   H: this help   Esc: quit\n";

// Timed input for tests and demos: "FRAME ACTION [ARGS]" per line.
//   key NAME [down|up]   a tap, or a press or release (names: W, F12, PLUS, LEFT_BRACKET, ...)
//   look DX DY           mouse look by DX, DY pixels (as with the right button held)
//   scroll STEPS         speed up (positive) or down
//   resize W H           resize the window
//   quit                 close the window
std::multimap<uint32_t, present::InputEvent> read_script(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open script");
  std::multimap<uint32_t, present::InputEvent> events;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    uint32_t frame;
    std::string action;
    if (!(ss >> frame >> action)) throw InputError(path + ":" + std::to_string(n) + ": expected FRAME ACTION");
    auto fail = [&](const std::string& what) { throw InputError(path + ":" + std::to_string(n) + ": " + what); };
    if (action == "key") {
      std::string name, dir;
      ss >> name >> dir;
      int key = present::key_from_name(name);
      if (key < 0) fail("unknown key " + name);
      if (dir.empty() || dir == "down") events.insert({frame, {present::InputEvent::kKeyDown, key}});
      if (dir.empty() || dir == "up") events.insert({frame, {present::InputEvent::kKeyUp, key}});
      if (!dir.empty() && dir != "down" && dir != "up") fail("expected down or up after the key");
    } else if (action == "look" || action == "scroll" || action == "resize") {
      double a = 0, b = 0;
      if (!(ss >> a) || (action != "scroll" && !(ss >> b))) fail("missing numbers after " + action);
      auto kind = action == "look" ? present::InputEvent::kLook
                  : action == "scroll" ? present::InputEvent::kScroll : present::InputEvent::kResize;
      events.insert({frame, {kind, 0, a, action == "scroll" ? a : b}});
    } else if (action == "quit") {
      events.insert({frame, {present::InputEvent::kQuit}});
    } else {
      fail("unknown action " + action);
    }
  }
  return events;
}

// The fly camera: position, yaw and pitch; poses keep world up.
struct Fly {
  glm::vec3 position;
  float yaw, pitch, focus, vfov, speed;
  explicit Fly(const CameraPose& p) : position(p.position), vfov(p.vfov_deg) {
    glm::vec3 f = p.look_at - p.position;
    focus = glm::length(f);
    f /= focus;
    yaw = std::atan2(f.x, -f.z);
    pitch = std::asin(std::clamp(f.y, -1.0f, 1.0f));
    speed = focus;  // one focus distance per second: right at every scene scale
  }
  glm::vec3 forward() const {
    return {std::sin(yaw) * std::cos(pitch), std::sin(pitch), -std::cos(yaw) * std::cos(pitch)};
  }
  CameraPose pose() const { return {position, position + focus * forward(), {0, 1, 0}, vfov}; }
};

std::string fmt_alpha(float a) {
  if (a <= 0) return "auto";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", a);
  return buf;
}

int run_view(ViewCommand& c) {
  window_defaults(c.flags);
  Job job = make_job(c.flags);
  RenderSettings s = job.settings;
  const uint32_t start_mode = s.accumulate;  // window_defaults: reproject unless asked otherwise
  s.accumulate = gpu::kAccumReproject;  // resources for every mode; the keys switch
  const bool start_denoise = s.denoise != gpu::kDenoiseOff;
  s.denoise = gpu::kDenoiseSvgf;  // its resources too: N switches it
  s.tonemap = true;
  s.debug_outputs = true;  // F9
  VkPresentModeKHR present_mode = present::parse_present_mode(c.present);

  std::multimap<uint32_t, present::InputEvent> script;
  if (!c.script.empty()) script = read_script(c.script);

  present::Window window("Afterglow", int(s.width), int(s.height));
  vk::ContextOptions options = c.flags.device.options();
  options.instance_extensions = window.required_instance_extensions();
  options.create_surface = [&](VkInstance instance) { return window.create_surface(instance); };
  vk::Context ctx(options);

  int fw = 0, fh = 0;
  window.framebuffer_size(fw, fh);
  present::Swapchain sc = present::create_swapchain(ctx, {uint32_t(fw), uint32_t(fh)}, present_mode, nullptr);
  s.width = sc.extent.width;
  s.height = sc.extent.height;
  Renderer renderer(ctx, job.scene, s);
  renderer.set_accumulate(start_mode);
  renderer.set_denoise(start_denoise);

#ifdef AFTERGLOW_HAS_RENDERDOC
  RENDERDOC_API_1_1_2* rdoc = nullptr;
#endif
  if (c.renderdoc_frame >= 0) {
#ifdef AFTERGLOW_HAS_RENDERDOC
    // Only when the process runs under RenderDoc is its library already loaded.
    if (void* lib = dlopen("librenderdoc.so", RTLD_NOW | RTLD_NOLOAD)) {
      auto get_api = reinterpret_cast<pRENDERDOC_GetAPI>(dlsym(lib, "RENDERDOC_GetAPI"));
      if (!get_api || !get_api(eRENDERDOC_API_Version_1_1_2, reinterpret_cast<void**>(&rdoc))) rdoc = nullptr;
    }
#endif
#ifdef AFTERGLOW_HAS_RENDERDOC
    if (!rdoc)
#endif
      std::fprintf(stderr, "afterglow: --renderdoc-capture: RenderDoc's in-application API is not available "
                           "(run under RenderDoc); going on without a capture\n");
  }

  Fly fly(job.pose(0));
  std::map<int, bool> held;
  bool quit = false, paused = false, shot = false, dump = false, capture_toggle = false, resized = false;
  int want_w = 0, want_h = 0;
  bool capturing = false;
  std::vector<CameraPose> captured;
  CameraPath::Recorded capture_settings;
  uint32_t frame = 0;  // the frame index the renderer sees (restarts with a capture)

  window.on_input = [&](const present::InputEvent& e) {
    using E = present::InputEvent;
    if (e.kind == E::kQuit) quit = true;
    if (e.kind == E::kResize) {
      want_w = int(e.dx);
      want_h = int(e.dy);
    }
    if (e.kind == E::kLook) {
      fly.yaw += float(e.dx) * 0.003f;
      fly.pitch = std::clamp(fly.pitch - float(e.dy) * 0.003f, -1.55f, 1.55f);
    }
    if (e.kind == E::kScroll) fly.speed *= std::pow(1.25f, float(e.dy));
    if (e.kind == E::kKeyUp) held[e.key] = false;
    if (e.kind != E::kKeyDown) return;
    held[e.key] = true;
    switch (e.key) {
      case GLFW_KEY_ESCAPE: quit = true; break;
      case GLFW_KEY_1: renderer.set_accumulate(gpu::kAccumNone); break;
      case GLFW_KEY_2: renderer.set_accumulate(gpu::kAccumPlain); break;
      case GLFW_KEY_3: renderer.set_accumulate(gpu::kAccumReproject); break;
      case GLFW_KEY_EQUAL: case GLFW_KEY_KP_ADD: renderer.set_spp(renderer.settings().spp * 2); break;
      case GLFW_KEY_MINUS: case GLFW_KEY_KP_SUBTRACT: renderer.set_spp(std::max(1u, renderer.settings().spp / 2)); break;
      case GLFW_KEY_LEFT_BRACKET: case GLFW_KEY_RIGHT_BRACKET: {
        float a = renderer.settings().alpha;
        if (a <= 0) a = 0.1f;  // leaving auto
        a = e.key == GLFW_KEY_LEFT_BRACKET ? a * 0.5f : std::min(1.0f, a * 2.0f);
        renderer.set_alpha(a);
        break;
      }
      case GLFW_KEY_R: renderer.reset_history(); break;
      case GLFW_KEY_N: renderer.set_denoise(!renderer.denoise()); break;
      case GLFW_KEY_P: paused = !paused; break;
      case GLFW_KEY_F12: shot = true; break;
      case GLFW_KEY_F9: dump = true; break;
      case GLFW_KEY_C: capture_toggle = true; break;
      case GLFW_KEY_H: std::fputs(kHelp, stdout); std::fflush(stdout); break;
      default: break;
    }
  };

  // On lavapipe vkQueuePresentKHR returns once all work queued before it is
  // done (Mesa's software present submits its own work behind the frame's and
  // waits for it, then copies the image to the window), so the main thread
  // sits here for most of the frame. Presenting frame N-1 after submitting
  // frame N was tried: the present then waits for N as well (measured: no
  // change, docs/performance.md).
  auto present = [&](uint32_t image, VkResult acquired) {
    VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
    pi.waitSemaphoreCount = 1;
    pi.pWaitSemaphores = &sc.rendered[image];
    pi.swapchainCount = 1;
    pi.pSwapchains = &sc.swapchain;
    pi.pImageIndices = &image;
    VkResult pr = vkQueuePresentKHR(ctx.queue, &pi);
    if (pr == VK_ERROR_OUT_OF_DATE_KHR || pr == VK_SUBOPTIMAL_KHR || acquired == VK_SUBOPTIMAL_KHR)
      resized = true;
    else
      VK_CHECK(pr);
  };

  auto recreate = [&] {
    int w = 0, h = 0;
    window.framebuffer_size(w, h);
    if (w == 0 || h == 0) return;
    renderer.finish();  // a resize, not the steady frame loop
    sc = present::create_swapchain(ctx, {uint32_t(w), uint32_t(h)}, present_mode, &sc);
    renderer.resize(sc.extent.width, sc.extent.height);
    std::printf("resized to %ux%u: history reset\n", sc.extent.width, sc.extent.height);
    resized = false;
  };

  std::fputs(kHelp, stdout);
  const bool scripted = !c.script.empty();
  auto t_start = std::chrono::steady_clock::now(), t_last = t_start, t_title = t_start;
  uint32_t iteration = 0, rendered = 0, frames_since_title = 0;
  // The steady rate leaves out the first frames: their first touch of every
  // image and the driver's lazy work (about 3 frames on lavapipe), and the
  // window's first map. The main thread's time per phase over those frames
  // says what the recording, submission and presentation cost beside the
  // device's own work (which shows as the wait for a free frame slot).
  const uint32_t kStartupFrames = 10;
  using Clock = std::chrono::steady_clock;
  auto t_steady = t_start;
  double phase_wait = 0, phase_acquire = 0, phase_submit = 0, phase_present = 0, phase_other = 0;
  auto ms_since = [](Clock::time_point& t) {
    auto now = Clock::now();
    double ms = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
    return ms;
  };
  Clock::time_point t_phase = Clock::now();
  while (!quit && !window.should_close()) {
    window.poll();
    for (auto [it, end] = script.equal_range(iteration); it != end; ++it) window.on_input(it->second);
    if (want_w > 0) {
      window.set_size(want_w, want_h);
      want_w = want_h = 0;
      resized = true;
      window.poll();
    }
    if (quit) break;
    int w = 0, h = 0;
    window.framebuffer_size(w, h);
    if (w == 0 || h == 0 || paused) {  // minimised or paused: render nothing
      window.wait(0.05);
      ++iteration;
      continue;
    }
    if (resized || uint32_t(w) != sc.extent.width || uint32_t(h) != sc.extent.height) recreate();

    // Fly: real time, or a fixed 1/30 s per frame when scripted (reproducible).
    auto now = std::chrono::steady_clock::now();
    float dt = scripted ? 1.0f / 30.0f : std::chrono::duration<float>(now - t_last).count();
    t_last = now;
    glm::vec3 f = fly.forward(), r = glm::normalize(glm::cross(f, glm::vec3(0, 1, 0)));
    glm::vec3 move(0.0f);
    if (held[GLFW_KEY_W]) move += f;
    if (held[GLFW_KEY_S]) move -= f;
    if (held[GLFW_KEY_D]) move += r;
    if (held[GLFW_KEY_A]) move -= r;
    if (held[GLFW_KEY_E]) move.y += 1;
    if (held[GLFW_KEY_Q]) move.y -= 1;
    fly.position += move * fly.speed * dt;

    if (capture_toggle && !capturing) {
      // A capture starts from fresh history at frame 0, so that replaying it
      // headless renders exactly the frames seen here.
      capturing = true;
      capture_toggle = false;
      captured.clear();
      frame = 0;
      renderer.reset_history();
      const RenderSettings& cur = renderer.settings();
      capture_settings = {cur.width, cur.height, cur.spp, cur.max_depth, cur.seed, true,
                          accumulate_name(renderer.accumulate()), fmt_alpha(cur.alpha), cur.exposure, true,
                          renderer.denoise() ? "svgf" : "off",
                          trace_fraction_name(renderer.accumulate() ? cur.trace_divisor : gpu::kTraceAll),
                          cur.denoise_half ? "half" : "full"};
      std::printf("capturing to %s\n", c.capture_file.c_str());
    }

    // A moving camera path drives the camera (a fly-through to measure, or to
    // compare with render --realtime along the same path); a still one only
    // gives the starting pose, and the keys and mouse fly from there.
    CameraPose pose = job.path.is_static() ? fly.pose() : job.pose(rendered);
    const bool steady = rendered >= kStartupFrames;
    if (rendered == kStartupFrames) t_steady = Clock::now();
    double other_ms = ms_since(t_phase);
    uint32_t slot = renderer.wait_next_slot();
    double wait_ms = ms_since(t_phase);
    uint32_t image = 0;
    VkResult acq = vkAcquireNextImageKHR(ctx.device, sc.swapchain, UINT64_MAX, sc.acquired[slot], VK_NULL_HANDLE,
                                         &image);
    double acquire_ms = ms_since(t_phase);
    if (acq == VK_ERROR_OUT_OF_DATE_KHR) {
      resized = true;
      continue;
    }
    if (acq != VK_SUBOPTIMAL_KHR) VK_CHECK(acq);

    present::Swapchain* scp = &sc;
    PresentHook hook{sc.acquired[slot], sc.rendered[image], [&, scp, image](VkCommandBuffer cmd, const vk::Image& ldr) {
                       present::record_present_blit(ctx, cmd, ldr, scp->images[image], scp->extent);
                     }};
#ifdef AFTERGLOW_HAS_RENDERDOC
    bool rdoc_frame = rdoc && int(rendered) == c.renderdoc_frame;
    if (rdoc_frame) rdoc->StartFrameCapture(nullptr, nullptr);
#endif
    renderer.submit_frame(pose, frame, shot || dump, dump, &hook);
#ifdef AFTERGLOW_HAS_RENDERDOC
    if (rdoc_frame) rdoc->EndFrameCapture(nullptr, nullptr);
#endif
    double submit_ms = ms_since(t_phase);
    present(image, acq);
    double present_ms = ms_since(t_phase);
    if (steady) {
      phase_other += other_ms;
      phase_wait += wait_ms;
      phase_acquire += acquire_ms;
      phase_submit += submit_ms;
      phase_present += present_ms;
    }
    if (capturing) captured.push_back(pose);

    if (shot || dump) {
      renderer.finish();  // a user action: wait for this frame's images
      FrameImages img = renderer.read_back();
      char number[16];
      std::snprintf(number, sizeof(number), "%04u", rendered);
      const std::string base = c.out_dir + "/view-" + number;
      if (shot) {
        io::write_png(base + ".png", img.width, img.height, img.ldr);
        io::write_exr(base + ".exr", img.width, img.height, img.colour, img.distance);
        std::printf("screenshot %s.png and .exr\n", base.c_str());
      }
      if (dump) {
        write_frame_dump(base + "-dump.exr", img);
        std::printf("frame dump %s-dump.exr\n", base.c_str());
      }
      shot = dump = false;
    }
    if (capture_toggle && capturing) {
      capturing = capture_toggle = false;
      write_camera_path(c.capture_file, captured, &capture_settings, c.flags.scene);
      std::printf("captured %zu frames to %s\n", captured.size(), c.capture_file.c_str());
    }

    ++frame;
    ++rendered;
    ++iteration;
    ++frames_since_title;
    double since = std::chrono::duration<double>(now - t_title).count();
    if (since > 0.25) {
      FrameStats st;
      for (const auto& x : renderer.take_finished()) st = x;
      char title[256];
      std::snprintf(title, sizeof(title),
                    "Afterglow  %.1f fps | raytrace %.2f ms  accumulate %.2f ms  denoise %.2f ms  tonemap %.2f ms | "
                    "%u spp | %s | alpha %s | denoise %s",
                    frames_since_title / since, st.stage_ms[kStageRaytrace], std::max(0.0, st.stage_ms[kStageAccumulate]),
                    std::max(0.0, st.stage_ms[kStageDenoise]), st.stage_ms[kStageTonemap], renderer.settings().spp,
                    accumulate_name(renderer.accumulate()), fmt_alpha(renderer.settings().alpha).c_str(),
                    renderer.denoise() ? "svgf" : "off");
      window.set_title(title);
      t_title = now;
      frames_since_title = 0;
    }
    if (c.max_frames && rendered >= c.max_frames) break;
  }
  renderer.finish();
  if (capturing) {
    write_camera_path(c.capture_file, captured, &capture_settings, c.flags.scene);
    std::printf("captured %zu frames to %s\n", captured.size(), c.capture_file.c_str());
  }
  auto t_end = std::chrono::steady_clock::now();
  double secs = std::chrono::duration<double>(t_end - t_start).count();
  std::printf("viewed %u frames in %.2f s: %.1f fps at %ux%u, %u spp, %s, denoise %s\n", rendered, secs,
              rendered / secs, renderer.settings().width, renderer.settings().height, renderer.settings().spp,
              accumulate_name(renderer.accumulate()), renderer.denoise() ? "svgf" : "off");
  if (rendered > kStartupFrames + 1) {
    // Frames kStartupFrames+1 .. rendered, from the start of the first of them
    // to the device's end of the last (finish() above waited for it).
    const uint32_t n = rendered - kStartupFrames;
    double steady_s = std::chrono::duration<double>(t_end - t_steady).count();
    std::printf("steady: %.1f fps over frames %u-%u (the first %u left out: first touch and the driver's lazy work); "
                "main thread per frame: waiting for a free frame slot %.2f ms, acquire %.2f ms, record + submit "
                "%.2f ms, present %.2f ms, input and the rest %.2f ms\n",
                n / steady_s, kStartupFrames + 1, rendered, kStartupFrames, phase_wait / n, phase_acquire / n,
                phase_submit / n, phase_present / n, phase_other / n);
  }
  vkDeviceWaitIdle(ctx.device);
  present::destroy(ctx, sc);
  return validation_status(ctx);
}

}  // namespace

void add_view_command(CLI::App& app, std::function<int()>& action) {
  auto c = std::make_shared<ViewCommand>();
  CLI::App* cmd = app.add_subcommand("view", "render a scene in a window, interactively (H for the controls)");
  add_render_flags(cmd, c->flags);
  cmd->add_option("--present", c->present, "present mode: fifo (default), mailbox or immediate");
  cmd->add_option("--script", c->script, "timed input: lines of 'FRAME ACTION [ARGS]' (docs/viewer.md)");
  cmd->add_option("--out", c->out_dir, "folder for screenshots and frame dumps (default out)");
  cmd->add_option("--capture", c->capture_file, "camera-path file C writes (default out/capture.json)");
  cmd->add_option("--max-frames", c->max_frames, "close after this many frames (0: when the window closes)");
  cmd->add_option("--renderdoc-capture", c->renderdoc_frame, "trigger a RenderDoc capture of frame N (under RenderDoc)");
  cmd->callback([c, &action] {
    action = [c] { return run_guarded([&] { return run_view(*c); }); };
  });
}

}  // namespace ag::cli
