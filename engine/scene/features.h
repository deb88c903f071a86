// features.h: the feature mask a scene needs (shared.h's kFeature* bits). The
// raytrace pipeline is specialised with it so absent features cost nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "scene/scene.h"

namespace ag {

uint32_t scene_features(const Scene& scene);
// Whether some object is a perfect mirror or clear glass, which a specular
// chain passes through (shaders/chain.glsl specular_kind, the same rule).
bool scene_has_specular(const Scene& scene);
std::string describe_features(uint32_t mask);  // "diffuse metal dielectric ..."
// The lights light sampling chooses among: emissive spheres, and one per
// emissive material of the triangles (the loader gives each emissive mesh
// object a material of its own).
size_t scene_light_count(const Scene& scene);

}  // namespace ag
