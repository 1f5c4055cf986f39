//! A traffic simulation as an integrator would drive pedplan: a stream of
//! pedestrians enters a corridor placed in the simulator's own world (at an
//! angle, docs/model.md §10) with three obstacles of different danger, and a
//! stream of cyclists crosses it (docs/model.md §10.4); every simulation tick
//! the new arrivals are planned in one `POST /v1/plan/batch` in the world
//! frame, each told the cyclists where they are now with their world
//! velocities (the tick is clock 0 of its queries), and every walker then
//! advances along its planned 12-point path by the path's own times `t` (its
//! personality's `speed_mps`). All positions are world positions, written to
//! a CSV, one row per walker and per cyclist per tick.
//!
//! `--planner auto` (the default) plans with the policy when the server's
//! default model reads motion and a query's counting obstacles fit it, else
//! with the optimiser; `--cyclist-every-s 0` sends still scenes only.
//!
//! ```text
//! pedplan serve &                       # on 127.0.0.1:8080 with models/
//! cargo run --example traffic_sim -- --url http://127.0.0.1:8080 --ticks 120 --out trajectories.csv
//! ```
//!
//! CSV columns: `tick,t_s,walker,preset,x_m,y_m,done` (a cyclist's `walker`
//! is `cyclist-<k>`, its `preset` `cyclist`).

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

#[derive(Debug, Parser)]
struct Args {
    /// Base URL of a running `pedplan serve`.
    #[arg(long, default_value = "http://127.0.0.1:8080")]
    url: String,
    /// Simulation ticks.
    #[arg(long, default_value_t = 120)]
    ticks: usize,
    /// Seconds per tick.
    #[arg(long, default_value_t = 0.5)]
    tick_s: f64,
    /// Mean new pedestrians per tick.
    #[arg(long, default_value_t = 3.0)]
    arrivals_per_tick: f64,
    /// `auto`, `policy` or `optimizer`.
    #[arg(long, default_value = "auto")]
    planner: String,
    /// Seconds between two cyclists crossing the corridor (0: none).
    #[arg(long, default_value_t = 4.0)]
    cyclist_every_s: f64,
    /// Output CSV.
    #[arg(long, default_value = "trajectories.csv")]
    out: PathBuf,
    /// Seed of the arrivals.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// World coordinates of the centre of the corridor's start line, metres.
    #[arg(long, num_args = 2, default_values_t = [250.0, -40.0])]
    origin: Vec<f64>,
    /// The corridor's walking direction, degrees counter-clockwise from the world's +x.
    #[arg(long, default_value_t = 62.0, allow_negative_numbers = true)]
    heading_deg: f64,
}

/// The world point of a corridor point (docs/model.md §10): `origin + x·r̂ + (y + 12)·f̂`.
fn to_world(origin: (f64, f64), heading_deg: f64, (x, y): (f64, f64)) -> (f64, f64) {
    let (s, c) = heading_deg.to_radians().sin_cos();
    let along = y + 12.0;
    (origin.0 + x * s + along * c, origin.1 - x * c + along * s)
}

/// One walker: its planned world polyline with the time of each point, and
/// how long it has walked.
struct Walker {
    id: usize,
    preset: &'static str,
    /// `(x, y, t)`: world metres, seconds since it entered.
    path: Vec<(f64, f64, f64)>,
    walked_s: f64,
}

impl Walker {
    fn done(&self) -> bool {
        self.walked_s >= self.path.last().unwrap().2
    }

    /// Where the walker is `walked_s` seconds after entering (linear in `t`
    /// between the path's points).
    fn position(&self) -> (f64, f64) {
        for w in self.path.windows(2) {
            let ((x0, y0, t0), (x1, y1, t1)) = (w[0], w[1]);
            if self.walked_s <= t1 && t1 > t0 {
                let f = ((self.walked_s - t0) / (t1 - t0)).max(0.0);
                return (x0 + f * (x1 - x0), y0 + f * (y1 - y0));
            }
        }
        let (x, y, _) = *self.path.last().unwrap();
        (x, y)
    }
}

/// The cyclists: crossing the corridor along its line `y = CYCLIST_Y_M`
/// from `x = CYCLIST_FROM_M` to `-CYCLIST_FROM_M` at `CYCLIST_SPEED_MPS`,
/// felt radius and danger as given.
const CYCLIST_Y_M: f64 = 2.0;
const CYCLIST_FROM_M: f64 = 30.0;
const CYCLIST_SPEED_MPS: f64 = 4.5;
const CYCLIST_RADIUS_M: f64 = 1.5;
const CYCLIST_DANGER: f64 = 0.9;

/// The cyclists on the road at `t_s`: `(k, corridor x)` of each.
fn cyclists_at(every_s: f64, t_s: f64) -> Vec<(usize, f64)> {
    if every_s <= 0.0 {
        return Vec::new();
    }
    let crossing_s = 2.0 * CYCLIST_FROM_M / CYCLIST_SPEED_MPS;
    let first = ((t_s - crossing_s) / every_s).ceil().max(0.0) as usize;
    let last = (t_s / every_s).floor() as usize;
    (first..=last)
        .map(|k| {
            (
                k,
                CYCLIST_FROM_M - (t_s - k as f64 * every_s) * CYCLIST_SPEED_MPS,
            )
        })
        .collect()
}

/// The world vector of a corridor-frame vector (rotation alone).
fn to_world_vector(heading_deg: f64, (x, y): (f64, f64)) -> (f64, f64) {
    let (s, c) = heading_deg.to_radians().sin_cos();
    (x * s + y * c, -x * c + y * s)
}

/// Whether the default model reads motion, and how many obstacles it takes.
async fn default_model(client: &reqwest::Client, url: &str) -> anyhow::Result<(bool, usize)> {
    let models: Value = client
        .get(format!("{url}/v1/models"))
        .send()
        .await?
        .json()
        .await?;
    let card = models["models"]
        .as_array()
        .and_then(|m| m.iter().find(|m| m["id"] == models["default_model"]))
        .map(|m| m["card"].clone())
        .unwrap_or(Value::Null);
    Ok((
        card["moving_obstacles"].as_bool().unwrap_or(false),
        card["max_obstacles"].as_u64().unwrap_or(0) as usize,
    ))
}

const PRESETS: [&str; 5] = [
    "default",
    "law_abiding",
    "cautious",
    "hurried",
    "keep_right",
];

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let client = reqwest::Client::new();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let origin = (args.origin[0], args.origin[1]);
    let world = |p: (f64, f64)| to_world(origin, args.heading_deg, p);
    let frame = json!({"origin": {"x": origin.0, "y": origin.1}, "heading_deg": args.heading_deg});
    // Corridor-frame positions, sent as world points: centre, felt radius, danger.
    let obstacles: Vec<Value> = [
        ((-1.5, -4.0), 1.4, 0.9),
        ((2.0, 1.0), 1.2, 0.5),
        ((-0.5, 6.0), 0.8, 0.2),
    ]
    .into_iter()
    .map(|(c, radius, danger)| {
        let (x, y) = world(c);
        json!({"x": x, "y": y, "radius": radius, "danger": danger})
    })
    .collect();
    let (reads_motion, max_obstacles) = default_model(&client, &args.url).await?;
    let w_cyclist = to_world_vector(args.heading_deg, (-CYCLIST_SPEED_MPS, 0.0));
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&args.out)?);
    writeln!(csv, "tick,t_s,walker,preset,x_m,y_m,done")?;
    let mut walkers: Vec<Walker> = Vec::new();
    let mut next_id = 0;
    let (mut planned, mut batches) = (0, 0);
    for tick in 0..args.ticks {
        // Arrivals: Poisson-ish, by Bernoulli trials.
        let n = (0..10)
            .filter(|_| rng.random_bool((args.arrivals_per_tick / 10.0).min(1.0)))
            .count();
        let t_s = tick as f64 * args.tick_s;
        let cyclists = cyclists_at(args.cyclist_every_s, t_s);
        // This tick is clock 0 of its queries: each cyclist where it is now.
        let mut scene_obstacles = obstacles.clone();
        scene_obstacles.extend(cyclists.iter().map(|(_, cx)| {
            let (x, y) = world((*cx, CYCLIST_Y_M));
            json!({"x": x, "y": y, "radius": CYCLIST_RADIUS_M, "danger": CYCLIST_DANGER,
                   "velocity": {"x": w_cyclist.0, "y": w_cyclist.1}})
        }));
        let planner = match args.planner.as_str() {
            "auto" if reads_motion && scene_obstacles.len() <= max_obstacles => "policy",
            "auto" if cyclists.is_empty() && scene_obstacles.len() <= max_obstacles => "policy",
            "auto" => "optimizer",
            other => other,
        };
        if n > 0 {
            let presets: Vec<&'static str> = (0..n)
                .map(|_| PRESETS[rng.random_range(0..PRESETS.len())])
                .collect();
            let queries: Vec<Value> = presets
                .iter()
                .map(|preset| {
                    let (sx, sy) = world((rng.random_range(-4.5..4.5), -12.0));
                    let (gx, gy) = world((rng.random_range(-4.5..4.5), 10.0));
                    json!({"frame": frame, "start": {"x": sx, "y": sy}, "goal": {"x": gx, "y": gy},
                           "obstacles": scene_obstacles, "personality": {"preset": preset}, "planner": planner})
                })
                .collect();
            let response = client
                .post(format!("{}/v1/plan/batch", args.url))
                .json(&json!({"queries": queries}))
                .send()
                .await?;
            let status = response.status();
            let body: Value = response.json().await?;
            anyhow::ensure!(
                status.is_success(),
                "the batch was refused ({status}): {body}"
            );
            batches += 1;
            for (result, preset) in body["results"].as_array().unwrap().iter().zip(presets) {
                let path = result["path"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| {
                        let f = |k: &str| p[k].as_f64().unwrap();
                        (f("x"), f("y"), f("t"))
                    })
                    .collect();
                walkers.push(Walker {
                    id: next_id,
                    preset,
                    path,
                    walked_s: 0.0,
                });
                next_id += 1;
                planned += 1;
            }
        }
        for (k, cx) in &cyclists {
            let (x, y) = world((*cx, CYCLIST_Y_M));
            writeln!(csv, "{tick},{t_s:.2},cyclist-{k},cyclist,{x:.4},{y:.4},0")?;
        }
        // Move and record everyone; walkers that arrived are written once more and dropped.
        walkers.retain_mut(|w| {
            let (x, y) = w.position();
            let done = w.done();
            let _ = writeln!(
                csv,
                "{tick},{t_s:.2},{},{},{x:.4},{y:.4},{}",
                w.id, w.preset, done as u8
            );
            w.walked_s += args.tick_s;
            !done
        });
    }
    csv.flush()?;
    println!(
        "planned {planned} pedestrians in {batches} batches over {} ticks; {} still walking; wrote {}",
        args.ticks,
        walkers.len(),
        args.out.display()
    );
    Ok(())
}
