//! Writes a random-weights fixture policy model (`<id>.onnx` + `<id>.json`)
//! into a folder, for benchmarks and demos while no trained model exists:
//! a real ONNX model with the real observation layout that plans poorly.
//! The default hidden widths, 128,128, are the trained model's, so that it
//! costs what the trained model costs.
//!
//! `cargo run --release --example fixture_model -- DIR [ID] [SEED] [HIDDEN]`
//! e.g. `... -- /tmp/models default 7 128,128`

use pedplan::policy::observation::OBS_DIM;
use pedplan::policy::onnx::write_model;
use pedplan::policy::testing::{fixture_card, random_graph};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .ok_or("usage: fixture_model DIR [ID] [SEED] [HIDDEN]")?;
    let id = args.next().unwrap_or_else(|| "default".to_string());
    let seed: u64 = args.next().map_or(Ok(7), |s| s.parse())?;
    let hidden: Vec<usize> = args
        .next()
        .unwrap_or_else(|| "128,128".to_string())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let graph = random_graph(seed, OBS_DIM, &hidden, 5.0);
    let mut card = fixture_card();
    card.training.seed = seed;
    write_model(std::path::Path::new(&dir), &id, &graph, &card)?;
    eprintln!(
        "wrote {dir}/{id}.onnx and {dir}/{id}.json (random weights, seed {seed}, hidden {hidden:?})"
    );
    Ok(())
}
