//! The trained actor as `models/<id>.onnx` + its card `models/<id>.json`
//! (docs/model.md §9), through the project's ONNX writer.

use std::path::Path as FsPath;

use anyhow::Result;

use super::config::PpoConfig;
use super::ppo::Trained;
use crate::policy::card::{ModelCard, RewardCurve, RewardPoint, TrainingInfo};
use crate::policy::compose::{side_by_side, widened};
use crate::policy::graph::PolicyGraph;
use crate::policy::onnx::write_model;

/// At most this many points of the reward curve go into the card (the CSV
/// beside it holds every update).
const CARD_CURVE_POINTS: usize = 100;

/// Writes the model and its card; returns the card as written. With a
/// `companion` (the config's), the model answers its candidates first, then
/// the trained network's.
pub fn export(
    dir: &FsPath,
    id: &str,
    config: &PpoConfig,
    trained: &Trained,
    companion: Option<&PolicyGraph>,
    curve_file: &str,
    created_by: &str,
) -> Result<ModelCard> {
    let mut graph = trained.model.to_graph()?;
    if let Some(first) = companion {
        let first = widened(first).map_err(|e| anyhow::anyhow!("companion: {e}"))?;
        graph = side_by_side(&first, &graph).map_err(|e| anyhow::anyhow!("companion: {e}"))?;
    }
    let steps = trained.log.last().map_or(0, |r| r.global_step) as u64;
    let mut card = ModelCard::new(
        config.weight_ranges,
        TrainingInfo {
            config: serde_json::to_value(config)?,
            seed: config.seed,
            steps,
            wall_time_s: trained.wall_time_s,
        },
    );
    card.max_obstacles = config.max_obstacles;
    // Every v4 network reads motion; one that saw moving obstacles in
    // training is declared to plan them.
    card.moving_obstacles = config.moving_probability > 0.0;
    card.action.candidates = graph.candidate_count();
    // The companion's candidates come first and answer still scenes alone.
    card.action.still_candidates = companion.map(PolicyGraph::candidate_count);
    // The trainer's models are served with the repairs of docs/model.md §7.1:
    // its safety margin teaches a berth, the repairs the last centimetres.
    card.action.repair = true;
    card.final_mean_reward = trained.log.last().map(|r| r.deterministic_reward);
    let stride = trained.log.len().div_ceil(CARD_CURVE_POINTS).max(1);
    card.reward_curve = RewardCurve {
        file: Some(curve_file.to_string()),
        points: trained
            .log
            .iter()
            .enumerate()
            .filter(|(i, _)| i % stride == 0 || *i + 1 == trained.log.len())
            .map(|(_, r)| RewardPoint {
                step: r.global_step as u64,
                mean_reward: r.mean_reward,
            })
            .collect(),
    };
    card.created_by = created_by.to_string();
    Ok(write_model(dir, id, &graph, &card)?)
}
