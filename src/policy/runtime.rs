//! Serving policy models through ONNX Runtime (`ort`, loaded dynamically).
//!
//! - [`resolve_ort_library`] / [`init_ort`]: find `libonnxruntime.so` and
//!   initialise `ort` from it, once per process.
//! - [`PolicyRuntime::load`]: every `models/<id>.onnx` with its card, refusing
//!   (with the file's name) what docs/model.md §9 says to refuse.
//! - [`PolicyRuntime`] implements [`PolicyPlanner`]: encode the queries
//!   (keep-right mirrored), one batched `Session::run`, decode.
//!
//! Inference is synchronous and CPU-bound; an async server calls it from
//! `spawn_blocking`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{TensorElementType, TensorRef, ValueType};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::card::ModelCard;
use super::observation::{Encoded, OBS_DIM, counting_obstacle_count, decode, encode};
use super::onnx::{INPUT_NAME, OUTPUT_NAME, sha256_hex};
use crate::api::ModelRef;
use crate::error::ValidationError;
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::plan::{PolicyError, PolicyPlanner};
use crate::reward::{ranking_reward, total_reward};
use crate::scene::Scene;

/// The ONNX Runtime version `make ort` fetches.
pub const ORT_VERSION: &str = "1.31.1";
/// Where `make ort` puts the library, relative to the crate root.
pub const ORT_FETCHED_PATH: &str = ".ort/libonnxruntime.so.1.31.1";
const LIB_PREFIX: &str = "libonnxruntime.so";
const FIX_HINT: &str = "run `make ort`, or set ORT_DYLIB_PATH=/path/to/libonnxruntime.so.1.31.1";

/// Why the runtime could not start or load a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuntimeError {
    /// No ONNX Runtime library was found anywhere we look.
    #[error("ONNX Runtime library not found (looked in: {}); {FIX_HINT}", display_paths(.tried))]
    LibraryNotFound { tried: Vec<PathBuf> },
    /// The path given (flag or `ORT_DYLIB_PATH`) does not exist.
    #[error("ONNX Runtime library {} (from {origin}) does not exist; {FIX_HINT}", .path.display())]
    LibraryMissing { path: PathBuf, origin: String },
    /// The library exists but could not be loaded (wrong file, too old...).
    #[error("could not load ONNX Runtime from {}: {message}; {FIX_HINT}", .path.display())]
    LibraryLoad { path: PathBuf, message: String },
    /// `ort` was already initialised from another library in this process.
    #[error(
        "ONNX Runtime is already loaded from {} in this process; cannot switch to {}",
        .active.display(), .requested.display()
    )]
    LibraryConflict { active: PathBuf, requested: PathBuf },
    /// The models folder cannot be read.
    #[error("models folder {}: {message}", .path.display())]
    ModelsDir { path: PathBuf, message: String },
    /// One model file is refused (docs/model.md §9).
    #[error("refusing model {}: {message}", .path.display())]
    Model { path: PathBuf, message: String },
    /// The configured default model is not in the folder.
    #[error("default model {id:?} is not among the loaded models {available:?}")]
    UnknownDefault { id: String, available: Vec<String> },
}

fn display_paths(p: &[PathBuf]) -> String {
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `libonnxruntime.so*` files in `dir`, best first: the plain name, then
/// versioned names, highest version first.
fn libraries_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| {
            n == LIB_PREFIX
                || n.strip_prefix(LIB_PREFIX).is_some_and(|rest| {
                    rest.starts_with('.') && rest[1..].split('.').all(|p| p.parse::<u32>().is_ok())
                })
        })
        .collect();
    let key = |n: &String| -> Vec<u32> {
        n[LIB_PREFIX.len()..]
            .split('.')
            .filter_map(|p| p.parse().ok())
            .collect()
    };
    names.sort_by(|a, b| {
        (a != LIB_PREFIX)
            .cmp(&(b != LIB_PREFIX))
            .then_with(|| key(b).cmp(&key(a)))
    });
    names.into_iter().map(|n| dir.join(n)).collect()
}

/// Finds the ONNX Runtime shared library, in this order:
/// 1. `explicit` (a `--ort-library` flag), which must exist;
/// 2. `ORT_DYLIB_PATH`, which must exist when set and not empty;
/// 3. the project's fetched copy `.ort/libonnxruntime.so.1.31.1` relative to
///    the working directory, then relative to each ancestor of the
///    executable's folder (so `target/release/pedplan` finds `<repo>/.ort/`);
/// 4. `libonnxruntime.so*` beside the executable;
/// 5. `libonnxruntime.so*` in `LD_LIBRARY_PATH`'s folders, `/usr/local/lib`,
///    `/usr/lib`, `/usr/lib/x86_64-linux-gnu`, `/usr/lib64` (the Python
///    wheel ships only the versioned name, hence the glob).
///
/// An error says where it looked and how to fix it.
pub fn resolve_ort_library(explicit: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    if let Some(p) = explicit {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(RuntimeError::LibraryMissing {
                path: p.into(),
                origin: "the --ort-library option".into(),
            })
        };
    }
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(RuntimeError::LibraryMissing {
                path: p,
                origin: "ORT_DYLIB_PATH".into(),
            })
        };
    }
    let mut tried = Vec::new();
    let mut fetched = vec![PathBuf::from(ORT_FETCHED_PATH)];
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf));
    if let Some(dir) = &exe_dir {
        fetched.extend(dir.ancestors().take(5).map(|a| a.join(ORT_FETCHED_PATH)));
    }
    for p in fetched {
        if p.is_file() {
            return Ok(p);
        }
        tried.push(p);
    }
    let mut dirs: Vec<PathBuf> = exe_dir.into_iter().collect();
    if let Some(ld) = std::env::var_os("LD_LIBRARY_PATH") {
        dirs.extend(std::env::split_paths(&ld).filter(|p| !p.as_os_str().is_empty()));
    }
    dirs.extend(
        [
            "/usr/local/lib",
            "/usr/lib",
            "/usr/lib/x86_64-linux-gnu",
            "/usr/lib64",
        ]
        .map(PathBuf::from),
    );
    for dir in dirs {
        if let Some(p) = libraries_in(&dir).into_iter().next() {
            return Ok(p);
        }
        tried.push(dir.join(format!("{LIB_PREFIX}*")));
    }
    Err(RuntimeError::LibraryNotFound { tried })
}

/// The process's ONNX Runtime: the library it came from and its environment.
struct OrtHandle {
    path: PathBuf,
    env: ort::environment::Environment,
}

/// Initialised at most once per process (both `ort`'s dylib handle and its
/// environment are process-global); a failed attempt may be retried.
static ORT: Mutex<Option<OrtHandle>> = Mutex::new(None);

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Loads ONNX Runtime (see [`resolve_ort_library`]) and creates the process's
/// `ort` environment, once; later calls reuse it and return its library path.
/// A later call with an explicit, different library is an error rather than a
/// silent switch (`ort` cannot unload a library). Plain `ort::init` would
/// panic when the library is missing; this returns an error.
pub fn init_ort(explicit: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    let mut guard = ORT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(h) = guard.as_ref() {
        if let Some(req) = explicit
            && !same_file(req, &h.path)
        {
            return Err(RuntimeError::LibraryConflict {
                active: h.path.clone(),
                requested: req.into(),
            });
        }
        return Ok(h.path.clone());
    }
    let path = resolve_ort_library(explicit)?;
    let load_err = |message: String| RuntimeError::LibraryLoad {
        path: path.clone(),
        message,
    };
    let env = ort::init_from(&path)
        .map_err(|e| load_err(e.to_string()))?
        .with_name("pedplan")
        .with_telemetry(false)
        .build()
        .map_err(|e| load_err(e.to_string()))?;
    *guard = Some(OrtHandle {
        path: path.clone(),
        env,
    });
    Ok(path)
}

fn ort_environment() -> Option<ort::environment::Environment> {
    ORT.lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .map(|h| h.env.clone())
}

/// How to start the runtime (the server's and the CLI's flags).
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeConfig {
    /// Folder holding `<id>.onnx` + `<id>.json` pairs.
    pub models_dir: PathBuf,
    /// Explicit ONNX Runtime library (else see [`resolve_ort_library`]).
    pub ort_library: Option<PathBuf>,
    /// Model used when a request names none (else `default`, else the first id).
    pub default_model: Option<String>,
    /// Sessions per model: how many inferences of one model may run at once.
    pub sessions: usize,
}

impl RuntimeConfig {
    /// `models_dir` with the library found as usual, the usual default model
    /// and one session per available core.
    pub fn new(models_dir: impl Into<PathBuf>) -> Self {
        Self {
            models_dir: models_dir.into(),
            ort_library: None,
            default_model: None,
            sessions: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// A loaded model as `GET /v1/models` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct LoadedModel {
    pub id: String,
    /// sha256 of the ONNX file (checked against the card at load).
    pub sha256: String,
    pub card: ModelCard,
}

/// A few sessions of one model.
///
/// Why a pool: in `ort` 2.0.0-rc.15 `Session::run` takes `&mut self`
/// (some ONNX Runtime internals are not thread-safe), so one session
/// serves one inference at a time. Each session gets one intra-op thread
/// (the model is small: threads would cost more than they save, and the
/// server already runs requests in parallel), and the pool holds
/// `sessions` of them behind mutexes: a caller takes the next free one
/// (round-robin `try_lock`), and only when all are busy waits for its
/// round-robin pick. Outputs are copied out before the lock is released.
struct SessionPool {
    sessions: Vec<Mutex<Session>>,
    next: AtomicUsize,
}

impl SessionPool {
    fn run<T>(&self, f: impl FnOnce(&mut Session) -> T) -> T {
        let n = self.sessions.len();
        let start = self.next.fetch_add(1, Ordering::Relaxed) % n;
        for k in 0..n {
            if let Ok(mut s) = self.sessions[(start + k) % n].try_lock() {
                return f(&mut s);
            }
        }
        let mut s = self.sessions[start]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        f(&mut s)
    }
}

struct ModelEntry {
    loaded: LoadedModel,
    /// What each answer names (shared strings, cloned without allocating).
    model_ref: ModelRef,
    pool: SessionPool,
}

/// Every policy model of a folder, ready to plan (docs/model.md §7 `policy`, §8).
pub struct PolicyRuntime {
    /// Sorted by id.
    models: Vec<ModelEntry>,
    default_model: Option<String>,
    ort_library: Option<PathBuf>,
}

impl std::fmt::Debug for PolicyRuntime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolicyRuntime")
            .field("models", &self.ids())
            .field("default_model", &self.default_model)
            .field("ort_library", &self.ort_library)
            .finish()
    }
}

fn check_outlet(
    what: &str,
    outlets: &[ort::value::Outlet],
    name: &str,
    dims: &[usize],
) -> Result<(), String> {
    let want = dims
        .iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let [outlet] = outlets else {
        return Err(format!(
            "the graph has {} {what}s, expected one named {name:?}",
            outlets.len()
        ));
    };
    if outlet.name() != name {
        return Err(format!(
            "the graph's {what} is named {:?}, expected {name:?}",
            outlet.name()
        ));
    }
    match outlet.dtype() {
        ValueType::Tensor { ty, shape, .. }
            if *ty == TensorElementType::Float32
                && shape.len() == 1 + dims.len()
                && shape[0] < 0
                && shape[1..].iter().zip(dims).all(|(s, d)| *s == *d as i64) =>
        {
            Ok(())
        }
        ValueType::Tensor { ty, shape, .. } => Err(format!(
            "the graph's {what} {name:?} is {ty:?}{shape}, expected Float32[batch, {want}] with a symbolic batch"
        )),
        other => Err(format!(
            "the graph's {what} {name:?} is {other:?}, expected a tensor Float32[batch, {want}]"
        )),
    }
}

fn load_model(
    env: &ort::environment::Environment,
    onnx_path: &Path,
    id: &str,
    sessions: usize,
) -> Result<ModelEntry, RuntimeError> {
    let refuse = |message: String| RuntimeError::Model {
        path: onnx_path.to_path_buf(),
        message,
    };
    let card_path = onnx_path.with_extension("json");
    if !card_path.is_file() {
        return Err(refuse(format!(
            "its model card {} is missing (docs/model.md §9: every model needs one; the trainer writes it)",
            card_path.display()
        )));
    }
    let card = ModelCard::read(&card_path)
        .map_err(|e| refuse(format!("model card {}: {e}", card_path.display())))?;
    let bytes = std::fs::read(onnx_path).map_err(|e| refuse(format!("cannot read: {e}")))?;
    let sha256 = sha256_hex(&bytes);
    if !card.onnx_sha256.eq_ignore_ascii_case(&sha256) {
        return Err(refuse(format!(
            "its sha256 is {sha256}, but the card {} says {:?}; the file changed after the card was written",
            card_path.display(),
            card.onnx_sha256
        )));
    }
    if card.id != id {
        return Err(refuse(format!(
            "the card {} has id {:?}, but the file is named {id:?}",
            card_path.display(),
            card.id
        )));
    }
    card.check_observation()
        .map_err(|e| refuse(format!("card {}: {e}", card_path.display())))?;
    let mut pool = Vec::with_capacity(sessions);
    for _ in 0..sessions.max(1) {
        let session = Session::builder(env)
            .and_then(|b| Ok(b.with_optimization_level(GraphOptimizationLevel::Level3)?))
            .and_then(|b| Ok(b.with_intra_threads(1)?))
            .and_then(|b| Ok(b.with_inter_threads(1)?))
            .and_then(|mut b| b.commit_from_memory(&bytes))
            .map_err(|e| refuse(format!("ONNX Runtime cannot load it: {e}")))?;
        let k = card.action.candidates;
        let out_dims: &[usize] = if k > 1 {
            &[k, FREE_NODES]
        } else {
            &[FREE_NODES]
        };
        check_outlet(
            "input",
            session.inputs(),
            INPUT_NAME,
            &[card.observation.dim],
        )
        .and_then(|()| check_outlet("output", session.outputs(), OUTPUT_NAME, out_dims))
        .map_err(refuse)?;
        pool.push(Mutex::new(session));
    }
    let loaded = LoadedModel {
        id: id.into(),
        sha256,
        card,
    };
    Ok(ModelEntry {
        model_ref: model_ref(&loaded),
        loaded,
        pool: SessionPool {
            sessions: pool,
            next: AtomicUsize::new(0),
        },
    })
}

impl PolicyRuntime {
    /// Loads every `<models_dir>/*.onnx` with its card; any refused model
    /// fails the whole load with an error naming the file (a server must not
    /// come up serving a different set of models than its folder says). A
    /// folder without models gives a runtime with none (the server is then
    /// not ready); ONNX Runtime is only initialised when there is a model.
    pub fn load(config: &RuntimeConfig) -> Result<PolicyRuntime, RuntimeError> {
        let dir = &config.models_dir;
        let dir_err = |message: String| RuntimeError::ModelsDir {
            path: dir.clone(),
            message,
        };
        let entries = std::fs::read_dir(dir).map_err(|e| {
            dir_err(format!(
                "cannot read it ({e}); create it, or point the models option at the folder holding <id>.onnx and <id>.json"
            ))
        })?;
        let mut files: Vec<(String, PathBuf)> = Vec::new();
        for e in entries {
            let path = e.map_err(|e| dir_err(e.to_string()))?.path();
            if path.extension().is_some_and(|x| x == "onnx") && path.is_file() {
                let id = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .filter(|s| super::onnx::valid_model_id(s))
                    .ok_or_else(|| RuntimeError::Model {
                        path: path.clone(),
                        message:
                            "the file name is not a valid model id (letters, digits, '-', '_', '.')"
                                .into(),
                    })?
                    .to_string();
                files.push((id, path));
            }
        }
        files.sort();
        let mut models = Vec::with_capacity(files.len());
        let mut ort_library = None;
        if !files.is_empty() {
            ort_library = Some(init_ort(config.ort_library.as_deref())?);
            let env = ort_environment().expect("ort is initialised");
            for (id, path) in &files {
                models.push(load_model(&env, path, id, config.sessions)?);
            }
        }
        let ids: Vec<String> = files.into_iter().map(|(id, _)| id).collect();
        let default_model = match &config.default_model {
            Some(id) if ids.contains(id) => Some(id.clone()),
            Some(id) => {
                return Err(RuntimeError::UnknownDefault {
                    id: id.clone(),
                    available: ids,
                });
            }
            None if ids.iter().any(|i| i == "default") => Some("default".into()),
            None => ids.first().cloned(),
        };
        Ok(PolicyRuntime {
            models,
            default_model,
            ort_library,
        })
    }

    /// The loaded models, sorted by id, with their cards.
    pub fn models(&self) -> Vec<LoadedModel> {
        self.models.iter().map(|m| m.loaded.clone()).collect()
    }

    /// The ids of the loaded models, sorted.
    pub fn ids(&self) -> Vec<String> {
        self.models.iter().map(|m| m.loaded.id.clone()).collect()
    }

    /// The model used when a request names none.
    pub fn default_model(&self) -> Option<&str> {
        self.default_model.as_deref()
    }

    /// The ONNX Runtime library in use (`None` without models).
    pub fn ort_library(&self) -> Option<&Path> {
        self.ort_library.as_deref()
    }

    /// Whether the runtime holds no model (the server is then not ready).
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    fn entry(&self, model: Option<&str>) -> Result<&ModelEntry, PolicyError> {
        let Some(id) = model.or(self.default_model.as_deref()) else {
            return Err(PolicyError::NoModel);
        };
        self.models
            .iter()
            .find(|m| m.loaded.id == id)
            .ok_or_else(|| PolicyError::UnknownModel {
                requested: id.into(),
                available: self.ids(),
            })
    }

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

/// Queries per rayon task when a batch's candidates are scored in parallel.
const CANDIDATE_QUERIES_PER_TASK: usize = 32;

/// The fewest queries whose candidates [`PolicyPlanner::plan`] scores in
/// parallel on rayon's global pool; a smaller batch is scored on the
/// caller's thread alone.
pub const PARALLEL_SCORING_QUERIES: usize = 2 * CANDIDATE_QUERIES_PER_TASK;

/// The candidate (of the `K` in `rows`, each 10 wide) with the best exact
/// reward; the first of equals. With `repair`, the repairs of the best of
/// them ([`crate::repair::repairs`]) are scored too, after the candidates.
/// One candidate without repair is answered as it is.
///
/// The paths are ranked by [`ranking_reward`] (the exact reward up to
/// about 1e-15 relative, several times faster with obstacles); when other
/// paths come within 1e-9 of the best, those and the best are scored again
/// with [`total_reward`] and the exact best is kept, so the answer is always
/// the one the exact reward picks.
pub fn best_candidate(
    e: &Encoded,
    rows: &[f32],
    scene: &Scene,
    personality: &Personality,
    repair: bool,
) -> [f64; FREE_NODES] {
    let first = decode(e, &rows[..FREE_NODES]);
    if rows.len() <= FREE_NODES && !repair {
        return first;
    }
    let mut paths: Vec<[f64; FREE_NODES]> = std::iter::once(first)
        .chain(
            rows.chunks_exact(FREE_NODES)
                .skip(1)
                .map(|row| decode(e, row)),
        )
        .collect();
    let mut fast: Vec<f64> = paths
        .iter()
        .map(|u| ranking_reward(scene, personality, u))
        .collect();
    if repair {
        let best = first_best(&fast);
        for u in crate::repair::repairs(scene, personality, &paths[best]) {
            fast.push(ranking_reward(scene, personality, &u));
            paths.push(u);
        }
    }
    let best = first_best(&fast);
    let tol = 1e-9 * fast[best].abs().max(1.0);
    let close: Vec<usize> = (0..paths.len())
        .filter(|&i| fast[best] - fast[i] <= tol)
        .collect();
    if close.len() == 1 {
        return paths[best];
    }
    // Only paths within the ranking's rounding of the best can be the
    // exact best: those are scored exactly, the first of equals kept.
    let mut pick = (close[0], total_reward(scene, personality, &paths[close[0]]));
    for &i in &close[1..] {
        let r = total_reward(scene, personality, &paths[i]);
        if r > pick.1 {
            pick = (i, r);
        }
    }
    paths[pick.0]
}

/// The index of the largest value, the first of equals.
fn first_best(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate().skip(1) {
        if *v > values[best] {
            best = i;
        }
    }
    best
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

fn model_ref(m: &LoadedModel) -> ModelRef {
    ModelRef {
        id: m.id.as_str().into(),
        sha256: m.sha256.as_str().into(),
    }
}

/// Queries per chunk of a large batch in [`PolicyPlanner::plan`].
const PLAN_CHUNK_QUERIES: usize = 128;

impl PolicyRuntime {
    /// Encodes, infers and scores `queries` with one ONNX run; the scoring
    /// in parallel when `parallel` and the batch is large enough.
    fn plan_chunk(
        &self,
        entry: &ModelEntry,
        queries: &[(Scene, Personality)],
        parallel: bool,
    ) -> Result<Vec<[f64; FREE_NODES]>, PolicyError> {
        let mut encoded = Vec::with_capacity(queries.len());
        let mut obs = Vec::with_capacity(queries.len() * OBS_DIM);
        for (scene, personality) in queries {
            let e = encode(scene, personality).ok_or_else(|| {
                PolicyError::OutOfRange(ValidationError::single(
                    "/personality/weights/shortest_path",
                    "the policy needs shortest_path > 0; use \"planner\": \"optimizer\" for this personality",
                ))
            })?;
            obs.extend_from_slice(&e.obs);
            encoded.push(e);
        }
        let out = self.infer(Some(&entry.loaded.id), &obs, queries.len())?;
        let k = entry.loaded.card.action.candidates;
        let repair = entry.loaded.card.action.repair;
        let pick = |i: usize| {
            let (scene, personality) = &queries[i];
            let rows = &out[i * k * FREE_NODES..(i + 1) * k * FREE_NODES];
            best_candidate(&encoded[i], rows, scene, personality, repair)
        };
        Ok(
            if parallel && (k > 1 || repair) && queries.len() >= PARALLEL_SCORING_QUERIES {
                (0..queries.len())
                    .into_par_iter()
                    .with_min_len(CANDIDATE_QUERIES_PER_TASK)
                    .map(pick)
                    .collect()
            } else {
                (0..queries.len()).map(pick).collect()
            },
        )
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
