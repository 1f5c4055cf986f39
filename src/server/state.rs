//! What every handler shares: the policy planner (if any model is loaded), the
//! listing of the loaded models, the micro-batcher, the request limits and
//! the admission control.
//!
//! The planner is a `dyn PolicyPlanner` behind an `Arc`, cloned into the
//! blocking pool for each request; the runtime behind it shares its ONNX
//! Runtime sessions between concurrent requests itself. Models are loaded once
//! at start and never change, so their listing is computed once.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::plan::PolicyPlanner;
use crate::policy::runtime::{LoadedModel, PolicyRuntime};

/// `GET /v1/models`: the loaded policy models with their cards.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
pub struct ModelsResponse {
    /// The model that serves requests which name none; `null` when no model is loaded.
    #[schema(example = "default")]
    pub default_model: Option<String>,
    /// Every loaded model, in id order, with its model card.
    pub models: Vec<LoadedModel>,
}

/// The server's policy models: the planner that runs them and their listing.
#[derive(Clone, Default)]
pub struct PolicyModels {
    pub planner: Option<Arc<dyn PolicyPlanner>>,
    /// Behind an `Arc`: axum clones the state for every request, and the
    /// cards hold whole training configurations.
    pub listing: Arc<ModelsResponse>,
}

impl PolicyModels {
    /// No model: the optimizer and the SFM still work, policy requests get 503.
    pub fn none() -> Self {
        Self::default()
    }

    /// The models of a loaded runtime; a runtime without models serves none.
    pub fn from_runtime(runtime: PolicyRuntime) -> Self {
        if runtime.is_empty() {
            return Self::none();
        }
        let listing = ModelsResponse {
            default_model: runtime.default_model().map(str::to_string),
            models: runtime.models(),
        };
        PolicyModels {
            planner: Some(Arc::new(runtime)),
            listing: Arc::new(listing),
        }
    }

    /// Ready means at least one model can serve policy requests.
    pub fn is_ready(&self) -> bool {
        self.planner.is_some() && !self.listing.models.is_empty()
    }
}

/// Shared by every handler. The router holds it behind one `Arc`
/// (`State<Arc<AppState>>`): axum clones the state for every request, and one
/// reference count is cheaper to bump and drop than one per field.
pub struct AppState {
    pub policy: PolicyModels,
    /// Micro-batches lone policy plans (present when a model is loaded).
    pub batcher: Option<Arc<crate::server::batcher::PolicyBatcher>>,
    /// Largest body of `/v1/plan` and `/v1/evaluate`, bytes.
    pub body_limit: usize,
    /// Largest body of `/v1/plan/batch`, bytes.
    pub batch_body_limit: usize,
    /// Most queries one batch may hold.
    pub batch_limit: usize,
    /// Most optimiser queries one batch may hold.
    pub batch_optimizer_limit: usize,
    /// The planning capacity every planning request is admitted against.
    pub admission: crate::server::admission::Admission,
    /// Longest a streamed answer may wait for its client to read on (the
    /// request timeout): a client that stops reading gives up its capacity.
    pub stream_stall_limit: std::time::Duration,
}

impl AppState {
    pub fn planner(&self) -> Option<Arc<dyn PolicyPlanner>> {
        self.policy.planner.clone()
    }
}
