//! Writes a pedplan model again with today's exporter: the same weights, and
//! the same card but for `onnx_sha256`, which follows the new bytes (the rest
//! of the card file is left byte for byte as it was). For models exported by
//! an older pedplan, whose graph had one node per candidate path: ONNX
//! Runtime runs today's stacked graph faster, with the same outputs bit for
//! bit (docs/model.md §9).
//!
//!   cargo run --release --example reexport -- models default
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use pedplan::policy::card::ModelCard;
use pedplan::policy::onnx::{graph_from_onnx, graph_to_onnx, sha256_hex};

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let (dir, id) = match (args.next(), args.next()) {
        (Some(d), Some(i)) => (PathBuf::from(d), i),
        _ => bail!("usage: reexport <models folder> <model id>"),
    };
    let onnx = dir.join(format!("{id}.onnx"));
    let card_path = dir.join(format!("{id}.json"));
    let old = std::fs::read(&onnx).with_context(|| format!("reading {}", onnx.display()))?;
    let text = std::fs::read_to_string(&card_path)
        .with_context(|| format!("reading {}", card_path.display()))?;
    let card: ModelCard =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", card_path.display()))?;
    let old_sha = sha256_hex(&old);
    if card.onnx_sha256 != old_sha {
        bail!(
            "{} names sha256 {}, but {} has {old_sha}",
            card_path.display(),
            card.onnx_sha256,
            onnx.display()
        );
    }
    let graph = graph_from_onnx(&old).map_err(|e| anyhow::anyhow!("{}: {e}", onnx.display()))?;
    let new = graph_to_onnx(&graph);
    let new_sha = sha256_hex(&new);
    std::fs::write(&onnx, &new).with_context(|| format!("writing {}", onnx.display()))?;
    std::fs::write(&card_path, text.replace(&old_sha, &new_sha))
        .with_context(|| format!("writing {}", card_path.display()))?;
    println!("{}: sha256 {old_sha} -> {new_sha}", onnx.display());
    Ok(())
}
