//! Acceleration structures for the ray-query traversal (VK_KHR_acceleration_structure): one
//! bottom-level structure over all the scene's triangles, in BVH order so the primitive index a query
//! returns is the triangle index every other buffer uses, and a top-level structure with one identity
//! instance of it. Built on the device by the driver, once per scene.
//!
//! Every triangle is opaque (no any-hit shaders: the megakernel has no alpha testing) and culling is
//! off (one-sidedness is the material's business, as in the CWBVH traversal).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;

use super::buffer::{Buffer, BufferKind};
use super::context::Context;

/// One acceleration structure and the buffer that stores it.
struct Accel {
    ctx: Arc<Context>,
    raw: vk::AccelerationStructureKHR,
    buffer: Buffer,
}

impl Drop for Accel {
    fn drop(&mut self) {
        if let Some(a) = &self.ctx.accel {
            unsafe { a.destroy_acceleration_structure(self.raw, None) };
        }
    }
}

/// The scene's two-level structure. `tlas` is bound to the megakernel like a buffer
/// ([`BufferKind::AccelerationStructure`]); the bottom level lives as long as it.
pub struct SceneAccel {
    _blas: Accel,
    tlas: Accel,
    /// Device time of both builds, including the uploads (wall time; the builds are synchronous).
    pub build_time: Duration,
    /// Bytes of both structures on the device.
    pub device_bytes: u64,
}

impl SceneAccel {
    /// The top-level structure as a bindable buffer.
    pub fn tlas(&self) -> &Buffer {
        &self.tlas.buffer
    }

    /// Build over `verts`: three vec4 per triangle (xyz position; w is ignored), as the megakernel's
    /// triangle buffer holds them.
    pub fn build(ctx: &Arc<Context>, verts: &[[f32; 4]]) -> Result<SceneAccel> {
        let t0 = Instant::now();
        let tri_count = (verts.len() / 3) as u32;
        let vertex_buffer = Buffer::new(
            ctx,
            "ray-query vertices",
            std::mem::size_of_val(verts) as u64,
            vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
                | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        vertex_buffer.upload(bytemuck::cast_slice(verts))?;
        let triangles = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
            .vertex_format(vk::Format::R32G32B32_SFLOAT)
            .vertex_data(vk::DeviceOrHostAddressConstKHR { device_address: device_address(ctx, &vertex_buffer) })
            .vertex_stride(16)
            .max_vertex((verts.len() as u32).saturating_sub(1))
            .index_type(vk::IndexType::NONE_KHR);
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
            .geometry(vk::AccelerationStructureGeometryDataKHR { triangles })
            .flags(vk::GeometryFlagsKHR::OPAQUE);
        let blas = build_one(ctx, "bottom-level", vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL, geometry, tri_count)?;

        let blas_address = unsafe {
            accel_fns(ctx)?.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default().acceleration_structure(blas.raw),
            )
        };
        let instance = vk::AccelerationStructureInstanceKHR {
            transform: vk::TransformMatrixKHR { matrix: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0] },
            instance_custom_index_and_mask: vk::Packed24_8::new(0, 0xff),
            instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(
                0,
                (vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE
                    | vk::GeometryInstanceFlagsKHR::FORCE_OPAQUE)
                    .as_raw() as u8,
            ),
            acceleration_structure_reference: vk::AccelerationStructureReferenceKHR { device_handle: blas_address },
        };
        let instance_bytes = unsafe {
            std::slice::from_raw_parts(
                (&instance as *const vk::AccelerationStructureInstanceKHR).cast::<u8>(),
                std::mem::size_of::<vk::AccelerationStructureInstanceKHR>(),
            )
        };
        let instance_buffer = Buffer::new(
            ctx,
            "ray-query instance",
            instance_bytes.len() as u64,
            vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
                | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        instance_buffer.upload(instance_bytes)?;
        let instances = vk::AccelerationStructureGeometryInstancesDataKHR::default()
            .array_of_pointers(false)
            .data(vk::DeviceOrHostAddressConstKHR { device_address: device_address(ctx, &instance_buffer) });
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::INSTANCES)
            .geometry(vk::AccelerationStructureGeometryDataKHR { instances });
        let mut tlas = build_one(ctx, "top-level", vk::AccelerationStructureTypeKHR::TOP_LEVEL, geometry, 1)?;
        tlas.buffer.kind = BufferKind::AccelerationStructure(tlas.raw);
        let device_bytes = blas.buffer.size + tlas.buffer.size;
        Ok(SceneAccel { _blas: blas, tlas, build_time: t0.elapsed(), device_bytes })
    }
}

fn accel_fns(ctx: &Context) -> Result<&ash::khr::acceleration_structure::Device> {
    ctx.accel.as_ref().ok_or_else(|| anyhow!("ray queries are not enabled on {}", ctx.info.name))
}

fn device_address(ctx: &Context, buffer: &Buffer) -> vk::DeviceAddress {
    unsafe { ctx.device.get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(buffer.raw)) }
}

/// Size, allocate and build one acceleration structure of `ty` over `geometry` (`count` primitives or
/// instances), waiting for the build.
fn build_one(
    ctx: &Arc<Context>,
    what: &str,
    ty: vk::AccelerationStructureTypeKHR,
    geometry: vk::AccelerationStructureGeometryKHR<'_>,
    count: u32,
) -> Result<Accel> {
    let fns = accel_fns(ctx)?;
    let geometries = [geometry];
    let mut info = vk::AccelerationStructureBuildGeometryInfoKHR::default()
        .ty(ty)
        .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
        .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
        .geometries(&geometries);
    let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
    unsafe {
        fns.get_acceleration_structure_build_sizes(
            vk::AccelerationStructureBuildTypeKHR::DEVICE,
            &info,
            &[count],
            &mut sizes,
        )
    };
    let buffer = Buffer::new(
        ctx,
        &format!("ray-query {what} structure"),
        sizes.acceleration_structure_size,
        vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::GpuOnly,
    )?;
    let create = vk::AccelerationStructureCreateInfoKHR::default()
        .buffer(buffer.raw)
        .size(sizes.acceleration_structure_size)
        .ty(ty);
    let raw = unsafe { fns.create_acceleration_structure(&create, None) }
        .with_context(|| format!("vkCreateAccelerationStructureKHR ({what})"))?;
    let accel = Accel { ctx: ctx.clone(), raw, buffer };

    let align = ctx.limits.accel_scratch_alignment.max(1);
    let scratch = Buffer::new(
        ctx,
        &format!("ray-query {what} build scratch"),
        sizes.build_scratch_size + align,
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::GpuOnly,
    )?;
    let scratch_address = device_address(ctx, &scratch).next_multiple_of(align);
    info = info
        .dst_acceleration_structure(accel.raw)
        .scratch_data(vk::DeviceOrHostAddressKHR { device_address: scratch_address });
    let range = [vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(count)];
    let ranges: [&[vk::AccelerationStructureBuildRangeInfoKHR]; 1] = [&range];
    ctx.one_shot(|cmd| unsafe {
        fns.cmd_build_acceleration_structures(cmd, std::slice::from_ref(&info), &ranges);
        // The build's writes before any later read (the next build, or the kernels' queries).
        ctx.record_memory_barrier(
            cmd,
            (
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR,
            ),
            (
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR | vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR | vk::AccessFlags::SHADER_READ,
            ),
        );
    })
    .with_context(|| format!("building the {what} acceleration structure"))?;
    Ok(accel)
}
