// error.h: the exceptions the engine throws and the exit codes the CLI maps
// them to. Bad input (a scene file, a flag, an output path) is exit 2; no usable
// Vulkan device is exit 3; anything else (a failed Vulkan call) is exit 1.
#pragma once

#include <stdexcept>
#include <string>

namespace ag {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,
  kExitBadInput = 2,
  kExitNoDevice = 3,
  kExitTransient = 75,  // EX_TEMPFAIL: a lost device or memory; a scheduler may retry
  kExitInterrupted = 130,  // 128 + SIGINT; SIGTERM gives 143
};

// Input the user can fix: the message names the file and the field.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// No Vulkan instance, no device, or no device with what the renderer needs.
struct DeviceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The device was lost or memory ran out: the same job may succeed on a retry.
struct TransientError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A frame did not finish within the watchdog's limit (a hung dispatch). Its
// work may still be running on the device, so nothing that it uses can be
// destroyed and the device cannot be waited for: the process reports it and
// exits at once (run_guarded), the frames finished before it kept.
struct HungError : TransientError {
  using TransientError::TransientError;
};

// A Vulkan call failed (VK_CHECK), or another internal failure.
struct VulkanError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace ag
