//! Export of a [`PolicyGraph`] to an ONNX model file, and writing a model
//! with its card into `models/` (SPEC §8).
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

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use prost::Message;
use sha2::{Digest, Sha256};

use super::card::ModelCard;
use super::graph::{Dense, PolicyGraph};
use super::observation::OBS_VERSION;
use crate::path::FREE_NODES;
use crate::scene::WALL_X_M;

/// Name of the graph's only input, `float32[batch, D]`.
pub const INPUT_NAME: &str = "obs";
/// Name of the graph's only output, `float32[batch, 10]`, node positions in metres.
pub const OUTPUT_NAME: &str = "action";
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

fn concat_node(name: &str, inputs: &[&str], output: &str) -> NodeProto {
    let mut n = node("Concat", name, inputs, output);
    n.attribute.push(int_attr("axis", 1));
    n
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
            // K candidates: every mean side by side, [N, K·10], squashed and
            // shifted as one; reshaped to [N, K, 10] at the end.
            push_gemm(&mut nodes, &mut inits, &out_prefix, &h, out, "mean.0");
            let mut names = vec!["mean.0".to_string()];
            for (j, d) in g.candidate_means.iter().enumerate() {
                let name = format!("mean.{}", j + 1);
                push_gemm(
                    &mut nodes,
                    &mut inits,
                    &format!("candidate{}", j + 1),
                    &h,
                    d,
                    &name,
                );
                names.push(name);
            }
            let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
            nodes.push(concat_node("mean.concat", &refs, "mean"));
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
    let prior_out = if candidates > 1 { "prior.one" } else { "prior" };
    inits.push(tensor(
        "prior.matrix",
        &[g.obs_dim, FREE_NODES],
        &g.prior_matrix,
    ));
    inits.push(tensor("prior.offset", &[FREE_NODES], &g.prior_offset));
    inits.push(tensor("offset.scale", &[FREE_NODES], &g.offset_scale));
    inits.push(tensor("clip.min", &[], &[-WALL_X_M as f32]));
    inits.push(tensor("clip.max", &[], &[WALL_X_M as f32]));
    nodes.push(node(
        "Gemm",
        "prior.gemm",
        &[INPUT_NAME, "prior.matrix", "prior.offset"],
        prior_out,
    ));
    let (scale, clipped) = if candidates > 1 {
        let copies = vec!["prior.one"; candidates];
        nodes.push(concat_node("prior.concat", &copies, "prior"));
        let all: Vec<f32> = (0..candidates)
            .flat_map(|_| g.offset_scale.iter().copied())
            .collect();
        inits.push(tensor("offset.scale.all", &[candidates * FREE_NODES], &all));
        ("offset.scale.all", "action.flat")
    } else {
        ("offset.scale", OUTPUT_NAME)
    };
    nodes.push(node("Tanh", "squash", &[&h], "squashed"));
    nodes.push(node("Mul", "offset.mul", &["squashed", scale], "offset"));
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
        doc_string: "pedplan PPO policy (SPEC §8)".into(),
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

/// The ONNX file's bytes for a graph (SPEC §8: `obs: float32[N, D]` →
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
