//! Planning requests end to end: a validated [`PlanQuery`] in, a
//! [`PlanResponse`] out, for every planner. Shared by the CLI and the server, so
//! both give the same JSON for the same request.
//!
//! The policy is reached through the [`PolicyPlanner`] trait, so this module
//! (and the rest of the core) knows nothing of ONNX Runtime.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::api::{
    EvaluateQuery, EvaluateResponse, ModelRef, PlanQuery, PlanResponse, PlannerKind, PointDto,
    SfmResultDto, TimedPoint, path_points, timed_path,
};
use crate::error::ValidationError;
use crate::frame::{Frame, to_world};
use crate::optimizer::{OptimizerConfig, optimize_until};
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
    /// Nobody waits for the answer any more (see [`Cancel`]).
    #[error("planning was cancelled: nobody waits for the answer any more")]
    Cancelled,
}

/// A corridor point and its time as an answer gives it: in `frame`'s world.
fn timed(frame: Option<&Frame>, p: &crate::scene::Point, t: f64) -> TimedPoint {
    let (x, y) = to_world(frame, p.x, p.y);
    TimedPoint { x, y, t }
}

/// A policy check's errors as the request names its obstacle: a request
/// that gave one `obstacle` (not a list) calls `/obstacles/0/…` `/obstacle/…`.
fn single_form(e: ValidationError, single_obstacle: bool) -> ValidationError {
    if !single_obstacle {
        return e;
    }
    ValidationError {
        errors: e
            .errors
            .into_iter()
            .map(|mut fe| {
                if let Some(rest) = fe.pointer.strip_prefix("/obstacles/0") {
                    fe.pointer = format!("/obstacle{rest}");
                }
                fe
            })
            .collect(),
    }
}

/// The SFM baseline for a scene, scored with the personality; its points in
/// `frame`'s world (or the corridor's), its 12-point path with the simulated
/// crossing times. The SFM walks at its own `v0`, whatever the personality's
/// speed.
pub fn sfm_result(scene: &Scene, personality: &Personality, frame: Option<&Frame>) -> SfmResultDto {
    sfm_result_with(scene, personality, frame, true)
}

/// As [`sfm_result`]; without `trajectory` its answer leaves the simulated
/// trajectory out (`"sfm_trajectory": false`, about 27 kB of JSON less).
pub fn sfm_result_with(
    scene: &Scene,
    personality: &Personality,
    frame: Option<&Frame>,
    trajectory: bool,
) -> SfmResultDto {
    let outcome = simulate(scene, personality.walking_side, &SfmParams::default());
    let eval = evaluate(scene, personality, &outcome.path);
    // Simulated seconds from the start, told as clock time.
    let depart_s = scene.clock().depart_s;
    SfmResultDto {
        trajectory: if trajectory {
            outcome
                .trajectory
                .iter()
                .map(|(p, t)| timed(frame, p, depart_s + *t))
                .collect()
        } else {
            Vec::new()
        },
        path: outcome
            .path
            .nodes()
            .iter()
            .zip(outcome.path_times_s)
            .map(|(p, t)| timed(frame, p, depart_s + t))
            .collect(),
        reward: eval.reward,
        metrics: eval.metrics,
        reached_goal: outcome.reached_goal,
    }
}

/// The answer to `q` whose path has the free nodes `u` (held within the
/// walls): the path with its times, reward breakdown and metrics, and the
/// SFM's walk when `q` asks for it.
pub fn respond(q: &PlanQuery, u: &[f64; FREE_NODES], model: Option<ModelRef>) -> PlanResponse {
    let u = u.map(|x| x.clamp(-crate::scene::WALL_X_M, crate::scene::WALL_X_M));
    let path = Path::from_free_nodes_unchecked(&q.scene, &u);
    let eval = evaluate(&q.scene, &q.personality, &path);
    PlanResponse {
        planner: q.planner,
        model,
        path: timed_path(&path, q.scene.clock(), q.frame.as_ref()),
        reward: eval.reward,
        metrics: eval.metrics,
        sfm: q
            .sfm
            .then(|| sfm_result_with(&q.scene, &q.personality, q.frame.as_ref(), q.sfm_trajectory)),
    }
}

/// The answer to an evaluate query: the path back in the query's frame with
/// its times, its reward breakdown and metrics.
pub fn evaluate_response(q: &EvaluateQuery) -> EvaluateResponse {
    let eval = evaluate(&q.scene, &q.personality, &q.path);
    EvaluateResponse {
        path: timed_path(&q.path, q.scene.clock(), q.frame.as_ref()),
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
    optimizer_response_until(q, seed, model, &|| false)
}

/// As [`optimizer_response`], giving up early (with a useless answer) once
/// `stop` says so.
fn optimizer_response_until(
    q: &PlanQuery,
    seed: Option<&[f64; FREE_NODES]>,
    model: Option<ModelRef>,
    stop: &dyn Fn() -> bool,
) -> PlanResponse {
    let seeds: Vec<[f64; FREE_NODES]> = seed.into_iter().copied().collect();
    let best = optimize_until(
        &q.scene,
        &q.personality,
        &seeds,
        &OptimizerConfig::default(),
        stop,
    );
    respond(q, &best.free_nodes, model)
}

/// Set when nobody waits for an answer any more (the request timed out or its
/// client went away): planning checks it between queries and inside each
/// optimiser run, so abandoned work stops within milliseconds.
///
/// A shared flag rather than a future: the planning core is synchronous and
/// runs on worker threads, where a relaxed atomic load costs about a nanosecond.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the flag: every check from now on says stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// A guard that sets the flag when it is dropped: held by a request
    /// handler's future, it cancels the work when the future is dropped
    /// (timeout, client gone) as well as when it finishes.
    pub fn on_drop(&self) -> CancelOnDrop {
        CancelOnDrop(self.clone())
    }
}

/// See [`Cancel::on_drop`].
#[derive(Debug)]
pub struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// A batch whose policy work is done: every query checked, every policy
/// query's (and optimiser seed's) inference run. What is left, answering
/// each query ([`Prepared::answer`]), is independent per query, so it can be
/// done in chunks (a server streams a large batch's answer chunk by chunk).
pub struct Prepared<'q> {
    queries: &'q [PlanQuery],
    refs: Vec<Option<ModelRef>>,
    seeds: Vec<Option<[f64; FREE_NODES]>>,
}

/// Checks every query and runs the policy (all or nothing): policy queries are
/// grouped by model and run as one batched inference each. Errors of the
/// policy's range checks name `/queries/<i>/...` when `batch` is set.
pub fn prepare<'q>(
    queries: &'q [PlanQuery],
    policy: Option<&dyn PolicyPlanner>,
    batch: bool,
) -> Result<Prepared<'q>, PlanError> {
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
                invalid.extend(single_form(v, q.single_obstacle).prefixed(&prefix(i)))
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
    Ok(Prepared {
        queries,
        refs,
        seeds,
    })
}

/// Fewest policy answers worth handing to the worker pool (one answer takes
/// a few microseconds; below this the hand-off costs more than it saves).
const POLICY_ANSWERS_PER_TASK: usize = 64;

/// The fewest policy answers that [`Prepared::answer`] spreads over rayon's
/// global pool; fewer are made on the caller's thread alone.
pub const PARALLEL_POLICY_ANSWERS: usize = 2 * POLICY_ANSWERS_PER_TASK;

impl Prepared<'_> {
    /// How many queries the batch holds.
    pub fn len(&self) -> usize {
        self.queries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.queries.is_empty()
    }

    /// The answers to the queries `range`, in order. Policy answers run on
    /// rayon's global pool, optimiser queries on [`optimizer_pool`] (fewer
    /// threads than cores, at a lower priority), so policy work never waits
    /// behind optimiser work. Stops with [`PlanError::Cancelled`] soon after
    /// `cancel` is set.
    pub fn answer(
        &self,
        range: std::ops::Range<usize>,
        cancel: &Cancel,
    ) -> Result<Vec<PlanResponse>, PlanError> {
        self.answer_with(range, cancel, &|_| {})
    }

    /// As [`Prepared::answer`], calling `answered` with a query's planner as
    /// soon as its answer is made (not for one cancelled before it was done):
    /// how a caller counts the queries planned while a long batch runs.
    pub fn answer_with(
        &self,
        range: std::ops::Range<usize>,
        cancel: &Cancel,
        answered: &(dyn Fn(PlannerKind) + Sync),
    ) -> Result<Vec<PlanResponse>, PlanError> {
        let answer = |i: usize| -> Option<PlanResponse> {
            if cancel.is_cancelled() {
                return None;
            }
            let q = &self.queries[i];
            let r = match q.planner {
                PlannerKind::Policy => respond(
                    q,
                    self.seeds[i]
                        .as_ref()
                        .expect("policy output for every policy query"),
                    self.refs[i].clone(),
                ),
                PlannerKind::Optimizer => optimizer_response_until(
                    q,
                    self.seeds[i].as_ref(),
                    self.refs[i].clone(),
                    &|| cancel.is_cancelled(),
                ),
            };
            if cancel.is_cancelled() {
                return None;
            }
            answered(q.planner);
            Some(r)
        };
        let (optimizer, policy): (Vec<usize>, Vec<usize>) = range
            .clone()
            .partition(|&i| self.queries[i].planner == PlannerKind::Optimizer);
        let policy_answers: Vec<Option<PlanResponse>> = if policy.len() >= PARALLEL_POLICY_ANSWERS {
            policy
                .par_iter()
                .with_min_len(POLICY_ANSWERS_PER_TASK)
                .map(|&i| answer(i))
                .collect()
        } else {
            policy.iter().map(|&i| answer(i)).collect()
        };
        let optimizer_answers: Vec<Option<PlanResponse>> = match optimizer.len() {
            0 => Vec::new(),
            1 => vec![answer(optimizer[0])],
            _ => optimizer_pool().install(|| optimizer.par_iter().map(|&i| answer(i)).collect()),
        };
        // Merge back into the queries' order.
        let mut out = Vec::with_capacity(range.len());
        let (mut p, mut o) = (policy_answers.into_iter(), optimizer_answers.into_iter());
        for i in range {
            let next = if self.queries[i].planner == PlannerKind::Optimizer {
                o.next()
            } else {
                p.next()
            };
            out.push(next.flatten().ok_or(PlanError::Cancelled)?);
        }
        Ok(out)
    }
}

/// Plans every query (all or nothing): [`prepare`], then every answer.
pub fn plan_batch(
    queries: &[PlanQuery],
    policy: Option<&dyn PolicyPlanner>,
    batch: bool,
) -> Result<Vec<PlanResponse>, PlanError> {
    let prepared = prepare(queries, policy, batch)?;
    prepared.answer(0..queries.len(), &Cancel::new())
}

/// The number of CPUs the process may use, read once: on Linux
/// `available_parallelism` reads cgroup files on every call, which a
/// per-request call would pay for.
pub fn cpu_count() -> usize {
    static CPUS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CPUS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// The worker pool of optimiser queries: one thread fewer than there are
/// cores (at least one), each at a lower scheduling priority (nice 10 on
/// Linux), so that policy work on rayon's global pool always finds a core.
/// A separate pool rather than lower-priority tasks on one pool: a rayon
/// worker runs the jobs of its own deque before injected ones, so a policy
/// job queued behind an optimiser batch would wait for it.
pub fn optimizer_pool() -> &'static rayon::ThreadPool {
    static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(cpu_count().saturating_sub(1).max(1))
            .thread_name(|i| format!("pedplan-optimizer-{i}"))
            .start_handler(|_| lower_this_threads_priority())
            .build()
            .expect("the optimiser's worker threads start")
    })
}

/// Nice 10 for the calling thread only (Linux schedules threads, and
/// `setpriority` on a thread id changes that thread alone).
fn lower_this_threads_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on the calling thread's own id.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let _ = libc::setpriority(libc::PRIO_PROCESS, tid, 10);
    }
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
