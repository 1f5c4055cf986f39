//! Inference: a batch of queries through one model in one ONNX Runtime
//! run — encoded (keep-right mirrored), inferred, decoded, and the best
//! candidate of each chosen by the reward ([`crate::candidates`]). This is
//! [`PolicyRuntime`] as a [`PolicyPlanner`].
//!
//! Inference is synchronous and CPU-bound; an async server calls it from
//! `spawn_blocking`.

use ort::value::TensorRef;
use rayon::prelude::*;

use super::loading::{ModelEntry, PolicyRuntime};
use crate::api::ModelRef;
use crate::error::ValidationError;
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::plan::{PolicyError, PolicyPlanner};
use crate::policy::answer::{answers, finish_answers};
use crate::policy::card::{INPUT_NAME, OUTPUT_NAME};
use crate::policy::observation::{Layout, counting_obstacle_count, encode_as};
use crate::policy::windows::plan_windowed;
use crate::scene::Scene;

impl PolicyRuntime {
    /// The graph's raw output for `n` observations (`obs` row-major `n × D`):
    /// `n × K × 10` numbers, row-major (`K` the card's candidates, 1 for most
    /// models). For parity tests and the trainer's
    /// evaluation; planning goes through [`PolicyPlanner::plan`].
    pub fn infer(
        &self,
        model: Option<&str>,
        obs: &[f32],
        n: usize,
    ) -> Result<Vec<f32>, PolicyError> {
        let entry = self.entry(model)?;
        let dim = entry.loaded.card.observation.dim;
        if obs.len() != n * dim {
            return Err(PolicyError::Runtime(format!(
                "infer: {} numbers given for {n} observations of width {dim}",
                obs.len()
            )));
        }
        if n == 0 {
            return Ok(Vec::new());
        }
        let rt = |e: ort::Error| PolicyError::Runtime(format!("model {:?}: {e}", entry.loaded.id));
        let input = TensorRef::from_array_view(([n, dim], obs)).map_err(rt)?;
        entry.pool.run(|session| {
            let outputs = session.run(ort::inputs![INPUT_NAME => input]).map_err(rt)?;
            let (shape, data) = outputs[OUTPUT_NAME]
                .try_extract_tensor::<f32>()
                .map_err(rt)?;
            let k = entry.loaded.card.action.candidates;
            let want: &[i64] = if k > 1 {
                &[n as i64, k as i64, FREE_NODES as i64]
            } else {
                &[n as i64, FREE_NODES as i64]
            };
            if **shape != *want {
                return Err(PolicyError::Runtime(format!(
                    "model {:?} returned shape {shape}, expected {want:?}",
                    entry.loaded.id
                )));
            }
            Ok(data.to_vec())
        })
    }
}

/// Refuses a query with more obstacles that can change the reward than the
/// model takes (its card's `max_obstacles`), pointing at the optimiser.
pub fn check_obstacle_count(
    model_id: &str,
    max_obstacles: usize,
    scene: &Scene,
    personality: &Personality,
) -> Result<(), ValidationError> {
    let n = counting_obstacle_count(scene, personality);
    if n > max_obstacles {
        return Err(ValidationError::single(
            "/obstacles",
            format!(
                "model {model_id:?} takes at most {max_obstacles} obstacles that can change the reward; this scene has {n}. Use \"planner\": \"optimizer\", which plans any number of obstacles (obstacles of danger 0, and all obstacles when the obstacle weight is 0, do not count)"
            ),
        ));
    }
    Ok(())
}

/// Refuses a query with a moving obstacle that can change which path is
/// best when the model does not read motion (its card's
/// `moving_obstacles`), naming that obstacle's velocity and pointing at the
/// optimiser.
pub fn check_motion(
    model_id: &str,
    reads_motion: bool,
    scene: &Scene,
    personality: &Personality,
) -> Result<(), ValidationError> {
    if reads_motion {
        return Ok(());
    }
    use crate::reward::{obstacle_counts, reaches_corridor};
    let (w, clock) = (personality.weights.obstacle, scene.clock());
    let moving = scene
        .obstacles()
        .iter()
        .position(|o| o.is_moving() && obstacle_counts(o, w) && reaches_corridor(o, clock));
    match moving {
        None => Ok(()),
        Some(i) => Err(ValidationError::single(
            format!("/obstacles/{i}/velocity"),
            format!(
                "model {model_id:?} does not read obstacles' motion (its card has no \"moving_obstacles\": true), and this obstacle moves into the walker's way; use \"planner\": \"optimizer\", which plans every sample against where each obstacle is at that time"
            ),
        )),
    }
}

/// Queries per chunk of a large batch in [`PolicyPlanner::plan`].
const PLAN_CHUNK_QUERIES: usize = 128;

impl PolicyRuntime {
    /// Plans `queries` with one ONNX run (two where an obstacle moves), a
    /// query with more obstacles than the network's slots through its
    /// windows (docs/model.md §7.2) in the same runs; the scoring in
    /// parallel when `parallel` and the batch is large enough.
    fn plan_chunk(
        &self,
        entry: &ModelEntry,
        queries: &[(Scene, Personality)],
        parallel: bool,
    ) -> Result<Vec<[f64; FREE_NODES]>, PolicyError> {
        let card = &entry.loaded.card;
        let answers = plan_windowed(
            queries,
            card.obstacle_windows,
            card.action.repair,
            parallel,
            |queries| self.plan_encoded(entry, queries, parallel),
        )?;
        Ok(finish_answers(card, queries, answers, parallel))
    }

    /// Encodes, infers and scores `queries` (each within the network's
    /// slots) with one ONNX run, and a second for the second look.
    fn plan_encoded(
        &self,
        entry: &ModelEntry,
        queries: &[(Scene, Personality)],
        parallel: bool,
    ) -> Result<Vec<[f64; FREE_NODES]>, PolicyError> {
        let layout = entry.loaded.card.layout().unwrap_or(Layout::V4);
        let mut encoded = Vec::with_capacity(queries.len());
        let mut obs = Vec::with_capacity(queries.len() * layout.dim());
        for (scene, personality) in queries {
            let e = encode_as(layout, scene, personality).ok_or_else(|| {
                PolicyError::OutOfRange(ValidationError::single(
                    "/personality/weights/shortest_path",
                    "the policy needs shortest_path > 0; use \"planner\": \"optimizer\" for this personality",
                ))
            })?;
            obs.extend_from_slice(e.features());
            encoded.push(e);
        }
        let out = self.infer(Some(&entry.loaded.id), &obs, queries.len())?;
        let card = &entry.loaded.card;
        answers(card, layout, queries, &encoded, &out, parallel, |obs, n| {
            self.infer(Some(&entry.loaded.id), obs, n)
        })
    }
}

impl PolicyPlanner for PolicyRuntime {
    fn check(
        &self,
        model: Option<&str>,
        scene: &Scene,
        personality: &Personality,
    ) -> Result<ModelRef, PolicyError> {
        let entry = self.entry(model)?;
        let card = &entry.loaded.card;
        card.weight_ranges
            .check(&entry.loaded.id, personality)
            .map_err(PolicyError::OutOfRange)?;
        check_obstacle_count(&entry.loaded.id, card.max_obstacles, scene, personality)
            .map_err(PolicyError::OutOfRange)?;
        check_motion(&entry.loaded.id, card.moving_obstacles, scene, personality)
            .map_err(PolicyError::OutOfRange)?;
        Ok(entry.model_ref.clone())
    }

    /// Expects queries that passed [`PolicyPlanner::check`]; a personality
    /// without weight ratios (`shortest_path = 0`) is still refused here.
    fn plan(
        &self,
        model: Option<&str>,
        queries: &[(Scene, Personality)],
    ) -> Result<(ModelRef, Vec<[f64; FREE_NODES]>), PolicyError> {
        let entry = self.entry(model)?;
        // A large batch goes in chunks over rayon's global pool (the
        // policy's; the optimiser has its own), each inferred and scored
        // on its own, so one core's inference overlaps the other's scoring.
        // A smaller one is inferred at once and scored in parallel.
        let paths = if queries.len() >= 2 * PLAN_CHUNK_QUERIES {
            let chunks: Vec<Vec<[f64; FREE_NODES]>> = queries
                .par_chunks(PLAN_CHUNK_QUERIES)
                .map(|chunk| self.plan_chunk(entry, chunk, false))
                .collect::<Result<_, _>>()?;
            chunks.concat()
        } else {
            self.plan_chunk(entry, queries, true)?
        };
        Ok((entry.model_ref.clone(), paths))
    }
}
