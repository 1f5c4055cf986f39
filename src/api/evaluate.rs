//! An evaluation as the client asks for it (`POST /v1/evaluate`: score a
//! given 12-point path in a scene) and as it is answered.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::answer::TimedPoint;
use super::object_only;
use super::personality::PersonalityDto;
use super::scene::{EndPoint, FrameDto, ObstacleDto, PointDto, goal_schema, start_schema};
use crate::reward::{Metrics, Reward};

/// `POST /v1/evaluate`: score a given 12-point path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluateRequest {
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
    /// 12 points: the start, one on each node line y = -10, -8, …, 8, the goal
    /// (with a frame: world points, each within 0.001 m of its line once
    /// mapped into the corridor). A `t` on a point is ignored.
    #[serde(deserialize_with = "object_only::objects")]
    #[schema(min_items = 12, max_items = 12)]
    pub path: Vec<PointDto>,
}

/// The answer to `POST /v1/evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvaluateResponse {
    /// The evaluated points in the query's frame, with the time the walker
    /// reaches each at its personality's `speed_mps`.
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
}
