#include "frame_writer.h"

#include <chrono>

namespace ag::cli {

FrameWriter::FrameWriter(std::vector<std::string> outputs, WriteOptions options)
    : outputs_(std::move(outputs)), options_(options), thread_([this] { run(); }) {}

FrameWriter::~FrameWriter() {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    wait_idle(lock);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void FrameWriter::wait_idle(std::unique_lock<std::mutex>& lock) {
  const auto t0 = std::chrono::steady_clock::now();
  changed_.wait(lock, [&] { return !job_ && !busy_; });
  wait_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void FrameWriter::rethrow(std::unique_lock<std::mutex>& lock) {
  if (!error_) return;
  std::exception_ptr e = error_;
  error_ = nullptr;
  lock.unlock();
  std::rethrow_exception(e);
}

void FrameWriter::push(uint32_t frame, FrameImages images) {
  std::unique_lock<std::mutex> lock(mutex_);
  wait_idle(lock);
  rethrow(lock);
  job_ = Job{frame, std::move(images)};
  lock.unlock();
  changed_.notify_all();
}

void FrameWriter::finish() {
  std::unique_lock<std::mutex> lock(mutex_);
  wait_idle(lock);
  rethrow(lock);
}

void FrameWriter::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return job_ || stop_; });
    if (!job_) return;  // stopped, and nothing left
    Job job = std::move(*job_);
    job_.reset();
    busy_ = true;
    lock.unlock();
    std::exception_ptr error;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      // After an error the frames after it are not written: the run ends at the next push.
      write_outputs(outputs_, job.frame, job.images, options_);
    } catch (...) {
      error = std::current_exception();
    }
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    lock.lock();
    write_s_ += took;
    written_ += error ? 0 : 1;
    if (error && !error_) error_ = error;
    busy_ = false;
    changed_.notify_all();
  }
}

}  // namespace ag::cli
