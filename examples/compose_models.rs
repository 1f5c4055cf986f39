//! Model files made from trained ones (`pedplan::policy::compose`):
//!
//! - one model: the same network reading this build's observation
//!   (`pedplan-obs-v4`; a v3 network is widened, its motion entries at zero
//!   weight), its card declaring `moving_obstacles`: it sees each moving
//!   obstacle through its still image, and the server scores its candidates
//!   and repairs in space and time (docs/model.md §7.1);
//! - two models: one file whose candidates are the first's, then the
//!   second's (`side_by_side`), the first's alone answering still scenes
//!   (`still_candidates`); the card is the second's.
//!
//! With `--windows N` the card takes up to `N` obstacles that count, those
//! past the network's slots through windows (`obstacle_windows`,
//! docs/model.md §7.1, "More obstacles than slots").
//!
//! `cargo run --release --example compose_models -- [--windows N] first.onnx [second.onnx] out_dir id`
//! (each `.onnx` with its card `.json` beside it).
use pedplan::policy::card::{ModelCard, ObservationSpec};
use pedplan::policy::compose::{side_by_side, widened};
use pedplan::policy::onnx::{graph_from_onnx, write_model};

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let windows = match args.iter().position(|a| a == "--windows") {
        Some(i) => {
            let n: usize = args
                .get(i + 1)
                .and_then(|n| n.parse().ok())
                .ok_or_else(|| {
                    anyhow::anyhow!("--windows takes the most obstacles, e.g. --windows 8")
                })?;
            args.drain(i..i + 2);
            Some(n)
        }
        None => None,
    };
    anyhow::ensure!(
        (3..=4).contains(&args.len()),
        "usage: [--windows N] first.onnx [second.onnx] out_dir id"
    );
    let (models, out) = args.split_at(args.len() - 2);
    let read = |p: &str| -> anyhow::Result<_> {
        let g = graph_from_onnx(&std::fs::read(p)?).map_err(anyhow::Error::msg)?;
        widened(&g).map_err(anyhow::Error::msg)
    };
    let first = read(&models[0])?;
    let card_of = |p: &str| -> anyhow::Result<ModelCard> {
        let path = std::path::Path::new(p).with_extension("json");
        Ok(serde_json::from_str(&std::fs::read_to_string(path)?)?)
    };
    let (graph, mut card) = match models.get(1) {
        Some(second) => {
            let both = side_by_side(&first, &read(second)?).map_err(anyhow::Error::msg)?;
            let mut card = card_of(second)?;
            card.action.still_candidates = Some(first.candidate_count());
            (both, card)
        }
        None => {
            let mut card = card_of(&models[0])?;
            card.moving_obstacles = true;
            (first, card)
        }
    };
    card.observation = ObservationSpec::current();
    card.action.candidates = graph.candidate_count();
    if let Some(n) = windows {
        card.obstacle_windows = true;
        card.max_obstacles = n;
    }
    card.created_by = std::env::args().collect::<Vec<_>>().join(" ");
    let card = write_model(std::path::Path::new(&out[0]), &out[1], &graph, &card)?;
    println!(
        "wrote {}/{}.onnx ({} candidates, sha256 {})",
        out[0], out[1], card.action.candidates, card.onnx_sha256
    );
    Ok(())
}
