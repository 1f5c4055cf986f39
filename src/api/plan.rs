//! A plan as the client asks for it (`POST /v1/plan`) and as it is answered:
//! the request, the planner it names, and the response with the model that
//! planned it and the optional Social Force Model baseline.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::answer::TimedPoint;
use super::scene::scene_request;
use crate::reward::{Metrics, Reward};

/// Which planner produces `path`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// The PPO-trained policy (one ONNX forward pass).
    #[default]
    Policy,
    /// A per-request numerical optimiser of the reward (the reference optimum).
    Optimizer,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

// The body opens with the seven scene fields (frame, start, goal, obstacle,
// obstacles, depart_s, personality) that `scene_request!` writes.
scene_request! {
    /// `POST /v1/plan`: plan one walker's path.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
    #[serde(deny_unknown_fields)]
    pub struct PlanRequest {
        /// `policy` (default) or `optimizer`.
        #[serde(default)]
        pub planner: PlannerKind,
        /// Also run the Social Force Model baseline and return it under `sfm`.
        #[serde(default)]
        pub sfm: bool,
        /// With `sfm`: `false` leaves the simulated `trajectory` (about 27 kB of JSON) out of the `sfm` answer; its 12-point path, reward and metrics stay.
        #[serde(default = "yes", skip_serializing_if = "is_true")]
        #[schema(default = true)]
        pub sfm_trajectory: bool,
        /// A model id from `GET /v1/models` (policy planner only); default: the server's default model.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schema(min_length = 1, max_length = 128)]
        pub model: Option<String>,
    }
}

/// The model that planned a path.
// Shared strings: a batch names the same model in every result, and cloning
// these costs no allocation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct ModelRef {
    #[schema(value_type = String)]
    pub id: std::sync::Arc<str>,
    #[schema(value_type = String)]
    pub sha256: std::sync::Arc<str>,
}

/// The SFM baseline's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = SfmResult)]
pub struct SfmResultDto {
    /// The simulated trajectory, one point per step of 0.05 s; left out when the query says `"sfm_trajectory": false`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trajectory: Vec<TimedPoint>,
    /// The trajectory resampled onto the 12-point form (x where it crosses
    /// each node line), with the simulated time of each crossing (0 at the
    /// start, the time the walk stopped at the goal).
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
    /// Whether the walker got within 0.25 m of the goal or to the goal line before 60 s.
    pub reached_goal: bool,
}

/// The answer to `POST /v1/plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanResponse {
    pub planner: PlannerKind,
    /// The model used (policy planner, or the optimiser's seed), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelRef>,
    /// 12 points: start, ten nodes, goal, each with the time the walker
    /// reaches it at its personality's `speed_mps`.
    #[schema(min_items = 12, max_items = 12)]
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sfm: Option<SfmResultDto>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_fields_are_refused_rather_than_ignored() {
        let r: Result<PlanRequest, _> =
            serde_json::from_str(r#"{"start":{"x":0},"goal":{"x":0},"obstacls":[]}"#);
        assert!(r.unwrap_err().to_string().contains("unknown field"));
    }
}
