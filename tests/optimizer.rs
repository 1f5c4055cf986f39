//! The optimiser's contract: deterministic for a seed, and on seeded random
//! problems within max(0.5 % of |best|, 1e-4) of the best of several thorough
//! runs. The full 200-problem check is `examples/optimizer_check.rs` (see
//! docs/benchmarks.md); this is its fast CI form.

#[path = "common/optimizer_cases.rs"]
mod optimizer_cases;

use optimizer_cases::{problems, reference, tolerance};
use pedplan::optimizer::{OptimizerConfig, optimize};
use pedplan::reward::total_reward;

#[test]
fn the_default_optimiser_comes_within_tolerance_of_the_best_of_thorough_runs() {
    let mut gaps = Vec::new();
    for (i, (scene, p)) in problems(16, 7).iter().enumerate() {
        let fast = optimize(scene, p, &[], &OptimizerConfig::default());
        assert_eq!(fast.total, total_reward(scene, p, &fast.free_nodes));
        assert!(fast.free_nodes.iter().all(|x| x.abs() <= 5.0));
        let best = reference(scene, p, 2);
        let gap = best.total - fast.total;
        assert!(
            gap <= tolerance(best.total),
            "problem {i}: fast {} vs best {} (gap {gap:e}) {scene:?} {p:?}",
            fast.total,
            best.total
        );
        gaps.push(gap);
    }
    assert_eq!(gaps.len(), 16);
}

#[test]
fn the_same_seed_gives_the_same_bits_and_another_seed_an_equally_good_path() {
    for (scene, p) in problems(6, 11) {
        let config = OptimizerConfig::default();
        let a = optimize(&scene, &p, &[], &config);
        let b = optimize(&scene, &p, &[], &config);
        assert_eq!(a.total.to_bits(), b.total.to_bits());
        assert_eq!(
            a.free_nodes.map(f64::to_bits),
            b.free_nodes.map(f64::to_bits)
        );
        assert_eq!(a.evaluations, b.evaluations);
        let other = optimize(&scene, &p, &[], &OptimizerConfig { seed: 99, ..config });
        let best = a.total.max(other.total);
        assert!(best - a.total <= tolerance(best));
        assert!(best - other.total <= tolerance(best));
    }
}

#[test]
fn a_good_seed_is_never_made_worse() {
    for (scene, p) in problems(6, 5) {
        let best = reference(&scene, &p, 1);
        let seeded = optimize(&scene, &p, &[best.free_nodes], &OptimizerConfig::default());
        assert!(
            seeded.total >= best.total,
            "{} < {}",
            seeded.total,
            best.total
        );
    }
}
