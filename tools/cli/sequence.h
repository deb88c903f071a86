// sequence.h: what a multi-frame run needs besides rendering: output names
// with a frame number (printf style, e.g. frame_%04d.png), progress on stderr,
// and Ctrl-C that finishes the frame in flight.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "io/image_io.h"
#include "render/renderer.h"

namespace ag::cli {

// True if the name holds one %d-style conversion (%d, %4d, %04d); throws
// InputError for any other use of '%' ("%%" is a literal percent).
bool has_frame_pattern(const std::string& name);
std::string frame_name(const std::string& pattern, uint32_t frame);

// Checks names and folders before rendering; returns whether a PNG is wanted.
bool check_outputs(const std::vector<std::string>& outputs);
struct WriteOptions {
  // EXR files also carry "mask" (1 where history was accepted) and "count"
  // (frames accumulated), when accumulating.
  bool layers = false;
  io::ExrCompression compression = io::ExrCompression::kZip;
};
void write_outputs(const std::vector<std::string>& outputs, uint32_t frame, const FrameImages& images,
                   const WriteOptions& options = {});

class Progress {
 public:
  explicit Progress(uint32_t total);
  void frame_done(uint32_t done);  // done = frames finished so far
  void finish(uint32_t done);      // the summary line

 private:
  uint32_t total_;
  bool tty_;
  uint32_t next_percent_ = 10;
  std::chrono::steady_clock::time_point start_;
};

// SIGINT and SIGTERM set a flag instead of killing the process; the loop polls it.
void install_interrupt_handler();
bool interrupted();
// 128 + the signal: 130 for SIGINT, 143 for SIGTERM.
int interrupted_exit_code();

}  // namespace ag::cli
