//! Property tests of the facts docs/model.md §6.3 lets implementations rely on,
//! on scenes of 0–8 obstacles:
//! mirroring maps keep-left onto keep-right exactly, the bias only shifts R
//! (by `κ1·Δb`), scaling every `κ` scales R (so the best path does not move),
//! and the total is the sum of the weighted components.

use pedplan::path::{FREE_NODES, Path};
use pedplan::personality::{Personality, WalkingSide, Weights};
use pedplan::reward::{evaluate, total_reward};
use pedplan::scene::{Obstacle, Scene};
use proptest::prelude::*;

fn obstacle_strategy() -> impl Strategy<Value = Obstacle> {
    (-5.0..=5.0f64, -12.0..=10.0f64, 0.5..=2.0f64, 0.0..=1.0f64)
        .prop_map(|(x, y, r, d)| Obstacle::new(x, y, r, d).unwrap())
}

/// Scenes with 0 to 8 obstacles (one a third of the time: the paper's scene).
fn scene_strategy() -> impl Strategy<Value = Scene> {
    let obstacles = prop_oneof![
        1 => prop::collection::vec(obstacle_strategy(), 0..=1),
        1 => prop::collection::vec(obstacle_strategy(), 1..=1),
        1 => prop::collection::vec(obstacle_strategy(), 2..=8),
    ];
    (-5.0..=5.0f64, -5.0..=5.0f64, obstacles)
        .prop_filter_map("an end inside an obstacle", |(s, g, o)| {
            Scene::new(s, g, &o).ok()
        })
}

/// Nodes drawn from the whole corridor, with the Heaviside edges over-represented.
fn nodes_strategy() -> impl Strategy<Value = [f64; FREE_NODES]> {
    let node = prop_oneof![
        4 => -5.0..=5.0f64,
        1 => prop::sample::select(vec![0.0, 4.5, -4.5, 5.0, -5.0]),
    ];
    prop::array::uniform10(node)
}

fn personality_strategy() -> impl Strategy<Value = Personality> {
    (
        prop::array::uniform6(0.0..=1.0f64),
        -100.0..=100.0f64,
        prop::bool::ANY,
    )
        .prop_map(|(w, bias, left)| {
            let side = if left {
                WalkingSide::Left
            } else {
                WalkingSide::Right
            };
            Personality::new(Weights::from_array(w), bias, side).unwrap()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mirroring_maps_keep_left_onto_keep_right_exactly(
        scene in scene_strategy(), u in nodes_strategy(), p in personality_strategy()
    ) {
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        let left = evaluate(&scene, &p.with_side(WalkingSide::Left), &path);
        let right = evaluate(
            &scene.mirrored(),
            &p.with_side(WalkingSide::Right),
            &path.mirrored(),
        );
        // Negation is exact in floating point, so every number is bit-equal.
        prop_assert_eq!(left.reward, right.reward);
        prop_assert_eq!(left.metrics, right.metrics);
    }

    #[test]
    fn the_bias_shifts_the_total_by_kappa1_times_its_change(
        scene in scene_strategy(), u in nodes_strategy(), p in personality_strategy(),
        delta_b in -100.0..=100.0f64
    ) {
        let shifted = Personality { bias: p.bias + delta_b, ..p };
        let r0 = total_reward(&scene, &p, &u);
        let r1 = total_reward(&scene, &shifted, &u);
        let want = p.weights.shortest_path * delta_b;
        prop_assert!((r1 - r0 - want).abs() <= 1e-9, "{} vs {}", r1 - r0, want);
    }

    #[test]
    fn scaling_every_weight_scales_the_total_and_keeps_the_better_path_better(
        scene in scene_strategy(), u in nodes_strategy(), v in nodes_strategy(),
        p in personality_strategy(), factor in 0.01..=100.0f64
    ) {
        let scaled = Personality { weights: p.weights.scaled(factor), ..p };
        let (ru, rv) = (total_reward(&scene, &p, &u), total_reward(&scene, &p, &v));
        let (su, sv) = (total_reward(&scene, &scaled, &u), total_reward(&scene, &scaled, &v));
        let tol = 1e-12 * factor.max(1.0) * (1.0 + ru.abs().max(rv.abs()));
        prop_assert!((su - factor * ru).abs() <= tol * 100.0);
        prop_assert!((sv - factor * rv).abs() <= tol * 100.0);
        if (ru - rv).abs() > 1e-9 {
            prop_assert_eq!(ru > rv, su > sv);
        }
    }

    #[test]
    fn the_total_is_the_sum_of_the_weighted_components(
        scene in scene_strategy(), u in nodes_strategy(), p in personality_strategy()
    ) {
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        let e = evaluate(&scene, &p, &path);
        let c = e.reward.components;
        let parts = [
            c.shortest_path, c.direction_change, c.parallel,
            c.walking_side, c.boundary, c.obstacle,
        ];
        let mut sum = 0.0;
        for part in parts {
            prop_assert_eq!(part.weighted, part.raw * part.weight);
            sum += part.weighted;
        }
        prop_assert!((sum - e.reward.total).abs() <= 1e-12 * (1.0 + sum.abs()));
        // The optimiser's fast objective is the same number, bit for bit.
        prop_assert_eq!(total_reward(&scene, &p, &u), e.reward.total);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn r6_adds_over_the_obstacles_and_nothing_else_depends_on_them(
        scene in scene_strategy(), u in nodes_strategy(), p in personality_strategy(),
        split in 0usize..=8
    ) {
        // Splitting the list into two scenes: R6 of the whole is the sum of
        // the two (to rounding), the clearances are the two lists joined, and
        // every other number is the same.
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        let all = scene.obstacles();
        let split = split.min(all.len());
        let part = |o: &[Obstacle]| Scene::new(scene.start().x, scene.goal().x, o).unwrap();
        let (a, b) = (part(&all[..split]), part(&all[split..]));
        let (e, ea, eb) = (evaluate(&scene, &p, &path), evaluate(&a, &p, &path), evaluate(&b, &p, &path));
        let (r, ra, rb) = (
            e.reward.components.obstacle.raw,
            ea.reward.components.obstacle.raw,
            eb.reward.components.obstacle.raw,
        );
        prop_assert!((r - (ra + rb)).abs() <= 1e-12 * (1.0 + r.abs()), "{} vs {} + {}", r, ra, rb);
        let joined: Vec<f64> = ea.metrics.obstacle_clearances_m.iter()
            .chain(&eb.metrics.obstacle_clearances_m).copied().collect();
        prop_assert_eq!(&e.metrics.obstacle_clearances_m, &joined);
        prop_assert_eq!(e.reward.components.walking_side, ea.reward.components.walking_side);
        prop_assert_eq!(e.reward.components.shortest_path, eb.reward.components.shortest_path);
        prop_assert_eq!(e.metrics.length_m, ea.metrics.length_m);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_repairs_never_lower_the_policys_reward_and_mirror_exactly(
        scene in scene_strategy(),
        rows in prop::collection::vec(-5.0f32..=5.0, 4 * FREE_NODES),
        p in personality_strategy(),
    ) {
        // The policy planner's choice among four candidate paths (`rows`,
        // as a graph's output in the keep-left frame), with and without the
        // repairs of docs/model.md §7.1.
        use pedplan::policy::observation::encode;
        use pedplan::policy::answer::best_candidate;
        prop_assume!(p.weights.shortest_path > 0.0);
        let e = encode(&scene, &p).unwrap();
        let plain = best_candidate(&e, &rows, &scene, &p, false);
        let repaired = best_candidate(&e, &rows, &scene, &p, true);
        prop_assert!(total_reward(&scene, &p, &repaired) >= total_reward(&scene, &p, &plain));
        // The same query walking on the other side, mirrored: the mirrored
        // answer, bit for bit.
        let other = match p.walking_side {
            WalkingSide::Left => WalkingSide::Right,
            WalkingSide::Right => WalkingSide::Left,
        };
        let q = p.with_side(other);
        let em = encode(&scene.mirrored(), &q).unwrap();
        let mirrored = best_candidate(&em, &rows, &scene.mirrored(), &q, true);
        prop_assert_eq!(mirrored, repaired.map(|x| -x));
    }
}
