//! Many plans in one request (`POST /v1/plan/batch`) and their answers, in
//! the order of the queries.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::object_only;
use super::plan::{PlanRequest, PlanResponse};

/// Most queries one `/v1/plan/batch` request may carry by default.
pub const DEFAULT_BATCH_LIMIT: usize = 10_000;

/// `POST /v1/plan/batch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// At least one; at most the server's batch limit (10 000 by default), of which at most the optimiser limit (256 by default) with `planner: optimizer`.
    #[serde(deserialize_with = "object_only::batch_objects")]
    #[schema(min_items = 1, max_items = 10_000)]
    pub queries: Vec<PlanRequest>,
}

/// The answer to `POST /v1/plan/batch`, in the order of the queries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BatchResponse {
    pub results: Vec<PlanResponse>,
}
