//! Writes a random-weights fixture policy model (`<id>.onnx` + `<id>.json`)
//! into a folder, for benchmarks and demos while no trained model exists:
//! a real ONNX model with the real observation layout that plans poorly.
//!
//! `cargo run --release --example fixture_model -- DIR [ID] [SEED]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or("usage: fixture_model DIR [ID] [SEED]")?;
    let id = args.next().unwrap_or_else(|| "default".to_string());
    let seed: u64 = args.next().map_or(Ok(7), |s| s.parse())?;
    std::fs::create_dir_all(&dir)?;
    pedplan::policy::testing::write_random_model(std::path::Path::new(&dir), &id, seed)?;
    eprintln!("wrote {dir}/{id}.onnx and {dir}/{id}.json (random weights, seed {seed})");
    Ok(())
}
