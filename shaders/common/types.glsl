// SPDX-License-Identifier: MIT OR Apache-2.0
// Role: GPU struct layouts, binding numbers and constants shared by every entry point.
//
// Keep in sync with src/gpu_types.rs (one #[repr(C)] Rust struct per GLSL struct, with size asserts).
// Layout is std430 with every struct made of 16-byte vectors, so std430 and the C layout agree without
// needing VK_EXT_scalar_block_layout: the same SPIR-V runs on any Vulkan 1.2 device.
#ifndef COMMON_TYPES_GLSL
#define COMMON_TYPES_GLSL

#define PI 3.14159265358979323846
#define INV_PI 0.31830988618379067154
#define FLOAT_INF uintBitsToFloat(0x7f800000u)
#define ONE_MINUS_EPSILON_F 0.99999994  // the largest float below 1
#define INVALID_INDEX 0xffffffffu

// Descriptor bindings (set 0). Keep in sync with src/gpu_types.rs::binding.
#define BINDING_GLOBALS 0
#define BINDING_BVH_NODES 1
#define BINDING_TRI_VERTS 2
#define BINDING_TRI_NORMALS 3
#define BINDING_MATERIALS 4
#define BINDING_EMITTERS 5
#define BINDING_ACCUM 6
#define BINDING_STATS 7
#define BINDING_AOV 10
#define BINDING_TRI_LIGHT_PMF 11
#define BINDING_TEXTURES 12
#define BINDING_TEXELS 13
#define BINDING_TRI_UVS 14
#define BINDING_TRI_TANGENTS 15
#define BINDING_COAT_ALBEDO 16
#define BINDING_PROFILE 17  // `ashlight profile` only (PROFILE_STAGES)
#define BINDING_TLAS 31     // the ray-query traversal only (FEATURE_RAY_QUERY)
#define BINDING_PUNCTUAL_LIGHTS 18
#define BINDING_MEDIA 19    // FEATURE_MEDIA: the media table (media/tracking.glsl)
#define BINDING_ENV_TEXELS 20
#define BINDING_ENV_ALIAS 21
#define BINDING_LIGHT_BVH_NODES 22  // --light-sampler bvh only (LIGHT_SAMPLER_BVH)
#define BINDING_TRI_LIGHT_TRAIL 23  // --light-sampler bvh with MIS
#define BINDING_GRID_HEADERS 24  // FEATURE_MEDIA_GRID: density grids (media/grid.glsl)
#define BINDING_GRID_VALUES 25
// Test entry points only.
#define BINDING_TEST_IN 8
#define BINDING_TEST_OUT 9

// Device counters (uint each), zeroed before every dispatch and summed on the host in 64 bits.
#define STAT_CAMERA_RAYS 0
#define STAT_EXTENSION_RAYS 1
#define STAT_SHADOW_RAYS 2
#define STAT_TRAVERSAL_CAPPED 3
#define STAT_NONFINITE_SAMPLES 4
#define STAT_MEDIA_CAPPED 5         // FEATURE_MEDIA: medium stack overflows and media loops at their bound
#define STAT_LOOPS_CUT 6            // with LOOP_LIMIT_GUARD: invocations whose loops the driver cut short
#define STAT_COUNT 8

// Auxiliary layers (FEATURE_AOV): AOV_STRIDE vec4 per pixel, running sums over samples:
//   [0, AOV_BOUNCE_BINS)  radiance by number of bounces: 0 (emitters seen directly), 1 (direct light),
//                         2, 3, and 4 or more; their sum is the beauty image
//   AOV_ALBEDO            rgb: first-hit albedo, w: first-hit distance along the camera ray
//   AOV_NORMAL            xyz: first-hit shading normal (world), w: number of samples whose camera ray hit
//   AOV_SECOND_MOMENT     rgb: sum of the squared sample radiance (for the variance of the mean)
#define AOV_BOUNCE_BINS 5
#define AOV_ALBEDO 5
#define AOV_NORMAL 6
#define AOV_SECOND_MOMENT 7
#define AOV_STRIDE 8

// Hard cap on BVH traversal iterations per ray: lavapipe has no watchdog, so an unbounded loop would
// hang the process. A ray that hits the cap is counted in STAT_TRAVERSAL_CAPPED and treated as a miss.
#define MAX_TRAVERSAL_STEPS 65536u

// Lavapipe (Mesa's llvmpipe) ends every loop of an invocation once the invocation's SIMD group has run
// 65535 loop iterations in all (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS, one budget shared by every
// loop), silently: paths are cut and the image is biased (measured: a 16x16 render of 2048 spp in one
// dispatch came out 18 % too dark). On that driver the host keeps dispatches small (src/integrator.rs)
// and compiles LOOP_LIMIT_GUARD: a final loop that detects a budget already spent, so a cut dispatch
// is an error. (Counting every loop iteration to size dispatches exactly cost 25 % of the time on a
// 144k-triangle scene for 1.5 % more instructions: a loop-carried counter through every loop.)
#define BVH_STACK_SIZE 32

struct Globals {
    vec4 cam_origin;   // xyz: pinhole position (world)
    vec4 cam_right;    // xyz: camera right * tan(half horizontal fov)
    vec4 cam_up;       // xyz: camera up * tan(half vertical fov)
    vec4 cam_forward;  // xyz: unit view direction
    vec4 background;   // rgb: constant environment radiance
    uvec4 dims;        // width, height, max_depth (segments incl. camera ray), rr_depth
    uvec4 params;      // seed, emitter count, triangle count, workgroup-to-tile strides (x | y << 16)
    vec4 scene;        // x: largest extent of the scene bounds (scales ray offsets), yzw unused
    uvec4 bvh_root[5]; // a copy of the CWBVH root node (node 0), read at uniform offsets
    vec4 env;          // environment: x radiance scale, y cos(rotation), z sin(rotation),
                       // w probability of choosing it over the emitter table (lights/environment.glsl)
    uvec4 env_dims;    // environment map width, height; z: 1 if hidden from camera rays; w unused
};

struct Material {
    vec4 base_color;  // rgb: glTF baseColorFactor (diffuse albedo, metal F0, glass tint)
    vec4 emission;    // rgb: emitted radiance (emissiveFactor * emissive_strength), front side only;
                      // w: KHR_materials_transmission factor
    vec4 params;      // x metallic, y roughness, z flags (uint bits), w index of refraction
    vec4 tex;         // texture index per slot (uint bits; INVALID_INDEX: none): x baseColor,
                      // y metallicRoughness, z emissive, w normal
    vec4 tex_xform[8];// KHR_texture_transform rows of slot k: u' = dot(tex_xform[2k].xyz, vec3(uv, 1)),
                      // v' = dot(tex_xform[2k + 1].xyz, vec3(uv, 1))
    vec4 volume;      // rgb: absorption coefficient inside (KHR_materials_volume), w: normal scale
    vec4 specular;    // KHR_materials_specular: rgb specularColorFactor, w specularFactor (the weight of
                      // the dielectric coat over the diffuse; 0: Lambertian base)
};
#define MATERIAL_TEXELS 14u  // vec4s per Material (its texels in the material buffer)
#define MATERIAL_FLAG_DOUBLE_SIDED 1u
#define MATERIAL_FLAG_THIN_WALLED 2u  // transmission without KHR_materials_volume (glTF: thin-walled)

// One entry of the alias table over emissive triangles (Walker/Vose), chosen with probability
// proportional to emitted power.
struct Emitter {
    float q;       // probability of keeping this slot rather than jumping to `alias`
    uint alias;    // the other slot's index
    uint tri;      // triangle index (BVH order)
    float pmf;     // probability that this emitter is chosen (for the pdf)
};
#ifdef FEATURE_PUNCTUAL_LIGHTS
// With punctual lights the table holds them too: `tri`'s top two bits are the kind, the rest the
// triangle index or the index into the punctual light buffer (src/gpu_types.rs EMITTER_KIND_*).
#define EMITTER_KIND_SHIFT 30u
#define EMITTER_KIND_TRIANGLE 0u
#define EMITTER_KIND_POINT 1u
#define EMITTER_KIND_SPOT 2u
#define EMITTER_KIND_DIRECTIONAL 3u
uint emitter_kind(Emitter e) { return e.tri >> EMITTER_KIND_SHIFT; }
uint emitter_index(Emitter e) { return e.tri & ((1u << EMITTER_KIND_SHIFT) - 1u); }

// One KHR_lights_punctual light (src/gpu_types.rs GpuPunctualLight), 3 RGBA32UI texels.
struct PunctualLight {
    vec3 position;      // world position (point, spot)
    float inv_range;    // 1 / range (0: no range)
    vec3 direction;     // unit direction the light travels: the node's world -Z (spot axis, directional)
    float angle_scale;  // spot: 1 / (cos_inner - cos_outer) (FLT_MAX for inner == outer: a hard edge)
    vec3 intensity;     // colour x intensity: W/sr (point, spot) or W/m^2 (directional)
    float cos_outer;    // spot: cos(outerConeAngle)
};
#endif

#endif
