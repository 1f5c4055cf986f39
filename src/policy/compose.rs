//! Policy graphs made from other policy graphs, exactly.
//!
//! - [`widened`]: a `pedplan-obs-v3` graph reading the trainer's observation
//!   (`pedplan-obs-v4`). Each obstacle slot's first nine entries are v3's
//!   own, the motion entries get zero weight, so on a still scene the widened
//!   graph computes what the v3 one did (docs/model.md §7.1).
//! - [`side_by_side`]: two graphs as one whose candidates are the first's,
//!   then the second's. The two networks run next to each other in one wider
//!   network: the hidden layers' weights are block-diagonal (ReLU acts entry
//!   by entry, so neither half sees the other), each candidate's head reads
//!   its own half. The server scores every candidate with the exact reward,
//!   so a specialist's candidates only replace the other's where they are
//!   better.

use super::graph::{Dense, PolicyGraph, check_graph};
use super::observation::{OBS_DIM, OBS_SLOTS, SLOT_BASE, SLOT_DIM, v3};
use crate::path::FREE_NODES;

/// Where each observation entry of a `from`-wide graph goes in the
/// trainer's observation, or why it cannot be mapped.
fn column_map(from: usize) -> Result<Vec<usize>, String> {
    if from == OBS_DIM {
        return Ok((0..OBS_DIM).collect());
    }
    if from != v3::DIM {
        return Err(format!(
            "the policy reads {from} observation entries; only {} (pedplan-obs-v3) or \
             {OBS_DIM} (pedplan-obs-v4) can be read",
            v3::DIM
        ));
    }
    let slots_end = SLOT_BASE + OBS_SLOTS * v3::SLOT_DIM;
    Ok((0..from)
        .map(|c| match c {
            c if c < SLOT_BASE => c,
            c if c < slots_end => {
                let (slot, entry) = (
                    (c - SLOT_BASE) / v3::SLOT_DIM,
                    (c - SLOT_BASE) % v3::SLOT_DIM,
                );
                SLOT_BASE + slot * SLOT_DIM + entry
            }
            c => c - slots_end + SLOT_BASE + OBS_SLOTS * SLOT_DIM,
        })
        .collect())
}

/// `layer` with its input columns moved by `map` into an `OBS_DIM`-wide
/// layer; columns nothing maps to get zero weight.
fn widen_layer(layer: &Dense, map: &[usize]) -> Dense {
    let mut weight = vec![0f32; layer.out_dim * OBS_DIM];
    for o in 0..layer.out_dim {
        for (i, &to) in map.iter().enumerate() {
            weight[o * OBS_DIM + to] = layer.weight[o * layer.in_dim + i];
        }
    }
    Dense {
        in_dim: OBS_DIM,
        weight,
        ..layer.clone()
    }
}

/// `graph` reading the trainer's observation (a v4 graph as it is).
pub fn widened(graph: &PolicyGraph) -> Result<PolicyGraph, String> {
    let map = column_map(graph.obs_dim)?;
    if graph.layers.len() < 2 {
        return Err("the policy has no hidden layer".into());
    }
    let mut out = graph.clone();
    out.obs_dim = OBS_DIM;
    out.layers[0] = widen_layer(&graph.layers[0], &map);
    out.prior_matrix = vec![0f32; OBS_DIM * FREE_NODES];
    for (i, &to) in map.iter().enumerate() {
        out.prior_matrix[to * FREE_NODES..(to + 1) * FREE_NODES]
            .copy_from_slice(&graph.prior_matrix[i * FREE_NODES..(i + 1) * FREE_NODES]);
    }
    Ok(out)
}

/// Layers `a` and `b` side by side: `a`'s outputs then `b`'s; with
/// `block`, each reads its own part of the input (`a`'s first), else both
/// read the whole input.
fn stack(a: &Dense, b: &Dense, block: bool) -> Dense {
    let in_dim = if block { a.in_dim + b.in_dim } else { a.in_dim };
    let mut weight = vec![0f32; (a.out_dim + b.out_dim) * in_dim];
    for o in 0..a.out_dim {
        weight[o * in_dim..o * in_dim + a.in_dim]
            .copy_from_slice(&a.weight[o * a.in_dim..(o + 1) * a.in_dim]);
    }
    let offset = if block { a.in_dim } else { 0 };
    for o in 0..b.out_dim {
        let row = (a.out_dim + o) * in_dim + offset;
        weight[row..row + b.in_dim].copy_from_slice(&b.weight[o * b.in_dim..(o + 1) * b.in_dim]);
    }
    Dense {
        in_dim,
        out_dim: a.out_dim + b.out_dim,
        weight,
        bias: [a.bias.as_slice(), b.bias.as_slice()].concat(),
    }
}

/// A head of one half reading the whole last hidden layer: zero weight on
/// the other half (`before` entries before its own, `after` after).
fn head_on(d: &Dense, before: usize, after: usize) -> Dense {
    let in_dim = before + d.in_dim + after;
    let mut weight = vec![0f32; d.out_dim * in_dim];
    for o in 0..d.out_dim {
        weight[o * in_dim + before..o * in_dim + before + d.in_dim]
            .copy_from_slice(&d.weight[o * d.in_dim..(o + 1) * d.in_dim]);
    }
    Dense {
        in_dim,
        weight,
        ..d.clone()
    }
}

/// The candidate heads of a candidate graph, the output layer's first.
fn heads(g: &PolicyGraph) -> impl Iterator<Item = &Dense> {
    std::iter::once(g.layers.last().expect("an output layer")).chain(&g.candidate_means)
}

/// One graph computing `a`'s candidates then `b`'s (see the module docs).
/// Both must read the same observation, through the same prior and offset
/// scale, with as many hidden layers, and answer candidates (not a gate).
pub fn side_by_side(a: &PolicyGraph, b: &PolicyGraph) -> Result<PolicyGraph, String> {
    if a.obs_dim != b.obs_dim
        || a.prior_matrix != b.prior_matrix
        || a.prior_offset != b.prior_offset
    {
        return Err("the two policies read different observations or priors".into());
    }
    if a.offset_scale != b.offset_scale {
        return Err("the two policies have different offset scales".into());
    }
    if a.layers.len() != b.layers.len() || a.alternative.is_some() || b.alternative.is_some() {
        return Err("the two policies need as many hidden layers, and candidate heads".into());
    }
    let hidden = a.layers.len() - 1;
    let mut layers: Vec<Dense> = (0..hidden)
        .map(|l| stack(&a.layers[l], &b.layers[l], l > 0))
        .collect();
    let (wa, wb) = (a.layers[hidden - 1].out_dim, b.layers[hidden - 1].out_dim);
    let mut all = heads(a)
        .map(|h| head_on(h, 0, wb))
        .chain(heads(b).map(|h| head_on(h, wa, 0)));
    layers.push(all.next().expect("a's first head"));
    let graph = PolicyGraph {
        obs_dim: a.obs_dim,
        layers,
        prior_matrix: a.prior_matrix.clone(),
        prior_offset: a.prior_offset.clone(),
        offset_scale: a.offset_scale.clone(),
        alternative: None,
        candidate_means: all.collect(),
    };
    check_graph(&graph)?;
    Ok(graph)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::policy::testing::{random_candidate_graph, random_graph};

    /// The entries of v4 observations that a v3 graph reads.
    pub(crate) fn v3_observations(obs: &[Vec<f32>]) -> Vec<Vec<f32>> {
        let map = column_map(v3::DIM).unwrap();
        obs.iter()
            .map(|x| map.iter().map(|&c| x[c]).collect())
            .collect()
    }

    /// A v3-wide graph: `g`'s (v4) columns that v3 also has.
    pub(crate) fn narrowed_to_v3(g: &PolicyGraph) -> PolicyGraph {
        let map = column_map(v3::DIM).unwrap();
        let mut out = g.clone();
        let first = &g.layers[0];
        let mut weight = Vec::new();
        for o in 0..first.out_dim {
            weight.extend(map.iter().map(|&c| first.weight[o * OBS_DIM + c]));
        }
        out.layers[0] = Dense {
            in_dim: v3::DIM,
            weight,
            ..first.clone()
        };
        out.prior_matrix = map
            .iter()
            .flat_map(|&c| g.prior_matrix[c * FREE_NODES..(c + 1) * FREE_NODES].to_vec())
            .collect();
        out.obs_dim = v3::DIM;
        out
    }

    fn observations() -> Vec<Vec<f32>> {
        (0..20)
            .map(|r| {
                (0..OBS_DIM)
                    .map(|c| ((r * 7 + c * 3) % 11) as f32 / 5.0 - 1.0)
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_widened_v3_graph_answers_as_the_v3_graph_whatever_the_motion_entries() {
        let g = narrowed_to_v3(&random_candidate_graph(1, OBS_DIM, &[12, 8], 6.0, 3));
        let w = widened(&g).unwrap();
        let obs = observations();
        for (x4, x3) in obs.iter().zip(v3_observations(&obs)) {
            assert_eq!(w.forward(x4), g.forward(&x3));
        }
        assert!(
            widened(&random_graph(2, 50, &[4], 6.0))
                .unwrap_err()
                .contains("50")
        );
    }

    #[test]
    fn side_by_side_answers_the_first_graphs_candidates_then_the_seconds() {
        let a = random_candidate_graph(1, OBS_DIM, &[12, 8], 6.0, 3);
        let b = random_candidate_graph(2, OBS_DIM, &[6, 10], 6.0, 2);
        let both = side_by_side(&a, &b).unwrap();
        assert_eq!(both.candidate_count(), 5);
        for x in observations() {
            let want = [a.forward(&x), b.forward(&x)].concat();
            let got = both.forward(&x);
            for (u, v) in got.iter().zip(&want) {
                assert!((u - v).abs() < 1e-5, "{u} vs {v}");
            }
        }
        let deeper = random_graph(3, OBS_DIM, &[6, 6, 6], 6.0);
        assert!(side_by_side(&a, &deeper).is_err());
    }
}
