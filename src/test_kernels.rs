//! Host side of the test entry points in `shaders/tests/`: they run pieces of the real GLSL (the same
//! include files the megakernel uses) on the device so tests can compare them with CPU twins.

use std::sync::Arc;

use anyhow::{bail, Result};

use crate::gpu_scene::GpuScene;
use crate::gpu_types::{binding, TestRay};
use crate::shaders;
use crate::vk::{Buffer, ComputePipeline, Context};

/// One result of `tests/bvh_trace.comp`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceResult {
    /// Hit distance, +inf on a miss.
    pub t: f32,
    /// Triangle (BVH slot), None on a miss.
    pub tri: Option<u32>,
    /// The traversal hit its iteration or stack bound.
    pub capped: bool,
}

/// Trace `rays` through the scene with the GLSL traversal it was uploaded for (the CWBVH, the inline
/// triangle list, or ray queries; closest hit, or any hit).
pub fn trace_rays(ctx: &Arc<Context>, gpu: &GpuScene, rays: &[TestRay], any_hit: bool) -> Result<Vec<TraceResult>> {
    const GROUP: usize = 64; // local_size_x of tests/bvh_trace.comp
    if rays.is_empty() {
        return Ok(Vec::new());
    }
    if rays.len().div_ceil(GROUP) > ctx.limits.max_compute_work_group_count[0] as usize {
        bail!("too many rays for one dispatch");
    }
    // The scene's traversal: ray queries, the inline triangle list, or the CWBVH.
    let mut defines: Vec<(String, String)> = [shaders::Feature::RayQuery, shaders::Feature::InlineTriangles]
        .into_iter()
        .filter(|f| gpu.features.contains(f))
        .map(|f| (f.define().to_string(), "1".to_string()))
        .collect();
    defines.extend(gpu.inline.defines());
    let compiled = shaders::compile(ctx, "tests/bvh_trace.comp", &defines)?;
    let globals = crate::gpu_types::Globals { bvh_root: gpu.bvh_root, ..Default::default() };
    let globals = Buffer::uniform_with_data(ctx, "test globals", bytemuck::bytes_of(&globals))?;
    let input = Buffer::storage_with_data(ctx, "test rays", bytemuck::cast_slice(rays))?;
    let output = Buffer::storage_zeroed(ctx, "test hits", (rays.len() * 16) as u64)?;
    let mut bindings = vec![
        (binding::GLOBALS, &globals),
        (binding::BVH_NODES, &gpu.bvh_nodes),
        (binding::TRI_VERTS, &gpu.tri_verts),
        (binding::TEST_IN, &input),
        (binding::TEST_OUT, &output),
    ];
    if let Some(a) = &gpu.accel {
        bindings.push((binding::TLAS, a.tlas()));
    }
    let pipeline = ComputePipeline::new(ctx, "bvh_trace", &compiled.spirv, &bindings, 8)?;
    let push: [u32; 2] = [rays.len() as u32, any_hit as u32];
    ctx.one_shot(|cmd| {
        pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), [rays.len().div_ceil(GROUP) as u32, 1, 1])
    })?;
    let bytes = output.read_back((rays.len() * 16) as u64)?;
    let raw: &[[u32; 4]] = bytemuck::cast_slice(&bytes);
    Ok(raw
        .iter()
        .map(|h| TraceResult { t: f32::from_bits(h[0]), tri: (h[1] != u32::MAX).then_some(h[1]), capped: h[2] != 0 })
        .collect())
}

/// A sampling routine of the megakernel, as `tests/sampling.comp` exposes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplingRoutine {
    /// Lambert BSDF sampling at normal incidence: (wi.x, wi.y, wi.z, pdf); pdf is NaN where the
    /// returned weight is not the albedo.
    Lambert = 0,
    /// Emitter sampling: (triangle as f32 bits, b1, b2, pdf_area); triangle is u32::MAX if the point
    /// was on no emitter.
    Emitter = 1,
    /// Smooth dielectric sampling: (wi.x, wi.y, wi.z, weight) for the parameters of
    /// [`draw_samples_with`]: cos(theta_o), relative ior, entering (> 0), thin-walled (> 0).
    Dielectric = 2,
    /// GGX conductor (F0 = 1) sampling: (wi.x, wi.y, pdf, weight) for cos(theta_o) and alpha; pdf 0
    /// marks a rejected sample, a negative pdf one that ggx_pdf does not reproduce.
    Ggx = 3,
    /// The whole material BSDF (lobe choice, one-sample MIS, delta lobes): (wi.xyz, code) for cos(theta_o),
    /// -, entering (> 0), material index; code = pdf of a non-delta sample, -1 delta, 0 rejected, NaN
    /// inconsistent with bsdf_pdf / bsdf_eval.
    BsdfSample = 4,
    /// The same samples' weights: (weight.rgb, 1 for a delta sample).
    BsdfWeight = 5,
    /// bsdf_pdf and bsdf_eval on a grid over the sphere (count cells, params[1] rows in cos theta):
    /// (pdf or NaN where eval < 0, eval(wo, wi).g, eval(wi, wo).g for wi.z > 0, P(delta)).
    BsdfGrid = 6,
    /// Phase function sampling (shaders/media/phase.glsl) for type params[0] (0 isotropic, 1 HG,
    /// 2 Rayleigh) and g = params[1], travel direction +z: (wi.xyz, pdf); pdf NaN where phase_eval
    /// at wi disagrees.
    Phase = 7,
    /// Free-flight sampling (shaders/media/homogeneous.glsl), sigma_t = sigma_s = params[0..3], t_max =
    /// params[3]: (t or -1 for a passage, weight.rgb).
    FreeFlight = 8,
}

/// Draw `count` samples (keyed by index and `seed`) from a GLSL sampling routine. The scene must have
/// emitters (the routine's bindings include the emitter table).
pub fn draw_samples(
    ctx: &Arc<Context>,
    gpu: &GpuScene,
    routine: SamplingRoutine,
    count: u32,
    seed: u32,
) -> Result<Vec<[f32; 4]>> {
    draw_samples_with(ctx, gpu, routine, count, seed, [0.0; 4])
}

/// [`draw_samples`] with the routine's parameters.
pub fn draw_samples_with(
    ctx: &Arc<Context>,
    gpu: &GpuScene,
    routine: SamplingRoutine,
    count: u32,
    seed: u32,
    params: [f32; 4],
) -> Result<Vec<[f32; 4]>> {
    const GROUP: u32 = 64; // local_size_x of tests/sampling.comp
    let Some(emitters) = &gpu.emitters else { bail!("the sampling test scene needs emitters") };
    let groups = count.div_ceil(GROUP);
    if groups > ctx.limits.max_compute_work_group_count[0] {
        bail!("too many samples for one dispatch");
    }
    let globals =
        crate::gpu_types::Globals { params: [seed, gpu.emitter_count, gpu.triangle_count, 0], ..Default::default() };
    let globals = Buffer::uniform_with_data(ctx, "test globals", bytemuck::bytes_of(&globals))?;
    let output = Buffer::storage_zeroed(ctx, "test samples", count as u64 * 16)?;
    let compiled = shaders::compile(ctx, "tests/sampling.comp", &[])?;
    let coat_albedo = crate::gpu_scene::coat_albedo_buffer(ctx)?;
    let pipeline = ComputePipeline::new(
        ctx,
        "sampling",
        &compiled.spirv,
        &[
            (binding::GLOBALS, &globals),
            (binding::TRI_VERTS, &gpu.tri_verts),
            (binding::MATERIALS, &gpu.materials),
            (binding::EMITTERS, emitters),
            (binding::TEST_OUT, &output),
            (binding::COAT_ALBEDO, &coat_albedo),
        ],
        28,
    )?;
    let p = params.map(f32::to_bits);
    let push: [u32; 7] = [count, routine as u32, seed, p[0], p[1], p[2], p[3]];
    ctx.one_shot(|cmd| pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), [groups, 1, 1]))?;
    let bytes = output.read_back(count as u64 * 16)?;
    Ok(bytemuck::cast_slice(&bytes).to_vec())
}

/// What `tests/env_sampling.comp` returns per sample or direction.
#[derive(Clone, Copy, Debug)]
pub struct EnvProbe {
    /// The sampled direction (mode 0) or the direction asked for.
    pub wi: glam::Vec3,
    /// The sample's pdf (mode 0) or env_pdf at the direction (mode 1).
    pub pdf: f32,
    /// env_pdf evaluated at the sampled direction (mode 0; equal to `pdf` in mode 1).
    pub pdf_eval: f32,
    /// The radiance the sample carries, or env_radiance at the direction.
    pub le: glam::Vec3,
    /// Mode 1: the (u, v) the GLSL reads at the direction.
    pub uv: [f32; 2],
}

/// Run the GLSL environment light of `gpu` (which must have an environment map): `count` samples of
/// env_sample keyed by `seed` when `dirs` is None, else env_radiance and env_pdf at `dirs`.
pub fn env_probe(
    ctx: &Arc<Context>,
    gpu: &GpuScene,
    count: u32,
    seed: u32,
    dirs: Option<&[glam::Vec3]>,
) -> Result<Vec<EnvProbe>> {
    const GROUP: u32 = 64; // local_size_x of tests/env_sampling.comp
    let Some(env) = &gpu.env_map else { bail!("the scene has no environment map") };
    let count = dirs.map(|d| d.len() as u32).unwrap_or(count);
    let groups = count.div_ceil(GROUP);
    if groups > ctx.limits.max_compute_work_group_count[0] {
        bail!("too many samples for one dispatch");
    }
    let globals = crate::gpu_types::Globals {
        env: gpu.env_params,
        env_dims: [env.width, env.height, 0, 0],
        ..Default::default()
    };
    let globals = Buffer::uniform_with_data(ctx, "test globals", bytemuck::bytes_of(&globals))?;
    let input: Vec<[f32; 4]> = dirs.unwrap_or(&[glam::Vec3::Y]).iter().map(|d| [d.x, d.y, d.z, 0.0]).collect();
    let input = Buffer::storage_with_data(ctx, "test directions", bytemuck::cast_slice(&input))?;
    let output = Buffer::storage_zeroed(ctx, "test samples", count as u64 * 32)?;
    let compiled = shaders::compile(ctx, "tests/env_sampling.comp", &[])?;
    let pipeline = ComputePipeline::new(
        ctx,
        "env_sampling",
        &compiled.spirv,
        &[
            (binding::GLOBALS, &globals),
            (binding::ENV_TEXELS, &env.texels),
            (binding::ENV_ALIAS, &env.alias),
            (binding::TEST_IN, &input),
            (binding::TEST_OUT, &output),
        ],
        12,
    )?;
    let push: [u32; 3] = [count, dirs.is_some() as u32, seed];
    ctx.one_shot(|cmd| pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), [groups, 1, 1]))?;
    let bytes = output.read_back(count as u64 * 32)?;
    let raw: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
    Ok(raw
        .chunks_exact(2)
        .enumerate()
        .map(|(i, p)| match dirs {
            None => EnvProbe {
                wi: glam::Vec3::new(p[0][0], p[0][1], p[0][2]),
                pdf: p[0][3],
                pdf_eval: p[1][0],
                le: glam::Vec3::new(p[1][1], p[1][2], p[1][3]),
                uv: [f32::NAN; 2],
            },
            Some(d) => EnvProbe {
                wi: d[i],
                pdf: p[0][3],
                pdf_eval: p[0][3],
                le: glam::Vec3::new(p[0][0], p[0][1], p[0][2]),
                uv: [p[1][0], p[1][1]],
            },
        })
        .collect())
}

/// Which pixels, samples and draws [`sampler_draws`] evaluates.
#[derive(Clone, Copy, Debug)]
pub struct SamplerQuery {
    pub sampler: crate::integrator::Sampler,
    pub pixels: u32,
    pub first_pixel: u32,
    pub spp: u32,
    pub first_sample: u32,
    pub seed: u32,
    /// 1D draws between the fourth draw and the last (a draw deep in a path).
    pub skip: u32,
}

/// The megakernel's random numbers (shaders/tests/sampler.comp) for every (pixel, sample) of `q`, pixel
/// major: [d0.x, d0.y, d1, d2.x, d2.y, d3, d5.x, d5.y] (d0, d2, d5 2D draws; d1, d3 1D; d5 after
/// `skip` more 1D draws).
pub fn sampler_draws(ctx: &Arc<Context>, q: SamplerQuery) -> Result<Vec<[f32; 8]>> {
    const GROUP: u32 = 64; // local_size_x of tests/sampler.comp
    let count = q.pixels.checked_mul(q.spp).ok_or_else(|| anyhow::anyhow!("too many samples"))?;
    let groups = count.div_ceil(GROUP);
    if groups > ctx.limits.max_compute_work_group_count[0] {
        bail!("too many samples for one dispatch");
    }
    let output = Buffer::storage_zeroed(ctx, "test samples", count as u64 * 32)?;
    let compiled = shaders::compile(ctx, "tests/sampler.comp", &q.sampler.defines())?;
    let pipeline = ComputePipeline::new(ctx, "sampler", &compiled.spirv, &[(binding::TEST_OUT, &output)], 24)?;
    let push: [u32; 6] = [count, q.spp, q.first_pixel, q.seed, q.first_sample, q.skip];
    ctx.one_shot(|cmd| pipeline.record_dispatch(cmd, bytemuck::bytes_of(&push), [groups, 1, 1]))?;
    let bytes = output.read_back(count as u64 * 32)?;
    Ok(bytemuck::cast_slice(&bytes).to_vec())
}

/// What `tests/light_bvh.comp` computes at a shading point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightBvhRoutine {
    /// `count` selections: (emitter slot as f32 bits or u32::MAX, pmf, pmf re-walked from the slot's bit
    /// trail, 0).
    Select = 0,
    /// The bit-trail pmf of every emitter (`count` = emitters): (pmf, 0, 0, 0).
    PmfOfEmitter = 1,
}

/// Run the GLSL light BVH (shaders/lights/light_bvh.glsl) over `tree` at point `p` with normal `n`.
pub fn light_bvh_samples(
    ctx: &Arc<Context>,
    tree: &crate::light_bvh::LightBvh,
    routine: LightBvhRoutine,
    count: u32,
    seed: u32,
    p: glam::Vec3,
    n: glam::Vec3,
) -> Result<Vec<[f32; 4]>> {
    const GROUP: u32 = 64; // local_size_x of tests/light_bvh.comp
    if tree.nodes.is_empty() {
        bail!("the light BVH is empty");
    }
    let groups = count.div_ceil(GROUP);
    if groups > ctx.limits.max_compute_work_group_count[0] {
        bail!("too many samples for one dispatch");
    }
    let nodes = Buffer::texels_with_data(
        ctx,
        "light BVH nodes",
        bytemuck::cast_slice(&tree.gpu_nodes()),
        ash::vk::Format::R32G32B32A32_UINT,
    )?;
    let trails = Buffer::storage_with_data(ctx, "light bit trails", bytemuck::cast_slice(&tree.trails))?;
    let output = Buffer::storage_zeroed(ctx, "test samples", count as u64 * 16)?;
    let compiled = shaders::compile(ctx, "tests/light_bvh.comp", &[])?;
    let pipeline = ComputePipeline::new(
        ctx,
        "light_bvh",
        &compiled.spirv,
        &[(binding::LIGHT_BVH_NODES, &nodes), (binding::TEST_IN, &trails), (binding::TEST_OUT, &output)],
        48,
    )?;
    let mut push = [0u32; 12];
    push[..3].copy_from_slice(&[count, routine as u32, seed]);
    for k in 0..3 {
        push[4 + k] = p[k].to_bits();
        push[8 + k] = n[k].to_bits();
    }
    ctx.one_shot(|cmd| pipeline.record_dispatch(cmd, bytemuck::cast_slice(&push), [groups, 1, 1]))?;
    let bytes = output.read_back(count as u64 * 16)?;
    Ok(bytemuck::cast_slice(&bytes).to_vec())
}
