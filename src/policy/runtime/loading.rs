//! Loading a models folder: every `<id>.onnx` with its card, checked as
//! docs/model.md §9 says (card present, sha256, id, observation layout, the
//! graph's input and output), each into a pool of sessions.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{TensorElementType, ValueType};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::RuntimeError;
use super::library::{init_ort, ort_environment};
use super::sessions::SessionPool;
use crate::api::ModelRef;
use crate::path::FREE_NODES;
use crate::plan::PolicyError;
use crate::policy::card::{INPUT_NAME, ModelCard, OUTPUT_NAME};
use crate::policy::onnx::{sha256_hex, valid_model_id};

/// How to start the runtime (the server's and the CLI's flags).
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeConfig {
    /// Folder holding `<id>.onnx` + `<id>.json` pairs.
    pub models_dir: PathBuf,
    /// Explicit ONNX Runtime library (else see [`resolve_ort_library`](super::resolve_ort_library)).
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

/// One loaded model: its card, what answers name, and its sessions.
pub(super) struct ModelEntry {
    pub(super) loaded: LoadedModel,
    /// What each answer names (shared strings, cloned without allocating).
    pub(super) model_ref: ModelRef,
    pub(super) pool: SessionPool,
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

fn model_ref(m: &LoadedModel) -> ModelRef {
    ModelRef {
        id: m.id.as_str().into(),
        sha256: m.sha256.as_str().into(),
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
        pool: SessionPool::new(pool),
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
                    .filter(|s| valid_model_id(s))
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

    pub(super) fn entry(&self, model: Option<&str>) -> Result<&ModelEntry, PolicyError> {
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
}
