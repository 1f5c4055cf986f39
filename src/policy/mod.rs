//! The trained policy (SPEC §6 `policy`, §8): the network as numbers
//! ([`graph`]), exported to ONNX and served through ONNX Runtime.

pub mod graph;
pub mod observation;
