//! The counter-based RNG makes every sample a pure function of (pixel, sample index, dimension, seed):
//! - the same seed renders a bit-identical EXR, whatever the dispatch chunking;
//! - two half sample ranges merged equal the full render up to float rounding;
//! - a different seed gives a different image;
//! - both ways of reading the scene data (uniform or storage texel buffers) render the same image.

mod common;

use ashlight::integrator::{render_scene, RenderSettings};
use ashlight::output::{merge, Image};
use ashlight::scene::{default_scene, LoadOptions};

#[test]
fn same_seed_is_bit_identical_and_shards_merge_to_the_full_render() {
    let ctx = common::validated_context();
    let scene = default_scene(&LoadOptions::default()).unwrap();
    let dir = common::temp_dir("determinism");
    let base = RenderSettings { width: 48, height: 40, spp: 12, seed: 3, ..Default::default() };

    let a = render_scene(&ctx, &scene, &base).unwrap();
    // Tiny dispatch target: one sample per dispatch, so the chunking differs from the first render.
    let b = render_scene(&ctx, &scene, &RenderSettings { dispatch_seconds: Some(1e-9), ..base.clone() }).unwrap();
    assert!(b.dispatches >= 12, "expected one dispatch per sample, got {}", b.dispatches);
    let differing = a.image.pixels.iter().zip(&b.image.pixels).filter(|(x, y)| x != y).count();
    assert_eq!(differing, 0, "{differing} pixels differ between two renders with the same seed");
    let (pa, pb) = (dir.join("a.exr"), dir.join("b.exr"));
    a.image.write_exr(&pa).unwrap();
    b.image.write_exr(&pb).unwrap();
    assert!(std::fs::read(&pa).unwrap() == std::fs::read(&pb).unwrap(), "same seed must give a bit-identical EXR");

    // Shards: samples 0..5 and 5..12, merged by spp weight.
    let s1 = render_scene(&ctx, &scene, &RenderSettings { spp: 5, ..base.clone() }).unwrap();
    let s2 = render_scene(&ctx, &scene, &RenderSettings { spp: 7, spp_offset: 5, ..base.clone() }).unwrap();
    let (p1, p2) = (dir.join("s1.exr"), dir.join("s2.exr"));
    s1.image.write_exr(&p1).unwrap();
    s2.image.write_exr(&p2).unwrap();
    let shards =
        vec![("s1".to_string(), Image::read_exr(&p1).unwrap()), ("s2".to_string(), Image::read_exr(&p2).unwrap())];
    assert_eq!(shards[1].1.spp_offset, Some(5));
    let merged = merge(&shards).unwrap();
    assert_eq!(merged.spp, Some(12));
    // Float rounding: each shard mean is rounded once, the merge once more; relative 1e-5 covers it
    // (a wrong merge, e.g. unweighted, errs by ~10% here).
    let mut worst = 0.0f32;
    for (m, f) in merged.pixels.iter().zip(&a.image.pixels) {
        for c in 0..3 {
            let err = (m[c] - f[c]).abs() / f[c].abs().max(1e-3);
            worst = worst.max(err);
        }
    }
    eprintln!("merged vs full: worst relative difference {worst:.2e}");
    assert!(worst < 1e-5, "merged shards differ from the full render by {worst}");

    let other = render_scene(&ctx, &scene, &RenderSettings { seed: 4, ..base.clone() }).unwrap();
    assert_ne!(other.image.pixels, a.image.pixels, "a different seed must change the image");
    common::assert_no_validation_messages(&ctx);
}

/// A 1024-spp 16x16 render of the default scene with an unbounded dispatch-time target, and the
/// number of its pixels that differ from the same render in dispatches of 8 samples (0: no dispatch
/// was cut short by the driver); with the scene, its upload and the settings, for the checks that follow.
fn long_render_against_short_dispatches(
    ctx: &std::sync::Arc<ashlight::vk::Context>,
) -> (ashlight::integrator::RenderResult, usize, ashlight::gpu_scene::GpuScene, ashlight::scene::Scene, RenderSettings)
{
    let scene = default_scene(&LoadOptions::default()).unwrap();
    let base = RenderSettings { width: 16, height: 16, spp: 1024, seed: 5, ..Default::default() };
    let long = render_scene(ctx, &scene, &RenderSettings { dispatch_seconds: Some(1e3), ..base.clone() }).unwrap();
    let gpu = ashlight::gpu_scene::GpuScene::upload(ctx, &scene, base.background).unwrap();
    let mut pt = ashlight::integrator::PathTracer::new(ctx, &gpu, &scene, &base).unwrap();
    for _ in 0..base.spp / 8 {
        pt.dispatch(8).unwrap();
    }
    let short = pt.image().unwrap();
    let differing = long.image.pixels.iter().zip(&short.pixels).filter(|(x, y)| x != y).count();
    eprintln!("{} dispatches for 1024 spp; {differing} pixels differ from 8-spp dispatches", long.dispatches);
    (long, differing, gpu, scene, base)
}

/// Lavapipe's compiler ends every loop of an invocation after 65535 iterations in all, silently: one
/// dispatch of 2048 samples of a 16x16 image came out 18 % too dark before dispatches were capped on
/// that driver. A long render with a huge dispatch-time target must equal the same
/// render in dispatches of 8 samples bit for bit, and a dispatch too large for the driver must be an
/// error, not a biased image.
#[test]
fn long_dispatches_are_split_below_the_drivers_loop_limit() {
    // The CWBVH: its traversal loops are what reach the limit (the inline traversal has none).
    let ctx = common::validated_context_inline_max(Some(0));
    let (long, differing, gpu, scene, base) = long_render_against_short_dispatches(&ctx);
    assert!(gpu.inline.triangles.is_none(), "the CWBVH is under test");
    assert_eq!(differing, 0, "{differing} of 256 pixels differ: a dispatch was cut short by the driver");
    if ctx.info.has_loop_limiter() {
        assert!(long.dispatches > 2, "the dispatches were not split: {}", long.dispatches);
        let mut pt = ashlight::integrator::PathTracer::new(&ctx, &gpu, &scene, &base).unwrap();
        let err = pt.dispatch(1024).expect_err("one dispatch of 1024 samples must be refused on lavapipe");
        assert!(format!("{err:#}").contains("65535 iterations"), "unexpected error: {err:#}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// The inline traversal (tiny scenes) has no loops, so its dispatches are capped for the path loop
/// alone (about 3,600 samples at depth 8 instead of 59): a long render of the default scene must run
/// in a few large dispatches, none of them cut by the driver's loop limit (a cut one would be undone
/// and retried, i.e. more dispatches), and equal the same render in dispatches of 8 samples bit for bit.
#[test]
fn inline_scenes_run_long_dispatches_within_the_drivers_loop_limit() {
    let ctx = common::validated_context();
    let (long, differing, gpu, _, _) = long_render_against_short_dispatches(&ctx);
    assert!(gpu.inline.triangles.is_some(), "the default scene is traced inline on a CPU device");
    assert_eq!(differing, 0, "{differing} of 256 pixels differ");
    if ctx.info.has_loop_limiter() {
        // 1, 16, 256 and the rest (a dispatch grows at most 16x), no retries; capped as for the
        // CWBVH (59 samples) it would take 19.
        assert!(long.dispatches <= 4, "{} dispatches: capped as for the CWBVH, or cut and retried", long.dispatches);
    }
    common::assert_no_validation_messages(&ctx);
}

/// The loop-limit bound on a dispatch assumes 32 traversal iterations per ray; the sliver scene's rays
/// need more (it was cut short at 32 samples per dispatch once `render` aimed at 2 s dispatches on
/// CPU devices). `render` must undo such a dispatch and retry it with fewer samples: the image and
/// the layers equal a render in dispatches of one sample, bit for bit.
#[test]
fn a_dispatch_cut_short_by_the_driver_is_undone_and_retried() {
    let ctx = common::validated_context();
    if !ctx.info.has_loop_limiter() {
        return; // only lavapipe cuts loops
    }
    let path = common::repo_root().join("assets/stability/cornell_slivers.gltf");
    let scene = ashlight::scene::load_gltf(&path, &LoadOptions::default()).unwrap();
    let base = RenderSettings { width: 64, height: 64, spp: 160, seed: 2, aov: true, ..Default::default() };
    let long = render_scene(&ctx, &scene, &RenderSettings { dispatch_seconds: Some(1e3), ..base.clone() }).unwrap();
    eprintln!("{} dispatches, {} cut short and retried", long.dispatches, long.cut_dispatches);
    assert!(long.cut_dispatches >= 1, "no dispatch was cut: the test no longer exercises the retry");
    let short = render_scene(&ctx, &scene, &RenderSettings { dispatch_seconds: Some(1e-9), ..base }).unwrap();
    assert_eq!(short.cut_dispatches, 0);
    assert!(long.image.pixels == short.image.pixels, "the images differ");
    let (a, b) = (long.aov.unwrap(), short.aov.unwrap());
    assert!(a.variance == b.variance && a.albedo == b.albedo && a.bounce == b.bounce, "the layers differ");
    assert_eq!(long.counters.total_rays(), short.counters.total_rays(), "an undone dispatch's rays were counted");
    common::assert_no_validation_messages(&ctx);
}

/// Path regeneration (a lane starts its next sample as soon as its path ends) and its opposite (the
/// lanes of a subgroup start their samples together; large scenes) trace the same paths and sum each
/// pixel's samples in the same order: bit-identical images and counters, also in a media scene.
#[test]
fn path_regeneration_on_and_off_render_the_same_image() {
    let ctx = common::validated_context();
    let fog =
        ashlight::scene::load_gltf(&common::repo_root().join("assets/media/cornell_fog.gltf"), &LoadOptions::default())
            .unwrap();
    for (name, scene) in [("default", default_scene(&LoadOptions::default()).unwrap()), ("fog", fog)] {
        let base = RenderSettings { width: 24, height: 24, spp: 12, seed: 4, aov: true, ..Default::default() };
        let on = render_scene(&ctx, &scene, &RenderSettings { path_regeneration: Some(true), ..base.clone() }).unwrap();
        let off = render_scene(&ctx, &scene, &RenderSettings { path_regeneration: Some(false), ..base }).unwrap();
        assert!(on.image.pixels == off.image.pixels, "{name}: the images differ");
        let (a, b) = (on.aov.unwrap(), off.aov.unwrap());
        assert!(a.variance == b.variance && a.depth == b.depth, "{name}: the layers differ");
        assert_eq!(on.counters.total_rays(), off.counters.total_rays(), "{name}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// Draw-ahead (a path segment's random numbers computed before its traversal, selected where they are
/// used) returns the numbers computed on the spot would: bit-identical images, layers and counters,
/// on scenes whose segments take each number of draws it covers: a light sample, a BSDF sample and
/// roulette (the default scene); MIS with several lobes (the Veach scene: a lobe choice too, four
/// draws); mirrors and glass, where delta vertices skip the light sample (path tracing and Whitted).
#[test]
fn draw_ahead_on_and_off_render_the_same_image() {
    let ctx = common::validated_context();
    let load = |rel: &str| ashlight::scene::load_gltf(&common::repo_root().join(rel), &LoadOptions::default()).unwrap();
    let base = RenderSettings { width: 24, height: 24, spp: 12, seed: 6, aov: true, ..Default::default() };
    let cases = [
        ("default", default_scene(&LoadOptions::default()).unwrap(), base.clone()),
        (
            "veach, MIS",
            load("assets/veach/veach.gltf"),
            RenderSettings { strategy: ashlight::integrator::Strategy::Mis, ..base.clone() },
        ),
        ("mirror and glass", load("assets/specular/cornell_mirror_glass.gltf"), base.clone()),
        (
            "mirror and glass, Whitted",
            load("assets/specular/cornell_mirror_glass.gltf"),
            RenderSettings { integrator: ashlight::integrator::Integrator::Whitted, ..base.clone() },
        ),
    ];
    for (name, scene, settings) in cases {
        let on = render_scene(&ctx, &scene, &settings).unwrap();
        let off = render_scene(&ctx, &scene, &RenderSettings { draw_ahead: false, ..settings }).unwrap();
        assert!(on.image.pixels == off.image.pixels, "{name}: the images differ");
        let (a, b) = (on.aov.unwrap(), off.aov.unwrap());
        assert!(a.variance == b.variance && a.bounce == b.bounce, "{name}: the layers differ");
        assert_eq!(on.counters.total_rays(), off.counters.total_rays(), "{name}");
    }
    common::assert_no_validation_messages(&ctx);
}

/// The device's own choices change no bit of the image. The read-only scene data reach the kernel as
/// uniform texel buffers (texelFetch; GPUs) or as readonly storage texel buffers (imageLoad; CPU
/// devices, the default here), and the traversal stack keeps its entries in 64-bit words (shaderInt64,
/// which lavapipe has) or in pairs of 32-bit words: bit-identical images and counters all three ways.
/// The scenes between them bind every scene buffer but the textures': triangles, materials, emitters
/// and their pmf (MIS), punctual lights and a homogeneous medium, a density grid, the light BVH with
/// its bit trails (MIS), an environment map.
#[test]
fn uniform_and_storage_texel_buffers_and_both_stack_entries_render_the_same_image() {
    use ashlight::env_map::{EnvLight, EnvMap};
    use ashlight::integrator::Strategy;
    use ashlight::vk::{Context, ContextDesc, TexelAccess};
    let context = |access, stack_int64| {
        Context::new(&ContextDesc {
            validation: true,
            device: None,
            ray_query: false,
            texel_access: Some(access),
            stack_int64,
            inline_triangles_max: None,
            inline_tables: None,
        })
        .unwrap()
    };
    let (sampled, storage) = (context(TexelAccess::Sampled, true), context(TexelAccess::Storage, true));
    let storage_u32 = context(TexelAccess::Storage, false);
    assert_eq!(sampled.limits.texel_access, TexelAccess::Sampled);
    assert_eq!(storage.limits.texel_access, TexelAccess::Storage);
    assert!(storage.limits.shader_int64, "lavapipe has shaderInt64");
    assert!(!storage_u32.limits.shader_int64);
    let root = common::repo_root().join("assets");
    let load = |p: &str| ashlight::scene::load_gltf(&root.join(p), &LoadOptions::default()).unwrap();
    let env = EnvLight {
        map: std::sync::Arc::new(EnvMap::load(&root.join("envmap/env_asym_64x32.exr")).unwrap()),
        scale: 1.0,
        rotate_deg: 0.0,
    };
    let base = RenderSettings { width: 16, height: 16, spp: 4, seed: 5, strategy: Strategy::Mis, ..Default::default() };
    let cases = [
        ("default", default_scene(&LoadOptions::default()).unwrap(), base.clone()),
        ("fog with a point light", load("media/cornell_fog_point.gltf"), base.clone()),
        ("density grid", load("media/grids/cornell_sparse.gltf"), base.clone()),
        ("manylights", load("manylights/manylights.glb"), base.clone()),
        ("environment map", load("envmap/env_glossy.gltf"), RenderSettings { env: Some(env), ..base.clone() }),
    ];
    for (name, scene, settings) in cases {
        let a = render_scene(&sampled, &scene, &settings).unwrap();
        let b = render_scene(&storage, &scene, &settings).unwrap();
        let c = render_scene(&storage_u32, &scene, &settings).unwrap();
        assert!(a.image.pixels.iter().any(|p| p[0] > 0.0), "{name}: the image is black");
        assert!(a.image.pixels == b.image.pixels, "{name}: the images differ (texel access)");
        assert!(b.image.pixels == c.image.pixels, "{name}: the images differ (stack entries)");
        assert_eq!(a.counters.total_rays(), b.counters.total_rays(), "{name}");
        assert_eq!(b.counters.total_rays(), c.counters.total_rays(), "{name}");
    }
    common::assert_no_validation_messages(&sampled);
    common::assert_no_validation_messages(&storage);
    common::assert_no_validation_messages(&storage_u32);
}

/// On a CPU device a kernel compiles scene data in (src/inline_scene.rs): a tiny scene's triangles,
/// and the materials and light-sampling records of any scene where they are few. They must be the
/// uploaded data to the bit: each scene renders the same image, with the same ray counts, as with
/// everything read from buffers through the CWBVH. Scenes: the default one (emissive triangles), the
/// punctual-light Cornell box (records of both kinds, with MIS), the smoke box (media, whose
/// tracking traces its own queries), a mirror box (all four tiny: everything compiled in), and the
/// fog and glass boxes (1316 and 3944 triangles: the tables only, beside the CWBVH).
#[test]
fn inline_scene_data_render_the_same_image_as_the_buffers() {
    use ashlight::integrator::Strategy;
    let inline = common::validated_context();
    let buffers = common::validated_context_buffers();
    let root = common::repo_root().join("assets");
    let load = |p: &str| ashlight::scene::load_gltf(&root.join(p), &LoadOptions::default()).unwrap();
    let base = RenderSettings { width: 24, height: 16, spp: 4, seed: 3, ..Default::default() };
    let cases = [
        ("default", default_scene(&LoadOptions::default()).unwrap(), base.clone(), true),
        (
            "punctual",
            load("punctual/cornell_punctual.gltf"),
            RenderSettings { strategy: Strategy::Mis, ..base.clone() },
            true,
        ),
        ("smoke", load("media/smoke/cornell_smoke.gltf"), base.clone(), true),
        ("mirror", load("specular/cornell_mirror.gltf"), base.clone(), true),
        ("fog", load("media/cornell_fog.gltf"), base.clone(), false),
        ("glass", load("specular/cornell_glass.gltf"), base.clone(), false),
    ];
    for (name, scene, settings, tiny) in cases {
        let gpu = ashlight::gpu_scene::GpuScene::upload(&inline, &scene, settings.background).unwrap();
        assert_eq!(gpu.inline.triangles.is_some(), tiny, "{name}: a CPU device traces tiny scenes inline");
        assert!(gpu.inline.materials.is_some() && gpu.inline.emitters.is_some(), "{name}: tables not compiled in");
        let plain = ashlight::gpu_scene::GpuScene::upload(&buffers, &scene, settings.background).unwrap();
        assert!(plain.inline.parts().is_empty(), "{name}: something compiled in with the buffers asked for");
        let a = render_scene(&inline, &scene, &settings).unwrap();
        let b = render_scene(&buffers, &scene, &settings).unwrap();
        assert!(a.image.pixels.iter().any(|p| p[0] > 0.0), "{name}: the image is black");
        assert!(a.image.pixels == b.image.pixels, "{name}: the inline scene data changed the image");
        assert_eq!(a.counters.total_rays(), b.counters.total_rays(), "{name}");
    }
    common::assert_no_validation_messages(&inline);
    common::assert_no_validation_messages(&buffers);
}
