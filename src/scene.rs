//! The corridor frame and the scene: start, goal and at most one obstacle
//! (SPEC §1).
//!
//! `x` runs across the corridor (positive to the walker's right), `y` along it;
//! the walker goes towards +y. A [`Scene`] can only be built through
//! [`Scene::new`], which checks every range, so the rest of the core never sees
//! an out-of-range or non-finite number.

use nalgebra::Point2;

use crate::error::{ValidationError, check_range};

/// Half the corridor width: the walls stand at `x = ±WALL_X_M`.
pub const WALL_X_M: f64 = 5.0;
/// The start line, `y = -12`.
pub const START_Y_M: f64 = -12.0;
/// The goal line, `y = +10`.
pub const GOAL_Y_M: f64 = 10.0;
/// Smallest and largest obstacle radius (paper §5).
pub const MIN_RADIUS_M: f64 = 0.5;
pub const MAX_RADIUS_M: f64 = 2.0;

/// A point in the corridor frame, metres.
pub type Point = Point2<f64>;

/// The obstacle: a disc of felt danger (paper §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    pub center: Point,
    /// Radius of the felt "spatial effect", metres, in `[0.5, 2]`.
    pub radius_m: f64,
    /// Danger level in `[0, 1]`.
    pub danger: f64,
}

impl Obstacle {
    /// Validates an obstacle; pointers are relative to the obstacle object.
    pub fn new(x: f64, y: f64, radius_m: f64, danger: f64) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        check_range(
            &mut e,
            "/x",
            x,
            -WALL_X_M,
            WALL_X_M,
            "metres across the corridor",
        );
        check_range(
            &mut e,
            "/y",
            y,
            START_Y_M,
            GOAL_Y_M,
            "metres along the corridor",
        );
        check_range(
            &mut e,
            "/radius",
            radius_m,
            MIN_RADIUS_M,
            MAX_RADIUS_M,
            "metres",
        );
        check_range(&mut e, "/danger", danger, 0.0, 1.0, "danger level");
        e.into_result(Obstacle {
            center: Point::new(x, y),
            radius_m,
            danger,
        })
    }

    /// The same obstacle seen in the mirrored frame `x → -x`.
    pub fn mirrored(&self) -> Self {
        Obstacle {
            center: Point::new(-self.center.x, self.center.y),
            ..*self
        }
    }

    /// Signed distance from `p` to the obstacle's circle (negative inside).
    pub fn clearance_m(&self, p: &Point) -> f64 {
        (p - self.center).norm() - self.radius_m
    }
}

/// A validated scene: start on the start line, goal on the goal line, an
/// optional obstacle, neither end inside the obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene {
    start: Point,
    goal: Point,
    obstacle: Option<Obstacle>,
}

impl Scene {
    /// Builds a scene from the start's and goal's `x`. Pointers in errors are
    /// those of the API request (`/start/x`, `/goal/x`, `/obstacle/...`).
    pub fn new(
        start_x: f64,
        goal_x: f64,
        obstacle: Option<Obstacle>,
    ) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        check_range(
            &mut e,
            "/start/x",
            start_x,
            -WALL_X_M,
            WALL_X_M,
            "metres across the corridor",
        );
        check_range(
            &mut e,
            "/goal/x",
            goal_x,
            -WALL_X_M,
            WALL_X_M,
            "metres across the corridor",
        );
        if !e.is_empty() {
            return Err(e);
        }
        let start = Point::new(start_x, START_Y_M);
        let goal = Point::new(goal_x, GOAL_Y_M);
        if let Some(o) = &obstacle {
            for (name, p) in [("start", &start), ("goal", &goal)] {
                let dist = (p - o.center).norm();
                if dist < o.radius_m {
                    e.push(
                        format!("/{name}"),
                        format!(
                            "the {name} ({}, {}) lies inside the obstacle (centre ({}, {}), radius {} m, distance {:.3} m); move the {name} or the obstacle, or shrink its radius",
                            p.x, p.y, o.center.x, o.center.y, o.radius_m, dist
                        ),
                    );
                }
            }
        }
        e.into_result(Scene {
            start,
            goal,
            obstacle,
        })
    }

    pub fn start(&self) -> Point {
        self.start
    }

    pub fn goal(&self) -> Point {
        self.goal
    }

    pub fn obstacle(&self) -> Option<&Obstacle> {
        self.obstacle.as_ref()
    }

    /// The same scene with the danger replaced (used by scenario sweeps).
    pub fn with_obstacle(&self, obstacle: Option<Obstacle>) -> Result<Self, ValidationError> {
        Scene::new(self.start.x, self.goal.x, obstacle)
    }

    /// The scene mirrored `x → -x`: a keep-left problem becomes the keep-right
    /// one exactly (SPEC §5).
    pub fn mirrored(&self) -> Self {
        Scene {
            start: Point::new(-self.start.x, self.start.y),
            goal: Point::new(-self.goal.x, self.goal.y),
            obstacle: self.obstacle.map(|o| o.mirrored()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_inside_the_obstacle_is_rejected_with_its_pointer() {
        let o = Obstacle::new(0.0, -11.5, 1.0, 0.5).unwrap();
        let err = Scene::new(0.0, 0.0, Some(o)).unwrap_err();
        assert_eq!(err.errors.len(), 1);
        assert_eq!(err.errors[0].pointer, "/start");
    }

    #[test]
    fn out_of_range_obstacle_fields_are_all_reported() {
        let err = Obstacle::new(6.0, 0.0, 3.0, f64::NAN).unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(pointers, ["/x", "/radius", "/danger"]);
    }

    #[test]
    fn an_end_on_the_obstacle_edge_is_allowed() {
        let o = Obstacle::new(1.0, -12.0, 1.0, 0.5).unwrap();
        assert!(Scene::new(0.0, 0.0, Some(o)).is_ok());
    }
}
