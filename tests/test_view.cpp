// The windowed viewer under Xvfb on lavapipe, driven by --script.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>

#include "cli_fixture.h"
#include "io/image_io.h"

namespace fs = std::filesystem;

namespace {

using ag::test::Result;

class View : public ag::test::Cli {
 protected:
  // The viewer in a virtual X server of its own.
  Result view(const std::string& args) const {
    return run("view " + args, "xvfb-run -a -s '-screen 0 1280x1024x24'");
  }
};

const std::string kScene = AFTERGLOW_SOURCE_DIR "/scenes/paper.json";

TEST_F(View, CaptureReplayedHeadlessGivesTheScreenshotsBytes) {
  std::string script = write("script.txt",
                             "5 key C\n"          // start capturing (history and frame number restart)
                             "8 key W down\n"     // fly forward
                             "20 key W up\n"
                             "22 look 60 -20\n"   // mouse look
                             "25 key D down\n"
                             "33 key D up\n"
                             "40 key F12\n"       // screenshot of frame 40 ...
                             "40 key C\n"         // ... the last captured frame
                             "45 key ESCAPE\n");
  // The window's settings travel in the capture: the replay names none of them
  // (with the denoise stage at half resolution, the capture records that too).
  for (const std::string flags : {"", " --denoise-resolution half"}) {
    Result r = view(kScene + " --size 160x90 --validation --script " + script + " --out " + path("shots") +
                    " --capture " + path("cap.json") + flags);
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("captured 36 frames"), std::string::npos) << r.out;
    ASSERT_TRUE(fs::exists(path("shots/view-0040.png"))) << r.out;
    ASSERT_TRUE(fs::exists(path("shots/view-0040.exr")));
    Result replay = run("render " + kScene + " --camera-path " + path("cap.json") +
                        " --out " + path("replay.png"));
    ASSERT_EQ(replay.code, 0) << replay.err;
    // Same settings, seed, frame numbers, poses and history: identical bytes.
    EXPECT_EQ(slurp(path("replay.png")), slurp(path("shots/view-0040.png"))) << "window flags:" << flags;
  }
}

// render --realtime is the window with its defaults (denoise on): the same
// path gives the screenshot's bytes, with every pixel traced, with a quarter,
// and with the denoise stage at half resolution.
TEST_F(View, RealtimeRenderGivesTheWindowsBytes) {
  std::string script = write("script.txt", "23 key F12\n24 quit\n");
  for (const std::string fraction : {"", " --trace-fraction 0.25", " --denoise-resolution half"}) {
    Result r = view(kScene + " --size 160x90 --camera-path orbit:1 --script " + script + " --out " + path("shots") +
                    fraction);
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    ASSERT_TRUE(fs::exists(path("shots/view-0023.png"))) << r.out;
    Result rt = run("render " + kScene + " --realtime --size 160x90 --camera-path orbit:1 --frames 24 --stats --out " +
                    path("rt.png") + fraction);
    ASSERT_EQ(rt.code, 0) << rt.err;
    const std::string want = fraction.find("0.25") == std::string::npos ? "trace fraction 1, denoise svgf"
                                                                          : "trace fraction 0.25, denoise svgf";
    EXPECT_NE(rt.out.find(want), std::string::npos) << rt.out;
    EXPECT_TRUE(slurp(path("rt.png")) == slurp(path("shots/view-0023.png")))
        << "render --realtime" << fraction << " differs from the window";
  }
  // Without --realtime the render traces every pixel and does not denoise: other bytes.
  Result full = run("render " + kScene + " --size 160x90 --camera-path orbit:1 --frames 24 --out " + path("full.png"));
  ASSERT_EQ(full.code, 0) << full.err;
  EXPECT_FALSE(slurp(path("full.png")) == slurp(path("rt.png")));
}

TEST_F(View, ResizeResetsHistoryAndKeepsRunning) {
  std::string script = write("script.txt", "10 resize 200 120\n30 key F9\n40 quit\n");
  Result r = view(kScene + " --size 160x90 --validation --script " + script + " --out " + path("shots"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("resized to 200x120: history reset"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("viewed 40 frames"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(path("shots/view-0030-dump.exr"))) << r.out;
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
}

TEST_F(View, HundredFramesUnderValidationLogNothing) {
  Result r = view(kScene + " --size 128x72 --validation --max-frames 100 --camera-path orbit:1");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("viewed 100 frames"), std::string::npos) << r.out;
  // The steady rate leaves out the first 10 frames and names the main thread's phases.
  EXPECT_TRUE(std::regex_search(r.out, std::regex("steady: [0-9.]+ fps over frames 11-100 .*record \\+ submit "
                                                   "[0-9.]+ ms, present [0-9.]+ ms")))
      << r.out;
  EXPECT_EQ(r.err, "");
}

TEST_F(View, KeysSwitchModesAndSettings) {
  std::string script = write("script.txt", "3 key 1\n6 key 2\n9 key PLUS\n12 key LEFT_BRACKET\n15 key 3\n"
                                           "18 key R\n21 key P\n22 key P\n25 scroll 2\n30 quit\n");
  Result r = view(kScene + " --size 96x54 --validation --script " + script);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("2 spp, reproject"), std::string::npos) << r.out;
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
}

TEST_F(View, DenoiseIsOnByDefaultAndNTogglesItUnderValidation) {
  // On at the start (the window's default), N turns it off and on again
  // while the camera moves; F9's dump then carries the denoised colour.
  std::string script = write("denoise.txt", "4 key N\n8 key N\n12 key F9\n16 key N\n18 quit\n");
  Result r = view(kScene + " --size 96x54 --validation --camera-path orbit:1 --script " + script + " --out " +
                  path("shots"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("reproject, denoise off"), std::string::npos) << r.out;  // toggled three times
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
  bool dumped = false;
  for (const auto& e : fs::directory_iterator(path("shots")))
    if (e.path().string().find("dump.exr") != std::string::npos) {
      uint32_t w = 0, h = 0;
      std::vector<float> d = ag::io::read_exr_channel(e.path().string(), "denoised.R", w, h);
      dumped = w == 96 && h == 54 && !d.empty();
    }
  EXPECT_TRUE(dumped) << "no frame dump with a denoised layer in " << path("shots");
  Result off = view(kScene + " --size 64x36 --max-frames 5 --denoise off");
  ASSERT_EQ(off.code, 0) << off.err;
  EXPECT_NE(off.out.find("denoise off"), std::string::npos) << off.out;
}

TEST_F(View, RenderDocFlagWithoutRenderDocGoesOn) {
  Result r = view(kScene + " --size 64x36 --max-frames 10 --renderdoc-capture 3");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("RenderDoc"), std::string::npos) << r.err;
}

// Logged, not asserted: timings belong to benchmarks.
TEST_F(View, LogsFpsAt640x360) {
  Result r = view(kScene + " --size 640x360 --max-frames 60 --present immediate --camera-path orbit:0.5");
  ASSERT_EQ(r.code, 0) << r.err;
  std::smatch m;
  if (std::regex_search(r.out, m, std::regex("viewed .*"))) std::cout << "[ fps ] " << m.str() << std::endl;
  if (std::regex_search(r.out, m, std::regex("steady: .*"))) std::cout << "[ fps ] " << m.str() << std::endl;
}

}  // namespace
