//! The corridor frame and the scene: start, goal and up to
//! [`MAX_OBSTACLES`] obstacles (docs/model.md §1, §1.4), each still or moving
//! at a constant velocity, and the walker's clock: when it departs and how
//! fast it walks, which say where a moving obstacle is when the walker gets
//! somewhere (docs/model.md §13).
//!
//! `x` runs across the corridor (positive to the walker's right), `y` along it;
//! the walker goes towards +y. A [`Scene`] can only be built through
//! [`Scene::new`], which checks every range, so the rest of the core never sees
//! an out-of-range or non-finite number.

use nalgebra::{Point2, Vector2};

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

/// The most obstacles a scene holds (docs/model.md §1.4).
pub const MAX_OBSTACLES: usize = 16;

/// A point in the corridor frame, metres.
pub type Point = Point2<f64>;

/// A velocity in the corridor frame, metres per second.
pub type Velocity = Vector2<f64>;

/// The fastest an obstacle may move, m/s (a vehicle in a shared space).
pub const MAX_OBSTACLE_SPEED_MPS: f64 = 15.0;
/// How far from the corridor a moving obstacle's clock-0 centre may be, in
/// each coordinate, metres.
pub const MAX_MOVING_CENTRE_M: f64 = 100_000.0;
/// The latest departure, clock seconds (a day).
pub const MAX_DEPART_S: f64 = 86_400.0;

/// An obstacle's radius and danger checked into `e` (`/radius`, `/danger`).
fn check_disc(e: &mut ValidationError, radius_m: f64, danger: f64) {
    check_range(e, "/radius", radius_m, MIN_RADIUS_M, MAX_RADIUS_M, "metres");
    check_range(e, "/danger", danger, 0.0, 1.0, "danger level");
}

/// The obstacle: a disc of felt danger (paper §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Where the centre is at clock time 0.
    pub center: Point,
    /// Radius of the felt "spatial effect", metres, in `[0.5, 2]`.
    pub radius_m: f64,
    /// Danger level in `[0, 1]`.
    pub danger: f64,
    /// Constant velocity, m/s; zero for a still obstacle.
    pub velocity: Velocity,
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
        check_disc(&mut e, radius_m, danger);
        e.into_result(Obstacle {
            center: Point::new(x, y),
            radius_m,
            danger,
            velocity: Velocity::zeros(),
        })
    }

    /// Validates an obstacle moving at `(vx, vy)` m/s whose centre is at
    /// `(x, y)` at clock time 0. A zero velocity is a still obstacle, with
    /// [`Obstacle::new`]'s bounds; a moving centre may lie anywhere within
    /// [`MAX_MOVING_CENTRE_M`] of the corridor frame's origin in each
    /// coordinate, and its speed is at most [`MAX_OBSTACLE_SPEED_MPS`].
    pub fn moving(
        x: f64,
        y: f64,
        radius_m: f64,
        danger: f64,
        vx: f64,
        vy: f64,
    ) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        let speed = vx.hypot(vy);
        if !(vx.is_finite() && vy.is_finite() && speed <= MAX_OBSTACLE_SPEED_MPS) {
            e.push(
                "/velocity",
                format!(
                    "the speed must be at most {MAX_OBSTACLE_SPEED_MPS} m/s; got ({vx}, {vy}), {speed} m/s"
                ),
            );
        }
        if !e.is_empty() {
            return Err(e);
        }
        if vx == 0.0 && vy == 0.0 {
            return Obstacle::new(x, y, radius_m, danger);
        }
        let m = MAX_MOVING_CENTRE_M;
        check_range(
            &mut e,
            "/x",
            x,
            -m,
            m,
            "metres (a moving obstacle's centre at clock 0)",
        );
        check_range(
            &mut e,
            "/y",
            y,
            -m,
            m,
            "metres (a moving obstacle's centre at clock 0)",
        );
        check_disc(&mut e, radius_m, danger);
        e.into_result(Obstacle {
            center: Point::new(x, y),
            radius_m,
            danger,
            velocity: Velocity::new(vx, vy),
        })
    }

    /// Whether the obstacle moves (a non-zero velocity).
    #[inline]
    pub fn is_moving(&self) -> bool {
        self.velocity.x != 0.0 || self.velocity.y != 0.0
    }

    /// Where the centre is at clock time `tau_s`: `o + τ·w` (exactly the
    /// clock-0 centre for a still obstacle).
    #[inline]
    pub fn center_at(&self, tau_s: f64) -> Point {
        if self.is_moving() {
            Point::new(
                self.center.x + tau_s * self.velocity.x,
                self.center.y + tau_s * self.velocity.y,
            )
        } else {
            self.center
        }
    }

    /// The same obstacle seen in the mirrored frame `x → -x`.
    pub fn mirrored(&self) -> Self {
        Obstacle {
            center: Point::new(-self.center.x, self.center.y),
            velocity: Velocity::new(-self.velocity.x, self.velocity.y),
            ..*self
        }
    }

    /// Signed distance from `p` to the obstacle's circle at clock 0
    /// (negative inside).
    pub fn clearance_m(&self, p: &Point) -> f64 {
        (p - self.center).norm() - self.radius_m
    }
}

/// A validated scene: start on the start line, goal on the goal line, up to
/// [`MAX_OBSTACLES`] obstacles in the client's order, neither end strictly
/// inside any obstacle.
///
/// The obstacles live in a fixed array so that a scene stays `Copy` and
/// allocation-free: the trainer and the batch planner copy scenes by the
/// thousand.
#[derive(Debug, Clone, Copy)]
pub struct Scene {
    start: Point,
    goal: Point,
    obstacles: [Obstacle; MAX_OBSTACLES],
    count: usize,
    clock: Clock,
}

/// The walker's clock: when it leaves the start and how fast it walks. A
/// sample's time follows from the path's length up to it (docs/model.md
/// §13); only moving obstacles read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Clock time at the start, seconds, in `[0, 86 400]`.
    pub depart_s: f64,
    /// Walking speed, m/s.
    pub speed_mps: f64,
}

impl Default for Clock {
    /// Departing at clock 0 at the default preset's 1.34 m/s.
    fn default() -> Self {
        Clock {
            depart_s: 0.0,
            speed_mps: crate::personality::DEFAULT_SPEED_MPS,
        }
    }
}

impl PartialEq for Scene {
    fn eq(&self, other: &Self) -> bool {
        self.start == other.start
            && self.goal == other.goal
            && self.obstacles() == other.obstacles()
            && self.clock == other.clock
    }
}

const NO_OBSTACLE: Obstacle = Obstacle {
    center: Point::new(0.0, 0.0),
    radius_m: MIN_RADIUS_M,
    danger: 0.0,
    velocity: Velocity::new(0.0, 0.0),
};

impl Scene {
    /// Builds a scene from the start's and goal's `x` and its obstacles.
    /// Pointers in errors are those of the API request (`/start/x`,
    /// `/goal/x`, `/obstacles`, `/start` naming the obstacle as
    /// `/obstacles/2`). A one-obstacle request that used the `obstacle` form
    /// is re-pointed by the caller.
    pub fn new(start_x: f64, goal_x: f64, obstacles: &[Obstacle]) -> Result<Self, ValidationError> {
        Self::with_pointers(start_x, goal_x, obstacles, "/obstacles", true)
    }

    /// As [`Scene::new`], naming obstacles in messages under `base`
    /// (`/obstacles` or `/obstacle`); `indexed` adds `/i` to the pointer.
    pub fn with_pointers(
        start_x: f64,
        goal_x: f64,
        obstacles: &[Obstacle],
        base: &str,
        indexed: bool,
    ) -> Result<Self, ValidationError> {
        Self::timed(start_x, goal_x, obstacles, Clock::default(), base, indexed)
    }

    /// As [`Scene::with_pointers`], for a walker on `clock`: the start is
    /// checked against where each obstacle is at the departure, the goal
    /// against the still obstacles only (when the walker arrives depends on
    /// its path).
    pub fn timed(
        start_x: f64,
        goal_x: f64,
        obstacles: &[Obstacle],
        clock: Clock,
        base: &str,
        indexed: bool,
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
        if obstacles.len() > MAX_OBSTACLES {
            e.push(
                "/obstacles",
                format!(
                    "at most {MAX_OBSTACLES} obstacles per scene; got {}. Merge nearby obstacles into one, or drop those far from the walker's way",
                    obstacles.len()
                ),
            );
        }
        if !e.is_empty() {
            return Err(e);
        }
        let start = Point::new(start_x, START_Y_M);
        let goal = Point::new(goal_x, GOAL_Y_M);
        for (name, p) in [("start", &start), ("goal", &goal)] {
            for (i, o) in obstacles.iter().enumerate() {
                let center = match name {
                    "start" => o.center_at(clock.depart_s),
                    _ if o.is_moving() => continue,
                    _ => o.center,
                };
                let dist = (p - center).norm();
                if dist < o.radius_m {
                    let which = if indexed {
                        format!("{base}/{i}")
                    } else {
                        base.to_string()
                    };
                    e.push(
                        format!("/{name}"),
                        format!(
                            "the {name} ({}, {}) lies inside the obstacle {which} (centre ({}, {}), radius {} m, distance {:.3} m); move the {name} or the obstacle, or shrink its radius",
                            p.x, p.y, center.x, center.y, o.radius_m, dist
                        ),
                    );
                }
            }
        }
        let mut array = [NO_OBSTACLE; MAX_OBSTACLES];
        array[..obstacles.len()].copy_from_slice(obstacles);
        e.into_result(Scene {
            start,
            goal,
            obstacles: array,
            count: obstacles.len(),
            clock,
        })
    }

    /// The walker's clock.
    pub fn clock(&self) -> Clock {
        self.clock
    }

    /// The clock time at which a walker on the straight line S→G (at the
    /// clock's speed) comes nearest to `o`'s centre: the authors' predicted
    /// point of conflict. The departure for a still obstacle.
    pub fn straight_line_conflict_s(&self, o: &Obstacle) -> f64 {
        let clock = self.clock;
        let (s, g) = (self.start, self.goal);
        let walk = (g - s).norm() / clock.speed_mps;
        // The walker at s + (g − s)·τ'/walk, the obstacle at o + (τ0 + τ')·w:
        // their offset is affine in τ'; its nearest approach, within the walk.
        let rel0 = s - o.center_at(clock.depart_s);
        let rel_v = (g - s) / walk - o.velocity;
        let v2 = rel_v.norm_squared();
        let t = if o.is_moving() && v2 > 0.0 {
            (-rel0.dot(&rel_v) / v2).clamp(0.0, walk)
        } else {
            0.0
        };
        clock.depart_s + t
    }

    /// Whether any obstacle moves.
    pub fn has_moving_obstacles(&self) -> bool {
        self.obstacles().iter().any(Obstacle::is_moving)
    }

    pub fn start(&self) -> Point {
        self.start
    }

    pub fn goal(&self) -> Point {
        self.goal
    }

    /// The obstacles, in the client's order.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles[..self.count]
    }

    /// The same scene with other obstacles (used by scenario sweeps).
    pub fn with_obstacles(&self, obstacles: &[Obstacle]) -> Result<Self, ValidationError> {
        Scene::timed(
            self.start.x,
            self.goal.x,
            obstacles,
            self.clock,
            "/obstacles",
            true,
        )
    }

    /// The scene mirrored `x → -x`: a keep-left problem becomes the keep-right
    /// one exactly (docs/model.md §6).
    pub fn mirrored(&self) -> Self {
        let mut m = *self;
        m.start = Point::new(-self.start.x, self.start.y);
        m.goal = Point::new(-self.goal.x, self.goal.y);
        for o in &mut m.obstacles[..self.count] {
            *o = o.mirrored();
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_inside_the_obstacle_is_rejected_with_its_pointer() {
        let o = Obstacle::new(0.0, -11.5, 1.0, 0.5).unwrap();
        let err = Scene::new(0.0, 0.0, &[o]).unwrap_err();
        assert_eq!(err.errors.len(), 1);
        assert_eq!(err.errors[0].pointer, "/start");
        assert!(err.errors[0].message.contains("/obstacles/0"));
    }

    #[test]
    fn an_end_inside_the_third_obstacle_names_it() {
        let far = Obstacle::new(4.0, 0.0, 0.5, 0.5).unwrap();
        let o = Obstacle::new(0.0, 9.5, 1.0, 0.5).unwrap();
        let err = Scene::new(0.0, 0.0, &[far, far, o]).unwrap_err();
        assert_eq!(err.errors.len(), 1);
        assert_eq!(err.errors[0].pointer, "/goal");
        assert!(
            err.errors[0].message.contains("/obstacles/2"),
            "{}",
            err.errors[0].message
        );
    }

    #[test]
    fn more_than_sixteen_obstacles_are_refused_naming_the_list() {
        let o = Obstacle::new(4.0, 0.0, 0.5, 0.5).unwrap();
        let err = Scene::new(0.0, 0.0, &[o; 17]).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacles");
        assert!(Scene::new(0.0, 0.0, &[o; 16]).is_ok());
    }

    #[test]
    fn mirroring_keeps_the_order_and_equality_ignores_unused_slots() {
        let a = Obstacle::new(1.0, 0.0, 0.5, 0.5).unwrap();
        let b = Obstacle::new(-2.0, 3.0, 1.0, 0.2).unwrap();
        let s = Scene::new(1.0, -1.0, &[a, b]).unwrap();
        let m = s.mirrored();
        assert_eq!(m.obstacles()[0].center.x, -1.0);
        assert_eq!(m.obstacles()[1].center.x, 2.0);
        assert_eq!(m.mirrored(), s);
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
        assert!(Scene::new(0.0, 0.0, &[o]).is_ok());
    }
}
