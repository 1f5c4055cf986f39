//! The planners an evaluation compares, as batch functions: the policy is
//! passed in ([`PlanFn`]), so the scoring knows nothing of ONNX Runtime and the
//! trainer can evaluate its own network ([`graph_planner`]); the optimiser,
//! seeded with the policy's path, is the reference ([`optimum_paths`]).

use crate::optimizer::{OptimizerConfig, optimize};
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::scene::Scene;

/// A batch planner: free nodes for each (scene, personality).
pub type PlanFn<'a> =
    dyn Fn(&[(Scene, Personality)]) -> anyhow::Result<Vec<[f64; FREE_NODES]>> + 'a;

/// Runs `f` on every query over all cores (rayon; results in the queries' order).
pub(super) fn par_map<T: Send>(
    queries: &[(Scene, Personality)],
    f: impl Fn(&Scene, &Personality, usize) -> T + Sync,
) -> Vec<T> {
    use rayon::prelude::*;
    (0..queries.len())
        .into_par_iter()
        .map(|i| f(&queries[i].0, &queries[i].1, i))
        .collect()
}

/// The optimiser's paths for `queries`, each seeded with `seeds[i]` (the
/// policy's path, so the optimum is never worse than it), over all cores.
pub fn optimum_paths(
    queries: &[(Scene, Personality)],
    seeds: &[[f64; FREE_NODES]],
) -> Vec<[f64; FREE_NODES]> {
    let config = OptimizerConfig::default();
    par_map(queries, |scene, p, i| {
        optimize(scene, p, &[seeds[i]], &config).free_nodes
    })
}

/// A batch planner running a `PolicyGraph` in plain Rust (the trainer's
/// export, before ONNX) as the server runs a model with `card`: encode,
/// forward, and the answers made of its output ([`crate::policy::answer`]:
/// mirroring, the candidates the card uses and their repairs, and where an
/// obstacle moves the second look; with the card's `obstacle_windows`, a
/// scene with more obstacles than slots through its windows; last, the
/// berth from moving obstacles).
pub fn graph_planner<'a>(
    graph: &'a crate::policy::graph::PolicyGraph,
    card: &'a crate::policy::card::ModelCard,
) -> impl Fn(&[(Scene, Personality)]) -> anyhow::Result<Vec<[f64; FREE_NODES]>> + 'a {
    use crate::policy::answer::finish_answers;
    use crate::policy::windows::plan_windowed;
    move |queries| {
        let answers = plan_windowed(
            queries,
            card.obstacle_windows,
            card.action.repair,
            false,
            |queries| graph_answers(graph, card, queries),
        )?;
        Ok(finish_answers(card, queries, answers, false))
    }
}

/// The answers of `graph` with `card` to `queries` (each within the
/// network's slots): encoded, forward, and made answers with the second
/// look ([`crate::policy::answer::answers`]).
fn graph_answers(
    graph: &crate::policy::graph::PolicyGraph,
    card: &crate::policy::card::ModelCard,
    queries: &[(Scene, Personality)],
) -> anyhow::Result<Vec<[f64; FREE_NODES]>> {
    use crate::policy::answer::answers;
    use crate::policy::observation::{Layout, encode_as};
    let encoded = queries
        .iter()
        .map(|(s, p)| {
            encode_as(Layout::V4, s, p).ok_or_else(|| anyhow::anyhow!("shortest_path weight is 0"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let out: Vec<f32> = encoded
        .iter()
        .flat_map(|e| graph.forward(e.features()))
        .collect();
    let forward = |obs: &[f32], n: usize| -> anyhow::Result<Vec<f32>> {
        let dim = obs.len() / n.max(1);
        Ok(obs
            .chunks_exact(dim)
            .flat_map(|o| graph.forward(o))
            .collect())
    };
    answers(card, Layout::V4, queries, &encoded, &out, false, forward)
}
