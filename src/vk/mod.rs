//! Vulkan host layer: context, buffers, compute pipelines, acceleration structures (ray queries). RAII wrappers; children hold an `Arc<Context>`.
pub mod accel;
pub mod buffer;
pub mod context;
pub mod pipeline;

pub use accel::SceneAccel;
pub use buffer::{Buffer, BufferKind};
pub use context::{list_devices, Context, ContextDesc, DeviceInfo, TexelAccess, INLINE_TRIANGLES_LIMIT};
pub use pipeline::{ComputePipeline, TimestampPool};
