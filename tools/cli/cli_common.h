// cli_common.h: what every subcommand shares: the device options, the error
// to exit-code mapping, and small parsers for flag values.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "vk/context.h"

namespace ag::cli {

struct DeviceFlags {
  std::string device;
  bool validation = false;
  std::string cache_dir;
  std::vector<std::string> fail;  // --debug-fail KIND:N
  vk::ContextOptions options() const;
};

void add_device_flags(CLI::App* cmd, DeviceFlags& flags);

// "1280x720" -> width, height; throws InputError naming the flag.
void parse_size(const std::string& flag, const std::string& text, uint32_t& width, uint32_t& height);

// Runs a subcommand body: maps InputError to exit 2, DeviceError to 3, any
// other failure to 1, printing one line "afterglow: ..." on stderr.
int run_guarded(const std::function<int()>& body);

// Exit status after a run with validation: non-zero if any message was logged.
int validation_status(const vk::Context& ctx);

}  // namespace ag::cli
