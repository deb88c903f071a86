// The afterglow executable as a user runs it: exit codes, one-line errors that
// name the file and the field, and no output file after any failure.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_fixture.h"
#include "io/image_io.h"
#include "vk/context.h"

namespace fs = std::filesystem;

namespace {

using ag::test::Cli;
using ag::test::Result;

using ag::test::kScene;

std::string with(const std::string& from, const std::string& to) {
  std::string s = kScene;
  return s.replace(s.find(from), from.size(), to);
}

TEST_F(Cli, RenderWritesExrAndPng) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --out " + path("o.exr") + " --out " + path("o.png") + " --stats");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("raytrace"), std::string::npos);
  EXPECT_NE(r.out.find("Msamples/s"), std::string::npos);
  auto exr = ag::io::read_exr(path("o.exr"));
  EXPECT_EQ(exr.width, 64u);
  EXPECT_EQ(exr.height, 36u);
  ASSERT_EQ(exr.z.size(), 64u * 36u) << "distance travels as Z";
  EXPECT_TRUE(std::isinf(exr.z[0])) << "the top-left pixel is sky";
  std::string png = slurp(path("o.png"));
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  expect_no_outputs({"o.exr", "o.png"});
}

TEST_F(Cli, OutputFoldersAreCreated) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --out " + path("deep/er/o.png"));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("deep/er/o.png")));
}

TEST_F(Cli, HelpAndVersion) {
  EXPECT_EQ(run("--help").code, 0);
  EXPECT_EQ(run("render --help").code, 0);
  EXPECT_EQ(run("devices --help").code, 0);
  Result v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("afterglow"), std::string::npos);
}

TEST_F(Cli, DevicesListsLavapipeOrAGpu) {
  Result r = run("devices");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(r.out.empty());
}

// Lavapipe older than Mesa 25 gets one warning line naming the version and the fix; nothing else does.
TEST(DriverWarning, OnlyLavapipeBeforeMesa25) {
  std::string old = ag::vk::outdated_driver_warning(VK_DRIVER_ID_MESA_LLVMPIPE, "Mesa 22.3.6 (LLVM 15.0.6)");
  EXPECT_NE(old.find("Mesa 22.3.6"), std::string::npos) << old;
  EXPECT_NE(old.find("2x slower"), std::string::npos) << old;
  EXPECT_NE(old.find("tools/install-deps.sh"), std::string::npos) << old;
  EXPECT_EQ(old.find('\n'), std::string::npos) << "one line";
  EXPECT_EQ(ag::vk::outdated_driver_warning(VK_DRIVER_ID_MESA_LLVMPIPE, "Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)"), "");
  EXPECT_EQ(ag::vk::outdated_driver_warning(VK_DRIVER_ID_MESA_LLVMPIPE, "Mesa 26.1.0"), "");
  EXPECT_EQ(ag::vk::outdated_driver_warning(VK_DRIVER_ID_NVIDIA_PROPRIETARY, "560.35.03"), "");
  EXPECT_EQ(ag::vk::outdated_driver_warning(VK_DRIVER_ID_MESA_RADV, "Mesa 22.3.6"), "");
}

// The warning is given at start-up, on stderr, and the render still succeeds. With
// AFTERGLOW_TEST_OLD_LAVAPIPE_ICD naming a Mesa 22.3 lavapipe ICD file, that driver is checked too
// (docs/performance.md says how to unpack one beside Mesa 25).
TEST_F(Cli, OutdatedLavapipeIsAWarningNotAnError) {
  std::string scene = write("scene.json", kScene);
  Result now = run("render " + scene + " --out " + path("o.png"));
  ASSERT_EQ(now.code, 0) << now.err;
  Result devices = run("devices");
  bool mesa25 = devices.out.find("Mesa 2") != std::string::npos &&
                ag::vk::outdated_driver_warning(VK_DRIVER_ID_MESA_LLVMPIPE, devices.out.substr(devices.out.find("Mesa "))) == "";
  if (mesa25) EXPECT_EQ(now.err.find("older than Mesa 25"), std::string::npos) << now.err;
  const char* old_icd = std::getenv("AFTERGLOW_TEST_OLD_LAVAPIPE_ICD");
  if (!old_icd || !*old_icd) GTEST_SKIP() << "AFTERGLOW_TEST_OLD_LAVAPIPE_ICD not set: the Mesa 22.3 driver was not tried";
  Result old = run("render " + scene + " --out " + path("old.png"), std::string("VK_ICD_FILENAMES=") + old_icd);
  EXPECT_EQ(old.code, 0) << old.err;
  EXPECT_NE(old.err.find("afterglow: warning: lavapipe"), std::string::npos) << old.err;
  EXPECT_NE(old.err.find("Mesa 22."), std::string::npos) << old.err;
  EXPECT_EQ(std::count(old.err.begin(), old.err.end(), '\n'), 1) << old.err;
}

TEST_F(Cli, MalformedJson) {
  std::string scene = write("scene.json", "{\n \"camera\": [1,\n");
  expect_bad_input("render " + scene + " --out " + path("o.png"), {"scene.json:", "malformed JSON"});
}
TEST_F(Cli, MissingField) {
  std::string scene = write("scene.json", with(R"("vfov": 40)", R"("look": 1)"));
  expect_bad_input("render " + scene + " --out " + path("o.png"), {"scene.json", "camera.look"});
}
TEST_F(Cli, NegativeRadius) {
  std::string scene = write("scene.json", with(R"("radius": 0.5, "material")", R"("radius": -1, "material")"));
  expect_bad_input("render " + scene + " --out " + path("o.png"), {"scene.json", "objects[1].radius"});
}
TEST_F(Cli, BadIor) {
  std::string scene = write("scene.json", with(R"("ior": 1.5)", R"("ior": -2)"));
  expect_bad_input("render " + scene + " --out " + path("o.exr"), {"scene.json", "materials.s.dielectric.ior"});
}
TEST_F(Cli, WrongType) {
  std::string scene = write("scene.json", with(R"("spp": 2)", R"("spp": "two")"));
  expect_bad_input("render " + scene + " --out " + path("o.exr"), {"scene.json", "render.spp"});
}
TEST_F(Cli, InfiniteNumber) {
  std::string scene = write("scene.json", with(R"("vfov": 40)", R"("vfov": 1e400)"));
  expect_bad_input("render " + scene + " --out " + path("o.exr"), {"scene.json", "finite"});
}
TEST_F(Cli, MissingSceneFile) {
  expect_bad_input("render " + path("scene-missing.json") + " --out " + path("o.png"), {"scene-missing.json"});
}
TEST_F(Cli, SppZero) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --spp 0 --out " + path("o.png"), {"--spp"});
}
TEST_F(Cli, MaxDepthZero) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --max-depth 0 --out " + path("o.png"), {"--max-depth"});
}
TEST_F(Cli, SizeZero) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --size 0x10 --out " + path("o.png"), {"--size"});
  expect_bad_input("render " + scene + " --size 64 --out " + path("o.png"), {"--size"});
}
TEST_F(Cli, SizeBeyondTheDeviceLimit) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --size 1000000x8 --out " + path("o.png"), {"--size", "limit"});
}
TEST_F(Cli, UnwritableOutput) {
  std::string scene = write("scene.json", kScene);
  write("a-file", "not a folder");
  expect_bad_input("render " + scene + " --out " + path("a-file/o.png"), {"a-file/o.png"});
}
TEST_F(Cli, UnknownOutputFormat) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --out " + path("o.jpg"), {"o.jpg", ".exr or .png"});
}
TEST_F(Cli, UnknownFlag) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --sp 3", {"--sp"});
}

TEST_F(Cli, NoVulkanDriverIsExitThree) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --out " + path("o.png"), "VK_ICD_FILENAMES=" + path("none.json") +
                                                                     " VK_DRIVER_FILES=" + path("none.json"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  expect_no_outputs();
}

TEST_F(Cli, NoSuchDeviceIsExitThree) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --device no-such-gpu --out " + path("o.png"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("no-such-gpu"), std::string::npos) << r.err;
  expect_no_outputs();
}

// With the validation layer and synchronization validation: silence.
TEST_F(Cli, ValidationIsSilent) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --validation --frames 30 --camera-path orbit:2 --accumulate reproject --out " +
                 path("o.png") + " --out " + path("o.exr"));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
  Result every = run("render " + scene + " --validation --frames 4 --camera-path pan:1 --accumulate plain --out " +
                     path("f_%02d.exr"));
  EXPECT_EQ(every.code, 0) << every.err;
  EXPECT_EQ(every.err.find("validation"), std::string::npos) << every.err;
  Result shipped = run(std::string("render ") + AFTERGLOW_SOURCE_DIR "/scenes/glass-checker.json --validation "
                       "--size 32x18 --spp 1 --out " + path("g.png"));
  EXPECT_EQ(shipped.code, 0) << shipped.err;
  EXPECT_EQ(shipped.err, "");
}

TEST_F(Cli, SequenceWritesEveryFrameAndReportsProgress) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --size 32x18 --frames 20 --camera-path orbit:2 --out " + path("f_%04d.png"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (int f = 0; f < 20; ++f) {
    char name[16];
    std::snprintf(name, sizeof(name), "f_%04d.png", f);
    EXPECT_TRUE(fs::exists(path(name))) << name;
  }
  // Not a terminal: a plain line every 10 % and a summary.
  EXPECT_NE(r.err.find("frame 2/20 (10%)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("frame 20/20 (100%)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("rendered 20 frame(s)"), std::string::npos) << r.err;
}

TEST_F(Cli, WithoutAFrameNumberOnlyTheLastFrameIsWritten) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --size 32x18 --frames 5 --out " + path("last.exr"));
  ASSERT_EQ(r.code, 0) << r.err;
  expect_no_outputs({"last.exr"});
}

TEST_F(Cli, ResumeWritesOnlyMissingFramesWithTheSameHistory) {
  std::string scene = write("scene.json", kScene);
  const std::string args = "render " + scene + " --size 32x18 --frames 6 --camera-path orbit:3 --out " + path("f_%02d.exr");
  ASSERT_EQ(run(args).code, 0);
  std::string f4 = slurp(path("f_04.exr")), f5 = slurp(path("f_05.exr"));
  auto t0 = fs::last_write_time(path("f_00.exr"));
  fs::remove(path("f_04.exr"));
  fs::remove(path("f_05.exr"));
  Result r = run(args + " --resume");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(fs::last_write_time(path("f_00.exr")), t0) << "frames on disk are not written again";
  EXPECT_EQ(slurp(path("f_04.exr")), f4) << "history rebuilt: the same bytes as the uninterrupted run";
  EXPECT_EQ(slurp(path("f_05.exr")), f5);
}

TEST_F(Cli, ResumeWithEveryFrameOnDiskRendersNothing) {
  std::string scene = write("scene.json", kScene);
  const std::string args = "render " + scene + " --size 16x9 --frames 3 --out " + path("f_%02d.exr");
  ASSERT_EQ(run(args).code, 0);
  auto t0 = fs::last_write_time(path("f_02.exr"));
  Result r = run(args + " --resume");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("nothing to render"), std::string::npos) << r.err;
  EXPECT_EQ(fs::last_write_time(path("f_02.exr")), t0);
}

// A chunk of a sequence (--frame-range) whose pre-roll reaches frame 0 is
// the unbroken run's frames, byte for byte; a short pre-roll is not (its
// history starts later). A finished chunk leaves a marker last, and --resume
// of the same range is then a no-op.
TEST_F(Cli, FrameRangeChunksWithPrerollMatchTheUnbrokenRun) {
  std::string scene = write("scene.json", kScene);
  const std::string base = "render " + scene + " --size 32x18 --frames 12 --camera-path orbit:2 --accumulate reproject ";
  ASSERT_EQ(run(base + "--out " + path("full_%02d.exr")).code, 0);
  Result a = run(base + "--frame-range 0:5 --out " + path("c_%02d.exr"));
  ASSERT_EQ(a.code, 0) << a.err;
  // Farm managers overshoot the last chunk: B is clamped to the sequence.
  Result b = run(base + "--frame-range 6:99 --preroll 6 --out " + path("c_%02d.exr"));
  ASSERT_EQ(b.code, 0) << b.err;
  for (int f = 0; f < 12; ++f) {
    char n[32];
    std::snprintf(n, sizeof(n), "%02d.exr", f);
    EXPECT_EQ(slurp(path(std::string("c_") + n)), slurp(path(std::string("full_") + n))) << "frame " << f;
  }
  EXPECT_FALSE(fs::exists(path("c_12.exr")));
  // Chunk 1 with a pre-roll of 2 starts its history at frame 4, and writes only 6..11.
  ASSERT_EQ(run(base + "--frame-range 6:11 --preroll 2 --out " + path("s_%02d.exr")).code, 0);
  EXPECT_FALSE(fs::exists(path("s_05.exr")));
  EXPECT_NE(slurp(path("s_06.exr")), slurp(path("full_06.exr")));
  // The marker, and --resume of the same range.
  const std::string marker = path(".c_%02d.exr.done-6-11.json");
  ASSERT_TRUE(fs::exists(marker));
  auto m = nlohmann::json::parse(slurp(marker));
  EXPECT_EQ(m["frame_range"], nlohmann::json::array({6, 11}));
  EXPECT_EQ(m["preroll"], 6);
  auto t0 = fs::last_write_time(path("c_11.exr"));
  Result again = run(base + "--frame-range 6:11 --preroll 6 --resume --out " + path("c_%02d.exr"));
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("are done"), std::string::npos) << again.err;
  EXPECT_EQ(fs::last_write_time(path("c_11.exr")), t0);
  // A chunk wholly past the end renders nothing and succeeds.
  Result past = run(base + "--frame-range 40:50 --out " + path("p_%02d.exr"));
  EXPECT_EQ(past.code, 0) << past.err;
  EXPECT_NE(past.err.find("nothing to render"), std::string::npos) << past.err;
}

TEST_F(Cli, BadFrameRangeFlags) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --frames 12 --frame-range 5:2 --out " + path("f_%02d.exr"), {"--frame-range"});
  expect_bad_input("render " + scene + " --frames 12 --frame-range 5 --out " + path("f_%02d.exr"), {"--frame-range"});
  expect_bad_input("render " + scene + " --frames 12 --frame-range a:b --out " + path("f_%02d.exr"), {"--frame-range"});
  expect_bad_input("render " + scene + " --frames 12 --preroll 3 --out " + path("f_%02d.exr"), {"--preroll"});
}

TEST_F(Cli, BadDenoiseFlags) {
  std::string scene = write("scene.json", kScene);
  const std::string out = " --out " + path("o.png");
  expect_bad_input("render " + scene + " --denoise bogus" + out, {"--denoise", "bogus"});
  expect_bad_input("render " + scene + " --denoise svgf --accumulate none" + out, {"--denoise", "--accumulate"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-passes 0" + out, {"--denoise-passes"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-passes 9" + out, {"--denoise-passes"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-sigma-luma 0" + out, {"--denoise-sigma-luma"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-firefly-k -1" + out, {"--denoise-firefly-k"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-feedback maybe" + out, {"--denoise-feedback"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-resolution quarter" + out,
                   {"--denoise-resolution", "quarter"});
  expect_bad_input("render " + scene + " --denoise svgf --denoise-resolution half --denoise-feedback on" + out,
                   {"--denoise-feedback", "--denoise-resolution"});
  expect_bad_input("bench " + scene + " --accumulate reproject --denoise off,nlm", {"--denoise", "nlm"});
  // A capture's recorded denoise is checked like the flag, naming the file's field.
  std::string cap = write("scene-cap.json", R"({"format": "afterglow-camera-path", "version": 1,
    "frames": [{"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40}],
    "settings": {"denoise": "blur"}})");
  expect_bad_input("render " + scene + " --camera-path " + cap + out, {"scene-cap.json", "settings.denoise"});
  std::string cap_res = write("scene-cap-res.json", R"({"format": "afterglow-camera-path", "version": 1,
    "frames": [{"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40}],
    "settings": {"denoise": "svgf", "denoise_resolution": "quarter"}})");
  expect_bad_input("render " + scene + " --camera-path " + cap_res + out,
                   {"scene-cap-res.json", "settings.denoise_resolution", "quarter"});
}

TEST_F(Cli, ExrCompressionsAreLosslessButDwaa) {
  std::string scene = write("scene.json", kScene);
  std::map<std::string, ag::io::ExrImage> got;
  for (const char* c : {"zip", "zips", "piz", "none", "dwaa"}) {
    const std::string out = path(std::string("c_") + c + ".exr");
    Result r = run("render " + scene + " --spp 4 --exr-compression " + c + " --out " + out);
    ASSERT_EQ(r.code, 0) << c << ": " << r.err;
    got[c] = ag::io::read_exr(out);
  }
  for (const char* c : {"zips", "piz", "none"}) {
    EXPECT_EQ(got[c].rgb, got["zip"].rgb) << c;
    EXPECT_EQ(got[c].z, got["zip"].z) << c;
  }
  // DWAA is lossy (a preview's choice): the mean stays within 2 %.
  double a = 0, b = 0;
  for (size_t i = 0; i < got["zip"].rgb.size(); ++i) {
    a += got["zip"].rgb[i];
    b += got["dwaa"].rgb[i];
  }
  EXPECT_NEAR(b / a, 1.0, 0.02);
  EXPECT_NE(got["dwaa"].rgb, got["zip"].rgb);
  for (const char* c : {"zip", "zips", "piz", "none", "dwaa"}) fs::remove(path(std::string("c_") + c + ".exr"));
  expect_bad_input("render " + scene + " --exr-compression lzma --out " + path("o.exr"), {"--exr-compression", "lzma"});
}

// With the denoise stage the tonemap runs in its last pass: the same bytes as
// the separate stage, and no tonemap dispatch recorded.
// The tonemap fused into the denoise stage's last pass, and without the
// denoise stage into accumulate and the extra stage (which rewrites the pixels
// it adds samples to: --extra-spp 8 on a moving camera gives it some).
TEST_F(Cli, FusedTonemapGivesTheSeparateStagesBytes) {
  std::string scene = write("scene.json", kScene);
  for (const char* denoise : {"svgf", "off"}) {
    std::map<std::string, std::string> png;
    std::map<std::string, nlohmann::json> log;
    for (const char* fuse : {"on", "off"}) {
      const std::string f(fuse);
      Result r = run("render " + scene + " --frames 3 --camera-path orbit:1 --extra-spp 8 --denoise " +
                     std::string(denoise) + " --validation --fuse-tonemap " + f + " --frame-log " +
                     path("log-" + f + ".json") + " --out " + path("t-" + f + ".png"));
      ASSERT_EQ(r.code, 0) << r.err;
      png[f] = slurp(path("t-" + f + ".png"));
      std::ifstream in(path("log-" + f + ".json"));
      log[f] = nlohmann::json::parse(in);
    }
    EXPECT_TRUE(png["on"] == png["off"]) << denoise << ": the fused tonemap changed the image";
    for (const auto& fr : log["on"]["frames"]) EXPECT_LT(fr["tonemap_ms"].get<double>(), 0.0) << fr.dump();
    for (const auto& fr : log["off"]["frames"]) EXPECT_GE(fr["tonemap_ms"].get<double>(), 0.0) << fr.dump();
    bool extra = false;
    for (const auto& fr : log["on"]["frames"]) extra = extra || fr["extra_ms"].get<double>() >= 0.0;
    EXPECT_TRUE(extra) << denoise << ": the extra stage must run for the test to cover it";
    for (const char* f : {"t-on.png", "t-off.png", "log-on.json", "log-off.json"}) fs::remove(path(f));
  }
  expect_bad_input("render " + scene + " --fuse-tonemap maybe --out " + path("o.png"), {"--fuse-tonemap", "maybe"});
}

TEST_F(Cli, BadTraceFractions) {
  std::string scene = write("scene.json", kScene);
  const std::string out = " --out " + path("o.png");
  for (const char* v : {"0.3", "0", "2", "half", "0.50"})
    expect_bad_input("render " + scene + " --frames 2 --trace-fraction " + std::string(v) + out,
                     {"--trace-fraction", v});
  expect_bad_input("render " + scene + " --trace-fraction 0.25 --accumulate none" + out,
                   {"--trace-fraction", "--accumulate"});
  expect_bad_input("render " + scene + " --frames 2 --trace-fraction 0.5 --size 1x8" + out, {"--trace-fraction", "2x2"});
  expect_bad_input("bench " + scene + " --accumulate reproject --trace-fraction 1,0.1", {"--trace-fraction", "0.1"});
}

TEST_F(Cli, BadCameraPathFiles) {
  std::string scene = write("scene.json", kScene);
  const char* pose = R"({"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40})";
  auto file = [&](const std::string& name, const std::string& text) { return write("scene-" + name, text); };
  std::string frames = std::string("[") + pose + "]";
  expect_bad_input("render " + scene + " --camera-path " +
                       file("v.json", R"({"format": "afterglow-camera-path", "version": "1", "frames": )" + frames + "}"),
                   {"version"});
  expect_bad_input("render " + scene + " --camera-path " +
                       file("f.json", R"({"format": 3, "version": 1, "frames": )" + frames + "}"),
                   {"format"});
  expect_bad_input("render " + scene + " --camera-path " +
                       file("k.json", R"({"format": "afterglow-camera-path", "version": 1, "frames": [{"position": [0, 1, 4], "look_at": [0, 0, 0], "up": [0, 1, 0], "vfov": 40, "roll": 3}]})"),
                   {"frames[0].roll", "unknown"});
  expect_bad_input("render " + scene + " --camera-path " +
                       file("s.json", R"({"format": "afterglow-camera-path", "version": 1, "settings": {"exposure": 100}, "frames": )" + frames + "}"),
                   {"settings.exposure"});
  expect_bad_input("render " + scene + " --frames 5 --camera-path " +
                       file("n.json", R"({"format": "afterglow-camera-path", "version": 1, "frames": )" + frames + "}"),
                   {"--frames"});
}

TEST_F(Cli, CorruptOrForeignPipelineCacheIsIgnoredWithAWarning) {
  std::string scene = write("scene.json", kScene);
  const std::string args = "render " + scene + " --size 16x9 --cache-dir " + path("cache") + " --out " + path("o.exr");
  ASSERT_EQ(run(args).code, 0);
  std::string file;
  for (const auto& e : fs::directory_iterator(path("cache"))) file = e.path().string();
  ASSERT_NE(file, "") << "the cache file is written";
  std::string good = slurp(file);
  EXPECT_EQ(run(args).err, "") << "a valid cache is used silently";
  write("cache/" + fs::path(file).filename().string(), "not a pipeline cache");
  Result corrupt = run(args);
  EXPECT_EQ(corrupt.code, 0) << corrupt.err;
  EXPECT_NE(corrupt.err.find("warning: ignoring pipeline cache"), std::string::npos) << corrupt.err;
  // A well-formed header of another device.
  std::string foreign = good;
  ASSERT_GE(foreign.size(), 32u);
  foreign[8] ^= 0x5a;  // vendorID
  write("cache/" + fs::path(file).filename().string(), foreign);
  Result other = run(args);
  EXPECT_EQ(other.code, 0) << other.err;
  EXPECT_NE(other.err.find("another device"), std::string::npos) << other.err;
  EXPECT_EQ(run(args).err, "") << "and replaced by a valid one";
}

TEST_F(Cli, ResumeNeedsAFrameNumber) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --frames 3 --resume --out " + path("o.exr"), {"--resume"});
}

TEST_F(Cli, BadSequenceFlags) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --camera-path spin:3 --out " + path("o.exr"), {"--camera-path"});
  expect_bad_input("render " + scene + " --accumulate always --out " + path("o.exr"), {"--accumulate"});
  expect_bad_input("render " + scene + " --alpha 1.5 --out " + path("o.exr"), {"--alpha"});
  expect_bad_input("render " + scene + " --frames 3 --out " + path("f_%s.exr"), {"--out"});
}

TEST_F(Cli, CtrlCFinishesTheFrameWritesItAndExits130) {
  std::string scene = write("scene.json", kScene);
  Result r = run("render " + scene + " --size 64x36 --frames 1000000 --camera-path orbit:1 --out " + path("o.exr"),
                 "timeout --preserve-status -s INT 1.5");
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  auto exr = ag::io::read_exr(path("o.exr"));  // a whole file
  EXPECT_EQ(exr.width, 64u);
  expect_no_outputs({"o.exr"});
}

TEST_F(Cli, DumpWritesEveryPipelineImage) {
  std::string scene = write("scene.json", kScene);
  Result r = run("dump " + scene + " --size 32x18 --frames 2,4 --camera-path orbit:2 --out " + path("dump"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"dump/frame_0002.exr", "dump/frame_0004.exr"}) {
    uint32_t w = 0, h = 0;
    for (const char* ch : {"raw.R", "distance.Z", "history.R", "history_distance.Z", "mask.Y", "accumulated.R",
                           "tonemapped.R", "nan_replaced.Y"})
      EXPECT_EQ(ag::io::read_exr_channel(path(f), ch, w, h).size(), 32u * 18u) << f << " " << ch;
  }
  EXPECT_NE(r.out.find(", 0 non-finite samples replaced"), std::string::npos) << r.out;
  // With the debug switch, the dump counts the replaced samples (2 of 17 pixels).
  Result inj = run("dump " + scene + " --size 34x17 --frames 3 --debug-inject-nonfinite --out " + path("dump2"));
  ASSERT_EQ(inj.code, 0) << inj.err;
  EXPECT_NE(inj.out.find(", 68 non-finite samples replaced"), std::string::npos) << inj.out;
}

// The paper scene on an orbit: mirror and glass pixels are reprojected through
// their chains, and the fallbacks (another chain, no solution) are counted, in
// the summary line and in the layers, consistently.
TEST_F(Cli, BadReprojectVariants) {
  std::string scene = write("scene.json", kScene);
  for (const char* v : {"chains", "chain+", "chain+clip+clip", "+clip", "paper+fast", ""})
    expect_bad_input("render " + scene + " --frames 2 --reproject '" + v + "' --out " + path("o.exr"), {"--reproject"});
  expect_bad_input("render " + scene + " --frames 2 --clamp-k 0.5 --out " + path("o.exr"), {"--clamp-k"});
  expect_bad_input("render " + scene + " --frames 2 --clip-gamma 0 --out " + path("o.exr"), {"--clip-gamma"});
  Result ok = run("render " + scene + " --size 16x9 --frames 3 --camera-path orbit:2 --reproject paper+clip+clamp --out " +
                  path("o.exr"));
  EXPECT_EQ(ok.code, 0) << ok.err;
}

TEST_F(Cli, DumpCountsChainReprojectionAndItsFallbacks) {
  Result r = run("dump " AFTERGLOW_SOURCE_DIR "/scenes/paper.json --size 160x90 --frames 12 --camera-path orbit:2 --out " +
                 path("dump"));
  ASSERT_EQ(r.code, 0) << r.err;
  std::string f = path("dump/frame_0012.exr");
  uint32_t w = 0, h = 0;
  auto chain = ag::io::read_exr_channel(f, "chain.Y", w, h);
  auto reason = ag::io::read_exr_channel(f, "reject_reason.Y", w, h);
  auto moved = ag::io::read_exr_channel(f, "reprojected_offset.X", w, h);
  auto iterations = ag::io::read_exr_channel(f, "chain_solver.iterations", w, h);
  size_t chained = 0, mismatch = 0, unsolved = 0, solved_in_few = 0;
  for (size_t i = 0; i < chain.size(); ++i) {
    chained += chain[i] > 0;
    mismatch += reason[i] == 4;
    unsolved += reason[i] == 5;
    solved_in_few += chain[i] > 0 && reason[i] == 0 && iterations[i] >= 1 && iterations[i] <= 6 && std::isfinite(moved[i]);
  }
  EXPECT_GT(chained, 1000u) << "the mirror and the glass sphere";
  EXPECT_GT(solved_in_few, chained * 9 / 10);
  EXPECT_LT(mismatch + unsolved, chained / 20) << "fallbacks are rare on a slow orbit";
  char expect[160];
  std::snprintf(expect, sizeof(expect), "%zu reprojected through a specular chain, of which %zu found another chain and %zu",
                chained, mismatch, unsolved);
  EXPECT_NE(r.out.find(expect), std::string::npos) << r.out << "\nexpected: " << expect;
}

}  // namespace

// bench --steady times the frames after the warm-up along the path, so a camera-path file must hold
// them all; the JSON says which frames were timed.
TEST_F(Cli, BenchSteadyNeedsThePathsFramesAndSaysSo) {
  std::string scene = write("scene.json", kScene);
  std::string cam = write("scene-two.json", R"({"format": "afterglow-camera-path", "version": 1, "frames": [
    {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40},
    {"position": [0.1, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40}]})");
  expect_bad_input("bench " + scene + " --camera-path " + cam + " --steady --warmup 2 --frames 2",
                   {"--steady", "scene-two.json"});
  Result r = run("bench " + scene + " --size 16x9 --camera-path orbit:1 --accumulate reproject --steady --warmup 2 "
                 "--frames 2 --repeat 1 --json " + path("steady.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(path("steady.json"));
  auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["steady"].get<bool>());
  EXPECT_GT(j["configs"][0]["accumulate_ms"]["median"].get<double>(), 0.0);
}

// bench --count-rays counts what the raytrace stage casts: looking straight
// up at the sky every path is the camera ray alone (exactly width x height x
// spp a frame, no shadow ray); looking at the scene there are bounces, and
// shadow rays only with light sampling on. --fma-ceiling gives a rate.
TEST_F(Cli, BenchCountsRaysAndMeasuresTheFmaCeiling) {
  auto count = [&](const std::string& scene_text, const std::string& extra) {
    std::string scene = write("rays.json", scene_text);
    Result r = run("bench " + scene + " --size 16x9 --spp 3 --frames 2 --warmup 0 --repeat 1 --count-rays " + extra +
                   " --json " + path("rays.json.out"));
    EXPECT_EQ(r.code, 0) << r.err;
    std::ifstream in(path("rays.json.out"));
    return nlohmann::json::parse(in);
  };
  auto up = count(with("\"look_at\": [0, 0.5, 0]", "\"look_at\": [0, 100, 4.001]"), "");
  const auto& rays = up["configs"][0]["rays_per_frame"];
  EXPECT_EQ(rays["path"].get<double>(), 16.0 * 9 * 3);
  EXPECT_EQ(rays["shadow"].get<double>(), 0.0);
  EXPECT_EQ(rays["chain"].get<double>(), 0.0);

  auto on = count(kScene, "--fma-ceiling");
  EXPECT_GT(on["configs"][0]["rays_per_frame"]["path"].get<double>(), 1.5 * 16 * 9 * 3) << "bounces";
  EXPECT_GT(on["configs"][0]["rays_per_frame"]["shadow"].get<double>(), 0.0);
  EXPECT_GT(on["fma_per_s"].get<double>(), 1e8);
  auto off = count(kScene, "--light-sampling off");
  EXPECT_EQ(off["configs"][0]["rays_per_frame"]["shadow"].get<double>(), 0.0);
}

// Extra samples (extra.comp) land only where the history was rejected or is
// short: with an unlimited budget every rejected pixel gets all of them, and a
// pixel with history gets what it lacks of 1 + 8 frames' worth.
TEST_F(Cli, ExtraSamplesGoOnlyToRejectedOrShortHistoryPixels) {
  Result r = run("dump " AFTERGLOW_SOURCE_DIR "/scenes/paper.json --size 96x54 --frames 3,12 --camera-path truck:0.08 "
                 "--extra-spp 8 --extra-budget 1000 --validation --out " + path("dump"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* frame : {"frame_0003.exr", "frame_0012.exr"}) {
    std::string f = path(std::string("dump/") + frame);
    uint32_t w = 0, h = 0;
    auto extra = ag::io::read_exr_channel(f, "extra_samples.Y", w, h);
    auto accepted = ag::io::read_exr_channel(f, "mask.Y", w, h);
    auto count = ag::io::read_exr_channel(f, "count.Y", w, h);
    auto partial = ag::io::read_exr_channel(f, "partial_footprint.Y", w, h);
    size_t rejected = 0, rejected_with_all = 0, with_history = 0, partial_kept = 0;
    for (size_t i = 0; i < extra.size(); ++i) {
      if (partial[i] > 0.5f && accepted[i] > 0.5f) {
        // Only part of its footprint matched, and its colour agreed with the
        // fresh samples (all 8, as it was tested): the history kept, for its part.
        ++partial_kept;
        EXPECT_EQ(extra[i], 8.0f) << frame << " pixel " << i;
        EXPECT_GT(count[i], 9.0f) << frame << " pixel " << i;
      } else if (accepted[i] < 0.5f) {
        ++rejected;
        rejected_with_all += extra[i] == 8.0f;
        EXPECT_NEAR(count[i], 9.0f, 1e-4f) << "a rejected pixel: its sample and 8 more, " << frame << " " << i;
      } else if (extra[i] > 0.0f) {
        ++with_history;
        // The history it had (count before this frame's blend and extras) was
        // under 8 frames; it is topped up to at
        // least 1 + 8 frames' worth, by less than one sample more.
        EXPECT_LT(count[i] - extra[i] - 1.0f, 8.0f) << frame << " pixel " << i;
        EXPECT_GE(count[i], 9.0f - 1e-4f) << frame << " pixel " << i;
        EXPECT_LT(count[i], 10.0f) << frame << " pixel " << i;
      }
    }
    EXPECT_GT(rejected, 20u) << frame << ": the truck reveals pixels";
    EXPECT_EQ(rejected_with_all, rejected) << frame;
    // Some partial footprints were rejected because their colour disagreed
    // with the fresh samples (reason 6), some kept; never a mirror or glass
    // pixel's (its taps are tested through its chain).
    auto reason = ag::io::read_exr_channel(f, "reject_reason.Y", w, h);
    auto chain = ag::io::read_exr_channel(f, "chain.Y", w, h);
    EXPECT_GT(std::count(reason.begin(), reason.end(), 6.0f), 0) << frame;
    EXPECT_GT(partial_kept, 0u) << frame;
    size_t chain_partial = 0, chained = 0;
    for (size_t i = 0; i < reason.size(); ++i) {
      chained += chain[i] > 0.0f;
      chain_partial += chain[i] > 0.0f && partial[i] > 0.5f;
      if (reason[i] == 6.0f) EXPECT_GT(partial[i], 0.5f) << frame << " pixel " << i;
    }
    EXPECT_GT(chained, 100u) << frame;
    EXPECT_EQ(chain_partial, 0u) << frame;
    std::printf("%s: %zu rejected, %zu topped-up pixels with history, %zu partial histories kept\n", frame, rejected,
                with_history, partial_kept);
  }
  EXPECT_EQ(r.err, "");
}

// A still camera takes no extra samples (nor does the first frame, a reset);
// a moving camera whose history holds everywhere dispatches the extra stage
// with zero pixels, which synchronization validation accepts.
TEST_F(Cli, ExtraSamplesNoneWhileStillAndAnEmptyDispatchIsValid) {
  std::string scene = write("scene.json", kScene);
  Result still = run("dump " + scene + " --size 48x27 --frames 0,5 --extra-spp 8 --validation --out " + path("still"));
  ASSERT_EQ(still.code, 0) << still.err;
  EXPECT_NE(still.out.find("frame_0000.exr: 1296 of 1296 pixels rejected"), std::string::npos) << still.out;
  size_t none = 0;
  for (size_t at = still.out.find("0 extra samples on 0 pixels"); at != std::string::npos;
       at = still.out.find("0 extra samples on 0 pixels", at + 1))
    ++none;
  EXPECT_EQ(none, 2u) << "frames 0 and 5: " << still.out;
  // Looking up at the sky only: every pixel reprojects by direction and keeps its history.
  std::string sky = write("sky.json", with("\"look_at\": [0, 0.5, 0]", "\"look_at\": [0, 100, 4.001]"));
  Result moving = run("dump " + sky + " --size 48x27 --frames 12 --camera-path pan:0.5 --extra-spp 8 --validation --out " +
                      path("sky"));
  ASSERT_EQ(moving.code, 0) << moving.err;
  EXPECT_NE(moving.out.find("0 extra samples on 0 pixels"), std::string::npos) << moving.out;
  EXPECT_EQ(moving.err, "");
}

// The same sequence twice gives the same bytes: the list's order (atomics)
// decides nothing.
TEST_F(Cli, ExtraSamplesAreDeterministic) {
  for (const char* name : {"a", "b"}) {
    Result r = run("render " AFTERGLOW_SOURCE_DIR "/scenes/paper.json --size 96x54 --frames 8 --camera-path orbit:2 "
                   "--extra-spp 8 --extra-budget 0.1 --out " + path(std::string(name) + "_%04d.exr"));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  for (int i : {3, 7}) {
    char a[32], b[32];
    std::snprintf(a, sizeof(a), "a_%04d.exr", i);
    std::snprintf(b, sizeof(b), "b_%04d.exr", i);
    std::ifstream fa(path(a), std::ios::binary), fb(path(b), std::ios::binary);
    std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_FALSE(sa.empty());
    EXPECT_TRUE(sa == sb) << a;
  }
}

// Without extra samples (--extra-spp 0) the footprint test is not compiled
// in: the paper's reprojection (and the chain's) decide alone, as before.
TEST_F(Cli, NoPartialFootprintRejectionWithoutExtraSamples) {
  Result r = run("dump " AFTERGLOW_SOURCE_DIR "/scenes/paper.json --size 96x54 --frames 12 --camera-path truck:0.08 "
                 "--extra-spp 0 --out " + path("dump"));
  ASSERT_EQ(r.code, 0) << r.err;
  uint32_t w = 0, h = 0;
  auto reason = ag::io::read_exr_channel(path("dump/frame_0012.exr"), "reject_reason.Y", w, h);
  auto extra = ag::io::read_exr_channel(path("dump/frame_0012.exr"), "extra_samples.Y", w, h);
  EXPECT_EQ(std::count(reason.begin(), reason.end(), 6.0f), 0);
  EXPECT_EQ(std::count(extra.begin(), extra.end(), 0.0f), long(extra.size()));
  EXPECT_GT(std::count(reason.begin(), reason.end(), 2.0f), 20) << "distance rejections as before";
}

TEST_F(Cli, BadExtraSampleFlags) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --frames 2 --extra-spp 256 --out " + path("o.exr"), {"--extra-spp"});
  expect_bad_input("render " + scene + " --frames 2 --extra-budget -1 --out " + path("o.exr"), {"--extra-budget"});
  expect_bad_input("render " + scene + " --frames 2 --extra-agree 0.5 --out " + path("o.exr"), {"--extra-agree"});
  expect_bad_input("render " + scene + " --scene-layout tree --out " + path("o.exr"), {"--scene-layout"});
}

// A partial footprint's history is kept exactly when its luma agrees with the
// fresh samples' within --extra-agree: at 1 (equal only) none is kept, with a
// factor no luma reaches every one is.
TEST_F(Cli, PartialFootprintKeptOnlyWhenItsColourAgrees) {
  std::map<std::string, std::pair<size_t, size_t>> kept_rejected;
  for (const char* agree : {"1", "1e30"}) {
    Result r = run("dump " AFTERGLOW_SOURCE_DIR "/scenes/paper.json --size 96x54 --frames 12 --camera-path truck:0.08 "
                   "--extra-agree " + std::string(agree) + " --out " + path(std::string("dump") + agree));
    ASSERT_EQ(r.code, 0) << r.err;
    uint32_t w = 0, h = 0;
    std::string f = path(std::string("dump") + agree + "/frame_0012.exr");
    auto partial = ag::io::read_exr_channel(f, "partial_footprint.Y", w, h);
    auto accepted = ag::io::read_exr_channel(f, "mask.Y", w, h);
    auto reason = ag::io::read_exr_channel(f, "reject_reason.Y", w, h);
    auto& [kept, rejected] = kept_rejected[agree];
    for (size_t i = 0; i < partial.size(); ++i) {
      if (partial[i] < 0.5f) continue;
      kept += accepted[i] > 0.5f;
      rejected += reason[i] == 6.0f;
    }
  }
  EXPECT_EQ(kept_rejected["1"].first, 0u);
  EXPECT_GT(kept_rejected["1"].second, 20u);
  EXPECT_EQ(kept_rejected["1e30"].second, 0u);
  EXPECT_EQ(kept_rejected["1e30"].first, kept_rejected["1"].second) << "the same partial footprints, all kept";
}

// Found by the scene fuzz target (docs/reliability.md, "Fuzzing"): with no sphere
// and --scene-layout bvh, the shader's BVH traversal never ended (the root, an
// empty leaf, read as an interior node whose first child is itself). The image
// is the block layout's; the timeout turns a regression into a failure, not a hang.
TEST_F(Cli, NoSphereSceneRendersUnderTheBvhLayout) {
  std::string scene = write("scene.json", R"({"camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"}],
    "sky": {"type": "constant", "radiance": [1, 1, 1]}})");
  for (const char* layout : {"bvh", "block"}) {
    Result r = run("render " + scene + " --size 16x16 --spp 2 --scene-layout " + layout + " --out " +
                       path(std::string(layout) + ".png"),
                   "timeout -s KILL 120");
    ASSERT_EQ(r.code, 0) << layout << ": " << r.err;
  }
  EXPECT_EQ(slurp(path("bvh.png")), slurp(path("block.png")));
}

// Found by the flags fuzz target: an alpha that rounds to 0 as a float (1e-50) was taken as
// auto; and a file's settings.alpha with a NUL was read up to it.
TEST_F(Cli, AlphaThatIsNotANumberInRangeIsBadInput) {
  std::string scene = write("scene.json", kScene);
  expect_bad_input("render " + scene + " --frames 2 --alpha 1e-50 --out " + path("o.exr"), {"--alpha", "1e-50"});
  std::string file = write("scene-path.json", R"({"format": "afterglow-camera-path", "version": 1, "settings": {"alpha": "0.5\u0000x"},
    "frames": [{"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40}]})");
  expect_bad_input("render " + scene + " --camera-path " + file + " --out " + path("o.exr"), {"settings.alpha"});
}
