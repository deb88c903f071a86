// Reprojection through specular chains (shaders/chain.glsl, accumulate.comp):
// where the accumulate stage fetches a mirror or glass pixel's history, checked
// against a closed form (a plane mirror) and against a brute-force search on the
// CPU in double precision (a mirror sphere, a glass sphere), and the rejection
// of history that shows another chain.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <vector>

#include "render_helpers.h"
#include "scene/features.h"
#include "camera/camera_path.h"
#include "shared.h"

namespace ag::test {
namespace {

using glm::dvec3;

// ---------------------------------------------------------------------------
// A double-precision tracer of the chain rule (chain.glsl / raytrace.comp trace_chain).

struct Surface {
  double t = INFINITY;
  uint32_t object = 0;  // sphere i: i + 1, plane j: kChainPlane + j
  dvec3 n{0.0};         // outward
  uint32_t kind = 0;    // 0 not specular, 1 mirror, 2 glass
  double ior = 1.0;
};

uint32_t kind_of(const Material& m) {
  if (m.emissive) return 0;
  if (m.w_metal >= 1.0f && m.fuzz == 0.0f) return 1;
  if (m.w_dielectric >= 1.0f) return 2;
  return 0;
}

double hit_sphere(dvec3 o, dvec3 d, dvec3 c, double r) {
  dvec3 f = o - c;
  double b = glm::dot(f, d), disc = b * b - (glm::dot(f, f) - r * r);
  if (disc < 0) return INFINITY;
  double s = std::sqrt(disc), t0 = -b - s, t1 = -b + s;
  if (t0 > 1e-9) return t0;
  if (t1 > 1e-9) return t1;
  return INFINITY;
}

double hit_plane(dvec3 o, dvec3 d, dvec3 n, double off) {
  double t = (off - glm::dot(n, o)) / glm::dot(n, d);
  return t > 1e-9 ? t : INFINITY;
}

Surface intersect(const Scene& s, dvec3 o, dvec3 d, uint32_t only = 0) {
  Surface best;
  for (size_t i = 0; i < s.spheres.size(); ++i) {
    if (only && only != i + 1) continue;
    double t = hit_sphere(o, d, dvec3(s.spheres[i].center), s.spheres[i].radius);
    if (t < best.t) {
      best.t = t;
      best.object = uint32_t(i + 1);
      best.n = glm::normalize(o + t * d - dvec3(s.spheres[i].center));
      const Material& m = s.materials[s.spheres[i].material];
      best.kind = kind_of(m);
      best.ior = m.ior;
    }
  }
  for (size_t j = 0; j < s.planes.size(); ++j) {
    if (only && only != gpu::kChainPlane + j) continue;
    double t = hit_plane(o, d, dvec3(s.planes[j].normal), s.planes[j].offset);
    if (t < best.t) {
      best.t = t;
      best.object = uint32_t(gpu::kChainPlane + j);
      best.n = dvec3(s.planes[j].normal);
      const Material& m = s.materials[s.planes[j].material];
      best.kind = kind_of(m);
      best.ior = m.ior;
    }
  }
  return best;
}

// Refraction through a smooth interface, n facing d; nullopt under TIR.
std::optional<dvec3> refract_dir(dvec3 d, dvec3 n, double eta_i, double eta_t, double& F) {
  double cos_i = std::min(1.0, -glm::dot(d, n)), ratio = eta_i / eta_t;
  double sin_t2 = ratio * ratio * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin_t2 >= 1.0) {
    F = 1.0;
    return std::nullopt;
  }
  double cos_t = std::sqrt(1.0 - sin_t2);
  double rs = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
  double rp = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
  F = 0.5 * (rs * rs + rp * rp);
  return glm::normalize(ratio * d + (ratio * cos_i - cos_t) * n);
}

struct Vertex {
  uint32_t object;
  bool reflect;
};

struct Chain {
  std::vector<Vertex> vertices;
  bool sky = false;
  dvec3 q{0.0};         // the point (or the sky direction)
  double fresnel_margin = 1.0;  // min |F - 1/2| over glass vertices: how safe the lobe choice is
};

// The chain a ray sees through the whole scene (what raytrace.comp records).
Chain trace(const Scene& s, dvec3 o, dvec3 d) {
  Chain c;
  for (uint32_t v = 0; v <= gpu::kChainVertices; ++v) {
    Surface h = intersect(s, o, d);
    if (!std::isfinite(h.t)) {
      c.sky = true;
      c.q = d;
      return c;
    }
    dvec3 p = o + h.t * d;
    if (h.kind == 0 || v == gpu::kChainVertices) {
      c.q = p;
      return c;
    }
    bool entering = glm::dot(d, h.n) < 0;
    dvec3 n = entering ? h.n : -h.n;
    double F = 1.0;
    std::optional<dvec3> t;
    if (h.kind == 2) t = refract_dir(d, n, entering ? 1.0 : h.ior, entering ? h.ior : 1.0, F);
    bool refracted = t && F <= 0.5;
    if (h.kind == 2) c.fresnel_margin = std::min(c.fresnel_margin, std::abs(F - 0.5));
    dvec3 next = refracted ? *t : glm::reflect(d, n);
    c.vertices.push_back({h.object, !refracted});
    o = p + 1e-9 * (glm::dot(next, n) > 0 ? n : -n);
    d = next;
  }
  return c;
}

// The old camera's ray through image position x replayed through chain c: the
// angle between the last segment and the way to Q (the sky: to its direction).
double residual(const Scene& s, const CameraBasis& b, uint32_t w, uint32_t h, glm::dvec2 x, const Chain& c) {
  dvec3 o = dvec3(b.origin);
  dvec3 d = glm::normalize(dvec3(b.top_left) + (x.x / w) * dvec3(b.horizontal) + (x.y / h) * dvec3(b.vertical));
  for (const Vertex& v : c.vertices) {
    Surface hit = intersect(s, o, d, v.object);
    if (!std::isfinite(hit.t)) return INFINITY;
    dvec3 p = o + hit.t * d;
    bool entering = glm::dot(d, hit.n) < 0;
    dvec3 n = entering ? hit.n : -hit.n;
    double F;
    dvec3 next;
    if (v.reflect) {
      next = glm::reflect(d, n);
    } else {
      auto t = refract_dir(d, n, entering ? 1.0 : hit.ior, entering ? hit.ior : 1.0, F);
      if (!t) return INFINITY;
      next = *t;
    }
    o = p + 1e-9 * (glm::dot(next, n) > 0 ? n : -n);
    d = next;
  }
  dvec3 to = c.sky ? c.q : glm::normalize(c.q - o);
  return std::acos(std::clamp(glm::dot(to, d), -1.0, 1.0));
}

// Brute force: the residual on a grid over a window about the guess, then
// ever finer grids about the best point, down to 1e-4 px.
glm::dvec2 brute_force(const Scene& s, const CameraBasis& b, uint32_t w, uint32_t h, glm::dvec2 guess,
                       const Chain& c, double window) {
  glm::dvec2 best = guess;
  double best_r = residual(s, b, w, h, guess, c);
  for (double step = window / 16.0; step > 1e-4; step /= 4.0) {
    glm::dvec2 centre = best;
    for (int iy = -16; iy <= 16; ++iy)
      for (int ix = -16; ix <= 16; ++ix) {
        glm::dvec2 x = centre + step * glm::dvec2(ix, iy);
        double r = residual(s, b, w, h, x, c);
        if (r < best_r) {
          best_r = r;
          best = x;
        }
      }
  }
  return best;
}

// Continuous image position (pixels) of a camera-relative direction.
glm::dvec2 project_dir(const CameraBasis& b, uint32_t w, uint32_t h, dvec3 dir) {
  // dir * a = top_left + u * horizontal + v * vertical
  glm::dmat3 m(dvec3(b.horizontal), dvec3(b.vertical), -dir);
  dvec3 sol = glm::inverse(m) * (-dvec3(b.top_left));
  return {sol.x * w, sol.y * h};
}

// ---------------------------------------------------------------------------
// Two frames on the device: the first from `before`, the second from `after`,
// whose reprojection the test reads (debug outputs: history_position).

struct TwoFrames {
  FrameImages images;
  CameraBasis after;
  CameraBasis before;
  glm::vec2 jitter;  // the second frame's sample-0 offset
};

TwoFrames render_two(const Scene& scene, const CameraPose& before, const CameraPose& after, uint32_t w, uint32_t h) {
  RenderSettings s = make_settings(w, h, 1, 8, gpu::kAccumReproject, 0.1f);
  s.debug_outputs = true;
  s.seed = 11;
  Renderer r(context(), scene, s);
  r.submit_frame(before, 0, false);
  r.submit_frame(after, 1, true, true);
  r.finish();
  EXPECT_EQ(context().validation_messages(), 0u);
  const float aspect = float(w) / float(h);
  return {r.read_back(), camera_basis(after, aspect), camera_basis(before, aspect), frame_jitter(s.seed, 1)};
}

dvec3 pixel_ray(const TwoFrames& f, uint32_t x, uint32_t y) {
  const uint32_t w = f.images.width, h = f.images.height;
  return dvec3(ray_direction(f.after, float(x) + f.jitter.x, float(y) + f.jitter.y, float(w), float(h)));
}

glm::dvec2 gpu_position(const FrameImages& img, uint32_t i) {
  return {img.history_position[4 * i], img.history_position[4 * i + 1]};
}

bool solved(uint32_t mask) {
  return (mask & gpu::kMaskChain) && !(mask & (gpu::kMaskSolveFailed | gpu::kMaskOffscreen));
}

const char* kPlaneMirror = R"({
  "camera": {"position": [0, 1, 4], "look_at": [0, 0.6, 0], "vfov": 50},
  "materials": {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}},
                "red": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}},
                "mirror": {"metal": {"albedo": [0.9, 0.9, 0.9]}}},
  "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"},
              {"type": "plane", "normal": [0, 0, 1], "offset": -1.5, "material": "mirror"},
              {"type": "sphere", "center": [0.6, 0.4, 0.3], "radius": 0.4, "material": "red"},
              {"type": "sphere", "center": [-0.35, 0.95, 2.4], "radius": 0.12, "material": "red"}],
  "sky": {"type": "constant", "radiance": [0.3, 0.35, 0.4]}
})";

// A plane mirror: Q is seen from the old camera at the projection of its mirror
// image Q' (the reflection of Q across the plane); the sky's direction mirrors.
TEST(ChainReprojection, PlaneMirrorMatchesTheMirroredPointWithinAHundredthOfAPixel) {
  Scene scene = parse_scene(kPlaneMirror, "plane-mirror.json");
  ASSERT_TRUE(scene_has_specular(scene));
  CameraPose before = pose_from(scene.camera), after = before;
  after.position += glm::vec3(0.06f, 0.02f, -0.05f);
  after.look_at += glm::vec3(0.03f, 0.0f, 0.0f);
  const uint32_t w = 96, h = 64;
  TwoFrames f = render_two(scene, before, after, w, h);
  const dvec3 n(0, 0, 1);
  const double off = -1.5;
  int checked = 0, sky = 0;
  double worst = 0;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const uint32_t i = y * w + x;
      Chain c = trace(scene, dvec3(after.position), pixel_ray(f, x, y));
      if (c.vertices.size() != 1 || c.vertices[0].object != gpu::kChainPlane + 1) continue;
      ASSERT_TRUE(f.images.mask[i] & gpu::kMaskChain) << "pixel " << x << "," << y << " shows the mirror";
      if (!solved(f.images.mask[i])) continue;
      dvec3 dir = c.sky ? c.q - 2.0 * glm::dot(c.q, n) * n
                        : (c.q - 2.0 * (glm::dot(c.q, n) - off) * n) - dvec3(before.position);
      glm::dvec2 expect = project_dir(f.before, w, h, glm::normalize(dir));
      double err = glm::length(gpu_position(f.images, i) - expect);
      worst = std::max(worst, err);
      EXPECT_LT(err, 0.01) << "pixel " << x << "," << y << (c.sky ? " (sky)" : "");
      ++checked;
      sky += c.sky;
    }
  std::cout << "[ measured ] plane mirror: " << checked << " pixels (" << sky << " of the sky), worst "
            << worst << " px" << std::endl;
  EXPECT_GT(checked, 400);
  EXPECT_GT(sky, 20);
}

// Curved mirror and glass: the solver's position against a brute-force search
// for the old image position whose ray, through the same chain, reaches Q.
void expect_matches_brute_force(const std::string& json, size_t chain_length, double ior_margin) {
  Scene scene = parse_scene(json, "chain.json");
  CameraPose before = pose_from(scene.camera);
  CameraPose after = before;
  // 2 degrees of orbit about the look-at point, and a little lift.
  glm::vec3 rel = before.position - before.look_at;
  const float a = glm::radians(2.0f);
  after.position = before.look_at + glm::vec3(std::cos(a) * rel.x + std::sin(a) * rel.z, rel.y + 0.03f,
                                              -std::sin(a) * rel.x + std::cos(a) * rel.z);
  const uint32_t w = 96, h = 64;
  TwoFrames f = render_two(scene, before, after, w, h);
  int checked = 0;
  double worst = 0;
  for (uint32_t y = 0; y < h; y += 1)
    for (uint32_t x = 0; x < w; x += 1) {
      const uint32_t i = y * w + x;
      Chain c = trace(scene, dvec3(after.position), pixel_ray(f, x, y));
      if (c.vertices.size() != chain_length || c.fresnel_margin < ior_margin) continue;
      ASSERT_TRUE(f.images.mask[i] & gpu::kMaskChain) << "pixel " << x << "," << y;
      if (!solved(f.images.mask[i])) continue;
      glm::dvec2 g = gpu_position(f.images, i);
      // The search starts from where the current pixel is, not from the solver's answer.
      glm::dvec2 found = brute_force(scene, f.before, w, h, glm::dvec2(x + 0.5, y + 0.5), c, 12.0);
      ASSERT_LT(residual(scene, f.before, w, h, found, c), 1e-4) << "the search found the point, " << x << "," << y;
      double err = glm::length(g - found);
      worst = std::max(worst, err);
      EXPECT_LT(err, 0.1) << "pixel " << x << "," << y << ": solver " << g.x << "," << g.y << " search " << found.x
                          << "," << found.y;
      ++checked;
    }
  std::cout << "[ measured ] " << checked << " pixels through a chain of " << chain_length << ", worst " << worst
            << " px from the brute-force search" << std::endl;
  EXPECT_GT(checked, 150);
}

TEST(ChainReprojection, MirrorSphereMatchesABruteForceSearchWithinATenthOfAPixel) {
  expect_matches_brute_force(R"({
    "camera": {"position": [0.2, 0.9, 2.2], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}, "red": {"diffuse": {"albedo": [0.7, 0.2, 0.2]}},
                  "mirror": {"metal": {"albedo": [0.8, 0.8, 0.8]}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"},
                {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "mirror"},
                {"type": "sphere", "center": [-1.1, 0.5, 0.3], "radius": 0.5, "material": "red"}],
    "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]}})",
                             1, 0.0);
}

TEST(ChainReprojection, GlassSphereMatchesABruteForceSearchWithinATenthOfAPixel) {
  expect_matches_brute_force(R"({
    "camera": {"position": [0.2, 0.9, 2.2], "look_at": [0, 0.5, 0], "vfov": 40},
    "materials": {"ground": {"diffuse": {"albedo": [0.5, 0.5, 0.5], "checker": {"albedo": [0.2, 0.2, 0.2], "size": 0.3}}},
                  "glass": {"dielectric": {"ior": 1.5}}},
    "objects": [{"type": "plane", "normal": [0, 1, 0], "offset": 0, "material": "ground"},
                {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "glass"}],
    "sky": {"type": "constant", "radiance": [0.1, 0.12, 0.15]}})",
                             2, 0.05);
}

// After the camera moved, the old pixel where the mirror showed Q may show
// something else: here a small sphere in front of the mirror covered it in the
// old frame. Such pixels must not take that history; pixels whose old ray
// reaches the same chain and Q keep theirs.
TEST(ChainReprojection, HistoryThatShowsAnotherChainIsRejected) {
  Scene scene = parse_scene(kPlaneMirror, "plane-mirror.json");
  CameraPose before = pose_from(scene.camera), after = before;
  after.position += glm::vec3(0.08f, 0.0f, 0.0f);
  after.look_at += glm::vec3(0.08f, 0.0f, 0.0f);
  const uint32_t w = 96, h = 64;
  TwoFrames f = render_two(scene, before, after, w, h);
  const dvec3 n(0, 0, 1);
  int covered = 0, kept = 0;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      const uint32_t i = y * w + x;
      Chain c = trace(scene, dvec3(after.position), pixel_ray(f, x, y));
      if (c.sky || c.vertices.size() != 1 || c.vertices[0].object != gpu::kChainPlane + 1) continue;
      dvec3 mirrored = c.q - 2.0 * (glm::dot(c.q, n) + 1.5) * n;
      dvec3 dir = glm::normalize(mirrored - dvec3(before.position));
      // What the old camera saw along the ray to Q's mirror image.
      Chain old = trace(scene, dvec3(before.position), dir);
      bool same = old.vertices.size() == 1 && old.vertices[0].object == c.vertices[0].object &&
                  glm::length(old.q - c.q) < 1e-3;
      // Covered: the old rays a pixel around that one saw no mirror either (so no
      // bilinear tap of the history shows the mirror's chain).
      glm::dvec2 at = project_dir(f.before, w, h, dir);
      bool around_covered = true;
      for (glm::dvec2 o : {glm::dvec2(-1, -1), glm::dvec2(1, -1), glm::dvec2(-1, 1), glm::dvec2(1, 1)}) {
        glm::dvec2 x = at + o;
        dvec3 d = glm::normalize(dvec3(f.before.top_left) + (x.x / w) * dvec3(f.before.horizontal) +
                                 (x.y / h) * dvec3(f.before.vertical));
        around_covered = around_covered && !trace(scene, dvec3(before.position), d).vertices.size();
      }
      if (!same && around_covered) {
        ++covered;
        EXPECT_FALSE(f.images.mask[i] & gpu::kMaskAccepted)
            << "pixel " << x << "," << y << " took history that showed another object (mask " << f.images.mask[i] << ")";
      } else if (f.images.mask[i] & gpu::kMaskAccepted) {
        ++kept;
      }
    }
  std::cout << "[ measured ] " << covered << " mirror pixels whose old view was covered, " << kept
            << " kept their history" << std::endl;
  EXPECT_GT(covered, 3) << "the occluder must cover some of the mirror's old view";
  EXPECT_GT(kept, 400);
}

// The paper's method (kReprojChain off) traces no chain and allocates no chain images.
TEST(ChainReprojection, PaperVariantAndScenesWithoutMirrorsTraceNoChain) {
  Scene paper = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  Scene diffuse = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/diffuse.json");
  RenderSettings s = make_settings(32, 18, 1, 8, gpu::kAccumReproject, 0.1f);
  EXPECT_TRUE(traces_chain(paper, s));
  EXPECT_FALSE(traces_chain(diffuse, s));
  s.reproject_flags = 0;
  EXPECT_FALSE(traces_chain(paper, s));
  s.reproject_flags = gpu::kReprojChain;
  s.accumulate = gpu::kAccumPlain;
  EXPECT_FALSE(traces_chain(paper, s));
}

// The colour tests (+clip, +clamp) act only on frames that reproject: on a still
// camera every variant accumulates the same bytes, so the converged still image
// is the one of the paper's method.
TEST(ChainReprojection, StillCameraGivesTheSameBytesWithEveryVariant) {
  Scene scene = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  std::vector<float> first;
  for (uint32_t flags : {0u, gpu::kReprojChain, gpu::kReprojChain | gpu::kReprojClip | gpu::kReprojClamp,
                         gpu::kReprojChain | gpu::kReprojNeighbourhood}) {
    RenderSettings s = make_settings(48, 27, 1, 8, gpu::kAccumReproject, 0.0f);
    s.reproject_flags = flags;
    std::vector<float> out;
    render_sequence(scene, s, parse_camera_path("static"), 12, {11},
                    [&](uint32_t, const FrameImages& img) { out = img.colour; });
    if (first.empty())
      first = out;
    else
      EXPECT_EQ(out, first) << "variant " << flags;
  }
}

// Under motion the colour tests act: the clamp takes fireflies out of the long
// history (lower error against a converged reference, measured 0.55-0.8x in
// docs/results.md), and a clip with a box far narrower than the noise fires and
// changes the image (at the default gamma it rarely does on this scene).
TEST(ChainReprojection, ClampLowersTheErrorAndANarrowClipFiresUnderMotion) {
  Scene scene = load_scene(AFTERGLOW_SOURCE_DIR "/scenes/paper.json");
  const uint32_t frames = 16;
  CameraPath path = parse_camera_path("orbit:2");
  auto last = [&](uint32_t flags, float gamma, float k) {
    RenderSettings s = make_settings(64, 36, 1, 8, gpu::kAccumReproject, 0.1f);
    s.reproject_flags = flags;
    s.clip_gamma = gamma;
    s.clamp_k = k;
    std::vector<float> out;
    render_sequence(scene, s, path, frames, {frames - 1}, [&](uint32_t, const FrameImages& img) { out = img.colour; });
    return out;
  };
  RenderSettings rs = make_settings(64, 36, 1, 8);
  FrameImages ref = reference(scene, rs, path.pose(pose_from(scene.camera), frames - 1), 2048);
  std::vector<float> chain = last(gpu::kReprojChain, 1.5f, 8.0f);
  std::vector<float> clamp = last(gpu::kReprojChain | gpu::kReprojClamp, 1.5f, 2.0f);
  std::vector<float> clip = last(gpu::kReprojChain | gpu::kReprojClip, 0.05f, 8.0f);
  double e_chain = rel_mse(chain, ref.raw), e_clamp = rel_mse(clamp, ref.raw);
  std::cout << "[ measured ] orbit, frame 15, relMSE: chain " << e_chain << ", chain+clamp (k 2) " << e_clamp
            << std::endl;
  EXPECT_LT(e_clamp, e_chain);
  size_t changed = 0;
  for (size_t i = 0; i < clip.size(); ++i) changed += clip[i] != chain[i];
  EXPECT_GT(changed, clip.size() / 10) << "a clip at gamma 0.05 must fire";
}

}  // namespace
}  // namespace ag::test
