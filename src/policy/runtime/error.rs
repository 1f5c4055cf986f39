//! Why the runtime could not start or load a model: one error for finding
//! ONNX Runtime and for loading a models folder, each saying how to fix it.

use std::path::PathBuf;

pub(super) const FIX_HINT: &str =
    "run `make ort`, or set ORT_DYLIB_PATH=/path/to/libonnxruntime.so.1.31.1";

/// Why the runtime could not start or load a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuntimeError {
    /// No ONNX Runtime library was found anywhere we look.
    #[error("ONNX Runtime library not found (looked in: {}); {FIX_HINT}", display_paths(.tried))]
    LibraryNotFound { tried: Vec<PathBuf> },
    /// The path given (flag or `ORT_DYLIB_PATH`) does not exist.
    #[error("ONNX Runtime library {} (from {origin}) does not exist; {FIX_HINT}", .path.display())]
    LibraryMissing { path: PathBuf, origin: String },
    /// The library exists but could not be loaded (wrong file, too old...).
    #[error("could not load ONNX Runtime from {}: {message}; {FIX_HINT}", .path.display())]
    LibraryLoad { path: PathBuf, message: String },
    /// `ort` was already initialised from another library in this process.
    #[error(
        "ONNX Runtime is already loaded from {} in this process; cannot switch to {}",
        .active.display(), .requested.display()
    )]
    LibraryConflict { active: PathBuf, requested: PathBuf },
    /// The models folder cannot be read.
    #[error("models folder {}: {message}", .path.display())]
    ModelsDir { path: PathBuf, message: String },
    /// One model file is refused (docs/model.md §9).
    #[error("refusing model {}: {message}", .path.display())]
    Model { path: PathBuf, message: String },
    /// The configured default model is not in the folder.
    #[error("default model {id:?} is not among the loaded models {available:?}")]
    UnknownDefault { id: String, available: Vec<String> },
}

fn display_paths(p: &[PathBuf]) -> String {
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
