//! Writes a random-weights fixture policy model (`<id>.onnx` + `<id>.json`)
//! into a folder, for running the server without a trained model (the
//! browser test does, when `models/default.onnx` is absent).
//!
//! `cargo run --example fixture_model -- <folder> [id] [seed]`

use std::path::PathBuf;

use pedplan::policy::testing::write_random_model;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or_else(|| anyhow::anyhow!("usage: fixture_model <folder> [id] [seed]"))?,
    );
    let id = args.next().unwrap_or_else(|| "default".to_string());
    let seed: u64 = match args.next() {
        Some(s) => s
            .parse()
            .map_err(|e| anyhow::anyhow!("seed {s:?} is not a whole number: {e}"))?,
        None => 7,
    };
    std::fs::create_dir_all(&dir)?;
    write_random_model(&dir, &id, seed)?;
    println!(
        "fixture model {id} (seed {seed}) written to {}",
        dir.display()
    );
    Ok(())
}
