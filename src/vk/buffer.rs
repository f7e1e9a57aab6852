//! Buffers, all allocated through gpu-allocator, freed on drop. Device-local buffers are filled by a
//! staging upload and read by a staging readback.
//!
//! A buffer knows how shaders read it ([`BufferKind`]), so a pipeline binds it with the right
//! descriptor type. The read-only scene data (BVH nodes, triangles, materials, emitters, textures) are
//! texel buffers, read through a view as the context's [`TexelAccess`] says (uniform texel buffers with
//! `texelFetch`, or `readonly` storage texel buffers with `imageLoad`): CPU drivers vectorise both at
//! per-lane indices into gathers, where a storage-buffer load at a per-lane offset becomes a loop over
//! the lanes (Mesa's gallivm), and a texel buffer may address up to maxTexelBufferElements texels
//! (2^27 on lavapipe and most GPUs: 2 GiB of RGBA32), past the 128 MiB of one storage binding.

use std::sync::Arc;

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::{Context, TexelAccess};

/// How shaders read a buffer: the descriptor type it is bound with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BufferKind {
    /// A storage buffer (read-write data: accumulation, counters, test input and output).
    Storage,
    /// A uniform buffer (small, read at uniform offsets: the per-render globals).
    Uniform,
    /// A texel buffer of 32-bit texels with 1, 2 or 4 channels (unsigned, so that the shader converts
    /// float data with uintBitsToFloat and every bit pattern arrives exactly; or R32 SFLOAT), bound as
    /// a uniform or a storage texel buffer.
    Texels(vk::Format, TexelAccess),
    /// The storage of a top-level acceleration structure, bound as that structure (ray queries).
    AccelerationStructure(vk::AccelerationStructureKHR),
    /// Staging memory, never bound.
    Staging,
}

pub struct Buffer {
    ctx: Arc<Context>,
    pub raw: vk::Buffer,
    pub size: u64,
    pub name: String,
    pub kind: BufferKind,
    allocation: Option<Allocation>,
}

/// Bytes per texel of the texel formats scene buffers use.
pub fn texel_bytes(format: vk::Format) -> u64 {
    match format {
        vk::Format::R32_UINT | vk::Format::R32_SFLOAT => 4,
        vk::Format::R32G32_UINT => 8,
        vk::Format::R32G32B32A32_UINT => 16,
        _ => unreachable!("texel buffers use R32 UINT or SFLOAT, R32G32 or R32G32B32A32 UINT"),
    }
}

impl Buffer {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let size = size.max(16);
        let kind = if usage.contains(vk::BufferUsageFlags::STORAGE_BUFFER) {
            BufferKind::Storage
        } else if usage.contains(vk::BufferUsageFlags::UNIFORM_BUFFER) {
            BufferKind::Uniform
        } else {
            BufferKind::Staging
        };
        if kind == BufferKind::Uniform && size > ctx.limits.max_uniform_buffer_range {
            bail!(
                "buffer '{name}' needs {size} bytes, more than this device's largest uniform buffer binding ({} bytes on {})",
                ctx.limits.max_uniform_buffer_range,
                ctx.info.name
            );
        }
        if kind == BufferKind::Storage && size > ctx.limits.max_storage_buffer_range {
            bail!(
                "buffer '{name}' needs {} MiB, more than this device's largest storage buffer binding ({} MiB, maxStorageBufferRange on {})",
                size.div_ceil(1 << 20),
                ctx.limits.max_storage_buffer_range >> 20,
                ctx.info.name
            );
        }
        let device = &ctx.device;
        let info = vk::BufferCreateInfo::default().size(size).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        let raw = unsafe { device.create_buffer(&info, None) }.with_context(|| format!("vkCreateBuffer '{name}'"))?;
        let requirements = unsafe { device.get_buffer_memory_requirements(raw) };
        let allocation = ctx.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.destroy_buffer(raw, None) };
                bail!("cannot allocate {size} bytes for buffer '{name}': {e}");
            }
        };
        if let Err(e) = unsafe { device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) } {
            let _ = ctx.allocator().free(allocation);
            unsafe { device.destroy_buffer(raw, None) };
            bail!("vkBindBufferMemory '{name}': {e}");
        }
        Ok(Buffer { ctx: ctx.clone(), raw, size, name: name.to_string(), kind, allocation: Some(allocation) })
    }

    /// A device-local texel buffer holding `data` as texels of `format` (R32_UINT, R32_SFLOAT,
    /// R32G32_UINT or R32G32B32A32_UINT), read as the context's [`TexelAccess`] says. Refused with a
    /// clear error past maxTexelBufferElements.
    pub fn texels_with_data(ctx: &Arc<Context>, name: &str, data: &[u8], format: vk::Format) -> Result<Buffer> {
        Buffer::texels_with_access(ctx, name, data, format, ctx.limits.texel_access)
    }

    /// [`Buffer::texels_with_data`] read with the given access (the load microbenchmarks time both).
    pub fn texels_with_access(
        ctx: &Arc<Context>,
        name: &str,
        data: &[u8],
        format: vk::Format,
        access: TexelAccess,
    ) -> Result<Buffer> {
        let texel = texel_bytes(format);
        let elements = (data.len() as u64).div_ceil(texel);
        if elements > ctx.limits.max_texel_buffer_elements {
            bail!(
                "buffer '{name}' needs {elements} texels ({} MiB), more than this device's largest texel buffer ({} texels, maxTexelBufferElements on {})",
                (data.len() as u64).div_ceil(1 << 20),
                ctx.limits.max_texel_buffer_elements,
                ctx.info.name
            );
        }
        // (Buffer::new rounds the size up to 16 bytes, at least one texel of any format used.)
        let usage = access.buffer_usage() | vk::BufferUsageFlags::TRANSFER_SRC;
        let mut buf = Buffer::device_local_with_data(ctx, name, data, usage)?;
        buf.kind = BufferKind::Texels(format, access);
        Ok(buf)
    }

    /// A device-local uniform buffer holding `data` (at most maxUniformBufferRange bytes).
    pub fn uniform_with_data(ctx: &Arc<Context>, name: &str, data: &[u8]) -> Result<Buffer> {
        Buffer::device_local_with_data(ctx, name, data, vk::BufferUsageFlags::UNIFORM_BUFFER)
    }

    /// A device-local storage buffer holding `data` (uploaded through a staging buffer).
    pub fn storage_with_data(ctx: &Arc<Context>, name: &str, data: &[u8]) -> Result<Buffer> {
        Buffer::device_local_with_data(
            ctx,
            name,
            data,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
        )
    }

    /// A device-local buffer of `usage` (plus TRANSFER_DST) filled with `data` through a staging buffer.
    fn device_local_with_data(
        ctx: &Arc<Context>,
        name: &str,
        data: &[u8],
        usage: vk::BufferUsageFlags,
    ) -> Result<Buffer> {
        let buf = Buffer::new(
            ctx,
            name,
            data.len() as u64,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        buf.upload(data)?;
        Ok(buf)
    }

    /// A device-local storage buffer of `size` bytes, zero-filled.
    pub fn storage_zeroed(ctx: &Arc<Context>, name: &str, size: u64) -> Result<Buffer> {
        let buf = Buffer::new(
            ctx,
            name,
            size,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST
                | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        ctx.one_shot(|cmd| unsafe { ctx.device.cmd_fill_buffer(cmd, buf.raw, 0, vk::WHOLE_SIZE, 0) })?;
        Ok(buf)
    }

    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation.as_ref().and_then(|a| a.mapped_slice())
    }

    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        self.allocation.as_mut().and_then(|a| a.mapped_slice_mut())
    }

    /// Copy `data` to the start of this buffer through a host-visible staging buffer.
    pub fn upload(&self, data: &[u8]) -> Result<()> {
        if data.is_empty() {
            return Ok(());
        }
        let mut staging = Buffer::new(
            &self.ctx,
            &format!("{} (staging)", self.name),
            data.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        staging.mapped_mut().ok_or_else(|| anyhow!("staging buffer is not host visible"))?[..data.len()]
            .copy_from_slice(data);
        let region = [vk::BufferCopy::default().size(data.len() as u64)];
        self.ctx.one_shot(|cmd| unsafe { self.ctx.device.cmd_copy_buffer(cmd, staging.raw, self.raw, &region) })
    }

    /// Read the first `len` bytes back to the host. The caller has waited for all writes (one_shot
    /// and submit_and_wait block until the queue is done).
    pub fn read_back(&self, len: u64) -> Result<Vec<u8>> {
        let staging = Buffer::new(
            &self.ctx,
            &format!("{} (readback)", self.name),
            len,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let region = [vk::BufferCopy::default().size(len)];
        self.ctx.one_shot(|cmd| unsafe {
            // Previous use: compute-shader writes. Next use: transfer read into the readback buffer.
            self.ctx.record_memory_barrier(
                cmd,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE,
                ),
                (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ),
            );
            self.ctx.device.cmd_copy_buffer(cmd, self.raw, staging.raw, &region);
        })?;
        // The fence wait in one_shot makes device writes available; GpuToCpu memory is host-coherent
        // or gpu-allocator maps it as such, so the mapped slice is up to date.
        Ok(staging.mapped().ok_or_else(|| anyhow!("readback buffer is not host visible"))?[..len as usize].to_vec())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator().free(a);
        }
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
    }
}
