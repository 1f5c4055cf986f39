//! The path of an answer as the client reads it: each point in the query's
//! frame with the time the walker reaches it.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::scene::PointDto;
use crate::frame::Frame;
use crate::path::Path;
use crate::scene::Clock;

/// A point of an answer with its time: in the query's frame (the corridor's,
/// or the world's with a `frame`), clock seconds (the query's `depart_s` at
/// the start, 0 by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimedPoint {
    pub x: f64,
    pub y: f64,
    /// Clock seconds: `depart_s` at the start, then the time the walker
    /// gets here.
    pub t: f64,
}

/// The points of a path as an answer gives them: in `frame`'s world (or the
/// corridor frame), each with the clock time the walker on `clock` reaches
/// it (`t_0 = τ0`, `t_{i+1} = t_i + ‖p_i‖ / speed`, lengths in the corridor).
pub fn timed_path(path: &Path, clock: Clock, frame: Option<&Frame>) -> Vec<TimedPoint> {
    let speed_mps = clock.speed_mps;
    let nodes = path.nodes();
    let mut t = clock.depart_s;
    nodes
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i > 0 {
                t += (p - nodes[i - 1]).norm() / speed_mps;
            }
            let (x, y) = crate::frame::to_world(frame, p.x, p.y);
            TimedPoint { x, y, t }
        })
        .collect()
}

/// Points of a path as the API returns them, in the corridor frame, without times.
pub fn path_points(path: &Path) -> Vec<PointDto> {
    path.nodes().iter().map(|&p| p.into()).collect()
}
