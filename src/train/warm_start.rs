//! Starting a training run from a trained policy (`init_from` in the config):
//! the actor's weights read back from the policy's graph, so a model that
//! reads motion can begin as a still-scene model and learn the rest.
//!
//! The graph holds what the trainer's actor computes, folded for the server
//! ([`super::network::ActorCritic::to_graph`]): each candidate's output rows
//! multiplied by the path basis `Qᵀ`, the gate dropped. Reading it back
//! unfolds the rows (`W = Q W'`, `Q` orthonormal) and sets the gate to zero,
//! every component equally likely. A `pedplan-obs-v3` graph is widened to the
//! trainer's observation first ([`crate::policy::compose::widened`]).

use crate::path::FREE_NODES;
use crate::policy::compose::widened;
use crate::policy::graph::{Dense, PolicyGraph};

/// A 10-row layer whose row `r` is `Σ_k coef(r, k) · row k` of `d` (weights
/// and bias): the basis folded into a mean's layer, or back out of it.
pub(super) fn mix_rows(d: &Dense, coef: impl Fn(usize, usize) -> f64) -> Dense {
    let in_dim = d.in_dim;
    let mut weight = vec![0f32; FREE_NODES * in_dim];
    let mut bias = vec![0f32; FREE_NODES];
    for r in 0..FREE_NODES {
        for i in 0..in_dim {
            weight[r * in_dim + i] = (0..FREE_NODES)
                .map(|k| coef(r, k) * d.weight[k * in_dim + i] as f64)
                .sum::<f64>() as f32;
        }
        bias[r] = (0..FREE_NODES)
            .map(|k| coef(r, k) * d.bias[k] as f64)
            .sum::<f64>() as f32;
    }
    Dense {
        in_dim,
        out_dim: FREE_NODES,
        weight,
        bias,
    }
}

/// A candidate's folded rows (`W' = Qᵀ W`, `b' = Qᵀ b`) back in the
/// Gaussian's coordinates: `W = Q W'`, `b = Q b'`.
fn unfold(d: &Dense, q: &[[f64; FREE_NODES]; FREE_NODES]) -> Dense {
    mix_rows(d, |j, k| q[j][k])
}

/// The actor's layers (row-major `[out][in]`, the output layer's rows the
/// `modes` means then, with `modes ≥ 2`, zero gate rows) that compute
/// `graph`'s candidates, for an actor of hidden widths `hidden` and path
/// basis `q`. Refuses a graph of another shape, naming what differs.
pub fn actor_layers(
    graph: &PolicyGraph,
    hidden: &[usize],
    modes: usize,
    offset_scale_m: f64,
    q: &[[f64; FREE_NODES]; FREE_NODES],
) -> Result<Vec<Dense>, String> {
    if graph
        .offset_scale
        .iter()
        .any(|&s| s != offset_scale_m as f32)
    {
        return Err(format!(
            "init_from: the policy's offset scale is {:?} m, the config's `offset_scale_m` is {offset_scale_m}",
            graph.offset_scale.first()
        ));
    }
    let widths: Vec<usize> = graph.layers[..graph.layers.len() - 1]
        .iter()
        .map(|l| l.out_dim)
        .collect();
    if widths != hidden {
        return Err(format!(
            "init_from: the policy's hidden layers are {widths:?}, the config's `hidden` is {hidden:?}"
        ));
    }
    if graph.alternative.is_some() || graph.candidate_count() != modes {
        return Err(format!(
            "init_from: the policy answers {} candidate paths, the config's `action_modes` is {modes}",
            graph.candidate_count()
        ));
    }
    let graph = &widened(graph).map_err(|e| format!("init_from: {e}"))?;
    let mut layers: Vec<Dense> = graph.layers[..graph.layers.len() - 1].to_vec();
    let last = graph.layers.last().expect("an output layer");
    let out_dim = FREE_NODES * modes + if modes > 1 { modes } else { 0 };
    let in_dim = last.in_dim;
    let mut out = Dense {
        in_dim,
        out_dim,
        weight: Vec::with_capacity(out_dim * in_dim),
        bias: Vec::with_capacity(out_dim),
    };
    for candidate in std::iter::once(last).chain(&graph.candidate_means) {
        let rows = unfold(candidate, q);
        out.weight.extend(rows.weight);
        out.bias.extend(rows.bias);
    }
    out.weight.resize(out_dim * in_dim, 0.0);
    out.bias.resize(out_dim, 0.0);
    layers.push(out);
    Ok(layers)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::observation::OBS_DIM;
    use crate::train::PpoConfig;
    use crate::train::network::ActorCritic;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn config() -> PpoConfig {
        PpoConfig {
            hidden: vec![16, 12],
            action_modes: 3,
            ..PpoConfig::default_config()
        }
    }

    fn trained_like(seed: u64) -> PolicyGraph {
        let model = ActorCritic::new(&config(), &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        model.to_graph().unwrap()
    }

    /// Observations with every entry in use (motion entries too).
    fn observations(dim: usize) -> Vec<Vec<f32>> {
        (0..20)
            .map(|r| {
                (0..dim)
                    .map(|c| ((r * 7 + c * 3) % 11) as f32 / 5.0 - 1.0)
                    .collect()
            })
            .collect()
    }

    fn assert_same_outputs(a: &PolicyGraph, b: &PolicyGraph, obs: &[Vec<f32>], obs_b: &[Vec<f32>]) {
        for (x, y) in obs.iter().zip(obs_b) {
            let (fa, fb) = (a.forward(x), b.forward(y));
            assert_eq!(fa.len(), fb.len());
            for (u, v) in fa.iter().zip(&fb) {
                assert!((u - v).abs() < 1e-4, "{u} vs {v}");
            }
        }
    }

    #[test]
    fn a_warm_started_actor_answers_the_candidates_of_the_policy_it_read() {
        let source = trained_like(1);
        let model = ActorCritic::new(&config(), &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        let before = model.to_graph().unwrap();
        model.warm_start(&source, &config()).unwrap();
        let after = model.to_graph().unwrap();
        let obs = observations(OBS_DIM);
        assert_same_outputs(&source, &after, &obs, &obs);
        // And the start did change the network it was drawn as.
        assert_ne!(before.forward(&obs[0]), after.forward(&obs[0]));
    }

    #[test]
    fn a_v3_policy_is_widened_and_ignores_the_motion_entries_at_first() {
        let v3_graph = crate::policy::compose::tests::narrowed_to_v3(&trained_like(3));
        let model = ActorCritic::new(&config(), &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
        model.warm_start(&v3_graph, &config()).unwrap();
        let widened = model.to_graph().unwrap();
        let obs4 = observations(OBS_DIM);
        let obs3 = crate::policy::compose::tests::v3_observations(&obs4);
        assert_same_outputs(&v3_graph, &widened, &obs3, &obs4);
    }

    #[test]
    fn a_policy_of_another_shape_is_refused_naming_the_setting() {
        let source = trained_like(5);
        let other = PpoConfig {
            hidden: vec![16, 16],
            ..config()
        };
        let model = ActorCritic::new(&other, &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
        let err = model.warm_start(&source, &other).unwrap_err().to_string();
        assert!(err.contains("`hidden`"), "{err}");
        let fewer = PpoConfig {
            action_modes: 2,
            ..config()
        };
        let model = ActorCritic::new(&fewer, &mut ChaCha8Rng::seed_from_u64(6)).unwrap();
        let err = model.warm_start(&source, &fewer).unwrap_err().to_string();
        assert!(err.contains("`action_modes`"), "{err}");
    }
}
