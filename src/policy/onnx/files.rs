//! Model files on disk: `models/<id>.onnx` written beside its card
//! `models/<id>.json`, the file's sha256 that the card names, and which ids
//! can be file names.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::export::graph_to_onnx;
use crate::policy::card::ModelCard;
use crate::policy::graph::{PolicyGraph, check_graph};

/// Why a graph could not be exported or a model not written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The graph's dimensions do not fit together (a trainer bug).
    #[error("policy graph is inconsistent: {0}")]
    Graph(String),
    /// The model id cannot be a file name.
    #[error("model id {0:?} is not usable as a file name: use letters, digits, '-', '_' or '.'")]
    BadId(String),
    #[error("could not write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Lower-case hex sha256 of some bytes (the card's `onnx_sha256`).
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// Whether `id` is safe as a file stem (and in URLs and JSON).
pub fn valid_model_id(id: &str) -> bool {
    !id.is_empty()
        && !id.starts_with('.')
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f = fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    fs::rename(&tmp, path).map_err(io)
}

/// Writes `<dir>/<id>.onnx` and its card `<dir>/<id>.json`, with the card's
/// `id` and `onnx_sha256` filled in; returns the card as written.
///
/// The ONNX file is written first and both files are renamed into place, so
/// a server loading the folder never sees a card whose hash names a
/// half-written model.
pub fn write_model(
    dir: &Path,
    id: &str,
    graph: &PolicyGraph,
    card: &ModelCard,
) -> Result<ModelCard, ExportError> {
    if !valid_model_id(id) {
        return Err(ExportError::BadId(id.into()));
    }
    check_graph(graph).map_err(ExportError::Graph)?;
    fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let bytes = graph_to_onnx(graph);
    let mut card = card.clone();
    card.id = id.into();
    card.onnx_sha256 = sha256_hex(&bytes);
    // The card states the graph's output shape as it is.
    card.action.candidates = graph.candidate_count();
    let json = serde_json::to_vec_pretty(&card).expect("a model card serialises");
    write_atomically(&dir.join(format!("{id}.onnx")), &bytes)?;
    write_atomically(&dir.join(format!("{id}.json")), &json)?;
    Ok(card)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::testing::random_graph;

    #[test]
    fn inconsistent_graphs_are_refused_with_the_reason() {
        let mut g = random_graph(3, 16, &[4], 1.0);
        g.layers[1].in_dim = 5;
        assert!(check_graph(&g).unwrap_err().contains("layer 1"));
        let mut g = random_graph(3, 16, &[4], 1.0);
        g.offset_scale[0] = f32::NAN;
        assert!(check_graph(&g).unwrap_err().contains("non-finite"));
        let dir = tempfile::tempdir().unwrap();
        let card = crate::policy::testing::fixture_card();
        assert!(matches!(
            write_model(dir.path(), "m", &g, &card),
            Err(ExportError::Graph(_))
        ));
        let g = random_graph(3, 16, &[4], 1.0);
        assert!(matches!(
            write_model(dir.path(), "../m", &g, &card),
            Err(ExportError::BadId(_))
        ));
    }

    #[test]
    fn write_model_fills_in_the_hash_of_the_written_file() {
        let dir = tempfile::tempdir().unwrap();
        let g = random_graph(4, 16, &[4], 1.0);
        let card = write_model(
            dir.path(),
            "tiny",
            &g,
            &crate::policy::testing::fixture_card(),
        )
        .unwrap();
        let bytes = fs::read(dir.path().join("tiny.onnx")).unwrap();
        assert_eq!(card.onnx_sha256, sha256_hex(&bytes));
        assert_eq!(card.id, "tiny");
        let read: ModelCard =
            serde_json::from_slice(&fs::read(dir.path().join("tiny.json")).unwrap()).unwrap();
        assert_eq!(read, card);
        assert!(!dir.path().join("tiny.onnx.tmp").exists());
    }
}
