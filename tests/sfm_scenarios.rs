//! Scenario tests of the Social Force baseline (SPEC §6), with asserted numbers.

use pedplan::personality::WalkingSide;
use pedplan::scene::{GOAL_Y_M, Obstacle, Point, START_Y_M, Scene, WALL_X_M};
use pedplan::sfm::{SfmOutcome, SfmParams, simulate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIDES: [WalkingSide; 2] = [WalkingSide::Left, WalkingSide::Right];

fn run(scene: &Scene, side: WalkingSide) -> SfmOutcome {
    simulate(scene, side, &SfmParams::default())
}

fn end_time_s(o: &SfmOutcome) -> f64 {
    o.trajectory.last().unwrap().1
}

/// Largest distance of any trajectory point from the straight line S→G.
fn max_deviation_m(scene: &Scene, o: &SfmOutcome) -> f64 {
    let (s, g) = (scene.start(), scene.goal());
    let d = (g - s).normalize();
    o.trajectory
        .iter()
        .map(|(p, _)| {
            let v = p - s;
            (v.x * d.y - v.y * d.x).abs()
        })
        .fold(0.0, f64::max)
}

/// `x` where the trajectory first reaches `y`.
fn x_at(o: &SfmOutcome, y: f64) -> f64 {
    o.trajectory
        .windows(2)
        .find(|w| w[0].0.y < y && w[1].0.y >= y)
        .map(|w| {
            let (a, b) = (w[0].0, w[1].0);
            a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x)
        })
        .expect("the trajectory reaches y")
}

#[test]
fn without_an_obstacle_the_walker_goes_nearly_straight_to_the_goal() {
    // (start x, goal x, largest allowed deviation from the line S→G, m): the
    // walls' push (50·exp(-dist/0.2) m/s²) bends only paths that pass within
    // about a metre of a wall.
    for (sx, gx, bound) in [
        (-2.0, -2.0, 1e-4),
        (0.0, 0.0, 1e-9), // the walls balance exactly
        (-3.0, -1.0, 0.005),
        (2.0, -3.5, 0.005),
        (-4.0, 4.0, 0.12),
        (-4.5, -4.5, 0.8), // pushed out to about x = -3.7
    ] {
        let scene = Scene::new(sx, gx, &[]).unwrap();
        for side in SIDES {
            let o = run(&scene, side);
            assert!(o.reached_goal, "({sx}, {gx})");
            let dev = max_deviation_m(&scene, &o);
            eprintln!(
                "({sx}, {gx}) {side:?}: max deviation {dev:.4} m, {:.2} s",
                end_time_s(&o)
            );
            assert!(dev <= bound, "({sx}, {gx}): deviates {dev} m from the line");
            // 22+ m at 1.34 m/s after a short acceleration: about 17 s.
            let t = end_time_s(&o);
            let straight_s = (scene.goal() - scene.start()).norm() / 1.34;
            assert!(t > straight_s - 0.5 && t < straight_s + 1.5, "{t} s");
            for k in 1..=10 {
                let want = sx + (gx - sx) * k as f64 / 11.0;
                assert!((o.path.nodes()[k].x - want).abs() <= bound + 1e-9);
            }
        }
    }
}

#[test]
fn the_walker_never_enters_the_obstacle_or_a_wall_on_many_seeded_scenes() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut scenes = 0;
    let mut reached = 0;
    let mut closest = f64::INFINITY;
    while scenes < 300 {
        let o = Obstacle::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-10.0..=8.0),
            rng.random_range(0.5..=2.0),
            rng.random_range(0.0..=1.0),
        )
        .unwrap();
        let Ok(scene) = Scene::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-5.0..=5.0),
            &[o],
        ) else {
            continue;
        };
        scenes += 1;
        for side in SIDES {
            let out = run(&scene, side);
            for (p, t) in &out.trajectory {
                let c = o.clearance_m(p);
                closest = closest.min(c);
                assert!(c >= 0.0, "inside the obstacle at t = {t}: {p:?}");
                assert!(p.x.abs() <= WALL_X_M, "through a wall at t = {t}: {p:?}");
            }
            reached += out.reached_goal as usize;
        }
    }
    // Nearly every walk ends at the goal; some obstacles block a wall-side goal
    // or start and may hold the walker back.
    assert!(
        reached >= 570,
        "only {reached} of 600 walks reached the goal"
    );
    assert!(closest > 0.1, "closest approach {closest} m");
}

#[test]
fn the_trajectory_is_the_same_for_every_danger_level() {
    let base = run(
        &Scene::new(-1.0, -2.0, &[Obstacle::new(-1.2, 0.0, 1.0, 0.0).unwrap()]).unwrap(),
        WalkingSide::Left,
    );
    for danger in [0.1, 0.5, 0.8, 1.0] {
        let o = Obstacle::new(-1.2, 0.0, 1.0, danger).unwrap();
        let scene = Scene::new(-1.0, -2.0, &[o]).unwrap();
        let out = run(&scene, WalkingSide::Left);
        assert_eq!(out.trajectory, base.trajectory);
        assert_eq!(out.path, base.path);
    }
}

#[test]
fn a_goal_at_a_wall_is_reached_through_the_goal_line() {
    for gx in [-5.0, 5.0] {
        let scene = Scene::new(0.0, gx, &[]).unwrap();
        let o = run(&scene, WalkingSide::Left);
        assert!(o.reached_goal);
        let last = o.trajectory.last().unwrap().0;
        assert!(last.y >= GOAL_Y_M - 0.25);
        // The wall's push keeps the walker off it, more than 0.25 m from G.
        assert!((last - Point::new(gx, GOAL_Y_M)).norm() > 0.25);
        assert!(last.x.abs() < WALL_X_M - 0.3, "{last:?}");
        assert!(end_time_s(&o) < 25.0);
    }
}

/// Head-on scenes: the obstacle's centre on the straight line S→G.
fn head_on_scenes() -> Vec<Scene> {
    [
        (0.0, 0.0, 0.0, 0.0, 1.0),
        (0.0, 0.0, 0.0, 0.0, 2.0),
        (-2.0, -2.0, -2.0, -1.0, 2.0),
        (1.0, 3.0, 2.0, -1.0, 0.5),
        (-3.0, 1.0, -1.0, -1.0, 1.5),
    ]
    .into_iter()
    .map(|(sx, gx, ox, oy, r)| {
        Scene::new(sx, gx, &[Obstacle::new(ox, oy, r, 0.7).unwrap()]).unwrap()
    })
    .collect()
}

#[test]
fn a_head_on_obstacle_is_passed_on_the_preferred_side_without_stalling() {
    for scene in head_on_scenes() {
        let o = scene.obstacles()[0];
        for side in SIDES {
            let out = run(&scene, side);
            assert!(out.reached_goal);
            let t = end_time_s(&out);
            assert!(t < 30.0, "{scene:?} {side:?}: {t} s");
            let x = x_at(&out, o.center.y);
            match side {
                WalkingSide::Left => assert!(x < o.center.x - o.radius_m, "{x}"),
                WalkingSide::Right => assert!(x > o.center.x + o.radius_m, "{x}"),
            }
        }
    }
}

#[test]
fn without_the_tie_break_a_symmetric_head_on_walker_stalls_until_the_time_limit() {
    // The reason for SPEC §6's tie-break: on the axis of symmetry the forces
    // balance exactly and nothing pushes the walker sideways.
    let no_tie_break = SfmParams {
        head_on_tolerance_deg: 0.0,
        ..SfmParams::default()
    };
    let scene = head_on_scenes()[0];
    let out = simulate(&scene, WalkingSide::Left, &no_tie_break);
    assert!(!out.reached_goal);
    assert_eq!(end_time_s(&out), 60.0);
    let last = out.trajectory.last().unwrap().0;
    assert!(last.y < 0.0 && last.y > START_Y_M);
    let with = run(&scene, WalkingSide::Left);
    assert!(end_time_s(&with) < 25.0);
}
