//! The Social Force Model baseline (docs/model.md §7; Helbing & Molnár 1995, paper §2).
//!
//! One walker starts at rest at S and heads for G. Each force is its own small
//! function returning a vector; [`simulate`] sums them and integrates with a
//! fixed step (semi-implicit Euler). The SFM knows no danger level: each
//! obstacle repels by its geometry alone, so the path is the same for every
//! danger; several obstacles' pushes add.

use nalgebra::{Rotation2, Vector2};

use crate::path::{FREE_NODES, NODE_COUNT, Path, node_y};
use crate::personality::WalkingSide;
use crate::scene::{GOAL_Y_M, Obstacle, Point, Scene, WALL_X_M};

/// The model's parameters, named after Helbing & Molnár (1995).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SfmParams {
    /// Desired speed `v0`, m/s.
    pub desired_speed_mps: f64,
    /// Relaxation time `τ`, s.
    pub relaxation_time_s: f64,
    /// Repulsion strength `U0`, m²/s².
    pub repulsion_strength_m2ps2: f64,
    /// Repulsion range `R`, m.
    pub repulsion_range_m: f64,
    /// Speed cap as a multiple of `v0`.
    pub max_speed_factor: f64,
    /// Integration step, s.
    pub dt_s: f64,
    /// Stop when this close to G, m.
    pub goal_radius_m: f64,
    /// Stop at `y ≥` this (the goal line less the goal radius), m.
    pub goal_line_y_m: f64,
    /// Give up at this time, s.
    pub max_time_s: f64,
    /// A head-on obstacle push within this angle of straight against the
    /// desired direction counts as a balance, degrees.
    pub head_on_tolerance_deg: f64,
    /// How far such a push is turned towards the preferred side, degrees.
    pub head_on_turn_deg: f64,
}

impl Default for SfmParams {
    fn default() -> Self {
        SfmParams {
            desired_speed_mps: 1.34,
            relaxation_time_s: 0.5,
            repulsion_strength_m2ps2: 10.0,
            repulsion_range_m: 0.2,
            max_speed_factor: 1.3,
            dt_s: 0.05,
            goal_radius_m: 0.25,
            goal_line_y_m: GOAL_Y_M - 0.25,
            max_time_s: 60.0,
            head_on_tolerance_deg: 1.0,
            head_on_turn_deg: 5.0,
        }
    }
}

/// What the simulation produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SfmOutcome {
    /// Positions and time stamps, from `(S, 0)`, one per step.
    pub trajectory: Vec<(Point, f64)>,
    /// The trajectory resampled onto the 12-point form.
    pub path: Path,
    /// The simulated time at each point of `path`, seconds: 0 at the start,
    /// the crossing of each node line (linear between steps; the end of the
    /// walk for a line never reached), the time the walk stopped at the goal.
    pub path_times_s: [f64; NODE_COUNT],
    /// Whether it stopped at the goal (not at the time limit).
    pub reached_goal: bool,
}

/// The driving force `(v0·ê − v)/τ` towards `goal`.
pub fn driving_force(pos: &Point, vel: &Vector2<f64>, goal: &Point, p: &SfmParams) -> Vector2<f64> {
    let to_goal = goal - pos;
    let dist = to_goal.norm();
    let e = if dist > 0.0 {
        to_goal / dist
    } else {
        Vector2::zeros()
    };
    (e * p.desired_speed_mps - vel) / p.relaxation_time_s
}

/// Exponential repulsion `(U0/R)·exp(−dist/R)` along `normal`.
fn repulsion(dist_m: f64, normal: Vector2<f64>, p: &SfmParams) -> Vector2<f64> {
    normal
        * (p.repulsion_strength_m2ps2 / p.repulsion_range_m * (-dist_m / p.repulsion_range_m).exp())
}

/// The push of both walls, along their inward normals.
pub fn wall_force(pos: &Point, p: &SfmParams) -> Vector2<f64> {
    repulsion(pos.x + WALL_X_M, Vector2::new(1.0, 0.0), p)
        + repulsion(WALL_X_M - pos.x, Vector2::new(-1.0, 0.0), p)
}

/// The obstacle's push, from its edge, along the outward normal. A push within
/// `head_on_tolerance_deg` of straight against `desired` is turned
/// `head_on_turn_deg` towards the preferred side, so the walker does not stall
/// in front of the obstacle.
pub fn obstacle_force(
    pos: &Point,
    desired: &Vector2<f64>,
    o: &Obstacle,
    side: WalkingSide,
    p: &SfmParams,
) -> Vector2<f64> {
    let away = pos - o.center;
    let centre_dist = away.norm();
    let normal = if centre_dist > 0.0 {
        away / centre_dist
    } else {
        // At the very centre: push straight back against the desired direction.
        -desired.try_normalize(0.0).unwrap_or(Vector2::new(0.0, 1.0))
    };
    let mut f = repulsion(centre_dist - o.radius_m, normal, p);
    if let Some(e) = desired.try_normalize(1e-12) {
        let against = (-e).dot(&normal).clamp(-1.0, 1.0).acos().to_degrees();
        if against < p.head_on_tolerance_deg {
            // Keep left = pass with the obstacle on the right = drift towards -x.
            let sign = match side {
                WalkingSide::Left => -1.0,
                WalkingSide::Right => 1.0,
            };
            let turn = p.head_on_turn_deg.to_radians();
            let a = Rotation2::new(turn) * f;
            let b = Rotation2::new(-turn) * f;
            f = if a.x * sign >= b.x * sign { a } else { b };
        }
    }
    f
}

/// Runs the SFM from S to G in `scene`.
pub fn simulate(scene: &Scene, side: WalkingSide, p: &SfmParams) -> SfmOutcome {
    let goal = scene.goal();
    let mut pos = scene.start();
    let mut vel = Vector2::zeros();
    let max_speed = p.max_speed_factor * p.desired_speed_mps;
    let max_steps = (p.max_time_s / p.dt_s).round() as usize;
    let mut trajectory = Vec::with_capacity(400);
    trajectory.push((pos, 0.0));
    let mut reached_goal = false;
    for step in 1..=max_steps {
        let to_goal = goal - pos;
        let mut a = driving_force(&pos, &vel, &goal, p) + wall_force(&pos, p);
        // Each obstacle pushes on its own and the pushes add (docs/model.md §1.4); the
        // head-on tie-break applies to each.
        // A moving obstacle pushes from where it is at the step's start
        // (docs/model.md §13); the walker knows no velocity.
        let now = scene.clock().depart_s + (step - 1) as f64 * p.dt_s;
        for o in scene.obstacles() {
            let here = Obstacle {
                center: o.center_at(now),
                ..*o
            };
            a += obstacle_force(&pos, &to_goal, &here, side, p);
        }
        vel += a * p.dt_s;
        let speed = vel.norm();
        if speed > max_speed {
            vel *= max_speed / speed;
        }
        pos += vel * p.dt_s;
        trajectory.push((pos, step as f64 * p.dt_s));
        if (goal - pos).norm() <= p.goal_radius_m || pos.y >= p.goal_line_y_m {
            reached_goal = true;
            break;
        }
    }
    let (path, path_times_s) = resample(scene, &trajectory);
    SfmOutcome {
        trajectory,
        path,
        path_times_s,
        reached_goal,
    }
}

/// `x` and time where the trajectory first crosses each node line (linear
/// between steps); a line it never reaches takes the last position's `x` and
/// the last time. The goal's time is the time the walk stopped.
fn resample(scene: &Scene, trajectory: &[(Point, f64)]) -> (Path, [f64; NODE_COUNT]) {
    let mut u = [0.0; FREE_NODES];
    let mut times = [0.0; NODE_COUNT];
    let (last, end_s) = trajectory.last().copied().unwrap_or((scene.start(), 0.0));
    for (k, slot) in u.iter_mut().enumerate() {
        let y = node_y(k + 1);
        let (mut x, mut t_s) = (last.x, end_s);
        for w in trajectory.windows(2) {
            let ((a, ta), (b, tb)) = (w[0], w[1]);
            if a.y < y && b.y >= y {
                let f = (y - a.y) / (b.y - a.y);
                x = a.x + f * (b.x - a.x);
                t_s = ta + f * (tb - ta);
                break;
            }
        }
        *slot = x.clamp(-WALL_X_M, WALL_X_M);
        times[k + 1] = t_s;
    }
    times[NODE_COUNT - 1] = end_s;
    let path = Path::from_free_nodes(scene, &u).expect("clamped into the corridor");
    (path, times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_moving_obstacle_pushes_from_where_it_is_at_each_step() {
        use crate::scene::Clock;
        let p = SfmParams::default();
        // Crossing y = 0 from the right at 1.5 m/s, its centre on the
        // straight line x = -1 when a 1.34 m/s walker gets to y = 0 (8.96 s).
        let meet = 12.0 / 1.34;
        let crossing = Obstacle::moving(-1.0 + 1.5 * meet, 0.0, 1.0, 0.9, -1.5, 0.0).unwrap();
        let scene = Scene::timed(
            -1.0,
            -1.0,
            &[crossing],
            Clock::default(),
            "/obstacles",
            true,
        )
        .unwrap();
        let out = simulate(&scene, WalkingSide::Left, &p);
        assert!(out.reached_goal);
        // Scored against where the obstacle is at each step: the walker
        // is pushed, and never closer than 0.3 m to its edge.
        let nearest = out
            .trajectory
            .iter()
            .map(|(pos, t)| (pos - crossing.center_at(*t)).norm() - 1.0)
            .fold(f64::INFINITY, f64::min);
        assert!(nearest > 0.3, "{nearest}");
        let straight = simulate(&Scene::new(-1.0, -1.0, &[]).unwrap(), WalkingSide::Left, &p);
        let shift = out
            .path
            .free_nodes()
            .iter()
            .zip(straight.path.free_nodes())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            shift > 0.1,
            "the crossing obstacle moved the walker by {shift} m"
        );
        // Frozen where it is at clock 0 (6.2 m to the right), it is no
        // obstacle to the walker at all.
        let frozen = Obstacle::new(5.0, 0.0, 1.0, 0.9).unwrap();
        let far = simulate(
            &Scene::new(-1.0, -1.0, &[frozen]).unwrap(),
            WalkingSide::Left,
            &p,
        );
        assert_ne!(far.path, out.path);
        // A zero velocity is the still obstacle, bit for bit.
        let still = Obstacle::new(-1.2, 0.0, 1.0, 0.8).unwrap();
        let zero = Obstacle::moving(-1.2, 0.0, 1.0, 0.8, 0.0, 0.0).unwrap();
        let later = Clock {
            depart_s: 100.0,
            ..Clock::default()
        };
        let a = simulate(
            &Scene::new(-1.0, -2.0, &[still]).unwrap(),
            WalkingSide::Left,
            &p,
        );
        let b = simulate(
            &Scene::timed(-1.0, -2.0, &[zero], later, "/obstacles", true).unwrap(),
            WalkingSide::Left,
            &p,
        );
        assert_eq!(a.trajectory, b.trajectory);
    }
}
