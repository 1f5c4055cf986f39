//! Export of a [`PolicyGraph`] to an ONNX model: the nodes and initializers
//! of the graph the [module docs](super) draw, and the model around them.
//!
//! The steps follow the graph from input to output: the hidden layers, the
//! mean (one head, `K` stacked heads, or two modes and a gate), the action
//! (prior, squashed offset, clip, and for `K > 1` the reshape), then the
//! graph's input and output and the model's header.

use prost::Message;

use super::proto::*;
use crate::path::FREE_NODES;
use crate::policy::card::{BATCH_DIM, INPUT_NAME, OUTPUT_NAME};
use crate::policy::graph::{AlternativeMode, Dense, PolicyGraph, check_graph};
use crate::policy::observation::OBS_VERSION;
use crate::scene::WALL_X_M;

/// The ONNX operator set the graph is written against.
pub const OPSET_VERSION: i64 = 17;
/// The ONNX IR version written (8 goes with opsets up to 18).
pub const IR_VERSION: i64 = 8;
/// Key of the model metadata entry that repeats the observation version.
pub const META_OBS_VERSION: &str = "pedplan.observation_version";

/// Initializer prefix of the stacked candidate means (`heads.weight`,
/// `heads.bias`) of a graph with several candidates.
pub(super) const HEADS: &str = "heads";

/// The name of the mean's output, `float32[batch, K·10]`.
const MEAN: &str = "mean";

/// A float32 initializer, its numbers as little-endian raw data.
pub(super) fn tensor(name: &str, dims: &[usize], data: &[f32]) -> TensorProto {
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

fn int_attr(name: &str, i: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        i,
        r#type: ATTR_INT,
        ..Default::default()
    }
}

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

/// The graph being written: its nodes and initializers, each in the order
/// they are added (the order is part of the file's bytes).
#[derive(Default)]
struct GraphBuilder {
    nodes: Vec<NodeProto>,
    inits: Vec<TensorProto>,
}

impl GraphBuilder {
    fn node(&mut self, op: &str, name: &str, inputs: &[&str], output: &str) {
        self.nodes.push(node(op, name, inputs, output));
    }

    fn init(&mut self, name: &str, dims: &[usize], data: &[f32]) {
        self.inits.push(tensor(name, dims, data));
    }

    /// Appends `output = Gemm(input, W, b, transB=1)`, with `W` and `b` as the
    /// initializers `prefix.weight` and `prefix.bias`.
    fn gemm(&mut self, prefix: &str, input: &str, d: &Dense, output: &str) {
        let (w, b) = (format!("{prefix}.weight"), format!("{prefix}.bias"));
        self.init(&w, &[d.out_dim, d.in_dim], &d.weight);
        self.init(&b, &[d.out_dim], &d.bias);
        let mut n = node("Gemm", &format!("{prefix}.gemm"), &[input, &w, &b], output);
        n.attribute.push(int_attr("transB", 1));
        self.nodes.push(n);
    }

    /// `h_l = Relu(Gemm(h_{l-1}, W_l, b_l))` for each hidden layer; returns
    /// the last one's name (the input's without hidden layers).
    fn hidden_layers(&mut self, hidden: &[Dense]) -> String {
        let mut h = INPUT_NAME.to_string();
        for (l, d) in hidden.iter().enumerate() {
            let lin = format!("layer{l}.linear");
            self.gemm(&format!("layer{l}"), &h, d, &lin);
            let act = format!("layer{l}.relu");
            self.node("Relu", &act, &[&lin], &act);
            h = act;
        }
        h
    }

    /// The (pre-squash) mean [`MEAN`] on the last hidden layer `h`: the
    /// output layer, every candidate's stacked, or the gate's pick of two.
    fn mean(&mut self, g: &PolicyGraph, h: &str) {
        let (out, hidden) = g.layers.split_last().expect("checked: at least one layer");
        let out_prefix = format!("layer{}", hidden.len());
        match &g.alternative {
            None if !g.candidate_means.is_empty() => {
                // K candidates: one Gemm of every mean's rows stacked, [N, K·10]
                // (one node instead of K and a Concat: ONNX Runtime's cost per
                // run is mostly per node), squashed and shifted as one; reshaped
                // to [N, K, 10] at the end.
                let heads = stacked_heads(out, &g.candidate_means);
                self.gemm(HEADS, h, &heads, MEAN);
            }
            None => self.gemm(&out_prefix, h, out, MEAN),
            Some(alt) => self.two_modes(&out_prefix, out, alt, h),
        }
    }

    /// `mean = Where(gate > 0, mean.a, mean.b)`: the first component's mean
    /// where its gate logit is positive, the second's elsewhere.
    fn two_modes(&mut self, out_prefix: &str, out: &Dense, alt: &AlternativeMode, h: &str) {
        self.gemm(out_prefix, h, out, "mean.a");
        self.gemm("alternative", h, &alt.mean, "mean.b");
        self.gemm("gate", h, &alt.gate, "gate");
        self.init("gate.zero", &[], &[0.0]);
        self.node(
            "Greater",
            "gate.greater",
            &["gate", "gate.zero"],
            "gate.first",
        );
        self.node(
            "Where",
            "gate.where",
            &["gate.first", "mean.a", "mean.b"],
            MEAN,
        );
    }

    /// `action = Clip(prior + s * Tanh(mean), -5, 5)`, the prior path and the
    /// scale once per candidate, reshaped to `[N, K, 10]` when `K > 1`.
    fn action(&mut self, g: &PolicyGraph) {
        let candidates = g.candidate_count();
        // The prior path, once per candidate: its matrix's columns and its offset
        // repeated K times, so that one Gemm gives [N, K·10].
        let repeat = |v: &[f32]| -> Vec<f32> {
            v.chunks(FREE_NODES)
                .flat_map(|row| std::iter::repeat_n(row, candidates).flatten().copied())
                .collect()
        };
        let width = candidates * FREE_NODES;
        self.init(
            "prior.matrix",
            &[g.obs_dim, width],
            &repeat(&g.prior_matrix),
        );
        self.init("prior.offset", &[width], &repeat(&g.prior_offset));
        self.init("offset.scale", &[width], &repeat(&g.offset_scale));
        self.init("clip.min", &[], &[-WALL_X_M as f32]);
        self.init("clip.max", &[], &[WALL_X_M as f32]);
        self.node(
            "Gemm",
            "prior.gemm",
            &[INPUT_NAME, "prior.matrix", "prior.offset"],
            "prior",
        );
        let clipped = if candidates > 1 {
            "action.flat"
        } else {
            OUTPUT_NAME
        };
        self.node("Tanh", "squash", &[MEAN], "squashed");
        self.node("Mul", "offset.mul", &["squashed", "offset.scale"], "offset");
        self.node("Add", "action.add", &["prior", "offset"], "unclipped");
        self.node(
            "Clip",
            "action.clip",
            &["unclipped", "clip.min", "clip.max"],
            clipped,
        );
        if candidates > 1 {
            self.reshape_candidates(candidates);
        }
    }

    /// `action = Reshape(action.flat, [-1, K, 10])`.
    fn reshape_candidates(&mut self, candidates: usize) {
        self.inits.push(TensorProto {
            dims: vec![3],
            data_type: INT64,
            name: "action.shape".into(),
            raw_data: [-1i64, candidates as i64, FREE_NODES as i64]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect(),
            ..Default::default()
        });
        self.node(
            "Reshape",
            "action.reshape",
            &["action.flat", "action.shape"],
            OUTPUT_NAME,
        );
    }
}

/// One dimension of a tensor shape.
fn dim(value: dimension::Value) -> Dimension {
    Dimension {
        value: Some(value),
        ..Default::default()
    }
}

/// `float32[batch, width]`.
fn batch_value_info(name: &str, width: usize, doc: &str) -> ValueInfoProto {
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TypeProtoTensor {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto {
                    dim: vec![
                        dim(dimension::Value::DimParam(BATCH_DIM.into())),
                        dim(dimension::Value::DimValue(width as i64)),
                    ],
                }),
            }),
            ..Default::default()
        }),
        doc_string: doc.into(),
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
        shape
            .dim
            .insert(1, dim(dimension::Value::DimValue(k as i64)));
    }
    v
}

/// The graph's input `obs: float32[batch, D]`.
fn input_info(g: &PolicyGraph) -> ValueInfoProto {
    batch_value_info(
        INPUT_NAME,
        g.obs_dim,
        "observation rows (see the model card's observation layout)",
    )
}

/// The graph's output `action`: `float32[batch, 10]`, or
/// `float32[batch, K, 10]` for `K > 1` candidates.
fn output_info(candidates: usize) -> ValueInfoProto {
    if candidates > 1 {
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
    }
}

/// The observation version a graph of input width `obs_dim` is written
/// with: v3's for a v3-wide graph (so a v3 model re-exports to its own
/// bytes), this build's for any other.
fn observation_version(obs_dim: usize) -> &'static str {
    use crate::policy::observation::v3;
    if obs_dim == v3::DIM {
        v3::VERSION
    } else {
        OBS_VERSION
    }
}

/// The model around a graph: IR version, producer, opset and the metadata
/// entry that repeats the observation version.
fn model(graph: GraphProto, obs_version: &str) -> ModelProto {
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
            value: obs_version.into(),
        }],
    }
}

/// The ONNX model (as a message) of a graph; see the [module docs](super).
///
/// # Panics
/// When [`check_graph`] fails: the trainer must hand over a consistent graph.
pub fn graph_to_model_proto(g: &PolicyGraph) -> ModelProto {
    if let Err(e) = check_graph(g) {
        panic!("graph_to_onnx: {e}");
    }
    let mut b = GraphBuilder::default();
    let hidden = &g.layers[..g.layers.len() - 1];
    let h = b.hidden_layers(hidden);
    b.mean(g, &h);
    b.action(g);
    model(
        GraphProto {
            node: b.nodes,
            name: "pedplan_policy".into(),
            initializer: b.inits,
            doc_string: "Deterministic pedplan policy: observation -> node positions u_1..u_10 (m)"
                .into(),
            input: vec![input_info(g)],
            output: vec![output_info(g.candidate_count())],
            value_info: Vec::new(),
        },
        observation_version(g.obs_dim),
    )
}

/// The ONNX file's bytes for a graph (docs/model.md §9: `obs: float32[N, D]` →
/// `action: float32[N, 10]`).
///
/// # Panics
/// When [`check_graph`] fails (see [`graph_to_model_proto`]);
/// [`write_model`](super::write_model) checks first and returns an error
/// instead.
pub fn graph_to_onnx(graph: &PolicyGraph) -> Vec<u8> {
    graph_to_model_proto(graph).encode_to_vec()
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
}
