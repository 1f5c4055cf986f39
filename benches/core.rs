//! Criterion benchmarks of the planning core: one reward evaluation (the fast
//! `total_reward` and the full `evaluate` breakdown), one SFM walk, one
//! optimiser query (no obstacle, one, four) and the JSON of one plan's
//! answer (serde_json from the derived `Serialize`, and the server's
//! writer). Results and targets: docs/benchmarks.md.
//!
//! `cargo bench --bench core`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pedplan::api::PlanQuery;
use pedplan::api::json::plan_response_json;
use pedplan::optimizer::{OptimizerConfig, optimize};
use pedplan::path::Path;
use pedplan::personality::{Preset, WalkingSide};
use pedplan::plan::respond;
use pedplan::reward::{evaluate, total_reward};
use pedplan::scene::{Obstacle, Scene};
use pedplan::sfm::{SfmParams, simulate};

/// The README's example scene: an obstacle on the default walker's line.
fn scene() -> Scene {
    Scene::new(-1.0, -2.0, &[Obstacle::new(-1.2, 0.0, 1.0, 0.8).unwrap()]).unwrap()
}

fn reward(c: &mut Criterion) {
    let scene = scene();
    let p = Preset::Default.personality();
    let u = [-1.1, -1.3, -1.8, -2.4, -2.6, -2.6, -2.4, -2.1, -2.0, -2.0];
    let path = Path::from_free_nodes(&scene, &u).unwrap();
    c.bench_function("total_reward", |b| {
        b.iter(|| total_reward(black_box(&scene), black_box(&p), black_box(&u)))
    });
    c.bench_function("evaluate", |b| {
        b.iter(|| evaluate(black_box(&scene), black_box(&p), black_box(&path)))
    });
}

fn answer_json(c: &mut Criterion) {
    let query = PlanQuery::policy(scene(), Preset::Default.personality());
    let u = [-1.1, -1.3, -1.8, -2.4, -2.6, -2.6, -2.4, -2.1, -2.0, -2.0];
    let answer = respond(&query, &u, None);
    assert_eq!(
        serde_json::to_vec(&answer).unwrap(),
        plan_response_json(&answer)
    );
    let mut group = c.benchmark_group("answer_json");
    group.bench_function("serde_json", |b| {
        b.iter(|| serde_json::to_vec(black_box(&answer)).unwrap())
    });
    group.bench_function("write_plan_response", |b| {
        b.iter(|| plan_response_json(black_box(&answer)))
    });
    group.finish();
}

fn sfm(c: &mut Criterion) {
    let scene = scene();
    let params = SfmParams::default();
    c.bench_function("sfm_simulate", |b| {
        b.iter(|| simulate(black_box(&scene), WalkingSide::Left, &params))
    });
}

fn optimiser(c: &mut Criterion) {
    let scene = scene();
    let p = Preset::Default.personality();
    let config = OptimizerConfig::default();
    let mut group = c.benchmark_group("optimizer");
    group.sample_size(30);
    group.bench_function("optimize_default", |b| {
        b.iter(|| optimize(black_box(&scene), black_box(&p), &[], &config))
    });
    let free = Scene::new(2.0, -3.0, &[]).unwrap();
    group.bench_function("optimize_no_obstacle", |b| {
        b.iter(|| optimize(black_box(&free), black_box(&p), &[], &config))
    });
    let four = four_obstacles();
    group.bench_function("optimize_four_obstacles", |b| {
        b.iter(|| optimize(black_box(&four), black_box(&p), &[], &config))
    });
    let moving = four_moving_obstacles();
    group.bench_function("optimize_four_moving_obstacles", |b| {
        b.iter(|| optimize(black_box(&moving), black_box(&p), &[], &config))
    });
    group.finish();
}

/// Four moving obstacles timed to meet the default walker (1.34 m/s,
/// leaving at clock 0) near the straight line: a cyclist crossing from the
/// right at 4 m/s (meets at y = 0), a walker coming down the corridor at
/// 1 m/s (meets near y = 6), a cart crossing from the left at 2 m/s (meets at
/// y = -6) and a scooter overtaking at 3 m/s from behind.
fn four_moving_obstacles() -> Scene {
    let at = |y: f64| (y + 12.0) / 1.34;
    Scene::new(
        -1.0,
        -2.0,
        &[
            Obstacle::moving(-1.5 + 4.0 * at(0.0), 0.0, 1.0, 0.9, -4.0, 0.0).unwrap(),
            Obstacle::moving(-1.8, 6.0 + 1.0 * at(6.0), 0.8, 0.7, 0.0, -1.0).unwrap(),
            Obstacle::moving(-1.2 - 2.0 * at(-6.0), -6.0, 1.2, 0.6, 2.0, 0.0).unwrap(),
            Obstacle::moving(-1.0, -20.0, 0.7, 0.8, 0.0, 3.0).unwrap(),
        ],
    )
    .unwrap()
}

/// The README's scene with four obstacles along the default walker's way:
/// one on its line, two leaving a gap, one near the goal.
fn four_obstacles() -> Scene {
    Scene::new(
        -1.0,
        -2.0,
        &[
            Obstacle::new(-1.2, -6.0, 1.0, 0.8).unwrap(),
            Obstacle::new(-3.0, 0.0, 1.2, 0.6).unwrap(),
            Obstacle::new(0.5, 0.5, 1.5, 1.0).unwrap(),
            Obstacle::new(-2.2, 6.0, 0.8, 0.5).unwrap(),
        ],
    )
    .unwrap()
}

criterion_group!(benches, reward, answer_json, sfm, optimiser);
criterion_main!(benches);
