//! The reward of docs/model.md §3–§4 and the metrics of §5 agree with an
//! independent implementation (`scripts/reference_reward.py`, written from the
//! contract alone) to 1e-9 on every number, over a few hundred seeded random
//! cases that aim at the Heaviside edges: nodes exactly at 0, ±4.5, ±5,
//! samples exactly on an obstacle's circle, zig-zags, keep-left/keep-right.
//!
//! Two sets: the one-obstacle cases of the paper's scene (the same seeded
//! cases as before several obstacles existed, unchanged), and scenes of 0–8
//! obstacles (random, overlapping, duplicated, on the walls, touching the path
//! at a node). With several obstacles R6 is the sum over obstacles of the
//! one-obstacle R6 and `obstacle_clearances_m` lists each obstacle's own
//! clearance: checked bit for bit against the same path scored with each
//! obstacle alone.

use std::io::Write;
use std::process::{Command, Stdio};

use pedplan::path::{FREE_NODES, Path};
use pedplan::personality::{COMPONENT_KEYS, Personality, Preset, WalkingSide, Weights};
use pedplan::reward::{Evaluation, evaluate, total_reward};
use pedplan::scene::{Clock, Obstacle, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

const TOL: f64 = 1e-9;
/// Node positions on the Heaviside edges of R4 and R5 and on the walls.
const EDGES: [f64; 7] = [0.0, 4.5, -4.5, 5.0, -5.0, 4.49, -0.05];

fn edge_or_uniform(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random_bool(0.3) {
        EDGES[rng.random_range(0..EDGES.len())]
    } else {
        rng.random_range(-5.0..=5.0)
    }
}

fn random_obstacle(rng: &mut ChaCha8Rng, u: &[f64; FREE_NODES]) -> Option<Obstacle> {
    let radius = rng.random_range(0.5..=2.0);
    let danger = if rng.random_bool(0.1) {
        0.0
    } else {
        rng.random_range(0.0..=1.0)
    };
    match rng.random_range(0..4) {
        0 => None,
        // Centred near a node: the path runs through or just past it.
        1 => {
            let k = rng.random_range(0..FREE_NODES);
            let x = (u[k] + rng.random_range(-1.0..=1.0) * radius).clamp(-5.0, 5.0);
            let y = -10.0 + 2.0 * k as f64 + rng.random_range(-1.0..=1.0);
            Obstacle::new(x, y, radius, danger).ok()
        }
        // Touching a straight vertical stretch at a node exactly (δ = 0).
        2 => {
            let k = rng.random_range(0..FREE_NODES);
            let r = [0.5, 1.0, 1.5, 2.0][rng.random_range(0..4)];
            let x = u[k] + if rng.random_bool(0.5) { r } else { -r };
            Obstacle::new(x, -10.0 + 2.0 * k as f64, r, danger).ok()
        }
        _ => Obstacle::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-12.0..=10.0),
            radius,
            danger,
        )
        .ok(),
    }
}

fn random_nodes(rng: &mut ChaCha8Rng, start_x: f64, goal_x: f64) -> [f64; FREE_NODES] {
    match rng.random_range(0..6) {
        0 => std::array::from_fn(|_| rng.random_range(-5.0..=5.0)),
        1 => std::array::from_fn(|_| edge_or_uniform(rng)),
        // Zig-zag between two levels.
        2 => {
            let (a, b) = (edge_or_uniform(rng), edge_or_uniform(rng));
            std::array::from_fn(|k| if k % 2 == 0 { a } else { b })
        }
        // Keep-left / keep-right offsets: a constant x a little off the centre.
        3 => {
            let x = [-0.3, 0.3, -1e-9, 1e-9, 0.0][rng.random_range(0..5)];
            [x; FREE_NODES]
        }
        // The straight line S→G, perturbed a little.
        4 => std::array::from_fn(|k| {
            let x = start_x + (goal_x - start_x) * (k + 1) as f64 / 11.0;
            (x + rng.random_range(-0.2..=0.2)).clamp(-5.0, 5.0)
        }),
        // A smooth detour.
        _ => {
            let amp = rng.random_range(-4.0..=4.0);
            std::array::from_fn(|k| {
                let s = (k + 1) as f64 / 11.0;
                (start_x + (goal_x - start_x) * s + amp * (std::f64::consts::PI * s).sin())
                    .clamp(-5.0, 5.0)
            })
        }
    }
}

fn random_personality(rng: &mut ChaCha8Rng) -> Personality {
    let mut p = Preset::ALL[rng.random_range(0..Preset::ALL.len())].personality();
    if rng.random_bool(0.5) {
        let mut w = p.weights.as_array();
        for x in &mut w {
            if rng.random_bool(0.5) {
                *x = if rng.random_bool(0.1) {
                    0.0
                } else {
                    rng.random_range(0.0..=0.5)
                };
            }
        }
        p.weights = Weights::from_array(w);
    }
    if rng.random_bool(0.5) {
        p.bias = rng.random_range(-100.0..=100.0);
    }
    if rng.random_bool(0.5) {
        p.walking_side = p.walking_side.opposite();
    }
    Personality::new(p.weights, p.bias, p.walking_side).unwrap()
}

fn cases(count: usize) -> Vec<(Scene, Personality, Path)> {
    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (start_x, goal_x) = (edge_or_uniform(&mut rng), edge_or_uniform(&mut rng));
        let u = random_nodes(&mut rng, start_x, goal_x);
        let obstacle = random_obstacle(&mut rng, &u);
        let Ok(scene) = Scene::new(start_x, goal_x, obstacle.as_slice()) else {
            continue; // an end inside the obstacle
        };
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        out.push((scene, random_personality(&mut rng), path));
    }
    out
}

fn case_json(scene: &Scene, p: &Personality, path: &Path) -> Value {
    let weights: serde_json::Map<String, Value> = COMPONENT_KEYS
        .iter()
        .zip(p.weights.as_array())
        .map(|(k, w)| (k.to_string(), json!(w)))
        .collect();
    json!({
        "start_x": scene.start().x,
        "goal_x": scene.goal().x,
        "obstacles": scene.obstacles().iter().map(|o| json!({
            "x": o.center.x, "y": o.center.y, "radius": o.radius_m, "danger": o.danger,
            "velocity": {"x": o.velocity.x, "y": o.velocity.y},
        })).collect::<Vec<_>>(),
        "depart_s": scene.clock().depart_s,
        "speed_mps": scene.clock().speed_mps,
        "weights": weights,
        "bias": p.bias,
        "walking_side": match p.walking_side { WalkingSide::Left => "left", WalkingSide::Right => "right" },
        "path": path.nodes().iter().map(|n| json!([n.x, n.y])).collect::<Vec<_>>(),
    })
}

fn run_reference(input: &Value) -> Vec<Value> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/reference_reward.py");
    let mut child = Command::new("python3")
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 must be installed to run the reference reward");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "reference_reward.py failed");
    serde_json::from_slice(&out.stdout).unwrap()
}

fn assert_close(what: &str, case: usize, rust: f64, reference: &Value) {
    let r = reference
        .as_f64()
        .unwrap_or_else(|| panic!("case {case}: {what} is not a number"));
    assert!(
        (rust - r).abs() <= TOL,
        "case {case}: {what}: rust {rust} vs reference {r} (diff {:e})",
        (rust - r).abs()
    );
}

/// Checks every number of `e` against the reference's answer `want` for case
/// `i`: the six raw components, the total, and every metric, each obstacle's
/// clearance included (same length, same order).
fn assert_agrees(i: usize, e: &Evaluation, want: &Value) {
    let c = e.reward.components;
    let raws = [
        c.shortest_path,
        c.direction_change,
        c.parallel,
        c.walking_side,
        c.boundary,
        c.obstacle,
    ];
    for (key, comp) in COMPONENT_KEYS.iter().zip(raws) {
        assert_close(key, i, comp.raw, &want["raw"][key]);
    }
    assert_close("total", i, e.reward.total, &want["total"]);
    let m = &want["metrics"];
    assert_close("length_m", i, e.metrics.length_m, &m["length_m"]);
    match e.metrics.min_clearance_m {
        Some(c) => assert_close("min_clearance_m", i, c, &m["min_clearance_m"]),
        None => assert!(m["min_clearance_m"].is_null(), "case {i}: clearance"),
    }
    let each = m["obstacle_clearances_m"]
        .as_array()
        .unwrap_or_else(|| panic!("case {i}: obstacle_clearances_m is not a list"));
    assert_eq!(
        e.metrics.obstacle_clearances_m.len(),
        each.len(),
        "case {i}: one clearance per obstacle"
    );
    for (k, (got, want)) in e.metrics.obstacle_clearances_m.iter().zip(each).enumerate() {
        assert_close(&format!("obstacle_clearances_m[{k}]"), i, *got, want);
    }
    for (key, v) in [
        ("direction_changes", e.metrics.direction_changes),
        ("wrong_side_samples", e.metrics.wrong_side_samples),
        ("boundary_samples", e.metrics.boundary_samples),
    ] {
        assert_close(key, i, v as f64, &m[key]);
    }
}

#[test]
fn the_reward_agrees_with_the_independent_python_reference_on_every_number() {
    // The one-obstacle (or no-obstacle) cases of the paper's scene, drawn
    // exactly as before several obstacles existed.
    let cases = cases(400);
    let input = Value::Array(
        cases
            .iter()
            .map(|(s, p, path)| case_json(s, p, path))
            .collect(),
    );
    let reference = run_reference(&input);
    assert_eq!(reference.len(), cases.len());
    let (mut inside, mut edge_hits, mut wrong_side, mut boundary) = (0, 0, 0, 0);
    for (i, ((scene, p, path), want)) in cases.iter().zip(&reference).enumerate() {
        assert!(scene.obstacles().len() <= 1);
        let e = evaluate(scene, p, path);
        assert_agrees(i, &e, want);
        if let Some(c) = e.metrics.min_clearance_m {
            if c < 0.0 {
                inside += 1;
            }
            if c.abs() < 1e-12 {
                edge_hits += 1;
            }
        }
        if e.metrics.wrong_side_samples > 0 && e.metrics.wrong_side_samples < 221 {
            wrong_side += 1;
        }
        if e.metrics.boundary_samples > 0 {
            boundary += 1;
        }
    }
    // The generator really reaches the interesting regions.
    assert!(inside >= 40, "only {inside} cases cross the obstacle");
    assert!(edge_hits >= 10, "only {edge_hits} cases touch the circle");
    assert!(wrong_side >= 100, "only {wrong_side} cases change sides");
    assert!(boundary >= 60, "only {boundary} cases near a wall");
}

/// Most obstacles in the several-obstacle cases.
const MOST_OBSTACLES: usize = 8;

fn random_danger(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..10) {
        0 => 0.0,
        1 => 1.0,
        _ => rng.random_range(0.0..=1.0),
    }
}

/// One obstacle for a scene that already holds `earlier`, of one of the
/// shapes that matter with several: anywhere, across the path, touching the
/// path at a node exactly, overlapping (or duplicating) an earlier one, over
/// a wall, touching the start or the goal.
fn another_obstacle(
    rng: &mut ChaCha8Rng,
    u: &[f64; FREE_NODES],
    ends: (f64, f64),
    earlier: &[Obstacle],
) -> Option<Obstacle> {
    let radius = rng.random_range(0.5..=2.0);
    let danger = random_danger(rng);
    let exact_r = [0.5, 1.0, 1.5, 2.0][rng.random_range(0..4)];
    match rng.random_range(0..8) {
        0 => Obstacle::new(
            rng.random_range(-5.0..=5.0),
            rng.random_range(-12.0..=10.0),
            radius,
            danger,
        )
        .ok(),
        1 => {
            let k = rng.random_range(0..FREE_NODES);
            let x = (u[k] + rng.random_range(-1.0..=1.0) * radius).clamp(-5.0, 5.0);
            let y = -10.0 + 2.0 * k as f64 + rng.random_range(-1.0..=1.0);
            Obstacle::new(x, y, radius, danger).ok()
        }
        // δ = 0 at a node of a vertical stretch.
        2 => {
            let k = rng.random_range(0..FREE_NODES);
            let x = u[k]
                + if rng.random_bool(0.5) {
                    exact_r
                } else {
                    -exact_r
                };
            Obstacle::new(x, -10.0 + 2.0 * k as f64, exact_r, danger).ok()
        }
        // Overlapping an earlier obstacle (its centre inside the other disc).
        3 if !earlier.is_empty() => {
            let o = earlier[rng.random_range(0..earlier.len())];
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = rng.random_range(0.0..o.radius_m);
            Obstacle::new(
                (o.center.x + d * a.cos()).clamp(-5.0, 5.0),
                (o.center.y + d * a.sin()).clamp(-12.0, 10.0),
                radius,
                danger,
            )
            .ok()
        }
        // The same disc twice, perhaps with another danger.
        4 if !earlier.is_empty() => {
            let o = earlier[rng.random_range(0..earlier.len())];
            let d = if rng.random_bool(0.5) {
                o.danger
            } else {
                danger
            };
            Obstacle::new(o.center.x, o.center.y, o.radius_m, d).ok()
        }
        // Over a wall: centre on it or just inside, the disc reaching past it.
        5 => {
            let x = [5.0, -5.0, 4.8, -4.6][rng.random_range(0..4)];
            Obstacle::new(x, rng.random_range(-12.0..=10.0), radius, danger).ok()
        }
        // Touching the start or the goal exactly (allowed: not strictly inside).
        6 => {
            if rng.random_bool(0.5) {
                Obstacle::new(ends.0, -12.0 + exact_r, exact_r, danger).ok()
            } else {
                Obstacle::new(ends.1, 10.0 - exact_r, exact_r, danger).ok()
            }
        }
        _ => {
            // One of a row of discs that touch side by side across the
            // corridor (a barrier with gaps of zero width).
            let y = [-6.0, -1.0, 4.0][rng.random_range(0..3)];
            let m = rng.random_range(0..=(5.0 / exact_r) as usize);
            Obstacle::new(-5.0 + 2.0 * exact_r * m as f64, y, exact_r, danger).ok()
        }
    }
}

fn several_obstacle_cases(count: usize) -> Vec<(Scene, Personality, Path)> {
    let mut rng = ChaCha8Rng::seed_from_u64(20261215);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        // Every count 0..=8 equally often.
        let want = out.len() % (MOST_OBSTACLES + 1);
        let (start_x, goal_x) = (edge_or_uniform(&mut rng), edge_or_uniform(&mut rng));
        let u = random_nodes(&mut rng, start_x, goal_x);
        let mut obstacles: Vec<Obstacle> = Vec::with_capacity(want);
        let mut tries = 0;
        while obstacles.len() < want && tries < 200 {
            tries += 1;
            let Some(o) = another_obstacle(&mut rng, &u, (start_x, goal_x), &obstacles) else {
                continue;
            };
            // An end strictly inside is a validation error, not a case.
            let mut with = obstacles.clone();
            with.push(o);
            if Scene::new(start_x, goal_x, &with).is_ok() {
                obstacles = with;
            }
        }
        if obstacles.len() < want {
            continue;
        }
        let scene = Scene::new(start_x, goal_x, &obstacles).unwrap();
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        out.push((scene, random_personality(&mut rng), path));
    }
    out
}

fn inside(o: &Obstacle, s: &pedplan::scene::Point) -> bool {
    (s - o.center).norm_squared() < o.radius_m * o.radius_m
}

#[test]
fn several_obstacles_agree_with_the_independent_python_reference_on_every_number() {
    let cases = several_obstacle_cases(450);
    let input = Value::Array(
        cases
            .iter()
            .map(|(s, p, path)| case_json(s, p, path))
            .collect(),
    );
    let reference = run_reference(&input);
    assert_eq!(reference.len(), cases.len());
    let mut per_count = [0usize; MOST_OBSTACLES + 1];
    let (mut crossing, mut two_at_once, mut edge_hits, mut over_wall, mut shuffled) =
        (0, 0, 0, 0, 0);
    for (i, ((scene, p, path), want)) in cases.iter().zip(&reference).enumerate() {
        let e = evaluate(scene, p, path);
        assert_agrees(i, &e, want);
        let obstacles = scene.obstacles();
        per_count[obstacles.len()] += 1;
        let samples = path.samples();
        if samples
            .iter()
            .any(|s| obstacles.iter().any(|o| inside(o, s)))
        {
            crossing += 1;
        }
        if samples
            .iter()
            .any(|s| obstacles.iter().filter(|o| inside(o, s)).count() >= 2)
        {
            two_at_once += 1;
        }
        if e.metrics
            .obstacle_clearances_m
            .iter()
            .any(|c| c.abs() < 1e-12)
            && obstacles.len() >= 2
        {
            edge_hits += 1;
        }
        if obstacles
            .iter()
            .any(|o| o.center.x.abs() + o.radius_m > 5.0)
        {
            over_wall += 1;
        }
        // The per-obstacle list is in the request's order, not sorted.
        let c = &e.metrics.obstacle_clearances_m;
        if c.windows(2).any(|w| w[0] > w[1]) && c.windows(2).any(|w| w[0] < w[1]) {
            shuffled += 1;
        }
    }
    eprintln!(
        "per count {per_count:?}; crossing {crossing}, a sample in two discs {two_at_once}, \
         edge hits {edge_hits}, over a wall {over_wall}, unsorted clearances {shuffled}"
    );
    assert!(per_count.iter().all(|&n| n == 50), "{per_count:?}");
    assert!(crossing >= 200, "only {crossing} cases cross an obstacle");
    assert!(
        two_at_once >= 60,
        "only {two_at_once} cases inside two discs at once"
    );
    assert!(
        edge_hits >= 20,
        "only {edge_hits} several-obstacle cases touch a circle"
    );
    assert!(
        over_wall >= 150,
        "only {over_wall} cases with a disc over a wall"
    );
    assert!(
        shuffled >= 100,
        "only {shuffled} cases with clearances out of order"
    );
}

/// R6 of one obstacle written out from docs/model.md §4.7 (no shortcut:
/// sample by sample through `Path::sample`).
fn one_obstacle_r6(path: &Path, o: &Obstacle) -> f64 {
    let (r2, d2) = (o.radius_m * o.radius_m, o.danger * o.danger);
    (0..=220)
        .map(|j| {
            let s = path.sample(j);
            let delta = (s - o.center).norm_squared() - r2;
            if delta < 0.0 {
                delta / r2 * d2
            } else if delta > 0.0 {
                0.01 * d2
            } else {
                0.0
            }
        })
        .sum()
}

#[test]
fn several_obstacles_are_the_one_obstacle_numbers_added_up_bit_for_bit() {
    // R6 of a scene is the sum, in the scene's order, of the R6 of each
    // obstacle alone; each listed clearance is that obstacle's own
    // min_clearance_m alone; everything else is the obstacle-free number. And
    // one obstacle alone is the one-obstacle formula.
    let cases = several_obstacle_cases(225);
    let mut checked = 0;
    for (i, (scene, p, path)) in cases.iter().enumerate() {
        let all = evaluate(scene, p, path);
        let bare = Scene::new(scene.start().x, scene.goal().x, &[]).unwrap();
        let none = evaluate(&bare, p, path);
        let (a, n) = (all.reward.components, none.reward.components);
        for (got, want) in [
            (a.shortest_path, n.shortest_path),
            (a.direction_change, n.direction_change),
            (a.parallel, n.parallel),
            (a.walking_side, n.walking_side),
            (a.boundary, n.boundary),
        ] {
            assert_eq!(got, want, "case {i}");
        }
        assert_eq!(all.metrics.length_m, none.metrics.length_m);
        let mut r6 = 0.0;
        for (k, o) in scene.obstacles().iter().enumerate() {
            let alone_scene = Scene::new(scene.start().x, scene.goal().x, &[*o]).unwrap();
            let alone = evaluate(&alone_scene, p, path);
            let raw = alone.reward.components.obstacle.raw;
            let formula = one_obstacle_r6(path, o);
            assert!(
                (raw - formula).abs() <= 1e-12,
                "case {i}, obstacle {k}: {raw} vs the formula's {formula}"
            );
            r6 += raw;
            assert_eq!(
                Some(all.metrics.obstacle_clearances_m[k]),
                alone.metrics.min_clearance_m,
                "case {i}, obstacle {k}"
            );
            assert_eq!(alone.metrics.obstacle_clearances_m.len(), 1);
            checked += 1;
        }
        assert_eq!(a.obstacle.raw, r6, "case {i}: R6 is the in-order sum");
        assert_eq!(
            all.metrics.min_clearance_m,
            all.metrics
                .obstacle_clearances_m
                .iter()
                .copied()
                .reduce(f64::min),
            "case {i}"
        );
        if scene.obstacles().is_empty() {
            assert_eq!(a.obstacle.raw, 0.0);
            assert_eq!(all.metrics.min_clearance_m, None);
        }
    }
    assert!(checked >= 800, "{checked}");
}

#[test]
fn the_order_of_the_obstacles_changes_only_the_order_of_their_clearances() {
    let cases = several_obstacle_cases(90);
    for (i, (scene, p, path)) in cases.iter().enumerate() {
        let mut reversed: Vec<Obstacle> = scene.obstacles().to_vec();
        reversed.reverse();
        let back = Scene::new(scene.start().x, scene.goal().x, &reversed).unwrap();
        let (e, r) = (evaluate(scene, p, path), evaluate(&back, p, path));
        let mut c = r.metrics.obstacle_clearances_m.clone();
        c.reverse();
        assert_eq!(c, e.metrics.obstacle_clearances_m, "case {i}");
        assert_eq!(r.metrics.min_clearance_m, e.metrics.min_clearance_m);
        // R6 is a sum of the same terms in another order: equal to rounding.
        let (a, b) = (
            e.reward.components.obstacle.raw,
            r.reward.components.obstacle.raw,
        );
        assert!(
            (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
            "case {i}: {a} vs {b}"
        );
    }
}

/// A moving obstacle timed to be near the walker: it passes through a point
/// of the straight line S→G at about the time a walker on `clock` gets
/// there, from any direction, at a walker's, a cyclist's or a vehicle's
/// speed.
fn meeting_obstacle(rng: &mut ChaCha8Rng, scene: &Scene, clock: Clock) -> Obstacle {
    let y = rng.random_range(-10.0..8.0);
    let x = rng.random_range(-5.0..5.0);
    let speed = [
        rng.random_range(0.5..1.8),
        rng.random_range(2.0..6.0),
        rng.random_range(6.0..12.0),
    ][rng.random_range(0..3)];
    let heading = rng.random_range(0.0..std::f64::consts::TAU);
    let (vx, vy) = (speed * heading.cos(), speed * heading.sin());
    let along = y - scene.start().y;
    let meet = clock.depart_s + along / clock.speed_mps + rng.random_range(-1.5..1.5);
    let radius = rng.random_range(0.5..2.0);
    let danger = random_danger(rng);
    Obstacle::moving(x - meet * vx, y - meet * vy, radius, danger, vx, vy).unwrap()
}

fn moving_cases(count: usize) -> Vec<(Scene, Personality, Path)> {
    let mut rng = ChaCha8Rng::seed_from_u64(20261218);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (start_x, goal_x) = (edge_or_uniform(&mut rng), edge_or_uniform(&mut rng));
        let clock = Clock {
            depart_s: [0.0, rng.random_range(0.0..600.0)][rng.random_range(0..2)],
            speed_mps: rng.random_range(0.5..2.5),
        };
        let plain = Scene::new(start_x, goal_x, &[]).unwrap();
        let u = random_nodes(&mut rng, start_x, goal_x);
        let obstacles: Vec<Obstacle> = (0..rng.random_range(1..=4))
            .map(|_| {
                if rng.random_bool(0.7) {
                    meeting_obstacle(&mut rng, &plain, clock)
                } else {
                    random_obstacle(&mut rng, &u)
                        .unwrap_or_else(|| Obstacle::new(3.0, 0.0, 1.0, 0.5).unwrap())
                }
            })
            .collect();
        let Ok(scene) = Scene::timed(start_x, goal_x, &obstacles, clock, "/obstacles", true) else {
            continue; // a start inside an obstacle at the departure, or a goal inside a still one
        };
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        out.push((scene, random_personality(&mut rng), path));
    }
    out
}

#[test]
fn moving_obstacles_agree_with_the_independent_python_reference_on_every_number() {
    let cases = moving_cases(400);
    let input = Value::Array(
        cases
            .iter()
            .map(|(s, p, path)| case_json(s, p, path))
            .collect(),
    );
    let want = run_reference(&input);
    let mut entered = 0;
    for (i, ((scene, p, path), want)) in cases.iter().zip(&want).enumerate() {
        let e = evaluate(scene, p, path);
        assert_agrees(i, &e, want);
        entered += usize::from(e.metrics.min_clearance_m.is_some_and(|c| c < 0.0));
        let u: [f64; FREE_NODES] = path.free_nodes();
        assert_close(
            "total_reward",
            i,
            total_reward(scene, p, &u),
            &want["total"],
        );
    }
    // The cases meet the walker: many paths enter a moving obstacle.
    assert!(
        entered > 40,
        "only {entered} of 400 paths enter an obstacle"
    );
}

#[test]
fn a_zero_velocity_and_a_departure_change_nothing_of_a_still_obstacles_numbers() {
    for (scene, p, path) in cases(200) {
        let still: Vec<Obstacle> = scene
            .obstacles()
            .iter()
            .map(|o| {
                Obstacle::moving(o.center.x, o.center.y, o.radius_m, o.danger, 0.0, 0.0).unwrap()
            })
            .collect();
        let clock = Clock {
            depart_s: 3_600.0,
            speed_mps: 0.7,
        };
        let later = Scene::timed(
            scene.start().x,
            scene.goal().x,
            &still,
            clock,
            "/obstacles",
            true,
        )
        .unwrap();
        assert_eq!(evaluate(&later, &p, &path), evaluate(&scene, &p, &path));
    }
}
