//! The 12-point path and its 221 samples (docs/model.md §2–§3).
//!
//! `P_0 = S`, `P_k = (u_k, -12 + 2k)` for `k = 1..10`, `P_11 = G`. Samples are
//! computed by index, never from `y`, so `s_{20k} = P_k` exactly and every
//! implementation of docs/model.md §3 gets the same bits.

use crate::error::{ValidationError, check_range};
use crate::scene::{Clock, GOAL_Y_M, Point, START_Y_M, Scene, WALL_X_M};

/// Points on a path: start, ten nodes, goal.
pub const NODE_COUNT: usize = 12;
/// Free nodes `u_1..u_10`.
pub const FREE_NODES: usize = 10;
/// Segments `p_0..p_10`.
pub const SEGMENT_COUNT: usize = 11;
/// Along-corridor distance between node lines, metres.
pub const NODE_SPACING_M: f64 = 2.0;
/// Samples per segment (20, as in the authors' Unity code).
pub const SAMPLES_PER_SEGMENT: usize = 20;
/// `N`: the last sample index; there are `N + 1 = 221` samples.
pub const N: usize = SEGMENT_COUNT * SAMPLES_PER_SEGMENT;
pub const SAMPLE_COUNT: usize = N + 1;

/// `y` of node line `k` (`k = 0..=11`; `k = 11` is the goal line).
pub fn node_y(k: usize) -> f64 {
    if k >= NODE_COUNT - 1 {
        GOAL_Y_M
    } else {
        START_Y_M + NODE_SPACING_M * k as f64
    }
}

/// A validated path for a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Path {
    nodes: [Point; NODE_COUNT],
}

impl Path {
    /// A path from the ten free node positions `u_1..u_10` (metres). Pointers in
    /// errors are `/path/k/x`.
    pub fn from_free_nodes(scene: &Scene, u: &[f64; FREE_NODES]) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        for (i, &x) in u.iter().enumerate() {
            check_range(
                &mut e,
                &format!("/path/{}/x", i + 1),
                x,
                -WALL_X_M,
                WALL_X_M,
                "metres across the corridor: nodes must lie in the corridor",
            );
        }
        e.into_result(Self::from_free_nodes_unchecked(scene, u))
    }

    /// As [`Path::from_free_nodes`] for positions already known to lie in
    /// `[-5, 5]` (clamped outputs of a planner).
    pub(crate) fn from_free_nodes_unchecked(scene: &Scene, u: &[f64; FREE_NODES]) -> Self {
        let mut nodes = [Point::origin(); NODE_COUNT];
        nodes[0] = scene.start();
        for (k, &x) in u.iter().enumerate() {
            nodes[k + 1] = Point::new(x, node_y(k + 1));
        }
        nodes[NODE_COUNT - 1] = scene.goal();
        Path { nodes }
    }

    /// A path given as 12 points, as a client sends it to `/v1/evaluate`: the
    /// first must be the start, the last the goal, point `k` on node line
    /// `y = -12 + 2k`, all inside the corridor.
    pub fn from_points(scene: &Scene, points: &[(f64, f64)]) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        if points.len() != NODE_COUNT {
            e.push(
                "/path",
                format!(
                    "must have exactly {NODE_COUNT} points (start, ten nodes on y = -10, -8, …, 8, goal); got {}",
                    points.len()
                ),
            );
            return Err(e);
        }
        const TOL: f64 = 1e-9;
        let mut u = [0.0; FREE_NODES];
        for (k, &(x, y)) in points.iter().enumerate() {
            let want_y = node_y(k);
            if !y.is_finite() {
                e.push(format!("/path/{k}/y"), "must be a finite number");
            } else if (y - want_y).abs() > TOL {
                e.push(
                    format!("/path/{k}/y"),
                    format!("point {k} must lie on its node line y = {want_y}; got {y}"),
                );
            }
            if k == 0 || k == NODE_COUNT - 1 {
                let (end, want) = if k == 0 {
                    ("start", scene.start())
                } else {
                    ("goal", scene.goal())
                };
                if !x.is_finite() || (x - want.x).abs() > TOL {
                    e.push(
                        format!("/path/{k}/x"),
                        format!("the path must begin at the start and end at the goal: point {k} must be the {end}, x = {}; got {x}", want.x),
                    );
                }
            } else {
                check_range(
                    &mut e,
                    &format!("/path/{k}/x"),
                    x,
                    -WALL_X_M,
                    WALL_X_M,
                    "metres across the corridor: nodes must lie in the corridor",
                );
                u[k - 1] = x;
            }
        }
        e.into_result(Self::from_free_nodes_unchecked(scene, &u))
    }

    /// The straight line from S to G, resampled onto the node lines.
    pub fn straight(scene: &Scene) -> Self {
        Self::from_free_nodes_unchecked(scene, &straight_free_nodes(scene))
    }

    pub fn nodes(&self) -> &[Point; NODE_COUNT] {
        &self.nodes
    }

    /// `u_1..u_10`.
    pub fn free_nodes(&self) -> [f64; FREE_NODES] {
        std::array::from_fn(|k| self.nodes[k + 1].x)
    }

    /// The path mirrored `x → -x`.
    pub fn mirrored(&self) -> Self {
        Path {
            nodes: self.nodes.map(|p| Point::new(-p.x, p.y)),
        }
    }

    /// Sample `j` (docs/model.md §3): `P_i + t·p_i` with `i = ⌊j/20⌋`, `t = (j mod 20)/20`;
    /// `s_N = G`.
    pub fn sample(&self, j: usize) -> Point {
        sample_of(&self.nodes, j)
    }

    /// All `N + 1` samples.
    pub fn samples(&self) -> [Point; SAMPLE_COUNT] {
        std::array::from_fn(|j| self.sample(j))
    }
}

/// Sample `j` of a 12-point polyline, exactly as docs/model.md §3 prescribes.
#[inline]
pub(crate) fn sample_of(nodes: &[Point; NODE_COUNT], j: usize) -> Point {
    if j >= N {
        return nodes[NODE_COUNT - 1];
    }
    let i = j / SAMPLES_PER_SEGMENT;
    let t = (j % SAMPLES_PER_SEGMENT) as f64 / SAMPLES_PER_SEGMENT as f64;
    let p = nodes[i + 1] - nodes[i];
    nodes[i] + p * t
}

/// When the walker on a 12-point polyline reaches its samples (docs/model.md
/// §13), sample by sample: with `L_i = ‖p_i‖` and `C_i` the length before
/// segment `i`, sample `j = 20i + k` at `τ0 + (C_i + (k/20)·L_i) / v`, the
/// goal sample at `τ0 + C_11 / v`.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    clock: Clock,
    /// `C_0..C_11`.
    before: [f64; NODE_COUNT],
    /// `L_0..L_10`.
    length: [f64; SEGMENT_COUNT],
    /// The clock time of each segment's first sample (`j = 20i`), and of the
    /// goal sample.
    start: [f64; NODE_COUNT],
}

impl Timing {
    /// The timing of `nodes` walked on `clock`.
    pub fn of(nodes: &[Point; NODE_COUNT], clock: Clock) -> Self {
        let mut before = [0.0; NODE_COUNT];
        let mut length = [0.0; SEGMENT_COUNT];
        for i in 0..SEGMENT_COUNT {
            length[i] = (nodes[i + 1] - nodes[i]).norm();
            before[i + 1] = before[i] + length[i];
        }
        // `(C_i + 0·L_i) / v` is `C_i / v` bit for bit.
        let start = before.map(|c| clock.depart_s + c / clock.speed_mps);
        Timing {
            clock,
            before,
            length,
            start,
        }
    }

    /// The clock time of sample `j`.
    #[inline]
    pub fn at(&self, j: usize) -> f64 {
        let c = &self.clock;
        if j >= N {
            return self.start[SEGMENT_COUNT];
        }
        let (i, k) = (j / SAMPLES_PER_SEGMENT, j % SAMPLES_PER_SEGMENT);
        if k == 0 {
            return self.start[i];
        }
        let f = k as f64 / SAMPLES_PER_SEGMENT as f64;
        c.depart_s + (self.before[i] + f * self.length[i]) / c.speed_mps
    }

    /// The clock time of segment `i`'s first sample (`at(20·i)`).
    #[inline]
    pub fn segment_start(&self, i: usize) -> f64 {
        self.start[i]
    }

    /// `L_i`, the length of segment `i`.
    #[inline]
    pub fn length(&self, i: usize) -> f64 {
        self.length[i]
    }

    /// The clock the path is walked on.
    pub fn clock(&self) -> Clock {
        self.clock
    }
}

/// The node positions of the straight line S→G: `x_s + (x_g - x_s)·k/11`.
pub fn straight_free_nodes(scene: &Scene) -> [f64; FREE_NODES] {
    let (xs, xg) = (scene.start().x, scene.goal().x);
    std::array::from_fn(|k| {
        let y = node_y(k + 1);
        xs + (xg - xs) * (y - START_Y_M) / (GOAL_Y_M - START_Y_M)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        Scene::new(-1.0, 2.0, &[]).unwrap()
    }

    #[test]
    fn sample_times_follow_the_formula_of_section_13_bit_for_bit() {
        let clock = Clock {
            depart_s: 37.25,
            speed_mps: 1.3,
        };
        let u = [0.3, -1.7, 2.2, 4.9, -4.4, 0.0, 1.1, -0.6, 3.3, -2.8];
        let scene = Scene::new(-1.0, 2.0, &[]).unwrap();
        let nodes = *Path::from_free_nodes(&scene, &u).unwrap().nodes();
        let timing = Timing::of(&nodes, clock);
        let mut before = 0.0;
        for i in 0..SEGMENT_COUNT {
            let length = (nodes[i + 1] - nodes[i]).norm();
            for k in 0..SAMPLES_PER_SEGMENT {
                let f = k as f64 / SAMPLES_PER_SEGMENT as f64;
                let literal = clock.depart_s + (before + f * length) / clock.speed_mps;
                assert_eq!(
                    timing.at(i * SAMPLES_PER_SEGMENT + k).to_bits(),
                    literal.to_bits()
                );
            }
            assert_eq!(timing.segment_start(i), timing.at(i * SAMPLES_PER_SEGMENT));
            assert_eq!(timing.length(i), length);
            before += length;
        }
        let goal = clock.depart_s + before / clock.speed_mps;
        assert_eq!(timing.at(N).to_bits(), goal.to_bits());
    }

    #[test]
    fn every_twentieth_sample_is_exactly_a_node() {
        let u = [0.3, -1.7, 2.2, 4.9, -5.0, 0.0, 1.1, 1.2, -0.4, 3.3];
        let path = Path::from_free_nodes(&scene(), &u).unwrap();
        for k in 0..NODE_COUNT {
            assert_eq!(path.sample(k * SAMPLES_PER_SEGMENT), path.nodes()[k]);
        }
        assert_eq!(path.samples().len(), 221);
    }

    #[test]
    fn samples_step_a_tenth_of_a_metre_along_the_corridor() {
        let path = Path::straight(&scene());
        for (j, s) in path.samples().iter().enumerate() {
            assert!((s.y - (-12.0 + 0.1 * j as f64)).abs() < 1e-12);
        }
    }

    #[test]
    fn a_node_outside_the_corridor_is_rejected_by_index() {
        let mut u = [0.0; 10];
        u[3] = 5.5;
        let err = Path::from_free_nodes(&scene(), &u).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/path/4/x");
    }

    #[test]
    fn points_off_their_node_lines_or_not_ending_at_the_goal_are_rejected() {
        let mut pts: Vec<(f64, f64)> = (0..12).map(|k| (0.0, node_y(k))).collect();
        pts[0].0 = -1.0;
        pts[11].0 = 1.0; // goal is at 2.0
        pts[5].1 = -1.0;
        let err = Path::from_points(&scene(), &pts).unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(pointers, ["/path/5/y", "/path/11/x"]);
    }
}
