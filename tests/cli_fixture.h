// cli_fixture.h: the afterglow executable run as a user runs it, in a folder
// of the test's own, with its exit code and what it printed.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

namespace ag::test {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string out, err;
};

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("afterglow-cli-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }

  Result run(const std::string& args, const std::string& env = "") const {
    std::string cmd = env + " " AFTERGLOW_BIN " " + args + " >" + path("stdout.txt") + " 2>" + path("stderr.txt");
    int status = std::system(cmd.c_str());
    Result r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(path("stdout.txt")), slurp(path("stderr.txt"))};
    fs::remove(path("stdout.txt"));
    fs::remove(path("stderr.txt"));
    return r;
  }

  static std::string slurp(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  // Only what the test wrote itself is left in the folder: no output, no temporary.
  void expect_no_outputs(std::initializer_list<std::string> keep = {}) const {
    for (const auto& e : fs::directory_iterator(dir_)) {
      std::string name = e.path().filename().string();
      bool kept = name.rfind("scene", 0) == 0 || name == "a-file";
      for (const auto& k : keep) kept |= name == k;
      EXPECT_TRUE(kept) << "left behind: " << name;
    }
  }

  // Bad input: exit 2, one line on stderr naming each part, nothing written.
  void expect_bad_input(const std::string& args, std::initializer_list<const char*> parts) const {
    Result r = run(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    for (const char* p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "'" << p << "' not in: " << r.err;
    expect_no_outputs();
  }

  fs::path dir_;
};

// A small scene of every kind of object: a diffuse plane, a glass sphere (a
// specular chain), a spherical light, a constant sky.
inline const char* kScene = R"({
  "camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "vfov": 40},
  "materials": {"g": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "s": {"dielectric": {"ior": 1.5}}},
  "objects": [{"type": "plane", "normal": [0, 1, 0], "material": "g"},
              {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "s"}],
  "lights": [{"type": "sphere", "center": [0, 3, 1], "radius": 0.5, "radiance": [20, 20, 20]}],
  "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]},
  "render": {"width": 64, "height": 36, "spp": 2}
})";

}  // namespace ag::test
