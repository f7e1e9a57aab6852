//! ashlight: a headless, physically based Vulkan compute path tracer.
//!
//! Pipeline: glTF → [`scene::Scene`] (world-space triangles) → [`bvh::SceneBvh`] (obvhs CWBVH) →
//! [`gpu_scene::GpuScene`] (device buffers, feature set) → [`integrator::PathTracer`] (the megakernel,
//! specialised per scene) → [`output::Image`] (EXR/PNG).

pub mod bench;
pub mod bsdf_tables;
pub mod bvh;
pub mod checkpoint;
pub mod compare;
pub mod converge;
pub mod env_map;
pub mod gpu_scene;
pub mod gpu_types;
pub mod inline_scene;
pub mod integrator;
pub mod light_bvh;
pub mod lights;
pub mod metrics;
pub mod output;
pub mod profile;
pub mod scene;
pub mod shaders;
pub mod test_kernels;
pub mod vk;
