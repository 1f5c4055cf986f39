//! The policy network as plain numbers: what the trainer hands to the ONNX
//! exporter, and what the exporter turns into a graph.
//!
//! The deterministic action of docs/model.md §9 is computed in the graph itself:
//!
//! ```text
//! h_0  = obs                                   (float32[N, D])
//! h_l  = relu(h_{l-1} · W_lᵀ + b_l)            hidden layers
//! m    = h_L · W_outᵀ + b_out                  (float32[N, 10]) the Gaussian mean
//! u    = clip(obs · A + c + s ⊙ tanh(m), -5, 5) node positions in metres
//! ```
//!
//! A two-component mixture policy ([`PolicyGraph::alternative`]) adds a
//! second mean `m_b = h_L · W_bᵀ + b_b` and a gate `g = h_L · w_gᵀ + b_g`
//! (float32[N, 1]) on the last hidden layer; the deterministic action takes
//! `m` where `g > 0` (the first component is the likelier) and `m_b`
//! elsewhere.
//!
//! A `K`-component mixture policy can instead be exported as `K` candidate
//! paths ([`PolicyGraph::candidate_means`]: the means beyond the first, on the
//! last hidden layer), returned as `float32[N, K, 10]` (docs/model.md §9): the
//! server scores each with the exact reward and answers the best one, so the
//! choice among the ways around the obstacles is made by the reward itself,
//! not by a gate's estimate of it.
//!
//! `A` (D×10) and `c` let the action be parameterised around a prior path
//! computed from the observation (e.g. the straight line S→G), and `s` scales
//! the squashed offset. Keep-right mirroring happens outside the graph.
//!
//! [`check_graph`] says whether a graph's dimensions fit together: the
//! exporter refuses one that does not, the importer checks what it read.

use crate::path::FREE_NODES;

/// One dense layer, `y = x · Wᵀ + b`, with `W` row-major `[out][in]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub in_dim: usize,
    pub out_dim: usize,
    /// Row-major, `out_dim × in_dim`.
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// The second component of a two-component mixture policy: its mean and the
/// gate that picks between the components, both on the last hidden layer.
#[derive(Debug, Clone, PartialEq)]
pub struct AlternativeMode {
    /// `out_dim` 10: the second component's (pre-squash) mean.
    pub mean: Dense,
    /// `out_dim` 1: the first component's logit; the first mean is used where
    /// it is positive.
    pub gate: Dense,
}

impl Dense {
    fn apply(&self, h: &[f32]) -> Vec<f32> {
        let mut y = self.bias.clone();
        for (o, yo) in y.iter_mut().enumerate() {
            let row = &self.weight[o * self.in_dim..(o + 1) * self.in_dim];
            *yo += row.iter().zip(h).map(|(w, x)| w * x).sum::<f32>();
        }
        y
    }
}

/// The whole deterministic policy: an MLP (ReLU between layers, none after the
/// last) followed by the action map of the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyGraph {
    /// Observation width `D`.
    pub obs_dim: usize,
    /// Hidden layers then the output layer (its `out_dim` is 10).
    pub layers: Vec<Dense>,
    /// Row-major `obs_dim × 10`.
    pub prior_matrix: Vec<f32>,
    /// Length 10.
    pub prior_offset: Vec<f32>,
    /// Length 10.
    pub offset_scale: Vec<f32>,
    /// The second mixture component, for a two-component policy.
    pub alternative: Option<AlternativeMode>,
    /// The means of candidates `2..=K` (each `out_dim` 10, on the last
    /// hidden layer): when not empty, the graph returns all `K` candidates'
    /// actions (`[N, K, 10]`, the output layer's first). Exclusive with
    /// `alternative`.
    pub candidate_means: Vec<Dense>,
}

impl PolicyGraph {
    /// The last hidden layer's activations for one observation.
    fn last_hidden(&self, obs: &[f32]) -> Vec<f32> {
        let mut h = obs.to_vec();
        for layer in &self.layers[..self.layers.len() - 1] {
            h = layer.apply(&h);
            h.iter_mut().for_each(|v| *v = v.max(0.0));
        }
        h
    }

    /// The gate's logit for one observation (a two-mode policy picks its
    /// first component where it is positive); `None` for a one-mode policy.
    pub fn gate(&self, obs: &[f32]) -> Option<f32> {
        assert_eq!(obs.len(), self.obs_dim);
        let alt = self.alternative.as_ref()?;
        Some(alt.gate.apply(&self.last_hidden(obs))[0])
    }

    /// `K`, the candidate paths of one forward pass.
    pub fn candidate_count(&self) -> usize {
        1 + self.candidate_means.len()
    }

    /// The graph's output for one observation, in plain Rust (f32, the same
    /// operation order as the ONNX graph): the reference for parity tests.
    /// `K·10` numbers, candidate by candidate.
    pub fn forward(&self, obs: &[f32]) -> Vec<f32> {
        assert_eq!(obs.len(), self.obs_dim);
        let h = self.last_hidden(obs);
        let out = self.layers.last().expect("at least one layer");
        let means: Vec<Vec<f32>> = match &self.alternative {
            Some(alt) if alt.gate.apply(&h)[0] <= 0.0 => vec![alt.mean.apply(&h)],
            _ => std::iter::once(out)
                .chain(&self.candidate_means)
                .map(|d| d.apply(&h))
                .collect(),
        };
        let prior: Vec<f32> = (0..10)
            .map(|k| {
                (0..self.obs_dim)
                    .map(|i| obs[i] * self.prior_matrix[i * 10 + k])
                    .sum::<f32>()
                    + self.prior_offset[k]
            })
            .collect();
        means
            .iter()
            .flat_map(|m| {
                (0..10).map(|k| (prior[k] + self.offset_scale[k] * m[k].tanh()).clamp(-5.0, 5.0))
            })
            .collect()
    }
}

/// Checks that the graph's dimensions fit together, as the exporter and
/// [`PolicyGraph::forward`] assume, and that it holds finite numbers.
pub fn check_graph(g: &PolicyGraph) -> Result<(), String> {
    if g.obs_dim == 0 {
        return Err("obs_dim is 0".into());
    }
    check_layers(g)?;
    check_heads(g)?;
    check_prior(g)?;
    check_finite(g)
}

/// The layers chain from `obs_dim` to the 10 outputs.
fn check_layers(g: &PolicyGraph) -> Result<(), String> {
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
    Ok(())
}

/// The alternative mode or the candidate means (not both) sit on the last
/// hidden layer beside the output layer; the candidate means are finite.
fn check_heads(g: &PolicyGraph) -> Result<(), String> {
    let last_in = g.layers.last().map_or(0, |d| d.in_dim);
    if let Some(alt) = &g.alternative {
        for (name, d, out) in [("mean", &alt.mean, FREE_NODES), ("gate", &alt.gate, 1)] {
            if d.in_dim != last_in
                || d.out_dim != out
                || d.weight.len() != last_in * out
                || d.bias.len() != out
            {
                return Err(format!(
                    "the alternative mode's {name} must map {last_in} inputs to {out} outputs"
                ));
            }
        }
    }
    if !g.candidate_means.is_empty() && g.alternative.is_some() {
        return Err("a graph has either an alternative mode or candidate means, not both".into());
    }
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
    Ok(())
}

/// The prior matrix is `obs_dim × 10`, its offset and the scale 10 long.
fn check_prior(g: &PolicyGraph) -> Result<(), String> {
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
    Ok(())
}

/// Every number of the layers, the alternative mode and the prior is finite
/// (the candidate means are checked with their shapes).
fn check_finite(g: &PolicyGraph) -> Result<(), String> {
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
