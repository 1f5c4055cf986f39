//! Two trained policies as one model file whose candidates are the first's,
//! then the second's (`pedplan::policy::compose::side_by_side`); the card is
//! the second's, with the candidate count of the pair.
//!
//! `cargo run --release --example compose_models -- first.onnx second.onnx out_dir id`
//! (each `.onnx` with its card `.json` beside it).
use pedplan::policy::card::ModelCard;
use pedplan::policy::compose::{side_by_side, widened};
use pedplan::policy::onnx::{graph_from_onnx, write_model};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(args.len() == 4, "usage: first.onnx second.onnx out_dir id");
    let read = |p: &str| -> anyhow::Result<_> {
        let g = graph_from_onnx(&std::fs::read(p)?).map_err(anyhow::Error::msg)?;
        widened(&g).map_err(anyhow::Error::msg)
    };
    let both = side_by_side(&read(&args[0])?, &read(&args[1])?).map_err(anyhow::Error::msg)?;
    let card_path = std::path::Path::new(&args[1]).with_extension("json");
    let mut card: ModelCard = serde_json::from_str(&std::fs::read_to_string(card_path)?)?;
    card.action.candidates = both.candidate_count();
    card.created_by = std::env::args().collect::<Vec<_>>().join(" ");
    let card = write_model(std::path::Path::new(&args[2]), &args[3], &both, &card)?;
    println!(
        "wrote {}/{}.onnx ({} candidates, sha256 {})",
        args[2], args[3], card.action.candidates, card.onnx_sha256
    );
    Ok(())
}
