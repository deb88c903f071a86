// frame_writer.h: writes a sequence's frames on a thread of its own, so that
// frame N is encoded and written while frame N+1 renders. One frame waits at
// most: a push waits until the frame before it is on disk, so memory stays at
// two frames' images and the files appear in order. An error of a write is
// thrown by the next push or by finish(), naming the file.
#pragma once

#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "render/frame_resources.h"
#include "sequence.h"

namespace ag::cli {

class FrameWriter {
 public:
  FrameWriter(std::vector<std::string> outputs, WriteOptions options);
  // Finishes the frame being written (its error, if any, is not reported:
  // call finish() for that), then stops the thread.
  ~FrameWriter();
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  // Hands frame's images over; waits while the previous frame is being written.
  void push(uint32_t frame, FrameImages images);
  // Waits until every pushed frame is on disk; throws the first write's error.
  void finish();

  // Frames written, the seconds their writes took on the writer's thread, and
  // the seconds push() and finish() waited for it (what writing added to the
  // sequence's wall time, beyond sharing the CPU).
  uint32_t frames_written() const { return written_; }
  double write_seconds() const { return write_s_; }
  double wait_seconds() const { return wait_s_; }

 private:
  struct Job {
    uint32_t frame;
    FrameImages images;
  };
  void run();
  void wait_idle(std::unique_lock<std::mutex>& lock);
  void rethrow(std::unique_lock<std::mutex>& lock);

  const std::vector<std::string> outputs_;
  const WriteOptions options_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Job> job_;   // the frame waiting to be written or being written
  bool busy_ = false;        // the thread holds job_
  bool stop_ = false;
  std::exception_ptr error_;
  uint32_t written_ = 0;
  double write_s_ = 0.0, wait_s_ = 0.0;
  std::thread thread_;       // last: starts once the rest is made
};

}  // namespace ag::cli
