//! Planning requests end to end: a validated [`PlanQuery`] in, a
//! [`PlanResponse`] out, for every planner. Shared by the CLI and the server, so
//! both give the same JSON for the same request.
//!
//! The policy is reached through the [`PolicyPlanner`] trait, so this module
//! (and the rest of the core) knows nothing of ONNX Runtime.

use crate::api::{
    EvaluateQuery, EvaluateResponse, ModelRef, PlanQuery, PlanResponse, PlannerKind, PointDto,
    SfmResultDto, TimedPoint, path_points, timed_path,
};
use crate::error::ValidationError;
use crate::frame::{Frame, to_world};
use crate::optimizer::{OptimizerConfig, optimize};
use crate::path::{FREE_NODES, Path};
use crate::personality::Personality;
use crate::reward::evaluate;
use crate::scene::Scene;
use crate::sfm::{SfmParams, simulate};

/// Why the policy could not plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// The request named a model that is not loaded.
    #[error("unknown model {requested:?}; loaded models: {available:?} (see GET /v1/models)")]
    UnknownModel {
        requested: String,
        available: Vec<String>,
    },
    /// No policy model is available at all.
    #[error(
        "no policy model is loaded; use \"planner\": \"optimizer\", or start with a models folder that holds a model (see README)"
    )]
    NoModel,
    /// The query lies outside what the model was trained for (pointers relative to the query).
    #[error("{0}")]
    OutOfRange(ValidationError),
    /// ONNX Runtime failed (a server fault, not the client's).
    #[error("policy inference failed: {0}")]
    Runtime(String),
}

/// Something that plans keep-left or keep-right scenes with a trained policy.
pub trait PolicyPlanner: Send + Sync {
    /// Checks that `personality` lies in the model's declared ranges and that
    /// `scene` has no more obstacles that can change the reward than the
    /// model takes, and names the model that would serve it.
    fn check(
        &self,
        model: Option<&str>,
        scene: &Scene,
        personality: &Personality,
    ) -> Result<ModelRef, PolicyError>;

    /// Plans all `queries` with one model in one batched inference; returns
    /// the free nodes `u_1..u_10` of each.
    fn plan(
        &self,
        model: Option<&str>,
        queries: &[(Scene, Personality)],
    ) -> Result<(ModelRef, Vec<[f64; FREE_NODES]>), PolicyError>;
}

/// Why a query could not be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The client's fault: fix the named fields.
    #[error("{0}")]
    Invalid(ValidationError),
    /// A model was asked for that is not loaded, or none is.
    #[error("{0}")]
    Policy(PolicyError),
}

/// A corridor point and its time as an answer gives it: in `frame`'s world.
fn timed(frame: Option<&Frame>, p: &crate::scene::Point, t: f64) -> TimedPoint {
    let (x, y) = to_world(frame, p.x, p.y);
    TimedPoint { x, y, t }
}

/// The SFM baseline for a scene, scored with the personality; its points in
/// `frame`'s world (or the corridor's), its 12-point path with the simulated
/// crossing times. The SFM walks at its own `v0`, whatever the personality's
/// speed.
pub fn sfm_result(scene: &Scene, personality: &Personality, frame: Option<&Frame>) -> SfmResultDto {
    let outcome = simulate(scene, personality.walking_side, &SfmParams::default());
    let eval = evaluate(scene, personality, &outcome.path);
    SfmResultDto {
        trajectory: outcome
            .trajectory
            .iter()
            .map(|(p, t)| timed(frame, p, *t))
            .collect(),
        path: outcome
            .path
            .nodes()
            .iter()
            .zip(outcome.path_times_s)
            .map(|(p, t)| timed(frame, p, t))
            .collect(),
        reward: eval.reward,
        metrics: eval.metrics,
        reached_goal: outcome.reached_goal,
    }
}

fn respond(q: &PlanQuery, u: &[f64; FREE_NODES], model: Option<ModelRef>) -> PlanResponse {
    let u = u.map(|x| x.clamp(-crate::scene::WALL_X_M, crate::scene::WALL_X_M));
    let path = Path::from_free_nodes_unchecked(&q.scene, &u);
    let eval = evaluate(&q.scene, &q.personality, &path);
    PlanResponse {
        planner: q.planner,
        model,
        path: timed_path(&path, q.speed_mps, q.frame.as_ref()),
        reward: eval.reward,
        metrics: eval.metrics,
        sfm: q
            .sfm
            .then(|| sfm_result(&q.scene, &q.personality, q.frame.as_ref())),
    }
}

/// The answer to an evaluate query: the path back in the query's frame with
/// its times, its reward breakdown and metrics.
pub fn evaluate_response(q: &EvaluateQuery) -> EvaluateResponse {
    let eval = evaluate(&q.scene, &q.personality, &q.path);
    EvaluateResponse {
        path: timed_path(&q.path, q.speed_mps, q.frame.as_ref()),
        reward: eval.reward,
        metrics: eval.metrics,
    }
}

/// The optimiser's answer to one query, seeded by `seed` (e.g. the policy's path).
pub fn optimizer_response(
    q: &PlanQuery,
    seed: Option<&[f64; FREE_NODES]>,
    model: Option<ModelRef>,
) -> PlanResponse {
    let seeds: Vec<[f64; FREE_NODES]> = seed.into_iter().copied().collect();
    let best = optimize(
        &q.scene,
        &q.personality,
        &seeds,
        &OptimizerConfig::default(),
    );
    respond(q, &best.free_nodes, model)
}

/// Plans every query (all or nothing): policy queries are grouped by model and
/// run as one batched inference each. Errors of the policy's range checks name
/// `/queries/<i>/...` when `batch` is set.
pub fn plan_batch(
    queries: &[PlanQuery],
    policy: Option<&dyn PolicyPlanner>,
    batch: bool,
) -> Result<Vec<PlanResponse>, PlanError> {
    let prefix = |i: usize| {
        if batch {
            format!("/queries/{i}")
        } else {
            String::new()
        }
    };
    // 1. Check every policy query first, collecting every problem.
    let mut invalid = ValidationError::new();
    let mut refs: Vec<Option<ModelRef>> = vec![None; queries.len()];
    for (i, q) in queries.iter().enumerate() {
        let wants_policy = q.planner == PlannerKind::Policy;
        let Some(policy) = policy else {
            if wants_policy {
                return Err(PlanError::Policy(PolicyError::NoModel));
            }
            if q.model.is_some() {
                invalid.push(
                    format!("{}/model", prefix(i)),
                    "no policy models are loaded, so none can seed the optimiser; leave model out",
                );
            }
            continue;
        };
        match policy.check(q.model.as_deref(), &q.scene, &q.personality) {
            Ok(r) => refs[i] = Some(r),
            Err(e @ PolicyError::UnknownModel { .. }) => {
                invalid.push(format!("{}/model", prefix(i)), e.to_string())
            }
            Err(PolicyError::OutOfRange(v)) if wants_policy => {
                invalid.extend(v.prefixed(&prefix(i)))
            }
            // The optimiser only uses the policy as a seed: without one it still plans.
            Err(PolicyError::OutOfRange(_)) | Err(PolicyError::NoModel) if !wants_policy => {}
            Err(other) => return Err(PlanError::Policy(other)),
        }
    }
    if !invalid.is_empty() {
        return Err(PlanError::Invalid(invalid));
    }
    // 2. One batched inference per model, for policy queries and optimiser seeds.
    let mut seeds: Vec<Option<[f64; FREE_NODES]>> = vec![None; queries.len()];
    if let Some(policy) = policy {
        let mut by_model: Vec<(std::sync::Arc<str>, Vec<usize>)> = Vec::new();
        for (i, r) in refs.iter().enumerate() {
            if let Some(r) = r {
                match by_model.iter_mut().find(|(id, _)| *id == r.id) {
                    Some((_, idx)) => idx.push(i),
                    None => by_model.push((r.id.clone(), vec![i])),
                }
            }
        }
        for (id, idx) in by_model {
            let batch: Vec<(Scene, Personality)> = idx
                .iter()
                .map(|&i| (queries[i].scene, queries[i].personality))
                .collect();
            let (_, out) = policy.plan(Some(&id), &batch).map_err(PlanError::Policy)?;
            for (&i, u) in idx.iter().zip(out) {
                seeds[i] = Some(u);
            }
        }
    }
    // 3. Answer each query, spread over the cores for large batches (each
    //    answer is independent; the order of the results is kept).
    let answer = |i: usize| {
        let q = &queries[i];
        match q.planner {
            PlannerKind::Policy => respond(
                q,
                seeds[i]
                    .as_ref()
                    .expect("policy output for every policy query"),
                refs[i].clone(),
            ),
            PlannerKind::Optimizer => optimizer_response(q, seeds[i].as_ref(), refs[i].clone()),
        }
    };
    // An optimiser query costs milliseconds, a policy answer microseconds.
    let any_optimizer = queries.iter().any(|q| q.planner == PlannerKind::Optimizer);
    let min_per_thread = if any_optimizer { 1 } else { 64 };
    Ok(parallel_map(queries.len(), min_per_thread, answer))
}

/// The number of CPUs the process may use, read once: on Linux
/// `available_parallelism` reads cgroup files on every call, which a
/// per-request call would pay for.
pub fn cpu_count() -> usize {
    static CPUS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CPUS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `(0..n).map(f)` on all cores when there is enough work to share.
pub fn parallel_map<T: Send>(
    n: usize,
    min_per_thread: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let threads = cpu_count().min(n.div_ceil(min_per_thread.max(1))).max(1);
    if threads == 1 {
        return (0..n).map(f).collect();
    }
    let chunk = n.div_ceil(threads);
    std::thread::scope(|scope| {
        let f = &f;
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    (t * chunk..((t + 1) * chunk).min(n))
                        .map(f)
                        .collect::<Vec<T>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("planning threads do not panic"))
            .collect()
    })
}

/// Plans one query.
pub fn plan_one(
    q: &PlanQuery,
    policy: Option<&dyn PolicyPlanner>,
) -> Result<PlanResponse, PlanError> {
    plan_batch(std::slice::from_ref(q), policy, false).map(|mut v| v.remove(0))
}

/// Points of the straight line S→G as the API returns them (for plots and docs).
pub fn straight_points(scene: &Scene) -> Vec<PointDto> {
    path_points(&Path::straight(scene))
}
