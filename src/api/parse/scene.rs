//! Parsing the scene of a request: its frame, its start and goal, its
//! obstacles, into a validated [`Scene`] in the corridor frame, every bad
//! field named (with a frame, at the world point the client sent).

use crate::api::scene::{EndPoint, FrameDto, ObstacleDto};
use crate::error::ValidationError;
use crate::frame::{Frame, LINE_TOLERANCE_M};
use crate::scene::{Clock, GOAL_Y_M, MAX_DEPART_S, MAX_OBSTACLES, Obstacle, START_Y_M, Scene};

fn check_end_y(e: &mut ValidationError, name: &str, p: &EndPoint, want: f64) {
    if let Some(y) = p.y
        && y != want
    {
        e.push(
            format!("/{name}/y"),
            format!(
                "the {name} lies on the line y = {want}; leave y out or set it to {want} (got {y})"
            ),
        );
    }
}

/// The frame of a request, its errors under `/frame`.
pub(super) fn parse_frame(dto: Option<&FrameDto>) -> Result<Option<Frame>, ValidationError> {
    dto.map(|f| Frame::new(f.origin.x, f.origin.y, f.heading_deg).map_err(|e| e.prefixed("/frame")))
        .transpose()
}

/// Re-points range errors on mapped corridor coordinates (`…/x`, `…/y`) at the
/// world point itself: with a frame the client sent no corridor `x` to blame.
pub(super) fn reframed(e: ValidationError) -> ValidationError {
    ValidationError {
        errors: e
            .errors
            .into_iter()
            .map(|mut fe| {
                let axis = if fe.pointer.ends_with("/x") {
                    Some("x (across)")
                } else if fe.pointer.ends_with("/y") {
                    Some("y (along)")
                } else {
                    None
                };
                if let Some(axis) = axis {
                    fe.pointer.truncate(fe.pointer.len() - 2);
                    fe.message = format!("mapped into the corridor frame, {axis} {}", fe.message);
                }
                fe
            })
            .collect(),
    }
}

/// A world point mapped into the corridor and put on the line `y = want`, if
/// it lies within [`LINE_TOLERANCE_M`] of it; farther off is an error at
/// `pointer` saying how far.
pub(super) fn onto_line(
    e: &mut ValidationError,
    frame: &Frame,
    pointer: &str,
    what: &str,
    (wx, wy): (f64, f64),
    want: f64,
) -> Option<f64> {
    let (x, y) = frame.to_corridor(wx, wy);
    let off = y - want;
    if off.is_finite() && off.abs() <= LINE_TOLERANCE_M {
        Some(x)
    } else {
        let side = if off < 0.0 { "short of" } else { "past" };
        e.push(
            pointer,
            format!(
                "mapped into the corridor frame this point lies {:.6} m {side} {what} (corridor y = {y}, want {want}); points within {LINE_TOLERANCE_M} m of it are put on it: check the frame and the point",
                off.abs()
            ),
        );
        None
    }
}

/// The corridor `x` of a start or goal: as given without a frame, mapped and
/// put on its line with one.
fn end_x(
    e: &mut ValidationError,
    frame: Option<&Frame>,
    name: &str,
    p: &EndPoint,
    want: f64,
) -> Option<f64> {
    let Some(frame) = frame else {
        check_end_y(e, name, p, want);
        return Some(p.x);
    };
    let Some(wy) = p.y else {
        e.push(
            format!("/{name}/y"),
            format!("with a frame the {name} is a world point: give both x and y"),
        );
        return None;
    };
    let line = if name == "start" {
        "the start line"
    } else {
        "the goal line"
    };
    onto_line(e, frame, &format!("/{name}"), line, (p.x, wy), want)
}

/// The departure of a request (`/depart_s`), 0 when left out.
fn parse_departure(e: &mut ValidationError, depart_s: Option<f64>) -> f64 {
    let Some(t) = depart_s else {
        return 0.0;
    };
    if t.is_finite() && (0.0..=MAX_DEPART_S).contains(&t) {
        t
    } else {
        e.push(
            "/depart_s",
            format!(
                "must be a clock time in [0, {MAX_DEPART_S}] seconds (when the walker leaves the start); got {t}"
            ),
        );
        0.0
    }
}

/// One obstacle in the corridor frame: its centre mapped like a point, its
/// velocity turned like a vector (with a frame).
fn parse_obstacle(frame: Option<&Frame>, o: &ObstacleDto) -> Result<Obstacle, ValidationError> {
    let (x, y) = match frame {
        Some(f) => f.to_corridor(o.x, o.y),
        None => (o.x, o.y),
    };
    match o.velocity {
        None => Obstacle::new(x, y, o.radius, o.danger),
        Some(v) => {
            let (vx, vy) = match frame {
                Some(f) => f.vector_to_corridor(v.x, v.y),
                None => (v.x, v.y),
            };
            Obstacle::moving(x, y, o.radius, o.danger, vx, vy)
        }
    }
}

/// The scene of a request in the corridor frame (mapped out of `frame`'s
/// world if given) for a walker leaving at `depart_s` at `speed_mps`: both
/// ends, the departure, then every obstacle, then the scene's own checks (no
/// end inside an obstacle), each error at its field.
pub(super) fn parse_scene(
    frame: Option<&Frame>,
    start: &EndPoint,
    goal: &EndPoint,
    (obstacle, obstacles): (Option<&ObstacleDto>, Option<&[ObstacleDto]>),
    depart_s: Option<f64>,
    speed_mps: f64,
) -> Result<Scene, ValidationError> {
    let mut e = ValidationError::new();
    let start_x = end_x(&mut e, frame, "start", start, START_Y_M);
    let goal_x = end_x(&mut e, frame, "goal", goal, GOAL_Y_M);
    let clock = Clock {
        depart_s: parse_departure(&mut e, depart_s),
        speed_mps,
    };
    if obstacle.is_some() && obstacles.is_some() {
        e.push(
            "/obstacle",
            "give either \"obstacle\" (one obstacle) or \"obstacles\" (a list of up to 16), not both: move this obstacle into the \"obstacles\" list",
        );
    }
    // The one-element form names its obstacle `/obstacle`, the list `/obstacles/i`.
    let (dtos, base, indexed): (&[ObstacleDto], &str, bool) = match (obstacle, obstacles) {
        (_, Some(list)) => (list, "/obstacles", true),
        (Some(one), None) => (std::slice::from_ref(one), "/obstacle", false),
        (None, None) => (&[], "/obstacles", true),
    };
    if dtos.len() > MAX_OBSTACLES {
        e.push(
            "/obstacles",
            format!(
                "at most {MAX_OBSTACLES} obstacles per scene; got {}. Merge nearby obstacles into one, or drop those far from the walker's way",
                dtos.len()
            ),
        );
        return Err(e);
    }
    let fix = |err: ValidationError| if frame.is_some() { reframed(err) } else { err };
    let mut parsed = Vec::with_capacity(dtos.len());
    for (i, o) in dtos.iter().enumerate() {
        match parse_obstacle(frame, o) {
            Ok(o) => parsed.push(o),
            Err(oe) => {
                let prefix = if indexed {
                    format!("{base}/{i}")
                } else {
                    base.to_string()
                };
                e.extend(fix(oe.prefixed(&prefix)));
            }
        }
    }
    let (Some(start_x), Some(goal_x)) = (start_x, goal_x) else {
        return Err(e);
    };
    if parsed.len() < dtos.len() {
        // Bad obstacles: still check the ends' own ranges.
        if let Err(se) = Scene::new(start_x, goal_x, &[]) {
            e.extend(fix(se));
        }
        return Err(e);
    }
    match Scene::timed(start_x, goal_x, &parsed, clock, base, indexed) {
        Ok(scene) => e.into_result(scene),
        Err(se) => {
            e.extend(fix(se));
            Err(e)
        }
    }
}
