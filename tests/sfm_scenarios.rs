//! Scenario tests of the Social Force baseline (docs/model.md §7), with asserted numbers.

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
    // The reason for docs/model.md §7's tie-break: on the axis of symmetry the forces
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

// ---------------------------------------------------------------------------
// Several obstacles (docs/model.md §7.3): each obstacle pushes on its own, the
// pushes add, and the head-on tie-break applies to each obstacle.

fn obstacle(x: f64, y: f64, radius: f64, danger: f64) -> Obstacle {
    Obstacle::new(x, y, radius, danger).unwrap()
}

/// The smallest clearance of the trajectory from each obstacle, in order.
fn clearances(scene: &Scene, out: &SfmOutcome) -> Vec<f64> {
    scene
        .obstacles()
        .iter()
        .map(|o| {
            out.trajectory
                .iter()
                .map(|(p, _)| o.clearance_m(p))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

#[test]
fn two_obstacles_either_side_of_the_line_are_passed_straight_between() {
    // A gap of 2.4 m centred on the straight line x = 0: the two pushes are
    // mirror images and cancel exactly, as the walls' do.
    let scene = Scene::new(
        0.0,
        0.0,
        &[obstacle(-2.2, 0.0, 1.0, 0.9), obstacle(2.2, 0.0, 1.0, 0.4)],
    )
    .unwrap();
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal, "{side:?}");
        let dev = out
            .trajectory
            .iter()
            .map(|(p, _)| p.x.abs())
            .fold(0.0, f64::max);
        assert!(dev <= 1e-9, "{side:?}: strays {dev} m from x = 0");
        let c = clearances(&scene, &out);
        eprintln!(
            "between {side:?}: clearances {c:?}, {:.2} s",
            end_time_s(&out)
        );
        // 1.2 m at y = 0; the trajectory's points lie a few cm either side.
        for c in c {
            assert!((1.2..1.2 + 1e-3).contains(&c), "{c}");
        }
        // The pushes (U0/R·exp(-1.2/0.2) ≈ 0.12 m/s² each) only cancel: the
        // walk takes as long as without the obstacles.
        let free = run(&Scene::new(0.0, 0.0, &[]).unwrap(), side);
        assert!((end_time_s(&out) - end_time_s(&free)).abs() < 1e-9);
    }
}

#[test]
fn an_off_centre_gap_between_two_obstacles_is_walked_through_pushed_to_its_middle() {
    // Gap from x = -1.5 to x = 1.0 (middle -0.25) at y = 0; the walker's line
    // x = 0.5 runs 0.5 m from the right-hand disc, whose push shifts it left.
    let scene = Scene::new(
        0.5,
        0.5,
        &[obstacle(-2.5, 0.0, 1.0, 0.5), obstacle(2.0, 0.0, 1.0, 0.5)],
    )
    .unwrap();
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal);
        let x = x_at(&out, 0.0);
        let c = clearances(&scene, &out);
        eprintln!("off-centre gap {side:?}: x at y=0 {x:.4}, clearances {c:?}");
        assert!(x > -1.5 && x < 1.0, "{side:?}: not through the gap ({x})");
        assert!(x < 0.5, "{side:?}: the nearer disc pushes harder ({x})");
        assert!(c.iter().all(|&c| c > 0.3), "{c:?}");
        // No tie-break here: both sides walk the same path.
    }
    assert_eq!(
        run(&scene, WalkingSide::Left).trajectory,
        run(&scene, WalkingSide::Right).trajectory
    );
}

#[test]
fn two_head_on_obstacles_in_a_row_are_each_passed_on_the_preferred_side() {
    // Both centres on the straight line S→G (x = 0): each one's push is
    // head-on in turn and the tie-break turns it towards the walking side.
    let scene = Scene::new(
        0.0,
        0.0,
        &[obstacle(0.0, -5.0, 1.0, 0.7), obstacle(0.0, 4.0, 1.5, 0.2)],
    )
    .unwrap();
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal, "{side:?}");
        let t = end_time_s(&out);
        assert!(t < 30.0, "{side:?}: stalled, {t} s");
        for o in scene.obstacles() {
            let x = x_at(&out, o.center.y);
            eprintln!("in a row {side:?}: x at y = {} is {x:.4}", o.center.y);
            match side {
                WalkingSide::Left => assert!(x < o.center.x - o.radius_m, "{x}"),
                WalkingSide::Right => assert!(x > o.center.x + o.radius_m, "{x}"),
            }
        }
        assert!(clearances(&scene, &out).iter().all(|&c| c >= 0.0));
    }
}

#[test]
fn without_the_tie_break_the_walker_stalls_at_the_first_of_two_head_on_obstacles() {
    let no_tie_break = SfmParams {
        head_on_tolerance_deg: 0.0,
        ..SfmParams::default()
    };
    let scene = Scene::new(
        0.0,
        0.0,
        &[obstacle(0.0, -5.0, 1.0, 0.7), obstacle(0.0, 4.0, 1.5, 0.2)],
    )
    .unwrap();
    let out = simulate(&scene, WalkingSide::Left, &no_tie_break);
    assert!(!out.reached_goal);
    assert_eq!(end_time_s(&out), 60.0);
    let last = out.trajectory.last().unwrap().0;
    // Held in front of the first disc (y < -6), on the axis.
    assert!(last.y < -6.0 && last.y > START_Y_M, "{last:?}");
    assert_eq!(last.x, 0.0);
}

/// Three discs in a slalom across the straight line x = 0.
fn slalom() -> Scene {
    Scene::new(
        0.0,
        0.0,
        &[
            obstacle(0.8, -6.0, 1.2, 0.3),
            obstacle(-0.8, -1.0, 1.2, 0.9),
            obstacle(0.8, 4.0, 1.2, 0.6),
        ],
    )
    .unwrap()
}

#[test]
fn three_obstacles_in_a_slalom_are_passed_around_each_and_the_goal_is_reached() {
    let scene = slalom();
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal, "{side:?}");
        let t = end_time_s(&out);
        let c = clearances(&scene, &out);
        let xs: Vec<f64> = scene
            .obstacles()
            .iter()
            .map(|o| x_at(&out, o.center.y))
            .collect();
        eprintln!("slalom {side:?}: {t:.2} s, x at each disc {xs:?}, clearances {c:?}");
        assert!(t < 25.0, "{t} s");
        assert!(c.iter().all(|&c| c > 0.0), "{c:?}");
        // Each disc is passed outside it.
        for (x, o) in xs.iter().zip(scene.obstacles()) {
            assert!(
                *x < o.center.x - o.radius_m || *x > o.center.x + o.radius_m,
                "{xs:?}"
            );
        }
        if side == WalkingSide::Left {
            // Pushed left by the first disc, the walker is left of the
            // second's centre, so that one pushes it further left: it passes
            // all three on their left, widest at the middle one.
            for (x, want) in xs.iter().zip([-1.3124, -2.8377, -1.8448]) {
                assert!((x - want).abs() < 1e-3, "{xs:?}");
            }
            assert!((t - 21.05).abs() < 0.01, "{t}");
        }
    }
}

#[test]
fn with_several_obstacles_the_trajectory_is_the_same_for_every_danger_level() {
    let scenes = [
        slalom(),
        Scene::new(
            0.0,
            0.0,
            &[obstacle(0.0, -5.0, 1.0, 0.7), obstacle(0.0, 4.0, 1.5, 0.2)],
        )
        .unwrap(),
    ];
    for scene in scenes {
        for side in SIDES {
            let base = run(&scene, side);
            for dangers in [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.1, 0.95, 0.5]] {
                let moved: Vec<Obstacle> = scene
                    .obstacles()
                    .iter()
                    .zip(dangers)
                    .map(|(o, d)| obstacle(o.center.x, o.center.y, o.radius_m, d))
                    .collect();
                let other = scene.with_obstacles(&moved).unwrap();
                let out = run(&other, side);
                assert_eq!(out.trajectory, base.trajectory, "{dangers:?}");
                assert_eq!(out.path, base.path);
            }
        }
    }
}

#[test]
fn a_mirrored_scene_walked_keeping_right_is_the_mirror_image_of_keeping_left() {
    // x → -x maps keep-left onto keep-right exactly (docs/model.md §6.3),
    // tie-breaks included: every position is the mirror image, bit for bit.
    let scenes = [
        slalom(),
        Scene::new(
            0.0,
            0.0,
            &[obstacle(0.0, -5.0, 1.0, 0.7), obstacle(0.0, 4.0, 1.5, 0.2)],
        )
        .unwrap(),
        Scene::new(
            -1.5,
            2.0,
            &[
                obstacle(-1.2, -7.0, 0.8, 0.5),
                obstacle(0.3, -1.0, 1.6, 0.5),
                obstacle(2.1, 5.0, 1.0, 0.5),
            ],
        )
        .unwrap(),
    ];
    for scene in scenes {
        let left = run(&scene, WalkingSide::Left);
        let right = run(&scene.mirrored(), WalkingSide::Right);
        assert_eq!(left.reached_goal, right.reached_goal);
        assert_eq!(left.trajectory.len(), right.trajectory.len());
        for ((a, ta), (b, tb)) in left.trajectory.iter().zip(&right.trajectory) {
            assert_eq!((a.x, a.y, ta), (-b.x, b.y, tb));
        }
        assert_eq!(left.path, right.path.mirrored());
    }
}

#[test]
fn the_same_disc_listed_twice_pushes_twice_as_hard() {
    // The pushes add: a duplicate doubles the obstacle's push, so the walker
    // keeps farther from it than from the disc alone.
    let o = obstacle(-0.6, 0.0, 1.0, 0.5);
    let once = Scene::new(0.0, 0.0, &[o]).unwrap();
    let twice = Scene::new(0.0, 0.0, &[o, o]).unwrap();
    let (a, b) = (
        run(&once, WalkingSide::Left),
        run(&twice, WalkingSide::Left),
    );
    let (ca, cb) = (clearances(&once, &a)[0], clearances(&twice, &b)[0]);
    let (xa, xb) = (x_at(&a, 0.0), x_at(&b, 0.0));
    eprintln!("once: clearance {ca:.4}, x {xa:.4}; twice: clearance {cb:.4}, x {xb:.4}");
    assert!(a.reached_goal && b.reached_goal);
    assert!(xa > o.center.x + o.radius_m && xb > xa, "{xa} {xb}");
    assert!(cb > ca, "{ca} {cb}");
}

#[test]
fn the_walker_never_enters_any_of_several_obstacles_on_many_seeded_scenes() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut scenes, mut walks, mut reached) = (0, 0, 0);
    let mut closest = f64::INFINITY;
    while scenes < 200 {
        let n = 2 + scenes % 2; // two or three obstacles
        let obstacles: Vec<Obstacle> = (0..n)
            .map(|_| {
                obstacle(
                    rng.random_range(-5.0..=5.0),
                    rng.random_range(-10.0..=8.0),
                    rng.random_range(0.5..=1.5),
                    rng.random_range(0.0..=1.0),
                )
            })
            .collect();
        let Ok(scene) = Scene::new(
            rng.random_range(-4.0..=4.0),
            rng.random_range(-4.0..=4.0),
            &obstacles,
        ) else {
            continue;
        };
        scenes += 1;
        for side in SIDES {
            let out = run(&scene, side);
            walks += 1;
            for (p, t) in &out.trajectory {
                for o in scene.obstacles() {
                    let c = o.clearance_m(p);
                    closest = closest.min(c);
                    assert!(c >= 0.0, "inside {o:?} at t = {t}: {p:?}");
                }
                assert!(p.x.abs() <= WALL_X_M, "through a wall at t = {t}: {p:?}");
            }
            reached += out.reached_goal as usize;
        }
    }
    eprintln!("{reached} of {walks} walks reached the goal; closest approach {closest:.3} m");
    assert!(reached * 100 >= walks * 90, "only {reached} of {walks}");
    assert!(closest > 0.05, "closest approach {closest} m");
}

// ---------------------------------------------------------------------------
// Moving obstacles (docs/model.md §10.4): each step an obstacle pushes from
// where it is at the step's start, clock time depart_s + t.

/// The smallest clearance of the trajectory from `o` where it is at each
/// point's clock time (the trajectory's `t` is simulated time from the
/// departure).
fn clearance_in_space_and_time(scene: &Scene, o: &Obstacle, out: &SfmOutcome) -> f64 {
    let depart = scene.clock().depart_s;
    out.trajectory
        .iter()
        .map(|(p, t)| (p - o.center_at(depart + t)).norm() - o.radius_m)
        .fold(f64::INFINITY, f64::min)
}

/// A walker from x = 0 to x = 0 leaving at clock 5 s, and `o`.
fn timed_scene(o: Obstacle) -> Scene {
    let clock = pedplan::scene::Clock {
        depart_s: 5.0,
        speed_mps: pedplan::personality::DEFAULT_SPEED_MPS,
    };
    Scene::timed(0.0, 0.0, &[o], clock, "/obstacles", true).unwrap()
}

#[test]
fn a_crossing_obstacle_pushes_from_where_it_is_and_the_walker_gives_way() {
    // Radius 1, crossing y = 0 right to left at 1.5 m/s, at x = 0 at clock
    // 5 + 12/1.34 s, when the straight-line walker would get there.
    let meet = 5.0 + 12.0 / 1.34;
    let o = Obstacle::moving(1.5 * meet, 0.0, 1.0, 0.9, -1.5, 0.0).unwrap();
    let scene = timed_scene(o);
    let frozen = Scene::new(0.0, 0.0, &[Obstacle::new(0.0, 0.0, 1.0, 0.9).unwrap()]).unwrap();
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal);
        let c = clearance_in_space_and_time(&scene, &o, &out);
        let dev = max_deviation_m(&scene, &out);
        let t = end_time_s(&out);
        eprintln!("crossing {side:?}: clearance {c:.4} m, deviation {dev:.4} m, {t:.3} s");
        let (want_c, want_dev, want_t) = CROSSING[side as usize];
        assert!((c - want_c).abs() < 1e-3, "{side:?}: clearance {c}");
        assert!((dev - want_dev).abs() < 1e-3, "{side:?}: deviation {dev}");
        assert!((t - want_t).abs() < 0.02, "{side:?}: {t} s");
        // Not the walk around the obstacle frozen where it meets the line.
        assert_ne!(out.path, run(&frozen, side).path);
    }
}

/// (clearance in space and time m, largest deviation m, walking time s) of
/// the crossing scene for keep-left and keep-right, measured.
const CROSSING: [(f64, f64, f64); 2] = [(0.3058, 0.8541, 18.950), (0.3058, 0.8499, 18.950)];

#[test]
fn an_oncoming_obstacle_is_passed_on_the_preferred_side_where_it_is_then() {
    // Radius 1 coming down the corridor along x = 0 at 1 m/s, at y = 8 at
    // the departure (clock 5 s): head-on. At full speed they would draw
    // level near y = -0.5 (a still obstacle at y = 8 is met at y = 8); its
    // push from ahead slows the SFM walker, so they draw level at y = -4.28.
    let o = Obstacle::moving(0.0, 8.0 + 5.0, 1.0, 0.7, 0.0, -1.0).unwrap();
    let scene = timed_scene(o);
    for side in SIDES {
        let out = run(&scene, side);
        assert!(out.reached_goal);
        let c = clearance_in_space_and_time(&scene, &o, &out);
        // Where the walker passes it: the first point level with it.
        let (level, t_level) = out
            .trajectory
            .iter()
            .find(|(p, t)| p.y >= o.center_at(5.0 + t).y)
            .copied()
            .unwrap();
        let beside = level.x - o.center_at(5.0 + t_level).x;
        eprintln!(
            "oncoming {side:?}: clearance {c:.4} m, level at y {:.3} m, {beside:.4} m beside it",
            level.y
        );
        match side {
            WalkingSide::Left => assert!(beside < -o.radius_m, "{beside}"),
            WalkingSide::Right => assert!(beside > o.radius_m, "{beside}"),
        }
        let (want_c, want_y) = ONCOMING[side as usize];
        assert!((c - want_c).abs() < 1e-3, "{side:?}: clearance {c}");
        assert!(
            (level.y - want_y).abs() < 0.05,
            "{side:?}: level at y {}",
            level.y
        );
    }
}

/// (clearance in space and time m, y where the walker is level with it) of the oncoming
/// scene for keep-left and keep-right, measured.
const ONCOMING: [(f64, f64); 2] = [(0.2264, -4.280), (0.2264, -4.280)];
