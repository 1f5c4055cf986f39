//! Policy inference in-process: one plan (observation → ONNX Runtime → the
//! best of the candidate paths by exact reward → reward breakdown) and a batch
//! of 1 000, on the bundled model as it is served (four candidate paths and
//! their repairs), each scene with four obstacles. Results
//! and command: docs/benchmarks.md, section "Policy inference".
//!
//! Run with `make bench` or `cargo bench --bench policy` (needs `make ort`).

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use pedplan::api::{PlanQuery, PlannerKind};
use pedplan::path::Path;
use pedplan::personality::{Personality, WalkingSide};
use pedplan::plan::{PolicyPlanner, plan_batch, plan_one};
use pedplan::policy::observation::{OBS_DIM, encode};
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig};
use pedplan::policy::testing::random_candidate_graph;

/// Candidate paths of the bundled model.
const CANDIDATES: usize = 4;
use pedplan::reward::evaluate;
use pedplan::scene::{Obstacle, Scene};

fn queries(n: usize) -> Vec<PlanQuery> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let obstacles: Vec<Obstacle> = (0..4)
            .map(|_| {
                Obstacle::new(
                    rng.random_range(-4.0..4.0),
                    rng.random_range(-8.0..6.0),
                    rng.random_range(0.5..2.0),
                    rng.random_range(0.05..1.0),
                )
                .unwrap()
            })
            .collect();
        let Ok(scene) = Scene::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            &obstacles,
        ) else {
            continue;
        };
        let side = if out.len() % 2 == 0 {
            WalkingSide::Left
        } else {
            WalkingSide::Right
        };
        out.push(PlanQuery {
            scene,
            personality: Personality::default().with_side(side),
            frame: None,
            planner: PlannerKind::Policy,
            sfm: false,
            sfm_trajectory: true,
            model: None,
            single_obstacle: false,
        });
    }
    out
}

fn bench_policy(c: &mut Criterion) {
    // The bundled model, as served: its four candidates and their repairs.
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut config = RuntimeConfig::new(&models);
    config.sessions = 1;
    let rt = PolicyRuntime::load(&config).unwrap_or_else(|e| panic!("{e}"));

    let one = queries(1).remove(0);
    let batch = queries(1000);
    let obs_one = encode(&one.scene, &one.personality).unwrap().obs;
    let obs_batch: Vec<f32> = batch
        .iter()
        .flat_map(|q| encode(&q.scene, &q.personality).unwrap().obs)
        .collect();

    let mut g = c.benchmark_group("policy");
    g.throughput(Throughput::Elements(1));
    g.bench_function("plan_one", |b| {
        b.iter(|| plan_one(black_box(&one), Some(&rt)).unwrap())
    });
    g.bench_function("infer_1", |b| {
        b.iter(|| rt.infer(None, black_box(&obs_one), 1).unwrap())
    });
    let (_, u) = rt.plan(None, &[(one.scene, one.personality)]).unwrap();
    g.bench_function("reward_breakdown_1", |b| {
        b.iter(|| {
            let path = Path::from_free_nodes(&one.scene, black_box(&u[0])).unwrap();
            evaluate(&one.scene, &one.personality, &path)
        })
    });
    // The Rust reference forward on a random graph of the same shape.
    let graph = random_candidate_graph(2024, OBS_DIM, &[128, 128], 5.0, CANDIDATES);
    g.bench_function("forward_rust_1", |b| {
        b.iter(|| graph.forward(black_box(&obs_one)))
    });
    g.throughput(Throughput::Elements(1000));
    g.bench_function("plan_batch_1000", |b| {
        b.iter_batched_ref(
            || batch.clone(),
            |qs| plan_batch(qs, Some(&rt), true).unwrap(),
            BatchSize::LargeInput,
        )
    });
    g.bench_function("infer_1000", |b| {
        b.iter(|| rt.infer(None, black_box(&obs_batch), 1000).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_policy);
criterion_main!(benches);
