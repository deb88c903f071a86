#include "cli_common.h"

#include <cstdio>
#include <cstdlib>
#include <new>
#include <regex>

#include "util/error.h"

namespace ag::cli {

void add_device_flags(CLI::App* cmd, DeviceFlags& flags) {
  cmd->add_option("--device", flags.device, "Vulkan device: an index or a name substring (see 'afterglow devices')");
  cmd->add_option("--cache-dir", flags.cache_dir,
                  "folder of the on-disk pipeline cache (default $XDG_CACHE_HOME/afterglow or ~/.cache/afterglow; "
                  "none: no file)");
  cmd->add_flag("--validation", flags.validation,
                "enable VK_LAYER_KHRONOS_validation with synchronization validation; exit 1 on any message");
  cmd->add_option("--debug-fail", flags.fail,
                  "debug: make the N-th call of a kind fail, to test the failure paths: device-alloc:N and "
                  "host-alloc:N (that memory runs out), submit:N (the device is lost at frame N's submit); "
                  "repeatable");
}

vk::ContextOptions DeviceFlags::options() const {
  vk::ContextOptions o;
  o.device = device;
  o.validation = validation;
  o.cache_dir = cache_dir;
  for (const auto& spec : fail) {
    static const std::regex re("^(device-alloc|host-alloc|submit):([0-9]{1,9})$");
    std::smatch m;
    if (!std::regex_match(spec, m, re) || std::stoul(m[2]) == 0)
      throw InputError("--debug-fail: expected device-alloc:N, host-alloc:N or submit:N with N >= 1, got \"" +
                       spec + "\"");
    const vk::Fault f = m[1] == "device-alloc" ? vk::Fault::kDeviceAlloc
                        : m[1] == "host-alloc" ? vk::Fault::kHostAlloc
                                               : vk::Fault::kSubmit;
    o.fail_at[int(f)] = uint32_t(std::stoul(m[2]));
  }
  return o;
}

void parse_size(const std::string& flag, const std::string& text, uint32_t& width, uint32_t& height) {
  static const std::regex re("^([0-9]{1,9})x([0-9]{1,9})$");
  std::smatch m;
  if (!std::regex_match(text, m, re)) throw InputError(flag + ": expected WIDTHxHEIGHT, got \"" + text + "\"");
  unsigned long w = std::stoul(m[1]), h = std::stoul(m[2]);
  if (w == 0 || h == 0) throw InputError(flag + ": width and height must be at least 1, got \"" + text + "\"");
  width = uint32_t(w);
  height = uint32_t(h);
}

int run_guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "afterglow: %s\n", e.what());
    return kExitBadInput;
  } catch (const DeviceError& e) {
    std::fprintf(stderr, "afterglow: %s\n", e.what());
    return kExitNoDevice;
  } catch (const HungError& e) {
    // The hung work may still run on the driver's threads, which a normal
    // exit would wait for: the frames before it are on disk, so leave now.
    std::fprintf(stderr, "afterglow: %s (transient: worth a retry)\n", e.what());
    std::fflush(stdout);
    std::fflush(stderr);
    std::_Exit(kExitTransient);
  } catch (const TransientError& e) {
    std::fprintf(stderr, "afterglow: %s (transient: worth a retry)\n", e.what());
    return kExitTransient;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "afterglow: out of memory (transient: worth a retry)\n");
    return kExitTransient;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "afterglow: %s\n", e.what());
    return kExitFailure;
  }
}

int validation_status(const vk::Context& ctx) {
  if (!ctx.validation || ctx.validation_messages() == 0) return kExitOk;
  std::fprintf(stderr, "afterglow: %u validation message(s) logged\n", ctx.validation_messages());
  return kExitFailure;
}

}  // namespace ag::cli
