//! An evaluation as the client asks for it (`POST /v1/evaluate`: score a
//! given 12-point path in a scene) and as it is answered.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::answer::TimedPoint;
use super::object_only;
use super::scene::{PointDto, scene_request};
use crate::reward::{Metrics, Reward};

// The body opens with the seven scene fields (frame, start, goal, obstacle,
// obstacles, depart_s, personality) that `scene_request!` writes.
scene_request! {
    /// `POST /v1/evaluate`: score a given 12-point path.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
    #[serde(deny_unknown_fields)]
    pub struct EvaluateRequest {
        /// 12 points: the start, one on each node line y = -10, -8, …, 8, the goal
        /// (with a frame: world points, each within 0.001 m of its line once
        /// mapped into the corridor). A `t` on a point is ignored.
        #[serde(deserialize_with = "object_only::objects")]
        #[schema(min_items = 12, max_items = 12)]
        pub path: Vec<PointDto>,
    }
}

/// The answer to `POST /v1/evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvaluateResponse {
    /// The evaluated points in the query's frame, with the time the walker
    /// reaches each at its personality's `speed_mps`.
    #[schema(min_items = 12, max_items = 12)]
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
}
