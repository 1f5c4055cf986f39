//! The path of an answer as the client reads it: each point in the query's
//! frame with the time the walker reaches it.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::scene::PointDto;
use crate::frame::Frame;
use crate::path::Path;

/// A point of an answer with its time: in the query's frame (the corridor's,
/// or the world's with a `frame`), seconds since the start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimedPoint {
    pub x: f64,
    pub y: f64,
    /// Seconds since the start.
    pub t: f64,
}

/// The points of a path as an answer gives them: in `frame`'s world (or the
/// corridor frame), each with the time the walker reaches it at `speed_mps`
/// (`t_0 = 0`, `t_{i+1} = t_i + ‖p_i‖ / speed_mps`, lengths in the corridor).
pub fn timed_path(path: &Path, speed_mps: f64, frame: Option<&Frame>) -> Vec<TimedPoint> {
    let nodes = path.nodes();
    let mut t = 0.0;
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
