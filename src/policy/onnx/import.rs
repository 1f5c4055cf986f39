//! Import of an ONNX model file back to a [`PolicyGraph`]: the inverse of
//! the [export](super::export), read from the initializers by name.
//!
//! Also reads files written before the candidate means were stacked (one
//! `candidate<j>` Gemm each and `Concat`s, one copy of the prior and of the
//! scale), so that such a model can be written again with
//! [`write_model`](super::write_model) (`examples/reexport.rs`).

use std::collections::HashMap;

use prost::Message;

use super::export::HEADS;
use super::proto::{FLOAT, GraphProto, ModelProto, TensorProto};
use crate::path::FREE_NODES;
use crate::policy::graph::{AlternativeMode, Dense, PolicyGraph, check_graph};

/// A model file's initializers by name; an error names what is missing.
struct Initializers<'a>(HashMap<&'a str, &'a TensorProto>);

impl<'a> Initializers<'a> {
    fn of(graph: &'a GraphProto) -> Self {
        Self(
            graph
                .initializer
                .iter()
                .map(|t| (t.name.as_str(), t))
                .collect(),
        )
    }

    fn has(&self, name: &str) -> bool {
        self.0.contains_key(name)
    }

    /// A float32 initializer's dims and numbers (raw data or `float_data`).
    fn floats(&self, name: &str) -> Result<(Vec<usize>, Vec<f32>), String> {
        let t = self
            .0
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
    }

    /// The dense layer of `prefix.weight` (`[out, in]`) and `prefix.bias`.
    fn dense(&self, prefix: &str) -> Result<Dense, String> {
        let (wd, weight) = self.floats(&format!("{prefix}.weight"))?;
        let (_, bias) = self.floats(&format!("{prefix}.bias"))?;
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
    }
}

/// The layers `layer0`, `layer1`, … as far as they go.
fn read_layers(inits: &Initializers) -> Result<Vec<Dense>, String> {
    let mut layers = Vec::new();
    while inits.has(format!("layer{}.weight", layers.len()).as_str()) {
        layers.push(inits.dense(&format!("layer{}", layers.len()))?);
    }
    Ok(layers)
}

/// The candidate means beyond the first: the stacked `heads` split (their
/// first is the output layer, pushed onto `layers`), or the older files'
/// `candidate1`, `candidate2`, … as far as they go.
fn read_candidate_means(
    inits: &Initializers,
    layers: &mut Vec<Dense>,
) -> Result<Vec<Dense>, String> {
    let mut candidate_means = Vec::new();
    if inits.has("heads.weight") {
        let mut split = split_heads(inits.dense(HEADS)?)?.into_iter();
        layers.push(split.next().expect("at least one head"));
        candidate_means.extend(split);
    } else {
        while inits.has(format!("candidate{}.weight", candidate_means.len() + 1).as_str()) {
            candidate_means.push(inits.dense(&format!("candidate{}", candidate_means.len() + 1))?);
        }
    }
    Ok(candidate_means)
}

/// The stacked heads as one layer of 10 outputs per candidate.
fn split_heads(heads: Dense) -> Result<Vec<Dense>, String> {
    if heads.out_dim == 0 || !heads.out_dim.is_multiple_of(FREE_NODES) {
        return Err(format!(
            "heads: {} outputs, not a multiple of {FREE_NODES}",
            heads.out_dim
        ));
    }
    let width = FREE_NODES * heads.in_dim;
    Ok(heads
        .weight
        .chunks(width)
        .zip(heads.bias.chunks(FREE_NODES))
        .map(|(w, b)| Dense {
            in_dim: heads.in_dim,
            out_dim: FREE_NODES,
            weight: w.to_vec(),
            bias: b.to_vec(),
        })
        .collect())
}

/// The second mode and its gate of a two-mode policy, when the file has them.
fn read_alternative(inits: &Initializers) -> Result<Option<AlternativeMode>, String> {
    if !inits.has("alternative.weight") {
        return Ok(None);
    }
    Ok(Some(AlternativeMode {
        mean: inits.dense("alternative")?,
        gate: inits.dense("gate")?,
    }))
}

/// The observation width, the prior path and the offset scale, one copy each.
struct Prior {
    obs_dim: usize,
    prior_matrix: Vec<f32>,
    prior_offset: Vec<f32>,
    offset_scale: Vec<f32>,
}

/// The prior's matrix and offset and the offset scale of a file of `k`
/// candidates, which holds `k` copies of each or (older files) one.
fn read_prior(inits: &Initializers, k: usize) -> Result<Prior, String> {
    let (pd, prior) = inits.floats("prior.matrix")?;
    let obs_dim = *pd.first().ok_or("prior.matrix has no dims")?;
    // Files written before the stacking held one copy of the prior and the
    // scale (repeated by Concat); today's hold one per candidate.
    let copies = if pd.get(1) == Some(&(k * FREE_NODES)) {
        k
    } else {
        1
    };
    Ok(Prior {
        obs_dim,
        prior_matrix: one_copy("prior.matrix", prior, copies)?,
        prior_offset: one_copy("prior.offset", inits.floats("prior.offset")?.1, copies)?,
        offset_scale: one_copy("offset.scale", inits.floats("offset.scale")?.1, copies)?,
    })
}

/// One copy of each row of 10 of `v`, which holds `copies` of each (the
/// copies must agree).
fn one_copy(name: &str, v: Vec<f32>, copies: usize) -> Result<Vec<f32>, String> {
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
}

/// The graph of a model file this exporter wrote: the inverse of
/// [`graph_to_onnx`](super::graph_to_onnx)
/// (`graph_to_onnx(&graph_from_onnx(b)?) == b` for its files). Also reads
/// files written before the candidate means were stacked (see the module
/// docs). An error names what is missing.
pub fn graph_from_onnx(bytes: &[u8]) -> Result<PolicyGraph, String> {
    let model = ModelProto::decode(bytes).map_err(|e| format!("not an ONNX model: {e}"))?;
    let graph = model.graph.ok_or("the model has no graph")?;
    let inits = Initializers::of(&graph);
    let mut layers = read_layers(&inits)?;
    let candidate_means = read_candidate_means(&inits, &mut layers)?;
    let alternative = read_alternative(&inits)?;
    let prior = read_prior(&inits, 1 + candidate_means.len())?;
    let g = PolicyGraph {
        obs_dim: prior.obs_dim,
        layers,
        prior_matrix: prior.prior_matrix,
        prior_offset: prior.prior_offset,
        offset_scale: prior.offset_scale,
        alternative,
        candidate_means,
    };
    check_graph(&g)?;
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::super::export::tensor;
    use super::super::{graph_to_model_proto, graph_to_onnx};
    use super::*;
    use crate::policy::testing::random_graph;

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
        let bytes = std::fs::read(&path).unwrap();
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
}
