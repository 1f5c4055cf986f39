//! A traffic simulation as an integrator would drive pedplan: a stream of
//! pedestrians enters a corridor with one obstacle; every simulation tick the
//! new arrivals are planned in one `POST /v1/plan/batch`, and every walker
//! then advances along its planned 12-point path at its own speed. All
//! positions are written to a CSV, one row per walker per tick.
//!
//! ```text
//! pedplan serve &                       # on 127.0.0.1:8080 with models/
//! cargo run --example traffic_sim -- --url http://127.0.0.1:8080 --ticks 120 --out trajectories.csv
//! ```
//!
//! CSV columns: `tick,t_s,walker,preset,x_m,y_m,done`.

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
    /// `policy` or `optimizer`.
    #[arg(long, default_value = "policy")]
    planner: String,
    /// Output CSV.
    #[arg(long, default_value = "trajectories.csv")]
    out: PathBuf,
    /// Seed of the arrivals.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// One walker: its planned polyline and how far along it it is.
struct Walker {
    id: usize,
    preset: &'static str,
    path: Vec<(f64, f64)>,
    speed_m_s: f64,
    walked_m: f64,
}

impl Walker {
    fn length_m(&self) -> f64 {
        self.path
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum()
    }

    /// The point `walked_m` metres along the path.
    fn position(&self) -> (f64, f64) {
        let mut left = self.walked_m;
        for w in self.path.windows(2) {
            let seg = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            if left <= seg && seg > 0.0 {
                let f = left / seg;
                return (
                    w[0].0 + f * (w[1].0 - w[0].0),
                    w[0].1 + f * (w[1].1 - w[0].1),
                );
            }
            left -= seg;
        }
        *self.path.last().unwrap()
    }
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
    let obstacle = json!({"x": 0.5, "y": 0.0, "radius": 1.5, "danger": 0.9});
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
        if n > 0 {
            let presets: Vec<&'static str> = (0..n)
                .map(|_| PRESETS[rng.random_range(0..PRESETS.len())])
                .collect();
            let queries: Vec<Value> = presets
                .iter()
                .map(|preset| {
                    json!({"start": {"x": rng.random_range(-4.5..4.5)}, "goal": {"x": rng.random_range(-4.5..4.5)},
                           "obstacle": obstacle, "personality": {"preset": preset}, "planner": args.planner})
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
                    .map(|p| (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap()))
                    .collect();
                walkers.push(Walker {
                    id: next_id,
                    preset,
                    path,
                    speed_m_s: rng.random_range(1.0..1.6),
                    walked_m: 0.0,
                });
                next_id += 1;
                planned += 1;
            }
        }
        // Move and record everyone; walkers that arrived are written once more and dropped.
        let t_s = tick as f64 * args.tick_s;
        walkers.retain_mut(|w| {
            let (x, y) = w.position();
            let done = w.walked_m >= w.length_m();
            let _ = writeln!(
                csv,
                "{tick},{t_s:.2},{},{},{x:.4},{y:.4},{}",
                w.id, w.preset, done as u8
            );
            w.walked_m += w.speed_m_s * args.tick_s;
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
