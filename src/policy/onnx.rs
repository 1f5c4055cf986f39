//! Export of a [`PolicyGraph`] to an ONNX model file, and writing a model
//! with its card into `models/` (docs/model.md §9).
//!
//! The few ONNX protobuf messages the exporter needs are declared here by hand
//! with `prost` derives, using the field numbers of the official `onnx.proto`
//! (repository onnx/onnx, file `onnx/onnx.proto`), so the build needs no
//! `protoc`. Fields the exporter never sets are left out; protobuf readers
//! skip nothing they would miss, since absent fields read as their defaults.
//!
//! The exported graph (opset 17, IR version 8) computes exactly
//! [`PolicyGraph::forward`]:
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
//! [`graph_from_onnx`] reads a graph back from a file this exporter wrote
//! (or one written before the candidates were stacked).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use prost::Message;
use sha2::{Digest, Sha256};

use super::card::ModelCard;
use super::graph::{AlternativeMode, Dense, PolicyGraph};
use super::observation::OBS_VERSION;
use crate::path::FREE_NODES;
use crate::scene::WALL_X_M;

/// The graph's I/O names are the card's contract (see [`super::card`]).
pub use super::card::{INPUT_NAME, OUTPUT_NAME};
/// Name of the symbolic batch dimension.
pub const BATCH_DIM: &str = "batch";
/// The ONNX operator set the graph is written against.
pub const OPSET_VERSION: i64 = 17;
/// The ONNX IR version written (8 goes with opsets up to 18).
pub const IR_VERSION: i64 = 8;
/// Key of the model metadata entry that repeats the observation version.
pub const META_OBS_VERSION: &str = "pedplan.observation_version";

/// The hand-written subset of `onnx.proto` (field numbers as there).
pub mod proto {
    /// `TensorProto.DataType.FLOAT`.
    pub const FLOAT: i32 = 1;
    /// `TensorProto.DataType.INT64`.
    pub const INT64: i32 = 7;
    /// `AttributeProto.AttributeType.INT`.
    pub const ATTR_INT: i32 = 2;
    /// `AttributeProto.AttributeType.FLOAT`.
    pub const ATTR_FLOAT: i32 = 1;

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ModelProto {
        #[prost(int64, tag = "1")]
        pub ir_version: i64,
        #[prost(string, tag = "2")]
        pub producer_name: String,
        #[prost(string, tag = "3")]
        pub producer_version: String,
        #[prost(string, tag = "4")]
        pub domain: String,
        #[prost(int64, tag = "5")]
        pub model_version: i64,
        #[prost(string, tag = "6")]
        pub doc_string: String,
        #[prost(message, optional, tag = "7")]
        pub graph: Option<GraphProto>,
        #[prost(message, repeated, tag = "8")]
        pub opset_import: Vec<OperatorSetIdProto>,
        #[prost(message, repeated, tag = "14")]
        pub metadata_props: Vec<StringStringEntryProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct OperatorSetIdProto {
        #[prost(string, tag = "1")]
        pub domain: String,
        #[prost(int64, tag = "2")]
        pub version: i64,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct StringStringEntryProto {
        #[prost(string, tag = "1")]
        pub key: String,
        #[prost(string, tag = "2")]
        pub value: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct GraphProto {
        #[prost(message, repeated, tag = "1")]
        pub node: Vec<NodeProto>,
        #[prost(string, tag = "2")]
        pub name: String,
        #[prost(message, repeated, tag = "5")]
        pub initializer: Vec<TensorProto>,
        #[prost(string, tag = "10")]
        pub doc_string: String,
        #[prost(message, repeated, tag = "11")]
        pub input: Vec<ValueInfoProto>,
        #[prost(message, repeated, tag = "12")]
        pub output: Vec<ValueInfoProto>,
        #[prost(message, repeated, tag = "13")]
        pub value_info: Vec<ValueInfoProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct NodeProto {
        #[prost(string, repeated, tag = "1")]
        pub input: Vec<String>,
        #[prost(string, repeated, tag = "2")]
        pub output: Vec<String>,
        #[prost(string, tag = "3")]
        pub name: String,
        #[prost(string, tag = "4")]
        pub op_type: String,
        #[prost(message, repeated, tag = "5")]
        pub attribute: Vec<AttributeProto>,
        #[prost(string, tag = "6")]
        pub doc_string: String,
        #[prost(string, tag = "7")]
        pub domain: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct AttributeProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(float, tag = "2")]
        pub f: f32,
        #[prost(int64, tag = "3")]
        pub i: i64,
        #[prost(bytes = "vec", tag = "4")]
        pub s: Vec<u8>,
        #[prost(float, repeated, tag = "7")]
        pub floats: Vec<f32>,
        #[prost(int64, repeated, tag = "8")]
        pub ints: Vec<i64>,
        #[prost(string, tag = "13")]
        pub doc_string: String,
        /// `AttributeType`: must match the value field in use.
        #[prost(int32, tag = "20")]
        pub r#type: i32,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorProto {
        #[prost(int64, repeated, tag = "1")]
        pub dims: Vec<i64>,
        #[prost(int32, tag = "2")]
        pub data_type: i32,
        #[prost(float, repeated, tag = "4")]
        pub float_data: Vec<f32>,
        #[prost(string, tag = "8")]
        pub name: String,
        /// Little-endian element bytes (used for float tensors here).
        #[prost(bytes = "vec", tag = "9")]
        pub raw_data: Vec<u8>,
        #[prost(string, tag = "12")]
        pub doc_string: String,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ValueInfoProto {
        #[prost(string, tag = "1")]
        pub name: String,
        #[prost(message, optional, tag = "2")]
        pub r#type: Option<TypeProto>,
        #[prost(string, tag = "3")]
        pub doc_string: String,
    }

    /// `TypeProto`; of its `value` oneof only `tensor_type` (tag 1) is needed,
    /// which is wire-identical to a plain optional field.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TypeProto {
        #[prost(message, optional, tag = "1")]
        pub tensor_type: Option<TypeProtoTensor>,
        #[prost(string, tag = "6")]
        pub denotation: String,
    }

    /// `TypeProto.Tensor`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TypeProtoTensor {
        #[prost(int32, tag = "1")]
        pub elem_type: i32,
        #[prost(message, optional, tag = "2")]
        pub shape: Option<TensorShapeProto>,
    }

    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorShapeProto {
        #[prost(message, repeated, tag = "1")]
        pub dim: Vec<Dimension>,
    }

    /// `TensorShapeProto.Dimension`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct Dimension {
        #[prost(oneof = "dimension::Value", tags = "1, 2")]
        pub value: Option<dimension::Value>,
        #[prost(string, tag = "3")]
        pub denotation: String,
    }

    pub mod dimension {
        #[derive(Clone, PartialEq, prost::Oneof)]
        pub enum Value {
            #[prost(int64, tag = "1")]
            DimValue(i64),
            #[prost(string, tag = "2")]
            DimParam(String),
        }
    }
}

use proto::*;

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

/// Checks that the graph's dimensions fit together, as the exporter and
/// [`PolicyGraph::forward`] assume.
pub fn check_graph(g: &PolicyGraph) -> Result<(), String> {
    if g.obs_dim == 0 {
        return Err("obs_dim is 0".into());
    }
    if g.layers.is_empty() {
        return Err("the graph has no layers".into());
    }
    let mut width = g.obs_dim;
    for (l, d) in g.layers.iter().enumerate() {
        if d.in_dim != width {
            return Err(format!(
                "layer {l} takes {} inputs, but the previous width is {width}",
                d.in_dim
            ));
        }
        if d.weight.len() != d.in_dim * d.out_dim {
            return Err(format!(
                "layer {l}: weight has {} numbers, expected {}×{}",
                d.weight.len(),
                d.out_dim,
                d.in_dim
            ));
        }
        if d.bias.len() != d.out_dim {
            return Err(format!(
                "layer {l}: bias has {} numbers, expected {}",
                d.bias.len(),
                d.out_dim
            ));
        }
        width = d.out_dim;
    }
    if width != FREE_NODES {
        return Err(format!(
            "the last layer has {width} outputs, expected {FREE_NODES}"
        ));
    }
    if let Some(alt) = &g.alternative {
        let in_dim = g.layers.last().map_or(0, |d| d.in_dim);
        for (name, d, out) in [("mean", &alt.mean, FREE_NODES), ("gate", &alt.gate, 1)] {
            if d.in_dim != in_dim
                || d.out_dim != out
                || d.weight.len() != in_dim * out
                || d.bias.len() != out
            {
                return Err(format!(
                    "the alternative mode's {name} must map {in_dim} inputs to {out} outputs"
                ));
            }
        }
    }
    if !g.candidate_means.is_empty() && g.alternative.is_some() {
        return Err("a graph has either an alternative mode or candidate means, not both".into());
    }
    let last_in = g.layers.last().map_or(0, |d| d.in_dim);
    for (j, d) in g.candidate_means.iter().enumerate() {
        if d.in_dim != last_in
            || d.out_dim != FREE_NODES
            || d.weight.len() != last_in * FREE_NODES
            || d.bias.len() != FREE_NODES
            || d.weight.iter().chain(&d.bias).any(|v| !v.is_finite())
        {
            return Err(format!(
                "candidate mean {} must map {last_in} inputs to {FREE_NODES} finite outputs",
                j + 2
            ));
        }
    }
    if g.prior_matrix.len() != g.obs_dim * FREE_NODES {
        return Err(format!(
            "prior_matrix has {} numbers, expected {}×{FREE_NODES}",
            g.prior_matrix.len(),
            g.obs_dim
        ));
    }
    if g.prior_offset.len() != FREE_NODES || g.offset_scale.len() != FREE_NODES {
        return Err(format!(
            "prior_offset and offset_scale must have {FREE_NODES} numbers each"
        ));
    }
    let all = g
        .layers
        .iter()
        .flat_map(|d| d.weight.iter().chain(&d.bias))
        .chain(g.alternative.iter().flat_map(|a| {
            a.mean
                .weight
                .iter()
                .chain(&a.mean.bias)
                .chain(&a.gate.weight)
                .chain(&a.gate.bias)
        }))
        .chain(&g.prior_matrix)
        .chain(&g.prior_offset)
        .chain(&g.offset_scale);
    if let Some(bad) = all.into_iter().find(|v| !v.is_finite()) {
        return Err(format!("the graph holds a non-finite number ({bad})"));
    }
    Ok(())
}

fn tensor(name: &str, dims: &[usize], data: &[f32]) -> TensorProto {
    debug_assert_eq!(dims.iter().product::<usize>(), data.len());
    TensorProto {
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: FLOAT,
        name: name.into(),
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn node(op: &str, name: &str, inputs: &[&str], output: &str) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: name.into(),
        op_type: op.into(),
        ..Default::default()
    }
}

/// Initializer prefix of the stacked candidate means (`heads.weight`,
/// `heads.bias`) of a graph with several candidates.
const HEADS: &str = "heads";

/// The output layer and the candidate means as one layer: their rows stacked,
/// the output layer's first.
fn stacked_heads(out: &Dense, candidates: &[Dense]) -> Dense {
    let all = || std::iter::once(out).chain(candidates);
    Dense {
        in_dim: out.in_dim,
        out_dim: all().map(|d| d.out_dim).sum(),
        weight: all().flat_map(|d| d.weight.iter().copied()).collect(),
        bias: all().flat_map(|d| d.bias.iter().copied()).collect(),
    }
}

/// Appends `output = Gemm(input, W, b, transB=1)`, with `W` and `b` as the
/// initializers `prefix.weight` and `prefix.bias`.
fn push_gemm(
    nodes: &mut Vec<NodeProto>,
    inits: &mut Vec<TensorProto>,
    prefix: &str,
    input: &str,
    d: &Dense,
    output: &str,
) {
    let (w, b) = (format!("{prefix}.weight"), format!("{prefix}.bias"));
    inits.push(tensor(&w, &[d.out_dim, d.in_dim], &d.weight));
    inits.push(tensor(&b, &[d.out_dim], &d.bias));
    let mut n = node("Gemm", &format!("{prefix}.gemm"), &[input, &w, &b], output);
    n.attribute.push(int_attr("transB", 1));
    nodes.push(n);
}

fn int_attr(name: &str, i: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        i,
        r#type: ATTR_INT,
        ..Default::default()
    }
}

/// `float32[batch, k, width]`.
fn batch_value_info_3d(name: &str, k: usize, width: usize, doc: &str) -> ValueInfoProto {
    let mut v = batch_value_info(name, width, doc);
    if let Some(shape) = v
        .r#type
        .as_mut()
        .and_then(|t| t.tensor_type.as_mut())
        .and_then(|t| t.shape.as_mut())
    {
        shape.dim.insert(
            1,
            Dimension {
                value: Some(dimension::Value::DimValue(k as i64)),
                ..Default::default()
            },
        );
    }
    v
}

fn batch_value_info(name: &str, width: usize, doc: &str) -> ValueInfoProto {
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TypeProtoTensor {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto {
                    dim: vec![
                        Dimension {
                            value: Some(dimension::Value::DimParam(BATCH_DIM.into())),
                            ..Default::default()
                        },
                        Dimension {
                            value: Some(dimension::Value::DimValue(width as i64)),
                            ..Default::default()
                        },
                    ],
                }),
            }),
            ..Default::default()
        }),
        doc_string: doc.into(),
    }
}

/// The ONNX model (as a message) of a graph; see the module docs.
///
/// # Panics
/// When [`check_graph`] fails: the trainer must hand over a consistent graph.
pub fn graph_to_model_proto(g: &PolicyGraph) -> ModelProto {
    if let Err(e) = check_graph(g) {
        panic!("graph_to_onnx: {e}");
    }
    let mut nodes = Vec::new();
    let mut inits = Vec::new();
    let mut h = INPUT_NAME.to_string();
    let (out, hidden) = g.layers.split_last().expect("checked: at least one layer");
    for (l, d) in hidden.iter().enumerate() {
        let lin = format!("layer{l}.linear");
        push_gemm(&mut nodes, &mut inits, &format!("layer{l}"), &h, d, &lin);
        let act = format!("layer{l}.relu");
        nodes.push(node("Relu", &act, &[&lin], &act));
        h = act;
    }
    let out_prefix = format!("layer{}", hidden.len());
    match &g.alternative {
        None if !g.candidate_means.is_empty() => {
            // K candidates: one Gemm of every mean's rows stacked, [N, K·10]
            // (one node instead of K and a Concat: ONNX Runtime's cost per
            // run is mostly per node), squashed and shifted as one; reshaped
            // to [N, K, 10] at the end.
            let heads = stacked_heads(out, &g.candidate_means);
            push_gemm(&mut nodes, &mut inits, HEADS, &h, &heads, "mean");
        }
        None => push_gemm(&mut nodes, &mut inits, &out_prefix, &h, out, "mean"),
        Some(alt) => {
            push_gemm(&mut nodes, &mut inits, &out_prefix, &h, out, "mean.a");
            push_gemm(
                &mut nodes,
                &mut inits,
                "alternative",
                &h,
                &alt.mean,
                "mean.b",
            );
            push_gemm(&mut nodes, &mut inits, "gate", &h, &alt.gate, "gate");
            inits.push(tensor("gate.zero", &[], &[0.0]));
            nodes.push(node(
                "Greater",
                "gate.greater",
                &["gate", "gate.zero"],
                "gate.first",
            ));
            nodes.push(node(
                "Where",
                "gate.where",
                &["gate.first", "mean.a", "mean.b"],
                "mean",
            ));
        }
    }
    let candidates = g.candidate_count();
    h = "mean".to_string();
    // The prior path, once per candidate: its matrix's columns and its offset
    // repeated K times, so that one Gemm gives [N, K·10].
    let repeat = |v: &[f32]| -> Vec<f32> {
        v.chunks(FREE_NODES)
            .flat_map(|row| std::iter::repeat_n(row, candidates).flatten().copied())
            .collect()
    };
    inits.push(tensor(
        "prior.matrix",
        &[g.obs_dim, candidates * FREE_NODES],
        &repeat(&g.prior_matrix),
    ));
    inits.push(tensor(
        "prior.offset",
        &[candidates * FREE_NODES],
        &repeat(&g.prior_offset),
    ));
    inits.push(tensor(
        "offset.scale",
        &[candidates * FREE_NODES],
        &repeat(&g.offset_scale),
    ));
    inits.push(tensor("clip.min", &[], &[-WALL_X_M as f32]));
    inits.push(tensor("clip.max", &[], &[WALL_X_M as f32]));
    nodes.push(node(
        "Gemm",
        "prior.gemm",
        &[INPUT_NAME, "prior.matrix", "prior.offset"],
        "prior",
    ));
    let clipped = if candidates > 1 {
        "action.flat"
    } else {
        OUTPUT_NAME
    };
    nodes.push(node("Tanh", "squash", &[&h], "squashed"));
    nodes.push(node(
        "Mul",
        "offset.mul",
        &["squashed", "offset.scale"],
        "offset",
    ));
    nodes.push(node("Add", "action.add", &["prior", "offset"], "unclipped"));
    nodes.push(node(
        "Clip",
        "action.clip",
        &["unclipped", "clip.min", "clip.max"],
        clipped,
    ));
    if candidates > 1 {
        inits.push(TensorProto {
            dims: vec![3],
            data_type: INT64,
            name: "action.shape".into(),
            raw_data: [-1i64, candidates as i64, FREE_NODES as i64]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect(),
            ..Default::default()
        });
        nodes.push(node(
            "Reshape",
            "action.reshape",
            &["action.flat", "action.shape"],
            OUTPUT_NAME,
        ));
    }
    let graph = GraphProto {
        node: nodes,
        name: "pedplan_policy".into(),
        initializer: inits,
        doc_string: "Deterministic pedplan policy: observation -> node positions u_1..u_10 (m)"
            .into(),
        input: vec![batch_value_info(
            INPUT_NAME,
            g.obs_dim,
            "observation rows (see the model card's observation layout)",
        )],
        output: vec![if candidates > 1 {
            batch_value_info_3d(
                OUTPUT_NAME,
                candidates,
                FREE_NODES,
                "candidate paths: x of the free nodes P_1..P_10 in metres, keep-left frame",
            )
        } else {
            batch_value_info(
                OUTPUT_NAME,
                FREE_NODES,
                "x of the free nodes P_1..P_10 in metres, keep-left frame",
            )
        }],
        value_info: Vec::new(),
    };
    ModelProto {
        ir_version: IR_VERSION,
        producer_name: "pedplan".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        domain: String::new(),
        model_version: 1,
        doc_string: "pedplan PPO policy (docs/model.md §9)".into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET_VERSION,
        }],
        metadata_props: vec![StringStringEntryProto {
            key: META_OBS_VERSION.into(),
            value: OBS_VERSION.into(),
        }],
    }
}

/// The graph of a model file this exporter wrote: the inverse of
/// [`graph_to_onnx`] (`graph_to_onnx(&graph_from_onnx(b)?) == b` for its
/// files). Also reads files written before the candidate means were stacked
/// (one `candidate<j>` Gemm each and `Concat`s), so that such a model can be
/// written again with [`write_model`]. An error names what is missing.
pub fn graph_from_onnx(bytes: &[u8]) -> Result<PolicyGraph, String> {
    let model = ModelProto::decode(bytes).map_err(|e| format!("not an ONNX model: {e}"))?;
    let graph = model.graph.ok_or("the model has no graph")?;
    let inits: std::collections::HashMap<&str, &TensorProto> = graph
        .initializer
        .iter()
        .map(|t| (t.name.as_str(), t))
        .collect();
    let floats = |name: &str| -> Result<(Vec<usize>, Vec<f32>), String> {
        let t = inits
            .get(name)
            .ok_or_else(|| format!("no initializer {name:?}: not a pedplan policy"))?;
        if t.data_type != FLOAT {
            return Err(format!("initializer {name:?} is not float32"));
        }
        let data: Vec<f32> = if t.raw_data.is_empty() {
            t.float_data.clone()
        } else {
            t.raw_data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        };
        let dims: Vec<usize> = t.dims.iter().map(|&d| d.max(0) as usize).collect();
        if dims.iter().product::<usize>() != data.len() {
            return Err(format!(
                "initializer {name:?} does not hold its dims {dims:?}"
            ));
        }
        Ok((dims, data))
    };
    let dense = |prefix: &str| -> Result<Dense, String> {
        let (wd, weight) = floats(&format!("{prefix}.weight"))?;
        let (_, bias) = floats(&format!("{prefix}.bias"))?;
        match wd[..] {
            [out_dim, in_dim] if bias.len() == out_dim => Ok(Dense {
                in_dim,
                out_dim,
                weight,
                bias,
            }),
            _ => Err(format!(
                "{prefix}: weight {wd:?} and bias {} do not fit",
                bias.len()
            )),
        }
    };
    let mut layers = Vec::new();
    while inits.contains_key(format!("layer{}.weight", layers.len()).as_str()) {
        layers.push(dense(&format!("layer{}", layers.len()))?);
    }
    let mut candidate_means = Vec::new();
    if inits.contains_key("heads.weight") {
        let heads = dense(HEADS)?;
        if heads.out_dim == 0 || !heads.out_dim.is_multiple_of(FREE_NODES) {
            return Err(format!(
                "heads: {} outputs, not a multiple of {FREE_NODES}",
                heads.out_dim
            ));
        }
        let width = FREE_NODES * heads.in_dim;
        let mut split = heads
            .weight
            .chunks(width)
            .zip(heads.bias.chunks(FREE_NODES))
            .map(|(w, b)| Dense {
                in_dim: heads.in_dim,
                out_dim: FREE_NODES,
                weight: w.to_vec(),
                bias: b.to_vec(),
            });
        layers.push(split.next().expect("at least one head"));
        candidate_means.extend(split);
    } else {
        while inits.contains_key(format!("candidate{}.weight", candidate_means.len() + 1).as_str())
        {
            candidate_means.push(dense(&format!("candidate{}", candidate_means.len() + 1))?);
        }
    }
    let alternative = if inits.contains_key("alternative.weight") {
        Some(AlternativeMode {
            mean: dense("alternative")?,
            gate: dense("gate")?,
        })
    } else {
        None
    };
    let k = 1 + candidate_means.len();
    let (pd, prior) = floats("prior.matrix")?;
    let obs_dim = *pd.first().ok_or("prior.matrix has no dims")?;
    // Files written before the stacking held one copy of the prior and the
    // scale (repeated by Concat); today's hold one per candidate.
    let copies = if pd.get(1) == Some(&(k * FREE_NODES)) {
        k
    } else {
        1
    };
    // One copy of each row of 10 (the copies must agree).
    let one_copy = |name: &str, v: Vec<f32>| -> Result<Vec<f32>, String> {
        let width = copies * FREE_NODES;
        if v.is_empty() || !v.len().is_multiple_of(width) {
            return Err(format!("{name}: {} numbers for {copies} copies", v.len()));
        }
        let mut out = Vec::with_capacity(v.len() / copies);
        for row in v.chunks(width) {
            let first = &row[..FREE_NODES];
            if row.chunks(FREE_NODES).any(|c| c != first) {
                return Err(format!("{name}: the candidates' copies differ"));
            }
            out.extend_from_slice(first);
        }
        Ok(out)
    };
    let prior_matrix = one_copy("prior.matrix", prior)?;
    let prior_offset = one_copy("prior.offset", floats("prior.offset")?.1)?;
    let offset_scale = one_copy("offset.scale", floats("offset.scale")?.1)?;
    let g = PolicyGraph {
        obs_dim,
        layers,
        prior_matrix,
        prior_offset,
        offset_scale,
        alternative,
        candidate_means,
    };
    check_graph(&g)?;
    Ok(g)
}

/// The ONNX file's bytes for a graph (docs/model.md §9: `obs: float32[N, D]` →
/// `action: float32[N, 10]`).
///
/// # Panics
/// When [`check_graph`] fails (see [`graph_to_model_proto`]); [`write_model`]
/// checks first and returns an error instead.
pub fn graph_to_onnx(graph: &PolicyGraph) -> Vec<u8> {
    graph_to_model_proto(graph).encode_to_vec()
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
    fn the_exported_bytes_decode_to_the_same_model() {
        let g = random_graph(1, 16, &[8, 8], 5.0);
        let bytes = graph_to_onnx(&g);
        let back = ModelProto::decode(bytes.as_slice()).unwrap();
        assert_eq!(back, graph_to_model_proto(&g));
        let graph = back.graph.unwrap();
        assert_eq!(graph.input[0].name, INPUT_NAME);
        assert_eq!(graph.output[0].name, OUTPUT_NAME);
        assert_eq!(graph.node.last().unwrap().op_type, "Clip");
        // 3 layers → 3 Gemm + 2 Relu, then prior Gemm, Tanh, Mul, Add, Clip.
        assert_eq!(graph.node.len(), 10);
    }

    #[test]
    fn the_candidates_share_one_gemm_and_one_prior() {
        use crate::policy::testing::random_candidate_graph;
        let m = graph_to_model_proto(&random_candidate_graph(4, 16, &[8, 8], 5.0, 4));
        let ops: Vec<String> = m
            .graph
            .unwrap()
            .node
            .iter()
            .map(|n| n.op_type.clone())
            .collect();
        // 2 hidden Gemm + Relu, the stacked means, the prior, then the squash,
        // shift, clip and reshape to [N, 4, 10]: no Concat.
        assert_eq!(
            ops,
            [
                "Gemm", "Relu", "Gemm", "Relu", "Gemm", "Gemm", "Tanh", "Mul", "Add", "Clip",
                "Reshape"
            ]
        );
    }

    #[test]
    fn every_kind_of_graph_reads_back_from_its_file_as_it_was() {
        use crate::policy::testing::{random_candidate_graph, random_mixture_graph};
        for g in [
            random_graph(5, 16, &[8, 8], 5.0),
            random_graph(6, 43, &[12], 1.5),
            random_candidate_graph(7, 43, &[16, 16], 5.0, 4),
            random_candidate_graph(8, 16, &[8], 2.0, 2),
            random_mixture_graph(9, 16, &[8, 8], 5.0),
        ] {
            let bytes = graph_to_onnx(&g);
            let back = graph_from_onnx(&bytes).unwrap();
            assert_eq!(back, g);
            assert_eq!(graph_to_onnx(&back), bytes);
        }
    }

    #[test]
    fn a_file_with_one_gemm_per_candidate_reads_as_the_same_graph() {
        use crate::policy::testing::random_candidate_graph;
        // The layout written before the candidates were stacked: the output
        // layer as `layer<L>`, each further mean as `candidate<j>`, and one
        // copy of the prior and of the scale.
        let g = random_candidate_graph(10, 16, &[8, 8], 5.0, 3);
        let mut m = graph_to_model_proto(&g);
        let graph = m.graph.as_mut().unwrap();
        graph.initializer.retain(|t| {
            !t.name.starts_with("heads.")
                && !t.name.starts_with("prior.")
                && t.name != "offset.scale"
        });
        let last = g.layers.len() - 1;
        for (prefix, d) in std::iter::once((format!("layer{last}"), g.layers.last().unwrap()))
            .chain(
                g.candidate_means
                    .iter()
                    .enumerate()
                    .map(|(j, d)| (format!("candidate{}", j + 1), d)),
            )
        {
            graph.initializer.push(tensor(
                &format!("{prefix}.weight"),
                &[d.out_dim, d.in_dim],
                &d.weight,
            ));
            graph
                .initializer
                .push(tensor(&format!("{prefix}.bias"), &[d.out_dim], &d.bias));
        }
        graph
            .initializer
            .push(tensor("prior.matrix", &[16, FREE_NODES], &g.prior_matrix));
        graph
            .initializer
            .push(tensor("prior.offset", &[FREE_NODES], &g.prior_offset));
        graph
            .initializer
            .push(tensor("offset.scale", &[FREE_NODES], &g.offset_scale));
        assert_eq!(graph_from_onnx(&m.encode_to_vec()).unwrap(), g);
    }

    #[test]
    fn the_bundled_model_is_what_the_exporter_writes_for_its_weights() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default.onnx");
        let bytes = fs::read(&path).unwrap();
        let g = graph_from_onnx(&bytes).unwrap();
        assert_eq!(g.candidate_count(), 4);
        assert!(
            graph_to_onnx(&g) == bytes,
            "models/default.onnx is not the exporter's output: re-export it (examples/reexport.rs)"
        );
    }

    #[test]
    fn what_is_not_a_pedplan_policy_is_refused_with_the_reason() {
        assert!(graph_from_onnx(b"not protobuf at all").is_err());
        let mut m = graph_to_model_proto(&random_graph(11, 16, &[8], 5.0));
        m.graph
            .as_mut()
            .unwrap()
            .initializer
            .retain(|t| t.name != "prior.matrix");
        let e = graph_from_onnx(&m.encode_to_vec()).unwrap_err();
        assert!(e.contains("prior.matrix"), "{e}");
    }

    #[test]
    fn the_model_declares_opset_17_and_a_symbolic_batch() {
        let m = graph_to_model_proto(&random_graph(2, 16, &[4], 1.0));
        assert_eq!(m.ir_version, 8);
        assert_eq!(m.opset_import[0].version, 17);
        let shape = m.graph.unwrap().input[0]
            .r#type
            .clone()
            .unwrap()
            .tensor_type
            .unwrap()
            .shape
            .unwrap();
        assert_eq!(
            shape.dim[0].value,
            Some(dimension::Value::DimParam("batch".into()))
        );
        assert_eq!(shape.dim[1].value, Some(dimension::Value::DimValue(16)));
    }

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
