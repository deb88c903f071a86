// afterglow devices: lists the Vulkan devices and marks the automatic choice.
#include <cstdio>

#include "cli_common.h"
#include "commands.h"
#include "util/error.h"

namespace ag::cli {

void add_devices_command(CLI::App& app, std::function<int()>& action) {
  CLI::App* cmd = app.add_subcommand("devices", "list the Vulkan devices");
  cmd->callback([&action] {
    action = [] {
      return run_guarded([] {
        auto devices = vk::list_devices();
        if (devices.empty()) throw DeviceError("no Vulkan device found");
        for (const auto& d : devices)
          std::printf("%u  %-40s %-10s Vulkan %u.%u  %s%s\n", d.index, d.name.c_str(), d.type.c_str(),
                      VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version), d.driver.c_str(),
                      d.usable ? "" : "  (not usable)");
        return 0;
      });
    };
  });
}

}  // namespace ag::cli
