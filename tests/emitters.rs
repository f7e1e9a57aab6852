//! Emitter selection: the alias table over emissive triangles gives each one the probability
//! power_i / sum(power), those probabilities sum to 1, and the table realises them exactly.

mod common;

use ashlight::bvh::SceneBvh;
use ashlight::lights::{build_emitters, luminance};
use ashlight::scene::{default_scene, load_gltf, LoadOptions, Scene};

fn check(scene: &Scene) -> usize {
    let bvh = SceneBvh::build(&scene.triangles);
    let table = build_emitters(scene, &bvh.order);
    assert!(!table.is_empty(), "{}: expected emitters", scene.name);
    let power = |slot: u32| {
        let t = &scene.triangles[bvh.order[slot as usize] as usize];
        std::f64::consts::PI * t.area() as f64 * luminance(scene.materials[t.material as usize].emission) as f64
    };
    let total: f64 = table.iter().map(|e| power(e.tri)).sum();
    let pmf_sum: f64 = table.iter().map(|e| e.pmf as f64).sum();
    assert!((pmf_sum - 1.0).abs() < 1e-5, "{}: pmf sums to {pmf_sum}", scene.name);
    // Probability the GPU's alias lookup picks entry i: uniform slot j (1/n), kept with q_j, else alias_j.
    let n = table.len() as f64;
    let mut realised = vec![0.0f64; table.len()];
    for (j, e) in table.iter().enumerate() {
        realised[j] += e.q as f64 / n;
        realised[e.alias as usize] += (1.0 - e.q as f64) / n;
    }
    for (i, e) in table.iter().enumerate() {
        let want = power(e.tri) / total;
        assert!((e.pmf as f64 - want).abs() < 1e-6, "pmf {} vs power share {want}", e.pmf);
        assert!((realised[i] - want).abs() < 1e-6, "alias table realises {} for {want}", realised[i]);
    }
    table.len()
}

#[test]
fn emitter_pmf_is_power_proportional_and_sums_to_one() {
    assert_eq!(check(&default_scene(&LoadOptions::default()).unwrap()), 2, "the Cornell light is one quad");
    // Four spherical lights of equal power and different sizes (many triangles, unequal radiance).
    let veach = load_gltf(&common::repo_root().join("assets/veach/veach.gltf"), &LoadOptions::default()).unwrap();
    assert!(check(&veach) > 4);
    // A small bright light (KHR_materials_emissive_strength) beside the glass sphere.
    let kajiya = load_gltf(&common::repo_root().join("assets/specular/kajiya.gltf"), &LoadOptions::default()).unwrap();
    assert!(check(&kajiya) >= 2);
}

#[test]
fn emissive_strength_test_model_from_the_corpus() {
    let Some(corpus) = common::scene_corpus("emitters on EmissiveStrengthTest.glb") else { return };
    let strength =
        load_gltf(&corpus.join("EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb"), &LoadOptions::default())
            .unwrap();
    assert!(check(&strength) > 2);
}
