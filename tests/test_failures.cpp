// When memory or the device fails: a size that cannot fit is refused before
// anything is allocated (exit 2, the figure and the limit), and an allocation
// or a submit that fails (simulated with --debug-fail) ends the run with one
// message naming what was being allocated or submitted, exit 75, the finished
// frames on disk and no partial file. A scheduler's SIGTERM is a Ctrl-C.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>

#include "cli_fixture.h"
#include "io/image_io.h"
#include "render/renderer.h"

namespace fs = std::filesystem;

namespace {

using ag::test::Cli;
using ag::test::Result;

using ag::test::kScene;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// One message, and it is ours: no validation message on the way out (every
// object made before the failure is destroyed before the device).
void expect_one_line(const Result& r) {
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(contains(r.err, "validation")) << r.err;
}

#ifndef AFTERGLOW_SANITIZE  // the sanitizers reserve terabytes of address space: no ulimit -v under them
TEST_F(Cli, AnAddressSpaceLimitRefusesTheSizeBeforeAllocating) {
  // Without the check, lavapipe crashes inside the driver at these sizes under
  // a 3 GB limit (SIGSEGV in its worker threads); with it, one message names
  // the size, the figure and the limit.
  const std::string scene = write("scene.json", kScene);
  for (const char* size : {"4096x4096", "8192x8192"}) {
    Result r = run(std::string("render ") + scene + " --size " + size +
                       " --frames 2 --camera-path orbit:1 --accumulate reproject --out " + path("o.exr"),
                   "ulimit -v 3000000;");
    EXPECT_EQ(r.code, 2) << size << ": " << r.err;
    EXPECT_TRUE(contains(r.err, std::string("--size ") + size)) << r.err;
    EXPECT_TRUE(contains(r.err, "ulimit -v")) << r.err;
    EXPECT_TRUE(contains(r.err, "GiB")) << r.err;
    expect_one_line(r);
    expect_no_outputs();
  }
  // The limit itself is no failure: a size that fits renders under it.
  Result ok = run("render " + scene + " --size 256x144 --frames 2 --camera-path orbit:1 --accumulate reproject --out " +
                      path("o.exr"),
                  "ulimit -v 3000000;");
  EXPECT_EQ(ok.code, 0) << ok.err;
}
#endif

TEST_F(Cli, OutOfDeviceMemoryNamesTheImageAndExits75) {
  const std::string scene = write("scene.json", kScene);
  // Device-local allocations in order: the specular chain's target and chain,
  // then the first history (colour and count).
  Result r = run("render " + scene + " --validation --frames 2 --camera-path orbit:1 --accumulate reproject "
                 "--debug-fail device-alloc:3 --out " + path("o.exr"));
  EXPECT_EQ(r.code, 75) << r.err;
  EXPECT_TRUE(contains(r.err, "out of device memory allocating the history colour and count (64x36 rgba32f")) << r.err;
  EXPECT_TRUE(contains(r.err, "VK_ERROR_OUT_OF_DEVICE_MEMORY")) << r.err;
  expect_one_line(r);
  expect_no_outputs();
}

TEST_F(Cli, OutOfHostMemoryNamesTheBufferAndExits75) {
  const std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --validation --debug-fail host-alloc:1 --out " + path("o.exr"));
  EXPECT_EQ(r.code, 75) << r.err;
  EXPECT_TRUE(contains(r.err, "out of host memory allocating the frame uniforms")) << r.err;
  expect_one_line(r);
  // Later host allocations: the scene's, then the read-back buffers; each is
  // named, until a count past the last one renders.
  int failed = 0;
  bool rendered = false;
  for (int n = 3; n <= 24 && !rendered; ++n) {
    Result later = run("render " + scene + " --debug-fail host-alloc:" + std::to_string(n) + " --out " + path("o.exr"));
    rendered = later.code == 0;  // past the last host allocation
    if (rendered) break;
    ++failed;
    EXPECT_EQ(later.code, 75) << n << ": " << later.err;
    EXPECT_TRUE(contains(later.err, "out of host memory allocating the ")) << later.err;
  }
  EXPECT_GT(failed, 0) << "no later host allocation was failed";
  EXPECT_TRUE(rendered) << "host-alloc:24 still failed: more host allocations than the test expects";
  expect_no_outputs({"o.exr"});
}

TEST_F(Cli, ALostDeviceKeepsTheFinishedFramesAndExits75) {
  const std::string scene = write("scene.json", kScene);
  // Frame 3's submit is the 4th: frames 0-2 are written and kept, nothing of 3.
  Result r = run("render " + scene + " --validation --frames 6 --camera-path orbit:1 --debug-fail submit:4 --out " +
                 path("f_%04d.exr"));
  EXPECT_EQ(r.code, 75) << r.err;
  EXPECT_TRUE(contains(r.err, "the device was lost submitting frame 3 (VK_ERROR_DEVICE_LOST)")) << r.err;
  EXPECT_TRUE(contains(r.err, "transient")) << r.err;
  for (const char* f : {"f_0000.exr", "f_0001.exr", "f_0002.exr"}) EXPECT_EQ(ag::io::read_exr(path(f)).width, 64u);
  expect_no_outputs({"f_0000.exr", "f_0001.exr", "f_0002.exr"});

  // A chunk that fails writes no done-marker, so a scheduler's retry renders it again.
  Result chunk = run("render " + scene + " --frames 6 --camera-path orbit:1 --frame-range 2:5 --preroll 2 "
                     "--debug-fail submit:5 --out " + path("c_%04d.exr"));
  EXPECT_EQ(chunk.code, 75) << chunk.err;
  expect_no_outputs({"f_0000.exr", "f_0001.exr", "f_0002.exr", "c_0002.exr", "c_0003.exr"});
  Result retry = run("render " + scene + " --frames 6 --camera-path orbit:1 --frame-range 2:5 --preroll 2 --resume "
                     "--out " + path("c_%04d.exr"));
  EXPECT_EQ(retry.code, 0) << retry.err;
  EXPECT_TRUE(fs::exists(path(".c_%04d.exr.done-2-5.json"))) << "the retry finishes the chunk";
}

TEST_F(Cli, AHungDispatchEndsTheRunAtTheWatchdogAndKeepsTheFinishedFrames) {
  const std::string scene = write("scene.json", kScene);
  // Frame 3's raytrace dispatch loops for minutes; the watchdog ends the run
  // after 1 s of waiting for it, naming it, with frames 0-2 on disk.
  const auto t0 = std::chrono::steady_clock::now();
  Result r = run("render " + scene + " --frames 6 --camera-path orbit:1 --debug-hang 3 --watchdog 1 --out " +
                 path("h_%04d.exr"));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.code, 75) << r.err;
  EXPECT_TRUE(contains(r.err, "frame 3 did not finish within 1.0 s (the watchdog")) << r.err;
  EXPECT_FALSE(contains(r.err, "validation")) << r.err;
  EXPECT_LT(took, 60.0) << "the process left without waiting for the hung work";
  for (const char* f : {"h_0000.exr", "h_0001.exr", "h_0002.exr"}) EXPECT_EQ(ag::io::read_exr(path(f)).width, 64u);
  expect_no_outputs({"h_0000.exr", "h_0001.exr", "h_0002.exr"});
  // The derived limit: generous before any frame finished, then 20 times the slowest, at least 10 s.
  ag::RenderSettings s;
  s.width = 1920;
  s.height = 1080;
  s.spp = 4096;
  EXPECT_NEAR(ag::watchdog_limit_s(s, 0.0, false), 1e-6 * 1920 * 1080 * 4096, 1e-6);
  s.spp = 1;
  EXPECT_EQ(ag::watchdog_limit_s(s, 0.0, false), 300.0);
  EXPECT_EQ(ag::watchdog_limit_s(s, 0.1, true), 10.0);
  EXPECT_EQ(ag::watchdog_limit_s(s, 2.0, true), 40.0);
  s.watchdog_s = 3.0;
  EXPECT_EQ(ag::watchdog_limit_s(s, 2.0, true), 3.0);
}

TEST_F(Cli, BadWatchdogFlag) {
  const std::string scene = write("scene.json", kScene);
  for (const char* v : {"0", "-1", "never", "1e9", ""})
    expect_bad_input("render " + scene + " --watchdog '" + v + "' --out " + path("o.exr"), {"--watchdog"});
}

TEST_F(Cli, BadDebugFailFlag) {
  const std::string scene = write("scene.json", kScene);
  for (const char* v : {"alloc:1", "submit:0", "submit:", "host-alloc:x"})
    expect_bad_input("render " + scene + " --debug-fail " + v + " --out " + path("o.exr"), {"--debug-fail"});
}

TEST_F(Cli, SigtermFinishesTheFrameWritesItAndExits143) {
  const std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --frames 1000000 --camera-path orbit:1 --out " + path("o.exr"),
                 "timeout --preserve-status -s TERM 1.5");
  EXPECT_EQ(r.code, 143) << r.err;
  EXPECT_TRUE(contains(r.err, "interrupted")) << r.err;
  EXPECT_EQ(ag::io::read_exr(path("o.exr")).width, 64u);  // a whole file
  expect_no_outputs({"o.exr"});
}

}  // namespace
