//! Writes a random-weights fixture policy model (`<id>.onnx` + `<id>.json`)
//! into a folder, for running the server without a trained model (the
//! browser test does, when `models/default.onnx` is absent) and for the HTTP
//! benchmarks: a real ONNX model with the real observation layout that plans
//! poorly.
//!
//! `cargo run --example fixture_model -- <folder> [id] [seed] [hidden]`
//!
//! `hidden` (e.g. `128,128`, the trained model's widths, so that it costs
//! what the trained model costs) defaults to the small test fixture's.

use std::path::PathBuf;

use pedplan::policy::observation::OBS_DIM;
use pedplan::policy::onnx::write_model;
use pedplan::policy::testing::{FIXTURE_HIDDEN, fixture_card, random_graph};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or_else(|| {
        anyhow::anyhow!("usage: fixture_model <folder> [id] [seed] [hidden, e.g. 128,128]")
    })?);
    let id = args.next().unwrap_or_else(|| "default".to_string());
    let seed: u64 = match args.next() {
        Some(s) => s
            .parse()
            .map_err(|e| anyhow::anyhow!("seed {s:?} is not a whole number: {e}"))?,
        None => 7,
    };
    let hidden: Vec<usize> = match args.next() {
        Some(h) => h
            .split(',')
            .map(|w| {
                w.trim()
                    .parse()
                    .map_err(|e| anyhow::anyhow!("hidden width {w:?}: {e}"))
            })
            .collect::<anyhow::Result<_>>()?,
        None => FIXTURE_HIDDEN.to_vec(),
    };
    std::fs::create_dir_all(&dir)?;
    // The same graph and card as `testing::write_random_model` for the default widths.
    let graph = random_graph(seed, OBS_DIM, &hidden, 5.0);
    let mut card = fixture_card();
    card.training.seed = seed;
    write_model(&dir, &id, &graph, &card)?;
    println!(
        "fixture model {id} (seed {seed}, hidden {hidden:?}) written to {}",
        dir.display()
    );
    Ok(())
}
