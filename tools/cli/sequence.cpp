#include "sequence.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <new>
#include <regex>

#include "io/atomic_file.h"
#include "io/image_io.h"
#include "shared.h"
#include "util/error.h"

namespace ag::cli {

bool has_frame_pattern(const std::string& name) {
  static const std::regex conversion("%(0?[0-9]?)d");
  int conversions = 0;
  for (size_t i = 0; i < name.size(); ++i) {
    if (name[i] != '%') continue;
    if (i + 1 < name.size() && name[i + 1] == '%') {
      ++i;
      continue;
    }
    std::smatch m;
    std::string rest = name.substr(i);
    if (!std::regex_search(rest, m, conversion, std::regex_constants::match_continuous))
      throw InputError("--out: " + name + ": only %d, %4d or %04d may follow '%' (the frame number)");
    ++conversions;
  }
  if (conversions > 1) throw InputError("--out: " + name + ": at most one frame-number conversion");
  return conversions == 1;
}

std::string frame_name(const std::string& pattern, uint32_t frame) {
  if (!has_frame_pattern(pattern)) return pattern;
  std::vector<char> buf(pattern.size() + 32);
  std::snprintf(buf.data(), buf.size(), pattern.c_str(), frame);
  return buf.data();
}

bool check_outputs(const std::vector<std::string>& outputs) {
  bool png = false;
  for (const auto& out : outputs) {
    std::string ext = io::extension(out);
    if (ext != ".exr" && ext != ".png") throw InputError("--out: " + out + ": the name must end in .exr or .png");
    png |= ext == ".png";
    io::prepare_output(frame_name(out, 0));  // fail now, before rendering, if it cannot be written
  }
  return png;
}

void write_outputs(const std::vector<std::string>& outputs, uint32_t frame, const FrameImages& img,
                   const WriteOptions& options) {
  const bool layers = options.layers;
  std::vector<float> accepted, extra;
  if (layers && !img.mask.empty()) {
    accepted.resize(img.mask.size());
    extra.resize(img.mask.size());
    for (size_t i = 0; i < img.mask.size(); ++i) {
      accepted[i] = (img.mask[i] & gpu::kMaskAccepted) ? 1.0f : 0.0f;
      extra[i] = float((img.mask[i] >> gpu::kMaskExtraShift) & 255u);
    }
  }
  for (const auto& out : outputs) {
    std::string name = frame_name(out, frame);
    try {
      if (io::extension(name) == ".exr" && layers) {
        std::vector<io::ExrLayer> l = {{"", {"R", "G", "B"}, img.colour.data(), 4},
                                       {"", {"Z"}, img.distance.data(), 1}};
        if (!accepted.empty()) {
          l.push_back({"", {"mask"}, accepted.data(), 1});
          l.push_back({"", {"count"}, img.count.data(), 1});
          l.push_back({"", {"extra"}, extra.data(), 1});
        }
        if (!img.accumulated.empty()) {
          // With the denoise stage (RGB is its output): what went in and what guided it.
          l.push_back({"raw", {"R", "G", "B"}, img.raw.data(), 4});
          l.push_back({"accumulated", {"R", "G", "B"}, img.accumulated.data(), 4});
          l.push_back({"albedo", {"R", "G", "B"}, img.albedo.data(), 3});
          l.push_back({"normal", {"X", "Y", "Z"}, img.normal.data(), 3});
          l.push_back({"", {"variance"}, img.variance.data(), 1});
        }
        io::write_exr_layers(name, img.width, img.height, l, options.compression);
      } else if (io::extension(name) == ".exr") {
        io::write_exr(name, img.width, img.height, img.colour, img.distance, options.compression);
      } else {
        io::write_png(name, img.width, img.height, img.ldr);
      }
    } catch (const std::bad_alloc&) {
      // The encoder's buffers; the temporary file is gone, the frames before are kept.
      throw TransientError("out of host memory writing " + name);
    }
  }
}

Progress::Progress(uint32_t total)
    : total_(total), tty_(isatty(STDERR_FILENO) != 0), start_(std::chrono::steady_clock::now()) {}

void Progress::frame_done(uint32_t done) {
  if (total_ <= 1) return;
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double fps = s > 0 ? done / s : 0.0;
  double left = fps > 0 ? (total_ - done) / fps : 0.0;
  if (tty_) {
    const int width = 30;
    int filled = int(width * double(done) / total_);
    std::fprintf(stderr, "\r[%-*s] frame %u/%u  %.1f fps  %.0f s left ", width, std::string(filled, '#').c_str(),
                 done, total_, fps, left);
    std::fflush(stderr);
  } else {
    uint32_t percent = uint32_t(100.0 * done / total_);
    if (percent >= next_percent_ || done == total_) {
      std::fprintf(stderr, "frame %u/%u (%u%%), %.1f fps, %.0f s left\n", done, total_, percent, fps, left);
      while (next_percent_ <= percent) next_percent_ += 10;
    }
  }
}

void Progress::finish(uint32_t done) {
  if (total_ <= 1) return;
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "rendered %u frame(s) in %.2f s (%.1f fps)\n", done, s, s > 0 ? done / s : 0.0);
}

namespace {
volatile std::sig_atomic_t g_signal = 0;  // the signal that asked us to stop, 0 if none
void on_signal(int sig) { g_signal = sig; }
}  // namespace

void install_interrupt_handler() {
  // Ctrl-C and a scheduler's SIGTERM (Slurm's scancel, Kubernetes' pod
  // shutdown) alike: the frame in flight is finished and written.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool interrupted() { return g_signal != 0; }

int interrupted_exit_code() { return g_signal ? 128 + int(g_signal) : kExitInterrupted; }

}  // namespace ag::cli
