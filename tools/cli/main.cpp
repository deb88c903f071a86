// afterglow: the one executable. Subcommands live in cmd_*.cpp.
#include <cstdio>

#include "commands.h"
#include "util/error.h"

#ifndef AFTERGLOW_VERSION
#define AFTERGLOW_VERSION "unknown"
#endif

int main(int argc, char** argv) {
  CLI::App app{"Afterglow: a Vulkan compute path tracer with spatiotemporal reprojection"};
  app.set_version_flag("--version", "afterglow " AFTERGLOW_VERSION);
  app.require_subcommand(1);
  std::function<int()> action;
  ag::cli::add_devices_command(app, action);
  ag::cli::add_render_command(app, action);
  ag::cli::add_dump_command(app, action);
  ag::cli::add_bench_command(app, action);
#ifdef AFTERGLOW_WITH_WINDOW
  ag::cli::add_view_command(app, action);
#else
  app.add_subcommand("view", "render a scene in a window (not in this build: configure with GLFW installed)")
      ->allow_extras()
      ->callback([&action] {
        action = [] {
          std::fprintf(stderr, "afterglow: view: this build has no window support (install libglfw3-dev and "
                               "configure with -DAFTERGLOW_WINDOW=ON)\n");
          return int(ag::kExitBadInput);
        };
      });
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Bad flags are bad input: one line, exit 2.
    std::fprintf(stderr, "afterglow: %s\n", e.what());
    return ag::kExitBadInput;
  }
  return action ? action() : ag::kExitBadInput;
}
