// fuzz_common.h: what every fuzz target shares. A parser may reject its input
// only with ag::InputError; any other exception, and any broken invariant of
// what it accepted, aborts, so that libFuzzer reports it as a crash and keeps
// the input (docs/reliability.md, "Fuzzing").
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include <glm/glm.hpp>

#include "camera/camera.h"
#include "util/error.h"

namespace ag::fuzz {

[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz check failed: %s (%s:%d)\n", what, file, line);
  std::fflush(stderr);
  std::abort();
}

// Runs one parser call: InputError is the expected rejection, anything else aborts.
template <class F>
void guarded(const char* name, F&& body) {
  try {
    body();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: unexpected exception %s: %s\n", name, typeid(e).name(), e.what());
    std::fflush(stderr);
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "%s: unexpected exception of a type not derived from std::exception\n", name);
    std::fflush(stderr);
    std::abort();
  }
}

inline bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool unit(glm::vec3 v) { return finite(v) && std::fabs(glm::length(v) - 1.0f) < 1e-3f; }

}  // namespace ag::fuzz

#define AG_FUZZ_CHECK(cond)                                          \
  do {                                                               \
    if (!(cond)) ::ag::fuzz::fail(#cond, __FILE__, __LINE__);        \
  } while (0)

namespace ag::fuzz {

// A camera as the raytrace stage is given it: a finite, orthonormal basis.
inline void check_basis(const CameraBasis& b) {
  AG_FUZZ_CHECK(unit(b.forward) && unit(b.right) && unit(b.up));
  AG_FUZZ_CHECK(std::fabs(glm::dot(b.forward, b.right)) < 1e-3f && std::fabs(glm::dot(b.forward, b.up)) < 1e-3f);
  AG_FUZZ_CHECK(std::isfinite(b.half_w) && std::isfinite(b.half_h) && b.half_h > 0.0f);
}

}  // namespace ag::fuzz
