//! The trained policy (docs/model.md §7 `policy`, §8).
//!
//! - [`observation`] — what the network reads (layout `pedplan-obs-v1`), keep-right
//!   mirroring, the weight-ratio ranges, and the mapping of its output to nodes.
//! - [`graph`] — the network as plain numbers with a plain-Rust `forward`,
//!   and the check that its dimensions fit.
//! - [`answer`] — the network's output made an answer, whatever ran it: the
//!   candidates decoded and chosen by the reward, and the second look where
//!   an obstacle moves.
//! - [`windows`] — scenes with more obstacles than the network's slots,
//!   planned through windows of consecutive slots and fused by the reward.
//! - [`card`] — the model card `models/<id>.json`, and the graph's input and
//!   output names it promises.
//! - [`onnx`] — ONNX model files: the protobuf schema (hand-written, no
//!   `protoc`), export of a graph, import back, and writing
//!   `models/<id>.onnx` with its card.
//! - [`runtime`] — finding and loading ONNX Runtime, loading a models folder
//!   (refusing what docs/model.md §9 refuses), and serving it as a
//!   [`PolicyPlanner`](crate::plan::PolicyPlanner) with batched inference;
//!   the choice among a query's candidates is the planning layer's
//!   ([`crate::candidates`]).
//! - [`testing`] — seeded random models for tests and benchmarks.

pub mod answer;
pub mod card;
pub mod compose;
pub mod graph;
pub mod observation;
pub mod onnx;
pub mod runtime;
pub mod testing;
pub mod windows;
