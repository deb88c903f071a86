#include "scene/features.h"

#include "shared.h"

namespace ag {

uint32_t scene_features(const Scene& scene) {
  uint32_t f = 0;
  // Only materials some object uses count.
  std::vector<bool> used(scene.materials.size(), false);
  for (const auto& s : scene.spheres) used[s.material] = true;
  for (const auto& p : scene.planes) used[p.material] = true;
  for (const auto& t : scene.triangles) used[t.material] = true;
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    if (!used[i]) continue;
    const Material& m = scene.materials[i];
    if (m.emissive) {
      f |= gpu::kFeatureEmitter;
      continue;
    }
    if (m.w_diffuse > 0) f |= gpu::kFeatureDiffuse;
    if (m.w_diffuse > 0 && m.checker) f |= gpu::kFeatureChecker;
    if (m.w_metal > 0) f |= gpu::kFeatureMetal;
    if (m.w_metal > 0 && m.fuzz > 0) f |= gpu::kFeatureFuzz;
    if (m.w_dielectric > 0) f |= gpu::kFeatureDielectric;
    if (m.absorption != glm::vec3(1.0f)) f |= gpu::kFeatureAbsorption;
  }
  if (scene.sky.kind == SkyKind::kGradient) f |= gpu::kFeatureSkyGradient;
  if (!scene.triangles.empty()) f |= gpu::kFeatureMesh;
  return f;
}

bool scene_has_specular(const Scene& scene) {
  auto specular = [&](uint32_t i) {
    const Material& m = scene.materials[i];
    return !m.emissive && ((m.w_metal >= 1.0f && m.fuzz == 0.0f) || m.w_dielectric >= 1.0f);
  };
  for (const auto& s : scene.spheres)
    if (specular(s.material)) return true;
  for (const auto& p : scene.planes)
    if (specular(p.material)) return true;
  for (const auto& t : scene.triangles)
    if (specular(t.material)) return true;
  return false;
}

size_t scene_light_count(const Scene& scene) {
  size_t n = 0;
  for (const auto& sp : scene.spheres) n += scene.materials[sp.material].emissive;
  std::vector<bool> mesh_light(scene.materials.size(), false);
  for (const auto& t : scene.triangles) mesh_light[t.material] = scene.materials[t.material].emissive;
  for (bool b : mesh_light) n += b;
  return n;
}

std::string describe_features(uint32_t mask) {
  static const std::pair<uint32_t, const char*> names[] = {
      {gpu::kFeatureDiffuse, "diffuse"},         {gpu::kFeatureMetal, "metal"},
      {gpu::kFeatureFuzz, "fuzz"},               {gpu::kFeatureDielectric, "dielectric"},
      {gpu::kFeatureAbsorption, "absorption"},   {gpu::kFeatureChecker, "checker"},
      {gpu::kFeatureSkyGradient, "sky-gradient"}, {gpu::kFeatureEmitter, "emitter"},
      {gpu::kFeatureMesh, "mesh"},
  };
  std::string out;
  for (const auto& [bit, name] : names) {
    if (!(mask & bit)) continue;
    // Appended in two steps: gcc 12 warns (-Wrestrict, a false positive) on
    // `"..." + std::string(name)` inlined here.
    if (!out.empty()) out += ' ';
    out += name;
  }
  return out.empty() ? "none" : out;
}

}  // namespace ag
