//! ONNX model files of a [`PolicyGraph`](super::graph::PolicyGraph)
//! (docs/model.md §9): the protobuf schema, the export, the import, and the
//! files `models/<id>.onnx` written beside their cards.
//!
//! - [`proto`] — the hand-written subset of `onnx.proto` (no `protoc`).
//! - [`export`] — a graph to an ONNX model ([`graph_to_onnx`]).
//! - [`import`] — an ONNX model this exporter wrote back to a graph
//!   ([`graph_from_onnx`]).
//! - [`files`] — writing `models/<id>.onnx` with its card ([`write_model`]),
//!   the file's sha256 and the valid model ids.
//!
//! The exported graph (opset 17, IR version 8) computes exactly
//! [`PolicyGraph::forward`](super::graph::PolicyGraph::forward):
//!
//! ```text
//! obs: float32[batch, D]
//! h_l    = Relu(Gemm(h_{l-1}, W_l, b_l, transB=1))     hidden layers
//! m      = Gemm(h_L, W_out, b_out, transB=1)           Gaussian mean
//! prior  = Gemm(obs, A, c)                             prior path
//! action = Clip(prior + s * Tanh(m), -5, 5)            float32[batch, 10]
//! ```
//!
//! A two-component mixture policy replaces `m` by
//! `Where(Greater(Gemm(h_L, w_g, b_g), 0), Gemm(h_L, W_out, b_out), Gemm(h_L, W_b, b_b))`.
//!
//! A policy with `K` candidate paths computes all of them with the same
//! nodes: `W_out` is every candidate's mean stacked (`heads.weight`,
//! `K·10 × H`), `A`, `c` and `s` are repeated `K` times, and a last
//! `Reshape` gives `float32[batch, K, 10]`. One node per step rather than
//! one per candidate: ONNX Runtime's cost for a small batch is mostly per
//! node, and the numbers are the same bit for bit.
//!
//! The graph's input and output names are the card's contract
//! ([`super::card`]) and are re-exported here.

pub mod export;
pub mod files;
pub mod import;
pub mod proto;

pub use super::card::{BATCH_DIM, INPUT_NAME, OUTPUT_NAME};
pub use super::graph::check_graph;
pub use export::{
    IR_VERSION, META_OBS_VERSION, OPSET_VERSION, graph_to_model_proto, graph_to_onnx,
};
pub use files::{ExportError, sha256_hex, valid_model_id, write_model};
pub use import::graph_from_onnx;
