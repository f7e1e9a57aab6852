//! A compute pipeline whose descriptor set holds buffers at the binding numbers the shader declares
//! (each bound as its [`BufferKind`] says: storage, uniform, or uniform or storage texel buffer through
//! a view this pipeline owns), with one push-constant range. Owns its layout, pool, set, views and module.

use std::sync::Arc;

use anyhow::{Context as _, Result};
use ash::vk;

use super::buffer::{Buffer, BufferKind};
use super::context::Context;

pub struct ComputePipeline {
    ctx: Arc<Context>,
    pub raw: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
    views: Vec<vk::BufferView>,
    module: vk::ShaderModule,
    pub push_constant_size: u32,
    /// Wall time spent in vkCreateComputePipelines (the driver's shader compile).
    pub creation_time: std::time::Duration,
}

impl ComputePipeline {
    /// `bindings`: the binding numbers of set 0, each bound to the buffer given with it.
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        spirv: &[u32],
        bindings: &[(u32, &Buffer)],
        push_constant_size: u32,
    ) -> Result<ComputePipeline> {
        let device = &ctx.device;
        let module = unsafe { device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(spirv), None) }
            .with_context(|| format!("vkCreateShaderModule '{name}'"))?;

        let descriptor_type = |buf: &Buffer| match buf.kind {
            BufferKind::Storage => Ok(vk::DescriptorType::STORAGE_BUFFER),
            BufferKind::Uniform => Ok(vk::DescriptorType::UNIFORM_BUFFER),
            BufferKind::Texels(_, access) => Ok(access.descriptor_type()),
            BufferKind::AccelerationStructure(_) => Ok(vk::DescriptorType::ACCELERATION_STRUCTURE_KHR),
            BufferKind::Staging => Err(anyhow::anyhow!("pipeline '{name}': staging buffer '{}' bound", buf.name)),
        };
        let types = bindings.iter().map(|(_, buf)| descriptor_type(buf)).collect::<Result<Vec<_>>>()?;
        let layout_bindings: Vec<_> = bindings
            .iter()
            .zip(&types)
            .map(|((b, _), ty)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(*b)
                    .descriptor_type(*ty)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let set_layout = unsafe {
            device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            )?
        };
        let set_layouts = [set_layout];
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(push_constant_size)];
        let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_constant_size > 0 {
            layout_info = layout_info.push_constant_ranges(&ranges);
        }
        let layout = unsafe { device.create_pipeline_layout(&layout_info, None)? };

        let entry = c"main";
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(entry);
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
        let t0 = std::time::Instant::now();
        let raw = unsafe { device.create_compute_pipelines(vk::PipelineCache::null(), &info, None) }
            .map_err(|(_, e)| e)
            .with_context(|| format!("vkCreateComputePipelines '{name}'"))?[0];
        let creation_time = t0.elapsed();

        let pool_sizes: Vec<_> = [
            vk::DescriptorType::STORAGE_BUFFER,
            vk::DescriptorType::UNIFORM_BUFFER,
            vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            vk::DescriptorType::STORAGE_TEXEL_BUFFER,
            vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
        ]
        .into_iter()
        .filter_map(|ty| {
            let n = types.iter().filter(|t| **t == ty).count() as u32;
            (n > 0).then(|| vk::DescriptorPoolSize::default().ty(ty).descriptor_count(n))
        })
        .collect();
        let pool_sizes = if pool_sizes.is_empty() {
            vec![vk::DescriptorPoolSize::default().ty(vk::DescriptorType::STORAGE_BUFFER).descriptor_count(1)]
        } else {
            pool_sizes
        };
        let pool = unsafe {
            device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&pool_sizes),
                None,
            )?
        };
        let set = unsafe {
            device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&set_layouts),
            )?
        }[0];
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = bindings
            .iter()
            .map(|(_, buf)| [vk::DescriptorBufferInfo::default().buffer(buf.raw).offset(0).range(vk::WHOLE_SIZE)])
            .collect();
        let mut views: Vec<vk::BufferView> = Vec::new();
        let mut view_of = Vec::with_capacity(bindings.len());
        for (_, buf) in bindings {
            if let BufferKind::Texels(format, _) = buf.kind {
                let info =
                    vk::BufferViewCreateInfo::default().buffer(buf.raw).format(format).offset(0).range(vk::WHOLE_SIZE);
                let view = unsafe { device.create_buffer_view(&info, None) }
                    .with_context(|| format!("vkCreateBufferView '{}'", buf.name))?;
                views.push(view);
                view_of.push([view]);
            } else {
                view_of.push([vk::BufferView::null()]);
            }
        }
        let accels: Vec<[vk::AccelerationStructureKHR; 1]> = bindings
            .iter()
            .map(|(_, buf)| match buf.kind {
                BufferKind::AccelerationStructure(a) => [a],
                _ => [vk::AccelerationStructureKHR::null()],
            })
            .collect();
        let mut accel_writes: Vec<vk::WriteDescriptorSetAccelerationStructureKHR> = accels
            .iter()
            .map(|a| vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(a))
            .collect();
        let writes: Vec<_> = bindings
            .iter()
            .zip(&types)
            .zip(infos.iter().zip(&view_of))
            .zip(accel_writes.iter_mut())
            .map(|((((b, _), ty), (info, view)), accel)| {
                let w = vk::WriteDescriptorSet::default().dst_set(set).dst_binding(*b).descriptor_type(*ty);
                match *ty {
                    vk::DescriptorType::UNIFORM_TEXEL_BUFFER | vk::DescriptorType::STORAGE_TEXEL_BUFFER => {
                        w.texel_buffer_view(view)
                    }
                    vk::DescriptorType::ACCELERATION_STRUCTURE_KHR => w.descriptor_count(1).push_next(accel),
                    _ => w.buffer_info(info),
                }
            })
            .collect();
        unsafe { device.update_descriptor_sets(&writes, &[]) };

        Ok(ComputePipeline {
            ctx: ctx.clone(),
            raw,
            layout,
            set_layout,
            pool,
            set,
            views,
            module,
            push_constant_size,
            creation_time,
        })
    }

    /// Record bind + push constants + dispatch.
    pub fn record_dispatch(&self, cmd: vk::CommandBuffer, push: &[u8], groups: [u32; 3]) {
        let d = &self.ctx.device;
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.raw);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, self.layout, 0, &[self.set], &[]);
            if !push.is_empty() {
                d.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::COMPUTE, 0, push);
            }
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        let d = &self.ctx.device;
        unsafe {
            d.destroy_pipeline(self.raw, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_pool(self.pool, None);
            for v in &self.views {
                d.destroy_buffer_view(*v, None);
            }
            d.destroy_descriptor_set_layout(self.set_layout, None);
            d.destroy_shader_module(self.module, None);
        }
    }
}

/// A two-entry timestamp query pool: before and after a dispatch.
pub struct TimestampPool {
    ctx: Arc<Context>,
    pub raw: vk::QueryPool,
}

impl TimestampPool {
    pub fn new(ctx: &Arc<Context>) -> Result<Option<TimestampPool>> {
        if ctx.limits.timestamp_period_ns.is_none() {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(2);
        let raw = unsafe { ctx.device.create_query_pool(&info, None)? };
        Ok(Some(TimestampPool { ctx: ctx.clone(), raw }))
    }

    pub fn record_reset(&self, cmd: vk::CommandBuffer) {
        unsafe { self.ctx.device.cmd_reset_query_pool(cmd, self.raw, 0, 2) };
    }

    pub fn record(&self, cmd: vk::CommandBuffer, index: u32, stage: vk::PipelineStageFlags) {
        unsafe { self.ctx.device.cmd_write_timestamp(cmd, stage, self.raw, index) };
    }

    /// Seconds between the two timestamps (after the command buffer completed).
    pub fn elapsed_seconds(&self) -> Result<f64> {
        let mut ticks = [0u64; 2];
        unsafe {
            self.ctx.device.get_query_pool_results(
                self.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )?
        };
        let period = self.ctx.limits.timestamp_period_ns.unwrap_or(1.0);
        Ok(ticks[1].saturating_sub(ticks[0]) as f64 * period * 1e-9)
    }
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_query_pool(self.raw, None) };
    }
}
