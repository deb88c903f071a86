// shared.h: the one header included by both C++ and GLSL. Structs, binding
// numbers, workgroup sizes and specialisation-constant ids live here so the two
// sides cannot drift. Layout: std430 (storage) / std140-compatible (uniform);
// every struct is built from vec4 and 4-byte scalars in multiples of 16 bytes,
// so both rules give the same offsets, and C++ static_asserts the sizes.
#ifndef AFTERGLOW_SHARED_H
#define AFTERGLOW_SHARED_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
#include <glm/glm.hpp>
namespace ag::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uvec4 = glm::uvec4;
using uint = uint32_t;
#define AG_CONST inline constexpr uint
#else
#define AG_CONST const uint
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#endif

// Workgroup size of the per-pixel stages. llvmpipe showed no difference between
// 8x8, 16x16 and 64x1, so a square tile keeps neighbouring rays coherent on GPUs.
AG_CONST kTileX = 8;
AG_CONST kTileY = 8;

// A frame's samples are traced in passes of at most this many loop iterations
// per invocation: llvmpipe gives each invocation a budget of 65535 loop
// iterations in all (its loop limiter) and silently stops looping beyond it,
// so 32768 samples of 8 segments in one dispatch came out dark. Half the
// budget leaves room for the other loops.
AG_CONST kLoopBudgetPerPass = 32768;

// Push constants of the raytrace stage: which pass of the frame's samples.
struct RaytracePass {
  uint first_sample;  // index of this pass's first sample
  uint pass;          // 0: write; later passes blend into the running mean
  uint row_stride;    // workgroup row r traces tile row (r * row_stride) % rows; 1 = in order
  uint pad0;
};

// Descriptor set 0 of the raytrace stage.
AG_CONST kRtBindingFrame = 0;     // uniform FrameUniforms
AG_CONST kRtBindingScene = 1;     // uniform SceneUniforms
// The raw colour: a storage buffer of vec4 per pixel, row by row (the pixel
// at x, y is element y * width + x): rgb the colour, a the first-hit distance
// of sample 0 (negative: the pixel has a specular chain, see below). It lives
// within the frame (raytrace to accumulate or tonemap), so a buffer, not an
// image: on lavapipe an image store is an indirect call that converts and
// writes lane by lane, about 20 ms for this store at 1280x720, a buffer store
// about 4 (docs/performance.md). The history, which lives across frames,
// stays in storage images.
AG_CONST kRtBindingColour = 2;    // storage buffer vec4[width * height], written (read from the second pass on)
AG_CONST kRtBindingTarget = 3;    // storage image rgba32f, written with kFeatureChain (see below)
AG_CONST kRtBindingChain = 4;     // storage image r32ui, written with kFeatureChain
AG_CONST kRtBindingRayCount = 5;  // storage buffer of kRayCount* uints, added to with kFeatureCountRays
AG_CONST kRtBindingGuide = 6;     // storage buffer uvec4[width * height], written with kFeatureGuide (see below)
AG_CONST kRayCountPath = 0u;      // path segments (the camera ray and every bounce)
AG_CONST kRayCountShadow = 1u;    // light sampling's shadow rays
AG_CONST kRayCountChain = 2u;     // rays of the specular chain (kFeatureChain)
AG_CONST kRayCounts = 3u;

// The specular chain of a pixel (primary surface replacement). For sample 0's
// camera ray the raytrace stage also follows the specular vertices
// deterministically (a perfect mirror reflects; a clear dielectric refracts,
// or reflects where Fresnel's F > 1/2 or under total internal reflection) to
// the first vertex Q that is not specular: a diffuse or glossy surface, a
// light, or the sky. The target image holds Q relative to the camera (the sky:
// the final direction) and, in w, the length of the whole path to Q (+inf for
// the sky). The chain image lists the specular objects passed, kChainBits a
// vertex, the first in the lowest bits: the object (sphere i: i + 1, plane j:
// kChainPlane + j) and whether it reflected (kChainReflect). 0: no specular
// vertex, Q is the first hit. The reprojection finds Q again from the old
// camera through the same chain (accumulate.comp). Only pixels with a chain
// write the two images (on lavapipe the two stores cost about 30 ms a 720p
// frame if every pixel makes them); the raw colour's distance says which: it
// is negated (-t, t > 0) where the pixel has a chain. read_back restores it.
AG_CONST kChainVertices = 3u;
AG_CONST kChainBits = 10u;
AG_CONST kChainObjectMask = 511u;   // the object code of one vertex
AG_CONST kChainPlane = 256u;        // plane j is kChainPlane + j
AG_CONST kChainReflect = 512u;      // this vertex reflected (mirror, TIR or F > 1/2)
AG_CONST kChainTooLong = 1u << 30;  // more than kChainVertices specular vertices: not reprojected
// A chain of one specular vertex on a mesh triangle (a mirror; a glass mesh's
// second face makes it too long): kChainMesh, the triangle (its index in the
// triangle BVH's leaf order) in the low bits and kChainMeshReflect. Replayed
// through the triangle's plane (chain.glsl), with its shading normal there.
// A vertex whose object has no code in kChainBits (a sphere past 255 of a
// large scene, a triangle after the first vertex) makes the chain kChainTooLong.
AG_CONST kChainMesh = 1u << 31;
AG_CONST kChainMeshReflect = 1u << 29;
AG_CONST kChainMeshIndex = (1u << 29) - 1u;

// The scene lives in a uniform buffer, not a storage buffer: llvmpipe reads a
// storage buffer lane by lane whenever some lanes are inactive (inside the
// divergent path loop, always), but reads a uniform at a uniform offset once
// for all lanes. Fixed maxima keep the block within the 16 KiB every device
// offers (maxUniformBufferRange).
AG_CONST kMaxSpheres = 128;
AG_CONST kMaxPlanes = 16;
AG_CONST kMaxMaterials = 64;
AG_CONST kMaxLights = 16;
// A scene's triangles when they are this few: in the block, every one tested
// by every ray (the Cornell box's 32: a BVH over them costs its node visits'
// gathers for no culling, every ray inside the box enters every node).
AG_CONST kMaxBlockTriangles = 64;

// The BVH: a 4-wide tree (BvhNode), collapsed from a binary one that is never
// deeper than kBvhMaxDepth; a leaf holds at most kBvhLeafSize spheres. Every
// wide node's interior children lie at least two binary levels below it, so
// the wide tree is at most kBvhMaxDepth / 2 nodes deep, and the traversal,
// which pushes at most three children a node, needs a stack of
// kBvhStackSize.
AG_CONST kBvhLeafSize = 4;
AG_CONST kBvhTriangleLeafSize = 8;  // the triangles' tree: a leaf of up to 8 (fewer node visits)
AG_CONST kBvhMaxDepth = 40;
AG_CONST kBvhWideDepth = kBvhMaxDepth / 2;
AG_CONST kBvhStackSize = 3 * kBvhWideDepth;

// Mesh triangles (scene/mesh_file.h) live in a large scene's buffers, in a BVH
// of their own (kPrimTriangle) beside the spheres' (kPrimSphere). A hit's
// object code (Hit.object in trace.glsl) for triangle k of the leaf order is
// kObjectTriangle | k (the chain's codes, kChain*, are made from these).
AG_CONST kPrimSphere = 0u;
AG_CONST kPrimTriangle = 1u;
AG_CONST kObjectTriangle = 1u << 31;
AG_CONST kObjectPlane = 1u << 30;  // plane j: kObjectPlane | j; sphere i: i + 1
AG_CONST kTriSmooth = 1u;  // Triangle.p1's w bits: the corners' normals differ (TriangleShading is read)

// Descriptor set 0 of the reprojection-accumulate stage.
AG_CONST kAcBindingFrame = 0;        // uniform FrameUniforms
AG_CONST kAcBindingColour = 1;       // storage buffer, this frame's raw colour and first-hit distance (kRtBindingColour), read
// The history's colour and its frames share one texel (rgb, a = frames), one
// store a pixel: on lavapipe every image access costs about 2.5 ms per
// 1280x720 pass. What each history pixel showed (the distance the paper's test
// compares, and the chain) needs no store of its own: it is the previous
// frame's raytrace output, double-buffered (raytrace writes one copy while
// accumulate reads the other as the history's).
AG_CONST kAcBindingHistIn = 2;       // rgba32f, the previous history: rgb accumulated colour, a frames in it, read
AG_CONST kAcBindingPrevColour = 3;   // storage buffer, the previous frame's raw colour (its distances), read
AG_CONST kAcBindingHistOut = 4;      // rgba32f, the new history (rgb colour, a frames), written
AG_CONST kAcBindingPrevTarget = 5;   // rgba32f, the previous frame's chain targets (w its tagged length), read
AG_CONST kAcBindingMask = 6;         // r32ui, kMask* bits, written
AG_CONST kAcBindingDebugColour = 7;  // rgba32f, reprojected history colour (frame dump only), written
AG_CONST kAcBindingDebugDist = 8;    // r32f, reprojected history distance (frame dump only), written
AG_CONST kAcBindingScene = 9;       // uniform SceneUniforms (the chain's objects)
AG_CONST kAcBindingTarget = 10;      // rgba32f, this frame's chain target Q and path length, read
AG_CONST kAcBindingChain = 11;       // r32ui, this frame's chain, read
AG_CONST kAcBindingPrevChain = 12;   // r32ui, the previous frame's chains, read
AG_CONST kAcBindingFastIn = 14;      // rgba32f, the short ("fast") history: rgb mean, a mean of Y^2 (YCoCg luma), read
AG_CONST kAcBindingFastOut = 15;     // rgba32f, the short history, written
AG_CONST kAcBindingDebugPos = 13;    // rgba32f, where the history was fetched: xy old image position, z solver iterations, w residual (frame dump only)

// Each accumulate invocation handles a row of pixels: lavapipe pays a fixed
// cost per invocation (about 11 ns per pixel per dispatch at one pixel each).
AG_CONST kAccumPixelsPerInvocation = 4;

// Specialisation constants of the accumulate pipeline.
AG_CONST kSpecAccumMode = 0;   // kAccumPlain or kAccumReproject
AG_CONST kSpecAccumDebug = 1;  // 1: also write the reprojected history (frame dump)
AG_CONST kSpecAccumMask = 2;   // 1: write the mask (on frames that read it back: the store costs ~5 ms at 720p)
AG_CONST kSpecAccumChain = 3;  // 1: the scene has specular chains and the variant reprojects them
AG_CONST kSpecAccumColour = 4; // kReprojClip | kReprojClamp | kReprojNeighbourhood bits: the colour tests compiled in

// A fraction of the pixels traced a frame (RenderSettings::trace_fraction):
// the divisor of FrameUniforms.trace_pattern. Half: a checkerboard whose
// colour alternates; a quarter: one pixel of every 2x2 block, the same one in
// every block, the four in an order drawn anew every 4 frames. Either way
// every pixel of a 2x2 block is traced within 4 frames (2 for half).
AG_CONST kTraceAll = 1u;
AG_CONST kTraceHalf = 2u;
AG_CONST kTraceQuarter = 4u;
// Debug (--debug-hang): FrameUniforms.trace_pattern's bit that makes this
// frame's raytrace dispatch loop for a very long time, to test the watchdog.
AG_CONST kTraceDebugHang = 1u << 16;

AG_CONST kAccumNone = 0u;       // the stage is not recorded
AG_CONST kAccumPlain = 1u;      // blend with the history at the same pixel
AG_CONST kAccumReproject = 2u;  // the paper's spatiotemporal reprojection

// Accept/reject mask bits.
AG_CONST kMaskAccepted = 1u;     // history was used
AG_CONST kMaskOffscreen = 2u;    // rejected: the point was outside the previous view (or behind it)
AG_CONST kMaskDistance = 4u;     // rejected: distance differs from the history distance
AG_CONST kMaskReset = 8u;        // rejected: no valid history (first frame, cut, resize)
AG_CONST kMaskNanReplaced = 16u; // this frame's sample was not finite and was replaced
AG_CONST kMaskChain = 32u;       // the pixel shows a specular chain and was reprojected through it
AG_CONST kMaskChainMismatch = 64u;  // rejected: the history at the old position shows another chain
AG_CONST kMaskSolveFailed = 128u;   // rejected: the old position through the chain was not found
AG_CONST kMaskPartial = 256u;       // with extra samples: only part of the footprint matched, and extra.comp tested the
                                    // history against the fresh samples (rejected unless kMaskAccepted is set too)
AG_CONST kMaskUntraced = 512u;      // with a trace fraction below 1: the pixel was not traced this frame
AG_CONST kMaskSpatial = 1024u;      // untraced and without history: the colour is the traced neighbours' (a spatial estimate)
// Bits 16-23: the extra samples the pixel got this frame (extra.comp), at most 255.
AG_CONST kMaskExtraShift = 16u;

// Reprojection variants (RenderSettings::reproject_flags; the pipelines are
// specialised with them: kSpecAccumChain, kSpecAccumColour): the paper's method is 0.
AG_CONST kReprojChain = 1u;  // reproject what a mirror or glass pixel shows, through its chain
AG_CONST kReprojClip = 2u;   // clip the history to the short history's mean +- gamma sigma (YCoCg)
AG_CONST kReprojClamp = 4u;  // clamp a new sample's luminance to k times the short history's
AG_CONST kReprojNeighbourhood = 8u;  // for comparison: clip to this frame's 3x3 neighbourhood mean +- gamma sigma
AG_CONST kReprojColourTests = 14u;   // the bits that need the short history or the neighbourhood

// The extra-sample stage (extra.comp): pixels whose history was rejected, or
// is short, get more samples in the frame they lost it. Accumulate appends
// such pixels to a list in one buffer (the header, then entries[]), with the
// samples each wants; the stage is dispatched indirectly from the header, one
// invocation an entry, and blends its samples into the history accumulate
// wrote. The budget is shared in proportion: every pixel gets
// want * min(1, budget / demand), dithered, so the result does not depend on
// the order of the list (which the atomics make arbitrary).
struct ExtraListHeader {
  uint groups_x, groups_y, groups_z;  // vkCmdDispatchIndirect's arguments (groups of kExtraGroupSize)
  uint count;                         // entries appended
  uint demand;                        // the samples they want, in all
  uint pad0, pad1, pad2;
};
AG_CONST kExtraGroupSize = 64u;
// An entry of the list: x the pixel index, y the samples wanted (bit 31: a
// partial history to test, kExtraPartial), z and w that history's colour and
// frames (packHalf2x16: z r g, w b count).
AG_CONST kExtraPartial = 0x80000000u;
AG_CONST kExtraSampleBase = 0x80000000u;  // extra sample j of a pixel is sample kExtraSampleBase + j (its own random numbers)
// Descriptor set 0 of the extra-sample stage; kRtBindingFrame, kRtBindingScene
// and kRtBindingRayCount as in the raytrace stage.
AG_CONST kExBindingList = 2;      // storage buffer: ExtraListHeader, then uvec4 entries (kExtraEntry*)
AG_CONST kExBindingHistory = 3;   // rgba32f, this frame's history, colour and frames (accumulate's output), read and written
AG_CONST kExBindingMask = 4;      // r32ui, the mask: the extra samples in bits kMaskExtraShift.., read and written
AG_CONST kExBindingLdr = 6;       // rgba8, the displayed image, rewritten at the pixels it adds to where display.x is 1
// Accumulate's binding of the list, and its switch.
AG_CONST kAcBindingExtraList = 16;   // storage buffer, the extra-sample list (kSpecAccumExtra), appended to
AG_CONST kSpecAccumExtra = 5;        // 1: append pixels that lost or lack history to the extra-sample list
AG_CONST kSpecAccumLargeScene = 6;   // 1: the scene in buffers with a BVH (kFeatureBvh), for the chain solve
AG_CONST kSpecAccumDenoise = 7;      // 1: also accumulate the denoise stage's albedo and luma moment (kAcBindingFeatures*)
AG_CONST kAcBindingGuide = 17;       // storage buffer, this frame's guide (kRtBindingGuide), read with kSpecAccumDenoise
AG_CONST kAcBindingFeaturesIn = 18;  // rgba32f, the history's albedo (rgb) and mean luma^2 (a), read
AG_CONST kAcBindingFeaturesOut = 19; // rgba32f, the same, written
AG_CONST kAcBindingLdr = 20;         // rgba8, the displayed image, written where FrameUniforms.display.x is 1

// The denoise stage (denoise_stage.h, shaders/denoise_*.comp): spatiotemporal
// variance-guided filtering (SVGF, Schied et al. 2017) of the accumulated
// colour, on illumination (colour / albedo). The raytrace stage writes, for
// sample 0, the guide of what the pixel shows (kRtBindingGuide: for a pixel
// with a specular chain the chain's end point Q, see kChain*): one uvec4, x y
// the albedo (packHalf2x16: r g, b and 0), z the normal (octahedral,
// packSnorm2x16), w the depth (the path's length to what it shows, +inf for
// the sky). Accumulate blends the albedo and the luma's second moment into the
// history beside the colour, with the same weights. The passes, each a
// dispatch with a barrier after it: prepare (demodulate, variance from the
// moments, depth gradient), variance (a spatial estimate where the history is
// short, the firefly clamp), then kDenoiseMaxPasses at most a-trous passes of
// step 1, 2, 4, ...; the last multiplies the albedo back. Frame-local data
// lives in buffers read through their addresses (llvmpipe gathers such a load
// in one instruction; an image store costs it about 5x a buffer store).
AG_CONST kDenoiseOff = 0u;
AG_CONST kDenoiseSvgf = 1u;
AG_CONST kDenoiseMaxPasses = 8u;
AG_CONST kDenoisePixelsPerInvocation = 4u;  // a row of pixels an invocation, as accumulate
// Push constants of every denoise pass: the buffers' addresses (low, high 32 bits).
struct DenoisePass {
  uvec4 guide_aux;       // xy the guide (kRtBindingGuide), zw the per-pixel aux (DenoiseAux), full resolution
  uvec4 src_dst;         // xy the illumination read, zw the illumination written (vec4: rgb, a variance),
                         // on the pass's grid
  uvec4 denoised;        // xy the output: rgb the denoised colour (last pass), a the variance (variance pass);
                         // zw the geometry (vec4: xyz the guide's normal, w its depth, unpacked by prepare)
  uvec4 grid;            // the a-trous passes' geometry (xy) and aux (zw): those above, or at half
                         // resolution the coarse ones the down pass writes
  uvec4 half_res;        // at half resolution, for the up pass: xy the coarse illumination the a-trous
                         // passes started from (the down pass's), zw the full one (the variance pass's)
  uint step;             // the a-trous step, 1 << pass
  uint pass;             // the a-trous pass
  uint width, height;    // the pass's grid: the image, or the coarse grid (down and the a-trous passes)
  vec4 params;           // x sigma_luma, y sigma_normal (exponent), z sigma_depth, w the firefly clamp's k (0: off)
};
// At half resolution (RenderSettings::denoise_half) the a-trous passes filter
// a grid of 2x2 blocks: the down pass averages each block's pixels that lie on
// the surface of its nearest one, and the up pass brings the filtered
// illumination back to every pixel (docs/denoise.md).
// Per pixel, written by prepare: x the depth gradient (packHalf2x16: depth per
// pixel in x and y), y z the albedo the colour was divided by (packHalf2x16:
// r g, b and the history's length in frames).
// Descriptor set 0 of the denoise passes.
AG_CONST kDnBindingFrame = 0;      // uniform FrameUniforms
AG_CONST kDnBindingHistory = 1;    // rgba32f, this frame's history, rgb accumulated colour and a its frames, read by
                                   // prepare; its rgb written by the first a-trous pass with kSpecDnFeedback
AG_CONST kDnBindingFeatures = 2;   // rgba32f, the history's albedo and luma moment (kAcBindingFeaturesOut), read
AG_CONST kDnBindingLdr = 3;        // rgba8, the displayed image, written by the last a-trous pass with kSpecDnTonemap
AG_CONST kSpecDnLast = 0;          // a-trous: 1 for the last pass (multiplies the albedo back, writes the output)
AG_CONST kSpecDnFeedback = 1;      // a-trous: 1 where the first pass's output replaces the colour history
AG_CONST kSpecDnTonemap = 2;       // a-trous, last pass, or the up pass: 1 to tonemap the output into kDnBindingLdr
                                   // (no tonemap dispatch)

// Descriptor set 0 of the tonemap stage.
AG_CONST kTmBindingFrame = 0;     // uniform FrameUniforms
AG_CONST kTmBindingInput = 1;     // storage image rgba32f, read (the accumulated colour)
AG_CONST kTmBindingOutput = 2;    // storage image rgba8, written
AG_CONST kTmBindingRaw = 3;       // storage buffer, the raw colour (kRtBindingColour), read without accumulation
AG_CONST kSpecTmFromRaw = 0;      // 1: tonemap the raw colour buffer instead of the input image
AG_CONST kTonemapPixelsPerInvocation = 4;  // a row of pixels an invocation, as accumulate

// Specialisation constants of the raytrace pipeline. Scene sizes become
// compile-time constants so llvmpipe can unroll the intersection loops.
AG_CONST kSpecSphereCount = 0;
AG_CONST kSpecPlaneCount = 1;
AG_CONST kSpecMaxDepth = 2;
AG_CONST kSpecSpp = 3;
AG_CONST kSpecFeatures = 4;  // a mask of kFeature* bits
AG_CONST kSpecLightCount = 5;
// 1: the raytrace pipeline's geometry pass (trace fraction below 1): the
// pixels not traced this frame get sample 0's first hit, chain and guide (no
// colour), so that the accumulate stage reprojects them like traced ones.
AG_CONST kSpecGeometryOnly = 6;
// The triangles in the uniform block (SceneUniforms.triangles), tested by an
// unrolled loop, for a scene of at most kMaxBlockTriangles (0: in their BVH).
AG_CONST kSpecBlockTriangles = 7;

// Features a scene may use. llvmpipe runs both sides of every branch some lane
// takes for all its SIMD lanes (Mesa 22.3: of every branch), so the code of an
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
// A debug switch, not a scene feature (outside kFeatureAll): raytrace writes
// NaN and +Inf samples at a fixed pattern of pixels, for the stability tests.
AG_CONST kFeatureInjectNonFinite = 256u;
// A setting, not a scene feature: next-event estimation (light sampling with
// multiple importance sampling) at diffuse vertices; off is the paper's tracer.
AG_CONST kFeatureLightSampling = 512u;
// A setting: raytrace also writes the specular chain of sample 0 (the target
// and chain images), for the reprojection through mirrors and glass.
AG_CONST kFeatureChain = 1024u;
// A measurement switch: raytrace counts the rays it casts (kRtBindingRayCount),
// for segments per second against the FMA ceiling. Never in a timed frame.
AG_CONST kFeatureCountRays = 2048u;
// The scene's layout, not a feature: spheres, materials and lights in buffers
// read through their addresses (SceneAddresses) and the spheres in a BVH, for scenes past the
// uniform block's maxima or past the measured switch point (RenderSettings::bvh).
AG_CONST kFeatureBvh = 4096u;
// A setting: raytrace also writes the denoise stage's guide (kRtBindingGuide).
AG_CONST kFeatureGuide = 8192u;
// The scene has mesh triangles (in a large scene's buffers, kFeatureBvh).
AG_CONST kFeatureMesh = 16384u;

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
  uint light;            // an emitter's: the light it is (every light has an emissive material of its own)
};

// A light, for light sampling: a sphere (it is also one of the spheres), or
// a mesh object's emissive triangles (kLightMesh: its Emitter entries
// first .. first + count - 1, chosen by area, then a point uniform on the
// triangle; center_radius.w their total area).
AG_CONST kLightSphere = 0u;
AG_CONST kLightMesh = 1u;
struct Light {
  vec4 center_radius;
  vec4 radiance_prob;  // rgb emitted radiance, a = probability of choosing it (by power)
  uint material;       // its emissive material, its own: a shadow ray or a path reaching it hits this material
  uint kind;           // kLightSphere or kLightMesh
  uint first, count;   // kLightMesh: its triangles in the Emitter array
  float cdf;           // the probabilities summed in light order up to and including this one (float sums)
  uint pad0, pad1, pad2;
};

// A triangle of a mesh light: its corner p0 and edges e1 = p1 - p0, e2 = p2 -
// p0 (the front face is the side of cross(e1, e2)); p0_cdf.w the light's
// cumulative area fraction up to and including this triangle.
struct Emitter {
  vec4 p0_cdf;
  vec4 e1, e2;
};

// A mesh triangle: its corners, p0.w the material (uint bits), p1.w flags
// (kTriSmooth); its shading normals, read only for the nearest hit, apart.
struct Triangle {
  vec4 p0, p1, p2;
};
struct TriangleShading {
  uvec4 normals;  // xyz the corners' normals (octahedral, packSnorm2x16), w 0
};

// A node of the 4-wide BVH: its four children's boxes, one child a byte of
// each word (so a ray tests the four in vector operations), and the children
// as the traversal carries them, first << 4 | count: count 0 an interior node,
// first its index; else a leaf of count primitives from first (first stays
// below 2^28: at most 2^25 primitives and fewer nodes). A slot with no child
// has child 0 (the root, no node's child), and no ray enters it. Node 0 is the
// root.
// The boxes are compressed (Ylitie, Karras and Laine, "Efficient incoherent
// ray traversal on GPUs through compressed wide BVHs", 2017): coordinate c of
// a child's corner is origin_c + q * 2^(e_c - 127), q the corner's byte, e_c
// byte c of origin.w, rounded outward when built so that the box as decoded
// contains the child's (engine/scene/bvh.cpp; q * 2^e is exact, so the decode
// rounds once, alike on the CPU and the device). 14 words a node, where float
// boxes took 28: on llvmpipe every word of a node a ray reads is a gather.
struct BvhNode {
  uvec4 origin;  // xyz: the float bits of the node's box's minimum corner; w: the exponents e_x | e_y << 8 | e_z << 16
  uvec4 q_xy;    // the children's bytes (child i in bits 8i..8i+7): x lo_x, y hi_x, z lo_y, w hi_y
  uvec4 q_z;     // x lo_z, y hi_z; zw 0
  uvec4 child;
};

// Where a large scene's buffers are (their device addresses, low and high
// 32 bits): the shaders read them through these (scene_access.glsl), not
// through descriptors. Zero for a small scene.
struct SceneAddresses {
  uvec4 spheres_materials;   // xy the Sphere array, zw the Material array
  uvec4 lights_bvh;          // xy the Light array, zw the BvhNode array
  uvec4 triangles_shading;   // xy the Triangle array, zw the TriangleShading array
  uvec4 triangle_bvh_emitters;  // xy the triangles' BvhNode array, zw the Emitter array
};

struct SceneUniforms {
  Sphere spheres[kMaxSpheres];
  Plane planes[kMaxPlanes];
  Material materials[kMaxMaterials];
  Light lights[kMaxLights];
  SceneAddresses addresses;
  Triangle triangles[kMaxBlockTriangles];  // a scene of few triangles (kSpecBlockTriangles), in scene order
  // The box around each BVH's root (kPrimSphere's lo, hi, kPrimTriangle's lo,
  // hi), read once for all lanes: a ray that misses it skips the tree, as most
  // rays do in a scene with one small mesh.
  vec4 tree_bounds[4];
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
  uint history_valid;    // 0: first frame, cut or resize: every pixel takes the new sample alone
  uint camera_still;     // 1: same pose as the previous frame (alpha auto: exact running mean)
  // Reprojection (camera-relative matrices, see camera.h view_projection).
  mat4 inv_view_proj;    // this frame's, camera-relative
  mat4 prev_view_proj;   // the previous frame's, camera-relative
  vec4 cam_delta;        // xyz: this camera's position minus the previous one's (computed in double)
  float alpha;           // blend weight of the new sample; 0 = auto
  float alpha_floor;     // auto: the smallest weight while the camera moves
  float reject_threshold;// relative distance difference beyond which history is rejected
  // Which pixels the raytrace stage traces this frame (kTrace*, trace_pattern.glsl):
  // bits 0-7 the divisor (1 every pixel, 2 half, 4 a quarter), bits 8-15 the frame's phase,
  // bit 16 kTraceDebugHang.
  uint trace_pattern;
  // Sample 0 of every pixel sits at the same offset inside its pixel this
  // frame (a low-discrepancy sequence over frames): the distance image then
  // belongs to known positions, so the reprojection rebuilds exactly the
  // traced point and compares it with the old frame's exact sample positions.
  vec4 jitter;           // xy: this frame's offset in [0, 1)^2, zw: the previous frame's
  // The previous frame's camera rays (as cam_top_left etc.), for the chain solve.
  vec4 prev_cam_top_left;
  vec4 prev_cam_horizontal;
  vec4 prev_cam_vertical;
  // The colour tests: x gamma (clip box half-width in sigmas), y k (firefly
  // clamp), z the short history's blend weight, w the age (frames) from which
  // the short history's statistics are trusted.
  vec4 colour_test;
  // Extra samples for pixels that lost their history (extra.comp): x the most
  // a pixel gets this frame (0: none), y this frame's budget of extra samples
  // in all, z the frame's samples per pixel.
  uvec4 extra;
  // x: 1 when the tonemap is fused into accumulate and the extra stage (with
  // accumulation, a shown image and no denoise stage this frame): they also
  // write the displayed rgba8 image of the history they write, and no tonemap
  // dispatch is recorded. yzw 0.
  uvec4 display;
};

#ifdef __cplusplus
static_assert(sizeof(RaytracePass) == 16);
static_assert(sizeof(ExtraListHeader) == 32);
static_assert(sizeof(DenoisePass) == 112);
static_assert(sizeof(Sphere) == 32);
static_assert(sizeof(BvhNode) == 64);
static_assert(sizeof(SceneAddresses) == 64);
static_assert(sizeof(Emitter) == 48);
static_assert(sizeof(Triangle) == 48);
static_assert(offsetof(SceneUniforms, addresses) % 16 == 0);  // std140: a struct starts on 16 bytes
static_assert(sizeof(Plane) == 32);
static_assert(sizeof(Material) == 96);
static_assert(sizeof(FrameUniforms) == 128 + 17 * 16);
static_assert(sizeof(Light) == 64);
static_assert(sizeof(SceneUniforms) <= 16384);
}  // namespace ag::gpu
#undef AG_CONST
#endif

#endif
