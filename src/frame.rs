//! The world frame of docs/model.md §10: where a simulator's corridor sits in its own
//! coordinates, and the pure mapping of points between that world and the
//! corridor frame.
//!
//! The corridor sits with the centre of its start line at `origin` and its
//! walking direction `+y` at `heading_deg` counter-clockwise from the world's
//! `+x`. With `f̂ = (cos h, sin h)` and `r̂ = (sin h, −cos h)` a corridor point
//! `(x, y)` is the world point `origin + x·r̂ + (y + 12)·f̂`.
//!
//! The mapping lives at the API edge only: requests are mapped into the
//! corridor ([`Frame::to_corridor`], rounded to 1e-9 m so that a point meant on
//! the centre line or a wall stays exactly there), answers back to the world
//! ([`Frame::to_world`]). The planning core never sees a world point.

use crate::error::ValidationError;
use crate::scene::START_Y_M;

/// Corridor coordinates mapped from the world are rounded to a multiple of
/// this, metres: far below any planner's resolution, far above the float
/// error of the rotation.
pub const ROUNDING_M: f64 = 1e-9;

/// A start, goal or path point mapped within this of its line is put on it,
/// metres; one farther off is refused (it is not silently moved).
pub const LINE_TOLERANCE_M: f64 = 1e-3;

/// Largest magnitude of an origin coordinate, metres: ten thousand kilometres
/// holds any projected map coordinate, and a 64-bit float still places a
/// point there to a few nanometres.
pub const MAX_ORIGIN_M: f64 = 1e7;

/// A validated pose of the corridor in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    origin: (f64, f64),
    heading_deg: f64,
    /// `f̂ = (cos h, sin h)`, exact at multiples of 90°.
    forward: (f64, f64),
}

/// `(sin, cos)` of an angle in degrees, exact at multiples of 90° (so that
/// `heading_deg = 90` is the corridor frame itself, bit for bit).
fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let turns = (deg / 90.0).round();
    let rest = (deg - 90.0 * turns).to_radians();
    let (s, c) = rest.sin_cos();
    match (turns as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `v` rounded to the nearest multiple of [`ROUNDING_M`].
pub fn round_to_nm(v: f64) -> f64 {
    // Dividing by the integer 1e9 (not multiplying by 1e-9) gives the double
    // nearest to k·1e-9, the same one a literal with nine decimals parses to.
    let r = (v * 1e9).round() / 1e9;
    // `-0.0` would print as such; a point on the centre line is at 0.
    if r == 0.0 { 0.0 } else { r }
}

impl Frame {
    /// Validates a frame. Pointers are relative to the frame object
    /// (`/origin/x`, `/heading_deg`); the caller prefixes them.
    pub fn new(origin_x: f64, origin_y: f64, heading_deg: f64) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        for (name, v) in [("x", origin_x), ("y", origin_y)] {
            if !v.is_finite() || v.abs() > MAX_ORIGIN_M {
                e.push(
                    format!("/origin/{name}"),
                    format!(
                        "must be a finite number of magnitude ≤ {MAX_ORIGIN_M:e} metres (the world coordinates of the centre of the corridor's start line); got {v}"
                    ),
                );
            }
        }
        if !heading_deg.is_finite() || heading_deg.abs() > 360.0 {
            e.push(
                "/heading_deg",
                format!(
                    "must be between -360 and 360 (degrees counter-clockwise from the world's +x to the corridor's walking direction); got {heading_deg}"
                ),
            );
        }
        let (s, c) = sin_cos_deg(heading_deg);
        e.into_result(Frame {
            origin: (origin_x, origin_y),
            heading_deg,
            forward: (c, s),
        })
    }

    /// The world's centre of the start line.
    pub fn origin(&self) -> (f64, f64) {
        self.origin
    }

    pub fn heading_deg(&self) -> f64 {
        self.heading_deg
    }

    /// `r̂`, the corridor's `+x` in the world.
    fn right(&self) -> (f64, f64) {
        (self.forward.1, -self.forward.0)
    }

    /// The corridor point of world point `(wx, wy)`, each coordinate rounded
    /// to the nearest multiple of [`ROUNDING_M`].
    pub fn to_corridor(&self, wx: f64, wy: f64) -> (f64, f64) {
        let (dx, dy) = (wx - self.origin.0, wy - self.origin.1);
        let (r, f) = (self.right(), self.forward);
        (
            round_to_nm(dx * r.0 + dy * r.1),
            round_to_nm(dx * f.0 + dy * f.1 + START_Y_M),
        )
    }

    /// A world velocity (or any world vector) in the corridor frame: by
    /// rotation alone, `(w·r̂, w·f̂)`, each rounded to the nearest 1e-9.
    pub fn vector_to_corridor(&self, wx: f64, wy: f64) -> (f64, f64) {
        let (r, f) = (self.right(), self.forward);
        (
            round_to_nm(wx * r.0 + wy * r.1),
            round_to_nm(wx * f.0 + wy * f.1),
        )
    }

    /// The world point of corridor point `(x, y)`.
    pub fn to_world(&self, x: f64, y: f64) -> (f64, f64) {
        let (r, f) = (self.right(), self.forward);
        let along = y - START_Y_M;
        (
            self.origin.0 + x * r.0 + along * f.0,
            self.origin.1 + x * r.1 + along * f.1,
        )
    }
}

/// An optional frame applied to a corridor point: the point itself without one.
pub fn to_world(frame: Option<&Frame>, x: f64, y: f64) -> (f64, f64) {
    match frame {
        Some(f) => f.to_world(x, y),
        None => (x, y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(x: f64, y: f64, h: f64) -> Frame {
        Frame::new(x, y, h).unwrap()
    }

    #[test]
    fn heading_90_at_the_start_line_centre_is_the_corridor_frame_exactly() {
        let f = frame(0.0, -12.0, 90.0);
        for (x, y) in [(-5.0, -12.0), (1.25, 3.5), (5.0, 10.0), (0.0, 0.0)] {
            assert_eq!(f.to_world(x, y), (x, y));
            assert_eq!(f.to_corridor(x, y), (x, y));
        }
    }

    #[test]
    fn the_start_line_centre_is_the_origin_and_the_walker_heads_along_the_heading() {
        let f = frame(100.0, 50.0, 30.0);
        assert_eq!(f.to_world(0.0, -12.0), (100.0, 50.0));
        let (x, y) = f.to_world(0.0, -11.0);
        let (s, c) = 30f64.to_radians().sin_cos();
        assert!((x - 100.0 - c).abs() < 1e-12 && (y - 50.0 - s).abs() < 1e-12);
        // +x of the corridor is the walker's right: clockwise of the heading.
        let (x, y) = f.to_world(1.0, -12.0);
        assert!((x - 100.0 - s).abs() < 1e-12 && (y - 50.0 + c).abs() < 1e-12);
    }

    #[test]
    fn mapping_there_and_back_rounds_to_the_nanometre_and_keeps_walls_exact() {
        // Within 1e5 m of the world's origin a world coordinate holds ~1e-11 m;
        // near the 1e7 m bound its own float spacing is ~1e-9 m.
        for h in [-360.0, -271.3, -90.0, 0.0, 17.0, 180.0, 359.9] {
            let f = frame(4.5e4, -3.2e4, h);
            for (x, y) in [(-5.0, -12.0), (5.0, 10.0), (0.0, -2.0), (-1.234567891, 7.0)] {
                let (wx, wy) = f.to_world(x, y);
                assert_eq!(
                    f.to_corridor(wx, wy),
                    (x, y),
                    "heading {h}, point ({x}, {y})"
                );
            }
        }
    }

    #[test]
    fn multiples_of_90_degrees_are_exact_rotations() {
        assert_eq!(sin_cos_deg(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_deg(90.0), (1.0, 0.0));
        assert_eq!(sin_cos_deg(180.0), (0.0, -1.0));
        assert_eq!(sin_cos_deg(-90.0), (-1.0, 0.0));
        assert_eq!(sin_cos_deg(360.0), (0.0, 1.0));
        let (s, c) = sin_cos_deg(123.4);
        let (s2, c2) = 123.4f64.to_radians().sin_cos();
        assert!((s - s2).abs() < 1e-15 && (c - c2).abs() < 1e-15);
    }

    #[test]
    fn a_nan_origin_a_far_origin_and_a_heading_past_a_turn_are_named() {
        let err = Frame::new(f64::NAN, 2e7, f64::INFINITY).unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(pointers, ["/origin/x", "/origin/y", "/heading_deg"]);
        let err = Frame::new(0.0, 0.0, 360.5).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/heading_deg");
        assert!(err.errors[0].message.contains("360.5"));
    }
}
