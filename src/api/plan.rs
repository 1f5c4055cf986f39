//! A plan as the client asks for it (`POST /v1/plan`) and as it is answered:
//! the request, the planner it names, and the response with the model that
//! planned it and the optional Social Force Model baseline.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::answer::TimedPoint;
use super::object_only;
use super::personality::PersonalityDto;
use super::scene::{EndPoint, FrameDto, ObstacleDto, goal_schema, start_schema};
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

/// `POST /v1/plan`: plan one walker's path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    /// Where the corridor sits in the world; with it every point in and out
    /// is a world point. Left out: the corridor frame.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub frame: Option<FrameDto>,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = start_schema)]
    pub start: EndPoint,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = goal_schema)]
    pub goal: EndPoint,
    /// A single obstacle: the one-element form of `obstacles`. Give one form
    /// or the other; a request with both is refused (422 naming `/obstacle`).
    /// Errors about it are named `/obstacle/...`.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub obstacle: Option<ObstacleDto>,
    /// The scene's obstacles: up to 16, in the client's order, which every
    /// answer keeps (`metrics.obstacle_clearances_m` has one entry per
    /// obstacle, in this order; errors name an entry as `/obstacles/3/...`).
    /// The reward's obstacle term adds up over all of them. Left out, `null`
    /// or `[]`: no obstacles. The policy planner takes only as many obstacles
    /// of danger above 0 as its model declares (`max_obstacles` in
    /// `GET /v1/models`); the optimiser takes any number.
    #[serde(
        default,
        deserialize_with = "object_only::opt_objects",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(max_items = 16)]
    pub obstacles: Option<Vec<ObstacleDto>>,
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub personality: Option<PersonalityDto>,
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
