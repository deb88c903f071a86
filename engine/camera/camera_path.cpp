#include "camera/camera_path.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/atomic_file.h"
#include "util/error.h"

namespace ag {
namespace {

using json = nlohmann::json;

glm::vec3 rotate_about_y(const glm::vec3& v, float degrees) {
  // Right-handed rotation about +y: counter-clockwise seen from above.
  float a = glm::radians(degrees), c = std::cos(a), s = std::sin(a);
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}

glm::vec3 read_vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw InputError(where + ": must be an array of 3 numbers");
  glm::vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) throw InputError(where + ": must be an array of 3 numbers");
    v[i] = j[i].get<float>();
    if (!std::isfinite(v[i])) throw InputError(where + ": must be finite");
  }
  return v;
}

CameraPath::Recorded read_settings(const json& j, const std::string& path) {
  CameraPath::Recorded r;
  if (!j.is_object()) throw InputError(path + ": settings: must be an object");
  auto count = [&](const char* key, uint32_t& out) {
    if (!j.contains(key)) return;
    if (!j[key].is_number_unsigned() || j[key].get<uint64_t>() == 0 || j[key].get<uint64_t>() > (1u << 20))
      throw InputError(path + ": settings." + key + ": must be a whole number >= 1");
    out = j[key].get<uint32_t>();
  };
  count("width", r.width);
  count("height", r.height);
  count("spp", r.spp);
  count("max_depth", r.max_depth);
  if (r.max_depth > 1024) throw InputError(path + ": settings.max_depth: must be in [1, 1024]");
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned() || j["seed"].get<uint64_t>() > 0xffffffffull)
      throw InputError(path + ": settings.seed: must be a whole number in [0, 4294967295]");
    r.seed = j["seed"].get<uint32_t>();
    r.has_seed = true;
  }
  if (j.contains("accumulate")) {
    if (!j["accumulate"].is_string()) throw InputError(path + ": settings.accumulate: must be a string");
    r.accumulate = j["accumulate"].get<std::string>();
  }
  if (j.contains("alpha")) {
    // A number is kept as its text; an array or object is refused before dump(), which
    // recurses once per level of nesting (a deep one overflowed the stack).
    if (!j["alpha"].is_string() && !j["alpha"].is_number())
      throw InputError(path + ": settings.alpha: must be \"auto\" or a number in (0, 1], as a string or a number");
    r.alpha = j["alpha"].is_string() ? j["alpha"].get<std::string>() : j["alpha"].dump();
  }
  if (j.contains("denoise")) {
    if (!j["denoise"].is_string()) throw InputError(path + ": settings.denoise: must be a string");
    r.denoise = j["denoise"].get<std::string>();
  }
  if (j.contains("trace_fraction")) {
    if (!j["trace_fraction"].is_string())
      throw InputError(path + ": settings.trace_fraction: must be a string (\"1\", \"0.5\" or \"0.25\")");
    r.trace_fraction = j["trace_fraction"].get<std::string>();
  }
  if (j.contains("denoise_resolution")) {
    if (!j["denoise_resolution"].is_string())
      throw InputError(path + ": settings.denoise_resolution: must be a string (\"full\" or \"half\")");
    r.denoise_resolution = j["denoise_resolution"].get<std::string>();
  }
  if (j.contains("exposure")) {
    if (!j["exposure"].is_number() || !(std::fabs(j["exposure"].get<double>()) <= 64.0))
      throw InputError(path + ": settings.exposure: must be a number of stops in [-64, 64]");
    r.exposure = j["exposure"].get<float>();
    r.has_exposure = true;
  }
  return r;
}

}  // namespace

std::vector<CameraPose> parse_camera_path_file(const std::string& text, const std::string& path,
                                               CameraPath::Recorded& recorded) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(path + ": malformed JSON: " + e.what());
  }
  if (!root.is_object() || !root.contains("format") || !root["format"].is_string() ||
      root["format"].get<std::string>() != "afterglow-camera-path")
    throw InputError(path + ": format: must be \"afterglow-camera-path\"");
  for (auto it = root.begin(); it != root.end(); ++it)
    if (it.key() != "format" && it.key() != "version" && it.key() != "frames" && it.key() != "settings")
      throw InputError(path + ": " + it.key() + ": unknown field (allowed: format, version, frames, settings)");
  if (!root.contains("version") || !root["version"].is_number_integer() || root["version"].get<int64_t>() != 1)
    throw InputError(path + ": version: must be the number 1");
  if (root.contains("settings")) recorded = read_settings(root["settings"], path);
  if (!root.contains("frames") || !root["frames"].is_array() || root["frames"].empty())
    throw InputError(path + ": frames: must be a non-empty array of poses");
  std::vector<CameraPose> poses;
  for (size_t i = 0; i < root["frames"].size(); ++i) {
    const json& f = root["frames"][i];
    std::string where = path + ": frames[" + std::to_string(i) + "]";
    if (!f.is_object()) throw InputError(where + ": must be an object");
    for (auto it = f.begin(); it != f.end(); ++it)
      if (it.key() != "position" && it.key() != "look_at" && it.key() != "up" && it.key() != "vfov")
        throw InputError(where + "." + it.key() + ": unknown field (allowed: look_at, position, up, vfov)");
    for (const char* key : {"position", "look_at", "up", "vfov"})
      if (!f.contains(key)) throw InputError(where + "." + key + ": missing");
    CameraPose p;
    p.position = read_vec3(f["position"], where + ".position");
    p.look_at = read_vec3(f["look_at"], where + ".look_at");
    p.up = read_vec3(f["up"], where + ".up");
    if (!f["vfov"].is_number()) throw InputError(where + ".vfov: must be a number");
    p.vfov_deg = f["vfov"].get<float>();
    if (!(p.vfov_deg > 0 && p.vfov_deg < 180)) throw InputError(where + ".vfov: must be in (0, 180) degrees");
    glm::vec3 view = p.look_at - p.position;
    if (!(glm::length(view) > 0)) throw InputError(where + ".look_at: must differ from position");
    // The renderer's basis (camera_basis): a length past about 1e19 overflows its square.
    const char* fault = camera_basis_fault(p);
    const std::string range = ": out of the range single precision can normalise (lengths about 1e-19 to 1e19)";
    if (fault && std::string(fault) == "look_at") throw InputError(where + ".look_at" + range);
    if (glm::length(glm::cross(glm::normalize(view), p.up)) < 1e-6f)
      throw InputError(where + ".up: must not be zero or parallel to the view direction");
    if (fault) throw InputError(where + ".up" + range);
    poses.push_back(p);
  }
  return poses;
}

namespace {

std::vector<CameraPose> read_path_file(const std::string& path, CameraPath::Recorded& recorded) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open camera-path file");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": cannot read camera-path file");
  return parse_camera_path_file(ss.str(), path, recorded);
}

}  // namespace

CameraPose CameraPath::pose(const CameraPose& base, uint32_t frame) const {
  CameraPose p = base;
  const float k = float(frame) * amount;
  switch (kind) {
    case Kind::kStatic:
      break;
    case Kind::kOrbit:
      p.position = base.look_at + rotate_about_y(base.position - base.look_at, k);
      p.up = rotate_about_y(base.up, k);
      break;
    case Kind::kPan:
      p.look_at = base.position + rotate_about_y(base.look_at - base.position, k);
      p.up = rotate_about_y(base.up, k);
      break;
    case Kind::kDolly: {
      glm::vec3 f = glm::normalize(base.look_at - base.position);
      p.position += k * f;
      p.look_at += k * f;
      break;
    }
    case Kind::kTruck: {
      glm::vec3 r = glm::normalize(glm::cross(base.look_at - base.position, base.up));
      p.position += k * r;
      p.look_at += k * r;
      break;
    }
    case Kind::kFile:
      p = poses[std::min<size_t>(frame, poses.size() - 1)];
      break;
  }
  return p;
}

CameraPath parse_camera_path(const std::string& spec, const std::string& flag) {
  CameraPath path;
  path.spec = spec;
  if (spec == "static") return path;
  auto colon = spec.find(':');
  if (colon != std::string::npos) {
    std::string kind = spec.substr(0, colon), value = spec.substr(colon + 1);
    const std::pair<const char*, CameraPath::Kind> kinds[] = {{"orbit", CameraPath::Kind::kOrbit},
                                                              {"pan", CameraPath::Kind::kPan},
                                                              {"dolly", CameraPath::Kind::kDolly},
                                                              {"truck", CameraPath::Kind::kTruck}};
    for (const auto& [name, k] : kinds) {
      if (kind != name) continue;
      char* end = nullptr;
      double v = std::strtod(value.c_str(), &end);
      // Finite as a float too: truck:1e39 would move by inf, and frame 0 by 0 * inf = NaN.
      if (value.empty() || *end != '\0' || !std::isfinite(v) || !std::isfinite(float(v)))
        throw InputError(flag + ": " + spec + ": expected a finite number after '" + kind + ":'");
      path.kind = k;
      path.amount = float(v);
      return path;
    }
  }
  std::ifstream probe(spec);
  if (!probe)
    throw InputError(flag + ": " + spec +
                     ": neither static, orbit:DEG, pan:DEG, dolly:METRES, truck:METRES nor a readable file");
  path.kind = CameraPath::Kind::kFile;
  path.poses = read_path_file(spec, path.recorded);
  return path;
}

void write_camera_path(const std::string& path, const std::vector<CameraPose>& poses,
                       const CameraPath::Recorded* settings, const std::string& scene) {
  json frames = json::array();
  for (const auto& p : poses)
    frames.push_back({{"position", {p.position.x, p.position.y, p.position.z}},
                      {"look_at", {p.look_at.x, p.look_at.y, p.look_at.z}},
                      {"up", {p.up.x, p.up.y, p.up.z}},
                      {"vfov", p.vfov_deg}});
  json root = {{"format", "afterglow-camera-path"}, {"version", 1}, {"frames", frames}};
  if (settings) {
    root["settings"] = {{"scene", scene},
                        {"width", settings->width},
                        {"height", settings->height},
                        {"spp", settings->spp},
                        {"max_depth", settings->max_depth},
                        {"seed", settings->seed},
                        {"accumulate", settings->accumulate},
                        {"alpha", settings->alpha},
                        {"exposure", settings->exposure}};
    if (!settings->denoise.empty()) root["settings"]["denoise"] = settings->denoise;
    if (!settings->trace_fraction.empty()) root["settings"]["trace_fraction"] = settings->trace_fraction;
    if (!settings->denoise_resolution.empty())
      root["settings"]["denoise_resolution"] = settings->denoise_resolution;
  }
  io::write_atomically(path, [&](const std::string& temp) {
    std::ofstream out(temp);
    out << root.dump(1) << "\n";
    if (!out) throw InputError(path + ": cannot write camera path");
  });
}

bool is_camera_cut(const CameraPose& a, const CameraPose& b, float threshold) {
  if (a.vfov_deg != b.vfov_deg) return true;
  float focus = glm::length(a.look_at - a.position);
  return glm::length(b.position - a.position) > threshold * focus;
}

}  // namespace ag
