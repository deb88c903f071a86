// shared.h: the one header included by both C++ and GLSL. Structs, binding
// numbers, workgroup sizes and specialisation-constant ids live here so the two
// sides cannot drift. Layout: std430 (storage) / std140-compatible (uniform);
// every struct is built from vec4 and 4-byte scalars in multiples of 16 bytes,
// so both rules give the same offsets, and C++ static_asserts the sizes.
#ifndef AFTERGLOW_SHARED_H
#define AFTERGLOW_SHARED_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace ag::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uint = uint32_t;
#define AG_CONST inline constexpr uint
#else
#define AG_CONST const uint
#endif

// Workgroup size of the per-pixel stages. llvmpipe showed no difference between
// 8x8, 16x16 and 64x1, so a square tile keeps neighbouring rays coherent on GPUs.
AG_CONST kTileX = 8;
AG_CONST kTileY = 8;

// Descriptor set 0 of the raytrace stage.
AG_CONST kRtBindingFrame = 0;     // uniform FrameUniforms
AG_CONST kRtBindingScene = 1;     // uniform SceneUniforms
AG_CONST kRtBindingColour = 2;    // storage image rgba32f, written
AG_CONST kRtBindingDistance = 3;  // storage image r32f, written

// The scene lives in a uniform buffer, not a storage buffer: llvmpipe reads a
// storage buffer lane by lane whenever some lanes are inactive (inside the
// divergent path loop, always), but reads a uniform at a uniform offset once
// for all lanes. Fixed maxima keep the block within the 16 KiB every device
// offers (maxUniformBufferRange).
AG_CONST kMaxSpheres = 128;
AG_CONST kMaxPlanes = 16;
AG_CONST kMaxMaterials = 64;

// Descriptor set 0 of the tonemap stage.
AG_CONST kTmBindingFrame = 0;     // uniform FrameUniforms
AG_CONST kTmBindingInput = 1;     // storage image rgba32f, read
AG_CONST kTmBindingOutput = 2;    // storage image rgba8, written

// Specialisation constants of the raytrace pipeline. Scene sizes become
// compile-time constants so llvmpipe can unroll the intersection loops.
AG_CONST kSpecSphereCount = 0;
AG_CONST kSpecPlaneCount = 1;
AG_CONST kSpecMaxDepth = 2;
AG_CONST kSpecSpp = 3;
AG_CONST kSpecFeatures = 4;  // a mask of kFeature* bits

// Features a scene may use. llvmpipe runs both sides of every branch across
// its SIMD lanes (it never skips a branch no lane takes), so the code of an
// absent feature costs as much as a used one; the pipeline is specialised with
// the scene's mask and the compiler drops the rest.
AG_CONST kFeatureDiffuse = 1u;
AG_CONST kFeatureMetal = 2u;
AG_CONST kFeatureFuzz = 4u;
AG_CONST kFeatureDielectric = 8u;
AG_CONST kFeatureAbsorption = 16u;
AG_CONST kFeatureChecker = 32u;
AG_CONST kFeatureSkyGradient = 64u;
AG_CONST kFeatureEmitter = 128u;
AG_CONST kFeatureAll = 255u;

// Material flags (Material.flags).
AG_CONST kMatChecker = 1u;   // diffuse albedo is a 3D checkerboard of albedo / albedo2
AG_CONST kMatEmissive = 2u;  // ends the path, adds emission, reflects nothing

// Sky kinds (FrameUniforms.sky_kind).
AG_CONST kSkyConstant = 0u;
AG_CONST kSkyGradient = 1u;  // mix(horizon, zenith, max(dir.y, 0))

struct Sphere {
  vec4 center_radius;  // xyz centre, w radius
  uint material;
  uint pad0, pad1, pad2;
};

struct Plane {
  vec4 normal_offset;  // xyz unit normal n, w offset d: points with dot(n, p) = d
  uint material;
  uint pad0, pad1, pad2;
};

// A material is a mixture of up to three lobes chosen at random by weight:
// diffuse (Lambertian), metal (mirror with fuzz) and dielectric (Fresnel).
struct Material {
  vec4 diffuse_albedo;   // rgb, a = diffuse lobe probability
  vec4 checker_albedo;   // rgb second checker colour, a = checker cell size
  vec4 metal_albedo;     // rgb, a = metal lobe probability
  vec4 absorption;       // rgb alpha per unit distance inside (1 = clear), a = dielectric lobe probability
  vec4 emission;         // rgb radiance of an emitter
  float ior;             // dielectric index of refraction (outside medium is vacuum, 1)
  float fuzz;            // metal roughness radius
  uint flags;
  uint pad0;
};

struct SceneUniforms {
  Sphere spheres[kMaxSpheres];
  Plane planes[kMaxPlanes];
  Material materials[kMaxMaterials];
};

struct FrameUniforms {
  vec4 cam_origin;       // xyz camera position
  vec4 cam_top_left;     // direction (unnormalised) to the image corner at pixel (0, 0), top-left
  vec4 cam_horizontal;   // spans the full image width
  vec4 cam_vertical;     // spans the full image height, pointing down the image
  vec4 sky_a;            // constant radiance, or horizon colour
  vec4 sky_b;            // zenith colour (gradient)
  uint width;
  uint height;
  uint frame;
  uint seed;
  uint sky_kind;
  float exposure;        // tonemap scale, 2^stops
  uint pad0, pad1;
};

#ifdef __cplusplus
static_assert(sizeof(Sphere) == 32);
static_assert(sizeof(Plane) == 32);
static_assert(sizeof(Material) == 96);
static_assert(sizeof(FrameUniforms) == 128);
static_assert(sizeof(SceneUniforms) <= 16384);
}  // namespace ag::gpu
#undef AG_CONST
#endif

#endif
