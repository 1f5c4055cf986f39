//! docs/model.md §8 (paper Figure 4) asserted on the bundled policy
//! `models/default.onnx`, run through ONNX Runtime as the server runs it.
//!
//! Needs the ONNX Runtime library (`make ort`).

use pedplan::eval::{behaviours, held_out_set};
use pedplan::path::FREE_NODES;
use pedplan::personality::{Personality, Preset};
use pedplan::plan::PolicyPlanner;
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig, resolve_ort_library};
use pedplan::scene::Scene;

fn bundled() -> PolicyRuntime {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    PolicyRuntime::load(&RuntimeConfig {
        models_dir: models,
        ort_library: Some(resolve_ort_library(None).unwrap_or_else(|e| panic!("{e}"))),
        default_model: Some("default".into()),
        sessions: 1,
    })
    .unwrap()
}

fn plan(
    rt: &PolicyRuntime,
    queries: &[(Scene, Personality)],
) -> anyhow::Result<Vec<[f64; FREE_NODES]>> {
    Ok(rt.plan(Some("default"), queries)?.1)
}

#[test]
fn the_bundled_policy_passes_every_behaviour_check_of_the_evaluation() {
    let rt = bundled();
    let motion = rt.models()[0].card.moving_obstacles;
    let checks = behaviours(&|q: &[(Scene, Personality)]| plan(&rt, q), motion).unwrap();
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{}: {}", c.name, c.detail))
        .collect();
    assert!(checks.len() >= 7);
    assert!(failed.is_empty(), "failed: {failed:#?}");
}

#[test]
fn the_bundled_policy_serves_every_preset_and_keeps_right_by_mirroring() {
    let rt = bundled();
    let empty = pedplan::scene::Scene::new(0.0, 0.0, &[]).unwrap();
    for p in Preset::ALL {
        rt.check(Some("default"), &empty, &p.personality()).unwrap();
    }
    let scene = held_out_set(1, 3, &pedplan::train::config::default_weight_ranges())[0].0;
    let left = plan(&rt, &[(scene.mirrored(), Preset::Default.personality())]).unwrap()[0];
    let right = plan(&rt, &[(scene, Preset::KeepRight.personality())]).unwrap()[0];
    for k in 0..FREE_NODES {
        assert_eq!(right[k], -left[k]);
    }
}
