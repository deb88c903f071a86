// scene_access.glsl: the scene's spheres, materials and lights, wherever they
// live: in the uniform block `scene` for a small scene, in storage buffers for
// a large one (kLargeScene, shared.h kFeatureBvh). The includer declares the
// block and kLargeScene. Ifs, not ?:, so that no load of the unused side is
// ever emitted; the specialised pipeline keeps one side only.

layout(std430, binding = kSceneBindingSpheres) readonly buffer SphereBuffer { Sphere scene_spheres[]; };
layout(std430, binding = kSceneBindingMaterials) readonly buffer MaterialBuffer { Material scene_materials[]; };
layout(std430, binding = kSceneBindingLights) readonly buffer LightBuffer { Light scene_lights[]; };
layout(std430, binding = kSceneBindingBvh) readonly buffer BvhBuffer { BvhNode bvh_nodes[]; };

vec4 sphere_geometry(uint i) {
  if (kLargeScene) return scene_spheres[i].center_radius;
  return scene.spheres[i].center_radius;
}
uint sphere_material(uint i) {
  if (kLargeScene) return scene_spheres[i].material;
  return scene.spheres[i].material;
}
Material material_at(uint i) {
  if (kLargeScene) return scene_materials[i];
  return scene.materials[i];
}
Light light_at(uint i) {
  if (kLargeScene) return scene_lights[i];
  return scene.lights[i];
}
