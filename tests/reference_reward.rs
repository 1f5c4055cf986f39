//! The reward of SPEC §3–§4 and the metrics of SPEC §9 agree with an
//! independent implementation (`scripts/reference_reward.py`, written from
//! SPEC.md alone) to 1e-9 on every number, over a few hundred seeded random
//! cases that aim at the Heaviside edges: nodes exactly at 0, ±4.5, ±5,
//! samples exactly on the obstacle's circle, zig-zags, keep-left/keep-right.

use std::io::Write;
use std::process::{Command, Stdio};

use pedplan::path::{FREE_NODES, Path};
use pedplan::personality::{COMPONENT_KEYS, Personality, Preset, WalkingSide, Weights};
use pedplan::reward::evaluate;
use pedplan::scene::{Obstacle, Scene};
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
        })).collect::<Vec<_>>(),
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

#[test]
fn the_reward_agrees_with_the_independent_python_reference_on_every_number() {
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
        let e = evaluate(scene, p, path);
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
            Some(c) => {
                assert_close("min_clearance_m", i, c, &m["min_clearance_m"]);
                if c < 0.0 {
                    inside += 1;
                }
                if c.abs() < 1e-12 {
                    edge_hits += 1;
                }
            }
            None => assert!(m["min_clearance_m"].is_null(), "case {i}: clearance"),
        }
        for (key, v) in [
            ("direction_changes", e.metrics.direction_changes),
            ("wrong_side_samples", e.metrics.wrong_side_samples),
            ("boundary_samples", e.metrics.boundary_samples),
        ] {
            assert_close(key, i, v as f64, &m[key]);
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
