// Camera math shared by the ray generation and the reprojection.
#include <gtest/gtest.h>

#include <string>

#include "camera/camera.h"
#include "camera/camera_path.h"
#include "util/error.h"

namespace ag {
namespace {

CameraPose pose() { return {{0.3f, 1.2f, 4.0f}, {0.0f, 0.5f, 0.0f}, {0, 1, 0}, 40.0f}; }

TEST(Camera, BasisIsOrthonormalAndRightHanded) {
  CameraBasis b = camera_basis(pose(), 16.0f / 9.0f);
  EXPECT_NEAR(glm::length(b.forward), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(b.forward, b.right), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(b.forward, b.up), 0.0f, 1e-6f);
  glm::vec3 c = glm::cross(b.forward, b.up);
  EXPECT_NEAR(glm::distance(c, b.right), 0.0f, 1e-6f);
}

TEST(Camera, CentreRayIsTheViewDirection) {
  CameraBasis b = camera_basis(pose(), 2.0f);
  glm::vec3 d = ray_direction(b, 100.0f, 50.0f, 200.0f, 100.0f);
  EXPECT_NEAR(glm::distance(d, b.forward), 0.0f, 1e-6f);
}

// The projection of a point along the ray through (px, py) lands on (px, py):
// the raytracer and the reprojection agree on what a pixel sees.
TEST(Camera, ProjectionInvertsRayGeneration) {
  CameraBasis b = camera_basis(pose(), 320.0f / 180.0f);
  glm::mat4 vp = view_projection(b);
  glm::mat4 inv = glm::inverse(vp);
  for (float px : {0.5f, 17.25f, 160.0f, 319.5f})
    for (float py : {0.5f, 90.0f, 179.5f}) {
      glm::vec3 d = ray_direction(b, px, py, 320.0f, 180.0f);
      glm::vec2 p;
      ASSERT_TRUE(project(vp, glm::vec4(d * 3.7f, 1.0f), 320.0f, 180.0f, p));
      EXPECT_NEAR(p.x, px, 1e-3f);
      EXPECT_NEAR(p.y, py, 1e-3f);
      ASSERT_TRUE(project(vp, glm::vec4(d, 0.0f), 320.0f, 180.0f, p)) << "directions project too";
      EXPECT_NEAR(p.x, px, 1e-3f);
      // The inverse view-projection gives the direction back from ndc.
      glm::vec2 ndc(px / 160.0f - 1.0f, py / 90.0f - 1.0f);
      glm::vec3 back = glm::normalize(glm::vec3(inv * glm::vec4(ndc, 1.0f, 1.0f)));
      EXPECT_NEAR(glm::distance(back, d), 0.0f, 1e-5f);
    }
  glm::vec2 p;
  EXPECT_FALSE(project(vp, glm::vec4(-b.forward, 1.0f), 320.0f, 180.0f, p)) << "behind the camera";
}

TEST(CameraPath, OrbitIsCounterClockwiseSeenFromAbove) {
  CameraPose base{{0, 1, 4}, {0, 0.5f, 0}, {0, 1, 0}, 40};
  CameraPath orbit = parse_camera_path("orbit:90");
  CameraPose p = orbit.pose(base, 1);
  // From +z, a quarter turn counter-clockwise (seen from +y) goes to +x.
  EXPECT_NEAR(p.position.x, 4.0f, 1e-5f);
  EXPECT_NEAR(p.position.z, 0.0f, 1e-5f);
  EXPECT_EQ(p.look_at, base.look_at);
  EXPECT_NEAR(glm::distance(orbit.pose(base, 4).position, base.position), 0.0f, 1e-5f);
}

TEST(CameraPath, PanTurnsAboutThePosition) {
  CameraPose base{{0, 1, 4}, {0, 1, 0}, {0, 1, 0}, 40};
  CameraPose p = parse_camera_path("pan:90").pose(base, 1);
  EXPECT_EQ(p.position, base.position);
  // Looking along -z, a turn counter-clockwise from above looks along -x (left).
  glm::vec3 f = glm::normalize(p.look_at - p.position);
  EXPECT_NEAR(f.x, -1.0f, 1e-5f);
}

TEST(CameraPath, DollyMovesAlongTheView) {
  CameraPose base{{0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 40};
  CameraPose p = parse_camera_path("dolly:0.5").pose(base, 2);
  EXPECT_NEAR(p.position.z, 3.0f, 1e-6f);
  EXPECT_NEAR(p.look_at.z, -1.0f, 1e-6f);
}

TEST(CameraPath, BadSpecsAreInputErrors) {
  EXPECT_THROW(parse_camera_path("orbit:"), InputError);
  EXPECT_THROW(parse_camera_path("orbit:abc"), InputError);
  EXPECT_THROW(parse_camera_path("spin:3"), InputError);
  EXPECT_THROW(parse_camera_path("no/such/file.json"), InputError);
}

TEST(CameraPath, CutsAreLargeJumps) {
  CameraPose a{{0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 40};
  CameraPose b = a;
  b.position.x += 0.1f;
  EXPECT_FALSE(is_camera_cut(a, b, 0.5f));
  b.position.x += 3.0f;
  EXPECT_TRUE(is_camera_cut(a, b, 0.5f));
  CameraPose c = a;
  c.vfov_deg = 60;
  EXPECT_TRUE(is_camera_cut(a, c, 0.5f));
}

// Found by the flags fuzz target (docs/reliability.md, "Fuzzing"): an amount that
// is finite as a double but not as a float moved the camera by inf, and frame 0
// by 0 * inf = NaN.
TEST(CameraPath, AmountsPastFloatAreInputErrors) {
  EXPECT_THROW(parse_camera_path("truck:22222222222222222222222222222222222222222222222222222222222222222222222222222"),
               InputError);
  EXPECT_THROW(parse_camera_path("dolly:-1e39"), InputError);
  EXPECT_THROW(parse_camera_path("orbit:1e300"), InputError);
  EXPECT_EQ(parse_camera_path("truck:3e38").amount, 3e38f);
}

std::string path_file(const std::string& settings, const std::string& pose, const std::string& version = "1") {
  return R"({"format": "afterglow-camera-path", "version": )" + version + (settings.empty() ? "" : R"(, "settings": )" + settings) +
         R"(, "frames": [)" + pose + "]}";
}
const std::string kPose = R"({"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "vfov": 40})";

void expect_file_error(const std::string& text, std::initializer_list<const char*> parts) {
  CameraPath::Recorded r;
  try {
    parse_camera_path_file(text, "p.json", r);
    ADD_FAILURE() << "no error for: " << text.substr(0, 300);
  } catch (const InputError& e) {
    for (const char* p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << p << " not in: " << e.what();
  }
}

TEST(CameraPath, FileTextParsesInMemory) {
  CameraPath::Recorded r;
  auto poses = parse_camera_path_file(path_file(R"({"spp": 4, "alpha": 0.25, "seed": 7})", kPose + ", " + kPose), "p.json", r);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].position, glm::vec3(0, 1, 4));
  EXPECT_EQ(r.spp, 4u);
  EXPECT_EQ(r.alpha, "0.25");
  EXPECT_TRUE(r.has_seed);
}

// Caught by the camera-path fuzz target under ASan, on an input longer than its
// runs make: settings.alpha as deep nested arrays overflowed the stack (dump()
// recurses once per level); it is a string or a number.
TEST(CameraPath, AlphaIsAStringOrANumber) {
  const int depth = 100000;
  expect_file_error(path_file(R"({"alpha": )" + std::string(depth, '[') + std::string(depth, ']') + "}", kPose),
                    {"p.json: settings.alpha"});
  expect_file_error(path_file(R"({"alpha": {"a": 1}})", kPose), {"settings.alpha"});
  expect_file_error(path_file(R"({"alpha": true})", kPose), {"settings.alpha"});
}

// Found by review while writing the fuzz targets: 2^32 + 1 read as an int is 1.
TEST(CameraPath, VersionIsExactlyOne) {
  expect_file_error(path_file("", kPose, "4294967297"), {"p.json: version"});
  expect_file_error(path_file("", kPose, "18446744073709551617"), {"p.json: version"});
}

// Caught by the camera-path fuzz target's checks: a pose whose lengths overflow
// a float gave a NaN or zero camera basis.
TEST(CameraPath, PoseLengthsPastSinglePrecisionAreRefused) {
  expect_file_error(path_file("", R"({"position": [3e38, 0, 0], "look_at": [-3e38, 0, 0], "up": [0, 1, 0], "vfov": 40})"),
                    {"frames[0].look_at", "single precision"});
  expect_file_error(path_file("", R"({"position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [3e38, 3e38, 3e38], "vfov": 40})"),
                    {"frames[0].up", "single precision"});
}

}  // namespace
}  // namespace ag
