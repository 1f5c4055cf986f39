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

/// docs/model.md §7.1, "A berth from what moves": in (m3)'s crossing the
/// answer keeps a berth that grows with the danger (the reward alone would
/// graze the cyclist at every danger), and none wider than `0.4·d²` m.
#[test]
fn the_bundled_policy_keeps_a_berth_from_a_crossing_obstacle_that_grows_with_danger() {
    use pedplan::berth::berth_m;
    use pedplan::eval::MovingScenes;
    use pedplan::path::Path;
    let rt = bundled();
    let p = Personality::default();
    let a = plan(&rt, &[(MovingScenes::scene_a(), p)]).unwrap()[0];
    let scenes = MovingScenes::new(&a);
    let dangers = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
    let queries: Vec<(Scene, Personality)> =
        dangers.iter().map(|&d| (scenes.crossing(d), p)).collect();
    let answers = plan(&rt, &queries).unwrap();
    let clearance = |(scene, p): &(Scene, Personality), u: &[f64; FREE_NODES]| {
        let path = Path::from_free_nodes(scene, u).unwrap();
        pedplan::reward::evaluate(scene, p, &path)
            .metrics
            .min_clearance_m
            .unwrap()
    };
    let c: Vec<f64> = queries
        .iter()
        .zip(&answers)
        .map(|(q, u)| clearance(q, u))
        .collect();
    for (i, &d) in dangers.iter().enumerate() {
        assert!(c[i] >= 0.25 * berth_m(d), "danger {d}: {c:?}");
        assert!(c[i] <= berth_m(d) + 0.02, "danger {d}: {c:?}");
        assert!(i == 0 || c[i] > c[i - 1], "{c:?}");
    }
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

#[test]
fn the_bundled_policy_plans_more_obstacles_than_its_slots_through_windows() {
    use pedplan::policy::windows::window_scenes;
    use pedplan::reward::total_reward;
    use pedplan::scene::Obstacle;
    let rt = bundled();
    let card = &rt.models()[0].card;
    assert!(card.obstacle_windows && card.max_obstacles >= 6, "{card:?}");
    let p = Preset::Default.personality();
    let crossing = Obstacle::moving(-12.0, 0.5, 0.8, 0.9, 1.3, 0.0).unwrap();
    let still = |x: f64, y: f64, d: f64| Obstacle::new(x, y, 0.9, d).unwrap();
    let obstacles = [
        still(-1.5, -8.0, 0.8),
        still(1.0, -4.5, 0.6),
        crossing,
        still(-2.0, 3.0, 0.9),
        still(2.5, 5.5, 0.5),
        still(-0.5, 8.0, 0.7),
    ];
    let scene = Scene::new(-1.0, -2.0, &obstacles).unwrap();
    let u = plan(&rt, &[(scene, p)]).unwrap()[0];
    // At least as good on the whole scene as each window's own answer.
    let windows = window_scenes(&scene, &p).unwrap();
    assert_eq!(windows.len(), 3);
    let reward = |v: &[f64; FREE_NODES]| total_reward(&scene, &p, v);
    let alone: Vec<(Scene, Personality)> = windows.iter().map(|w| (*w, p)).collect();
    for w in plan(&rt, &alone).unwrap() {
        assert!(reward(&u) >= reward(&w), "{} < {}", reward(&u), reward(&w));
    }
    assert!(reward(&u) > reward(&pedplan::path::straight_free_nodes(&scene)));
    // Keep-right is the mirror image; an obstacle of danger 0 changes nothing.
    let right = Preset::KeepRight.personality();
    let mirrored = plan(&rt, &[(scene.mirrored(), right)]).unwrap()[0];
    assert_eq!(mirrored.map(|x| (-x).to_bits()), u.map(f64::to_bits));
    let mut with_free = obstacles.to_vec();
    with_free.insert(2, still(0.0, 0.0, 0.0));
    let free = scene.with_obstacles(&with_free).unwrap();
    assert_eq!(plan(&rt, &[(free, p)]).unwrap()[0], u);
    // Past the card's max_obstacles, the query is refused.
    let many: Vec<Obstacle> = (0..=card.max_obstacles)
        .map(|i| {
            still(
                if i % 2 == 0 { -3.5 } else { 3.5 },
                -9.0 + 2.0 * i as f64,
                0.5,
            )
        })
        .collect();
    let crowded = scene.with_obstacles(&many).unwrap();
    assert!(rt.check(Some("default"), &crowded, &p).is_err());
}

#[test]
fn keep_right_is_the_mirror_image_of_keep_left_on_held_out_moving_and_crowded_scenes() {
    use pedplan::eval::{held_out_crowded_set, held_out_moving_set};
    use pedplan::personality::WalkingSide;
    let rt = bundled();
    let ranges = rt.models()[0].card.weight_ranges;
    let flip = |p: &Personality| match p.walking_side {
        WalkingSide::Left => p.with_side(WalkingSide::Right),
        WalkingSide::Right => p.with_side(WalkingSide::Left),
    };
    // Seeds of their own: many of these answers go through every step,
    // the escape and the windows included.
    for queries in [
        held_out_moving_set(300, 5, &ranges),
        held_out_crowded_set(300, 5, &ranges),
    ] {
        let mirrored: Vec<(Scene, Personality)> = queries
            .iter()
            .map(|(s, p)| (s.mirrored(), flip(p)))
            .collect();
        let (a, b) = (plan(&rt, &queries).unwrap(), plan(&rt, &mirrored).unwrap());
        for (i, (u, v)) in a.iter().zip(&b).enumerate() {
            assert!(
                u.iter().zip(v).all(|(x, y)| *x == -*y),
                "query {i}: {u:?} against the mirrored {v:?}"
            );
        }
    }
}
