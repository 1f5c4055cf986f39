//! Serving policy models through ONNX Runtime (`ort`, loaded dynamically).
//!
//! - [`library`] — [`resolve_ort_library`] / [`init_ort`]: find
//!   `libonnxruntime.so` and initialise `ort` from it, once per process.
//! - [`loading`] — [`PolicyRuntime::load`]: every `models/<id>.onnx` with its
//!   card, refusing (with the file's name) what docs/model.md §9 says to
//!   refuse, each model into a pool of sessions (`sessions`).
//! - [`inference`] — [`PolicyRuntime`] implements
//!   [`PolicyPlanner`](crate::plan::PolicyPlanner): encode the queries
//!   (keep-right mirrored), one batched `Session::run`, and the answers
//!   made of its output ([`crate::policy::answer`]: the candidates chosen by
//!   the reward, and where an obstacle moves a second look).
//! - [`error`] — [`RuntimeError`], why the runtime could not start or load.
//!
//! Inference is synchronous and CPU-bound; an async server calls it from
//! `spawn_blocking`.

pub mod error;
pub mod inference;
pub mod library;
pub mod loading;
mod sessions;

pub use error::RuntimeError;
pub use inference::check_obstacle_count;
pub use library::{ORT_FETCHED_PATH, ORT_VERSION, init_ort, resolve_ort_library};
pub use loading::{LoadedModel, PolicyRuntime, RuntimeConfig};
