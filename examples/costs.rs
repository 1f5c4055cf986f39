//! Measures the admission weights of `src/server/admission.rs`: the time one
//! policy query, one optimiser query, the SFM and the SFM's trajectory in the
//! answer take, each with its JSON as the server writes it
//! (`api::json`), on one thread; and, with the bundled model, a policy query
//! of the policy benchmark whose four obstacles all move against one whose
//! four obstacles stand still.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release --example costs` (needs `make ort`).

use std::time::Instant;

use pedplan::api::json::{plan_response_json, write_sfm};
use pedplan::api::{PlanQuery, PlanRequest, SfmResultDto};
use pedplan::plan::{optimizer_response, plan_batch, sfm_result_with};
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig};
use pedplan::policy::testing::write_random_model;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn queries(n: usize, planner: &str) -> Vec<PlanQuery> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let json = serde_json::json!({
            "start": {"x": rng.random_range(-4.5..4.5)},
            "goal": {"x": rng.random_range(-4.5..4.5)},
            "obstacle": {"x": rng.random_range(-4.0..4.0), "y": rng.random_range(-8.0..6.0),
                         "radius": rng.random_range(0.5..2.0), "danger": rng.random_range(0.0..1.0)},
            "planner": planner,
        });
        let request: PlanRequest = serde_json::from_value(json).expect("a plan request");
        if let Ok(q) = PlanQuery::try_from(&request) {
            out.push(q);
        }
    }
    out
}

/// Seconds per query of planning `queries` with `runtime`, JSON included.
fn per_query_s(queries: &[PlanQuery], runtime: &PolicyRuntime) -> anyhow::Result<f64> {
    let _ = plan_batch(&queries[..50], Some(runtime), true)?;
    let t = Instant::now();
    for a in plan_batch(queries, Some(runtime), true)? {
        std::hint::black_box(plan_response_json(&a));
    }
    Ok(t.elapsed().as_secs_f64() / queries.len() as f64)
}

fn sfm_json(sfm: &SfmResultDto) -> Vec<u8> {
    let mut out = Vec::new();
    write_sfm(&mut out, sfm);
    out
}

fn main() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    write_random_model(dir.path(), "default", 7)?;
    let runtime = PolicyRuntime::load(&RuntimeConfig::new(dir.path()))?;

    // Policy: a batch of 2 000, inference + scoring + JSON.
    let policy = queries(2000, "policy");
    let _ = plan_batch(&policy[..100], Some(&runtime), true)?;
    let t = Instant::now();
    let answers = plan_batch(&policy, Some(&runtime), true)?;
    let bytes: usize = answers.iter().map(|a| plan_response_json(a).len()).sum();
    let policy_s = t.elapsed().as_secs_f64() / policy.len() as f64;

    // Optimiser: 100 queries seeded by the policy, as the server runs them.
    let optimizer = queries(100, "optimizer");
    let t = Instant::now();
    for q in &optimizer {
        let r = optimizer_response(q, None, None);
        std::hint::black_box(plan_response_json(&r));
    }
    let optimizer_s = t.elapsed().as_secs_f64() / optimizer.len() as f64;

    // SFM without and with its trajectory (simulation, scoring, JSON).
    let t = Instant::now();
    for q in &policy[..500] {
        let r = sfm_result_with(&q.scene, &q.personality, None, false);
        std::hint::black_box(sfm_json(&r));
    }
    let sfm_s = t.elapsed().as_secs_f64() / 500.0;
    let t = Instant::now();
    let mut trajectory_bytes = 0;
    for q in &policy[..500] {
        let r = sfm_result_with(&q.scene, &q.personality, None, true);
        trajectory_bytes += sfm_json(&r).len();
    }
    let sfm_trajectory_s = t.elapsed().as_secs_f64() / 500.0;

    println!(
        "policy query:        {:8.1} µs  ({} B of JSON)",
        policy_s * 1e6,
        bytes / policy.len()
    );
    println!(
        "optimiser query:     {:8.1} µs  = {:.0} policy queries",
        optimizer_s * 1e6,
        optimizer_s / policy_s
    );
    println!(
        "SFM:                 {:8.1} µs  = {:.1} policy queries",
        sfm_s * 1e6,
        sfm_s / policy_s
    );
    println!(
        "SFM trajectory:      {:8.1} µs  = {:.1} policy queries ({} B of JSON with it)",
        (sfm_trajectory_s - sfm_s) * 1e6,
        (sfm_trajectory_s - sfm_s) / policy_s,
        trajectory_bytes / 500
    );

    // The bundled model, which reads motion: four moving obstacles against four still.
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut config = RuntimeConfig::new(&bundled);
    config.sessions = 1;
    let bundled = PolicyRuntime::load(&config)?;
    // The queries of the policy benchmark (`benches/policy.rs`).
    let scenes = |count: usize, moving: bool| -> Vec<PlanQuery> {
        pedplan::distribution::obstacle_scenes(1000, count, 7, moving)
            .into_iter()
            .map(|(scene, personality)| PlanQuery::policy(scene, personality))
            .collect()
    };
    let still_s = per_query_s(&scenes(4, false), &bundled)?;
    for (count, moving) in [(4, true), (6, false), (6, true), (8, false), (8, true)] {
        let s = per_query_s(&scenes(count, moving), &bundled)?;
        let kind = if moving { "moving" } else { "still" };
        println!(
            "bundled, {count} {kind:6}    {:8.1} µs  = {:.0} with 4 still",
            s * 1e6,
            s / still_s
        );
    }
    println!("bundled, 4 still     {:8.1} µs", still_s * 1e6);
    Ok(())
}
