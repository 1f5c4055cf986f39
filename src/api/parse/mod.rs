//! Parsing into domain types: a request becomes a [`PlanQuery`] or an
//! [`EvaluateQuery`] through `TryFrom` (a batch through [`parse_batch`]),
//! which collects *every* problem with a JSON pointer and a message that says
//! how to fix it.
//!
//! A plan and an evaluation open alike, with the scene part both requests
//! carry ([`parse_scene_part`]): the frame, the scene ([`scene`]) and the
//! walker ([`personality`]).

mod personality;
mod scene;

pub use personality::parse_personality;

use personality::parse_walker;
use scene::{onto_line, parse_frame, parse_scene, reframed};

use super::batch::BatchRequest;
use super::evaluate::EvaluateRequest;
use super::plan::PlanRequest;
use super::query::{EvaluateQuery, PlanQuery};
use super::scene::{PointDto, ScenePart};
use crate::error::ValidationError;
use crate::frame::{Frame, LINE_TOLERANCE_M};
use crate::path::{NODE_COUNT, Path, node_y};
use crate::personality::Personality;
use crate::scene::Scene;

/// The scene part of a request parsed, before the request's own fields: the
/// frame, then the scene and the walker each with its own errors, which the
/// caller collects in its order among its own.
struct SceneParsed {
    frame: Option<Frame>,
    scene: Result<Scene, ValidationError>,
    walker: Result<(Personality, f64), ValidationError>,
}

/// Parses the scene part of a plan or an evaluation. Without a valid frame
/// the points mean nothing: the frame's errors are then the whole answer.
fn parse_scene_part(r: ScenePart<'_>) -> Result<SceneParsed, ValidationError> {
    let frame = parse_frame(r.frame)?;
    let walker = parse_walker(r.personality);
    // A bad speed is the walker's error; the scene is checked at the
    // default speed meanwhile.
    let speed_mps = walker
        .as_ref()
        .map_or(crate::personality::DEFAULT_SPEED_MPS, |w| w.1);
    let scene = parse_scene(
        frame.as_ref(),
        r.start,
        r.goal,
        (r.obstacle, r.obstacles),
        r.depart_s,
        speed_mps,
    );
    Ok(SceneParsed {
        frame,
        scene,
        walker,
    })
}

impl TryFrom<&PlanRequest> for PlanQuery {
    type Error = ValidationError;

    fn try_from(r: &PlanRequest) -> Result<Self, ValidationError> {
        let SceneParsed {
            frame,
            scene,
            walker,
        } = parse_scene_part(r.scene_part())?;
        let mut e = ValidationError::new();
        if let Some(m) = &r.model
            && (m.is_empty() || m.len() > 128)
        {
            e.push(
                "/model",
                "must be a model id of 1 to 128 characters (see GET /v1/models)",
            );
        }
        match (scene, walker) {
            (Ok(scene), Ok((personality, _))) => e.into_result(PlanQuery {
                scene,
                personality,
                frame,
                planner: r.planner,
                sfm: r.sfm,
                sfm_trajectory: r.sfm_trajectory,
                model: r.model.clone(),
                single_obstacle: r.obstacle.is_some() && r.obstacles.is_none(),
            }),
            (s, p) => {
                if let Err(se) = s {
                    e.extend(se);
                }
                if let Err(pe) = p {
                    e.extend(pe);
                }
                Err(e)
            }
        }
    }
}

/// The 12 points of an evaluated path in the corridor frame: as given without
/// a frame; with one mapped, each put on its line within 0.001 m (the ends
/// also onto the scene's start and goal), farther off named.
fn path_in_corridor(
    e: &mut ValidationError,
    frame: Option<&Frame>,
    scene: Option<&Scene>,
    path: &[PointDto],
) -> Vec<(f64, f64)> {
    let Some(frame) = frame else {
        return path.iter().map(|p| (p.x, p.y)).collect();
    };
    path.iter()
        .enumerate()
        .map(|(k, p)| {
            let want = node_y(k.min(NODE_COUNT - 1));
            let what = match k {
                0 => "the start line".to_string(),
                k if k == NODE_COUNT - 1 => "the goal line".to_string(),
                _ => format!("node line y = {want}"),
            };
            let pointer = format!("/path/{k}");
            let mut x = onto_line(e, frame, &pointer, &what, (p.x, p.y), want).unwrap_or(f64::NAN);
            if let Some(scene) = scene {
                let end = match k {
                    0 => Some(scene.start().x),
                    k if k == NODE_COUNT - 1 => Some(scene.goal().x),
                    _ => None,
                };
                if let Some(end_x) = end
                    && (x - end_x).abs() <= LINE_TOLERANCE_M
                {
                    x = end_x;
                }
            }
            (x, want)
        })
        .collect()
}

impl TryFrom<&EvaluateRequest> for EvaluateQuery {
    type Error = ValidationError;

    fn try_from(r: &EvaluateRequest) -> Result<Self, ValidationError> {
        let SceneParsed {
            frame,
            scene,
            walker,
        } = parse_scene_part(r.scene_part())?;
        let mut e = ValidationError::new();
        let path = if r.path.len() != NODE_COUNT {
            e.push(
                "/path",
                format!(
                    "must have exactly {NODE_COUNT} points (start, ten nodes on y = -10, -8, …, 8, goal); got {}",
                    r.path.len()
                ),
            );
            None
        } else {
            let mut pe = ValidationError::new();
            let pts = path_in_corridor(&mut pe, frame.as_ref(), scene.as_ref().ok(), &r.path);
            match (&scene, pe.is_empty()) {
                (Ok(scene), true) => Path::from_points(scene, &pts)
                    .map_err(|pe| e.extend(if frame.is_some() { reframed(pe) } else { pe }))
                    .ok(),
                _ => {
                    e.extend(pe);
                    None
                }
            }
        };
        match (scene, walker, path) {
            (Ok(scene), Ok((personality, _)), Some(path)) if e.is_empty() => Ok(EvaluateQuery {
                scene,
                personality,
                frame,
                path,
            }),
            (s, p, _) => {
                let mut all = ValidationError::new();
                if let Err(se) = s {
                    all.extend(se);
                }
                if let Err(pe) = p {
                    all.extend(pe);
                }
                all.extend(e);
                Err(all)
            }
        }
    }
}

/// Validates every query of a batch; all or nothing. Pointers are
/// `/queries/<i>/...`.
pub fn parse_batch(r: &BatchRequest, limit: usize) -> Result<Vec<PlanQuery>, ValidationError> {
    if r.queries.is_empty() {
        return Err(ValidationError::single(
            "/queries",
            "must hold at least one plan request",
        ));
    }
    if r.queries.len() > limit {
        return Err(ValidationError::single(
            "/queries",
            format!(
                "holds {} queries; at most {limit} are allowed per batch: split it into several requests",
                r.queries.len()
            ),
        ));
    }
    let mut e = ValidationError::new();
    let mut out = Vec::with_capacity(r.queries.len());
    for (i, q) in r.queries.iter().enumerate() {
        match PlanQuery::try_from(q) {
            Ok(q) => out.push(q),
            Err(qe) => e.extend(qe.prefixed(&format!("/queries/{i}"))),
        }
    }
    e.into_result(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::PlannerKind;
    use crate::personality::{Personality, WalkingSide};

    fn req(json: &str) -> PlanRequest {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn the_minimal_request_uses_the_default_personality_and_the_policy() {
        let q = PlanQuery::try_from(&req(r#"{"start":{"x":-1},"goal":{"x":-2}}"#)).unwrap();
        assert_eq!(q.planner, PlannerKind::Policy);
        assert_eq!(q.personality, Personality::default());
        assert!(!q.sfm);
    }

    #[test]
    fn overrides_apply_on_top_of_the_preset() {
        let q = PlanQuery::try_from(&req(
            r#"{"start":{"x":-1},"goal":{"x":-2},"personality":{"preset":"cautious","weights":{"obstacle":0.2},"walking_side":"right"}}"#,
        ))
        .unwrap();
        assert_eq!(q.personality.weights.obstacle, 0.2);
        assert_eq!(q.personality.weights.boundary, 0.0015);
        assert_eq!(q.personality.walking_side, WalkingSide::Right);
    }

    #[test]
    fn every_bad_field_is_named() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":-7,"y":3},"goal":{"x":0},"obstacle":{"x":0,"y":0,"radius":9,"danger":0.5},"personality":{"preset":"nope"}}"#,
        ))
        .unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            [
                "/start/y",
                "/obstacle/radius",
                "/start/x",
                "/personality/preset"
            ]
        );
    }

    #[test]
    fn several_obstacles_are_kept_in_order_and_a_bad_entry_is_named_by_index() {
        let q = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":-2,"y":3,"radius":0.5,"danger":1}]}"#,
        ))
        .unwrap();
        let xs: Vec<f64> = q.scene.obstacles().iter().map(|o| o.center.x).collect();
        assert_eq!(xs, [1.0, -2.0]);
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":3,"danger":0.5}]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacles/3/radius");
    }

    #[test]
    fn both_obstacle_forms_at_once_are_refused_naming_obstacle() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":1,"y":0,"radius":1,"danger":0.5},"obstacles":[]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacle");
    }

    #[test]
    fn an_end_inside_a_listed_obstacle_names_it_and_the_one_element_form_names_obstacle() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":4,"y":0,"radius":1,"danger":0.5},{"x":0,"y":9.5,"radius":1,"danger":0.5}]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/goal");
        assert!(err.errors[0].message.contains("/obstacles/1"));
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":0,"y":9.5,"radius":1,"danger":0.5}}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/goal");
        assert!(err.errors[0].message.contains("obstacle /obstacle "));
    }

    #[test]
    fn seventeen_obstacles_are_refused_naming_the_list() {
        let one = r#"{"x":1,"y":0,"radius":1,"danger":0.5}"#;
        let list = vec![one; 17].join(",");
        let err = PlanQuery::try_from(&req(&format!(
            r#"{{"start":{{"x":0}},"goal":{{"x":0}},"obstacles":[{list}]}}"#
        )))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacles");
    }

    #[test]
    fn batch_errors_carry_the_query_index() {
        let b: BatchRequest = serde_json::from_str(
            r#"{"queries":[{"start":{"x":0},"goal":{"x":0}},{"start":{"x":9},"goal":{"x":0}}]}"#,
        )
        .unwrap();
        let err = parse_batch(&b, 10).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/queries/1/start/x");
        assert!(
            parse_batch(&b, 1).unwrap_err().errors[0]
                .message
                .contains("at most 1")
        );
    }
}
