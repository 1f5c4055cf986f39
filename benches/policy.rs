//! Policy inference in-process: one plan (observation → ONNX Runtime → the
//! best of the candidate paths by exact reward → reward breakdown) and a batch
//! of 1 000, on the bundled model as it is served (four candidate paths and
//! their repairs), each scene with four obstacles, still or (the `_moving`
//! benchmarks) all four moving, timed to meet the walker; and batches of 100
//! with eight obstacles, planned through windows. Results
//! and command: docs/benchmarks.md, section "Policy inference".
//!
//! Run with `make bench` or `cargo bench --bench policy` (needs `make ort`).

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};

use pedplan::api::PlanQuery;
use pedplan::path::Path;
use pedplan::plan::{PolicyPlanner, plan_batch, plan_one};
use pedplan::policy::observation::encode_as;
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig};
use pedplan::policy::testing::random_candidate_graph;

/// Candidate paths of the bundled model.
const CANDIDATES: usize = 4;
use pedplan::distribution::{four_obstacle_scenes, obstacle_scenes};
use pedplan::reward::evaluate;

/// `n` queries with four obstacles each: still, or all moving (drawn as
/// the training distribution draws them, `crate::distribution`).
fn queries(n: usize, moving: bool) -> Vec<PlanQuery> {
    four_obstacle_scenes(n, 7, moving)
        .into_iter()
        .map(|(scene, personality)| PlanQuery::policy(scene, personality))
        .collect()
}

fn bench_policy(c: &mut Criterion) {
    // The bundled model, as served: its four candidates and their repairs.
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut config = RuntimeConfig::new(&models);
    config.sessions = 1;
    let rt = PolicyRuntime::load(&config).unwrap_or_else(|e| panic!("{e}"));

    let one = queries(1, false).remove(0);
    let batch = queries(1000, false);
    let one_moving = queries(1, true).remove(0);
    let batch_moving = queries(1000, true);
    // The bundled model's own observation layout.
    let layout = rt.models()[0]
        .card
        .layout()
        .expect("a layout this build reads");
    let encode = |q: &PlanQuery| {
        encode_as(layout, &q.scene, &q.personality)
            .unwrap()
            .features()
            .to_vec()
    };
    let obs_one = encode(&one);
    let obs_batch: Vec<f32> = batch.iter().flat_map(encode).collect();

    let mut g = c.benchmark_group("policy");
    g.throughput(Throughput::Elements(1));
    g.bench_function("plan_one", |b| {
        b.iter(|| plan_one(black_box(&one), Some(&rt)).unwrap())
    });
    // Moving scenes only for a model that reads motion (others refuse them).
    let motion = rt.models()[0].card.moving_obstacles;
    if motion {
        g.bench_function("plan_one_moving", |b| {
            b.iter(|| plan_one(black_box(&one_moving), Some(&rt)).unwrap())
        });
    }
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
    let graph = random_candidate_graph(2024, layout.dim(), &[128, 128], 5.0, CANDIDATES);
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
    if motion {
        g.bench_function("plan_batch_1000_moving", |b| {
            b.iter_batched_ref(
                || batch_moving.clone(),
                |qs| plan_batch(qs, Some(&rt), true).unwrap(),
                BatchSize::LargeInput,
            )
        });
    }
    g.bench_function("infer_1000", |b| {
        b.iter(|| rt.infer(None, black_box(&obs_batch), 1000).unwrap())
    });
    g.finish();
    // A batch of 100 with eight obstacles each, past the network's four
    // slots: planned through windows, for a card that takes them.
    let card = &rt.models()[0].card;
    if card.obstacle_windows && card.max_obstacles >= 8 {
        let mut g = c.benchmark_group("policy");
        g.throughput(Throughput::Elements(100));
        g.sample_size(20);
        for (name, moving) in [
            ("plan_batch_100_eight", false),
            ("plan_batch_100_eight_moving", true),
        ] {
            if moving && !motion {
                continue;
            }
            let eight: Vec<PlanQuery> = obstacle_scenes(100, 8, 7, moving)
                .into_iter()
                .map(|(scene, personality)| PlanQuery::policy(scene, personality))
                .collect();
            g.bench_function(name, |b| {
                b.iter_batched_ref(
                    || eight.clone(),
                    |qs| plan_batch(qs, Some(&rt), true).unwrap(),
                    BatchSize::LargeInput,
                )
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench_policy);
criterion_main!(benches);
