//! The validated queries: what a request becomes once every field has been
//! checked, in the corridor frame, ready for the planners (parse, don't
//! validate: nothing downstream sees the raw JSON).

use super::plan::PlannerKind;
use crate::frame::Frame;
use crate::path::Path;
use crate::personality::Personality;
use crate::scene::Scene;

/// A validated plan request.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanQuery {
    /// The scene with the walker's clock (departure and speed: the times
    /// `t` of the answer's path).
    pub scene: Scene,
    pub personality: Personality,
    /// The world frame of the query's points and of its answer, if any.
    pub frame: Option<Frame>,
    pub planner: PlannerKind,
    pub sfm: bool,
    /// With `sfm`: whether its answer carries the simulated trajectory.
    pub sfm_trajectory: bool,
    pub model: Option<String>,
    /// Whether the request gave its obstacle as `obstacle` (errors then
    /// name `/obstacle/…`), not as a list.
    pub single_obstacle: bool,
}

impl PlanQuery {
    /// A policy query of `scene` and `personality` in the corridor frame,
    /// as a request with only those fields gives it: no SFM, the bundled
    /// model, the obstacles as a list.
    pub fn policy(scene: Scene, personality: Personality) -> Self {
        PlanQuery {
            scene,
            personality,
            frame: None,
            planner: PlannerKind::Policy,
            sfm: false,
            sfm_trajectory: true,
            model: None,
            single_obstacle: false,
        }
    }
}

/// A validated evaluate request.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluateQuery {
    pub scene: Scene,
    pub personality: Personality,
    pub frame: Option<Frame>,
    pub path: Path,
}
