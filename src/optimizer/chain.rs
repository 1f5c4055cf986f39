//! The chain form of the reward: docs/model.md §4 written as a sum of
//! segment terms (R1, R3 and the samples of R4–R6 on one segment, two
//! neighbouring nodes) and turn terms (R2, three neighbouring nodes), weighted.
//!
//! This is what the optimiser's searches score paths with, and what makes the
//! dynamic programme (`dp.rs`) possible. Its samples are bit-identical to
//! docs/model.md §3; only the order of the sums differs from
//! [`total_reward`](crate::reward::total_reward), which the optimiser's
//! answer is recomputed with.

use crate::path::{
    FREE_NODES, NODE_COUNT, NODE_SPACING_M, SAMPLES_PER_SEGMENT, SEGMENT_COUNT, node_y,
};
use crate::personality::{Personality, WalkingSide, Weights};
use crate::reward::{
    BOUNDARY_X_M, DIRECTION_CHANGE_DEG, OUTSIDE_OBSTACLE_REWARD, counting_obstacles,
    segment_heaviside_counts,
};
use crate::scene::{MAX_OBSTACLES, Obstacle, Scene};

use super::mover::Mover;
use super::rows::{ceil, delta_sum, floor, rows_inside};

/// One still obstacle that can change the reward, as the chain uses it
/// (a moving one is a [`Mover`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct ChainObstacle {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) r: f64,
    pub(super) r2: f64,
    pub(super) d2: f64,
    /// Per segment, the rows (sample offsets `first..=last`) that can come
    /// within the radius in `y`; `None` where the obstacle cannot reach the
    /// segment (its R6 terms there are the constant `0.01·d²` each).
    pub(super) rows: [Option<(usize, usize)>; SEGMENT_COUNT],
}

/// The still obstacles that can reach one segment, as indices into
/// [`Chain::obstacles`] (held in place: a chain is built for every query
/// the policy climbs).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Near {
    len: usize,
    k: [usize; MAX_OBSTACLES],
}

impl Near {
    pub(super) fn as_slice(&self) -> &[usize] {
        &self.k[..self.len]
    }
}

/// The reward of docs/model.md §4 as a chain of segment and turn terms, weighted.
pub(super) struct Chain {
    pub(super) start_x: f64,
    pub(super) goal_x: f64,
    /// The weights `κ1..κ6`.
    pub(super) w: Weights,
    side: WalkingSide,
    /// Each still obstacle that can change the reward
    /// ([`counting_obstacles`]); the others add exactly 0.
    pub(super) obstacles: Vec<ChainObstacle>,
    /// Each moving obstacle that can change the reward: its terms depend on
    /// the length walked before a segment, so they are kept apart from the
    /// still terms ([`Chain::segment`]) and added by [`Chain::mover_terms`].
    pub(super) movers: Vec<Mover>,
    /// Per segment, the still obstacles (indices into `obstacles`) that can
    /// reach it; every other still obstacle adds a constant there.
    pub(super) near: [Near; SEGMENT_COUNT],
    /// Per segment, the weighted R6 terms of the still obstacles that cannot
    /// reach it.
    pub(super) far_constant: [f64; SEGMENT_COUNT],
    /// Terms that no node moves: `κ1·b` and the last sample `s_N = G` (its
    /// still obstacles' terms; the movers' depend on when it is reached).
    pub(super) constant: f64,
    /// `cos²(30°)` for the sqrt-free angle test.
    cos2_limit: f64,
    /// Segment terms computed so far (the work an `Optimum` reports).
    pub(super) segment_evaluations: std::cell::Cell<usize>,
}

/// The longest a segment can be, `√(10² + 2²)` m.
pub(super) const LONGEST_SEGMENT_M: f64 = 10.198_039_027_185_569;

impl ChainObstacle {
    /// The still obstacle `o` as the chain sees it.
    fn new(o: &Obstacle) -> Self {
        let r = o.radius_m;
        ChainObstacle {
            x: o.center.x,
            y: o.center.y,
            r,
            r2: r * r,
            d2: o.danger * o.danger,
            rows: std::array::from_fn(|i| Chain::obstacle_rows(i, o.center.y, r)),
        }
    }

    /// The `x` outside which no sample of a segment can be inside the
    /// obstacle (its disc, with 1 µm to spare).
    pub(super) fn x_band(&self) -> (f64, f64) {
        (self.x - self.r - 1e-6, self.x + self.r + 1e-6)
    }
}

/// The length of a segment whose nodes are `dx` apart across the corridor.
#[inline]
pub(super) fn segment_length(dx: f64) -> f64 {
    (dx * dx + NODE_SPACING_M * NODE_SPACING_M).sqrt()
}

impl Chain {
    /// The chain of `scene`'s reward for `p`.
    pub(super) fn new(scene: &Scene, p: &Personality) -> Self {
        let w = p.weights;
        let (mut obstacles, mut movers) = (Vec::new(), Vec::new());
        for o in counting_obstacles(scene, w.obstacle) {
            if o.is_moving() {
                movers.push(Mover::new(o, scene.clock()));
            } else {
                obstacles.push(ChainObstacle::new(o));
            }
        }
        let near: [Near; SEGMENT_COUNT] = std::array::from_fn(|i| {
            let mut near = Near::default();
            for (k, o) in obstacles.iter().enumerate() {
                if o.rows[i].is_some() {
                    near.k[near.len] = k;
                    near.len += 1;
                }
            }
            near
        });
        let far_constant = std::array::from_fn(|i| {
            let far: f64 = obstacles
                .iter()
                .filter(|o| o.rows[i].is_none())
                .map(|o| SAMPLES_PER_SEGMENT as f64 * OUTSIDE_OBSTACLE_REWARD * o.d2)
                .sum();
            w.obstacle * far
        });
        let mut chain = Chain {
            start_x: scene.start().x,
            goal_x: scene.goal().x,
            w,
            side: p.walking_side,
            obstacles,
            movers,
            near,
            far_constant,
            constant: 0.0,
            cos2_limit: DIRECTION_CHANGE_DEG.to_radians().cos().powi(2),
            segment_evaluations: std::cell::Cell::new(0),
        };
        let g = scene.goal();
        chain.constant = w.shortest_path * p.bias + chain.sample_value(g.x, g.y);
        chain
    }

    /// Weighted R4, R5, R6 terms of one sample.
    #[inline]
    fn sample_value(&self, x: f64, y: f64) -> f64 {
        let wrong = match self.side {
            WalkingSide::Left => x >= 0.0,
            WalkingSide::Right => -x >= 0.0,
        };
        let mut v = 0.0;
        if wrong {
            v -= self.w.walking_side;
        }
        if x.abs() - BOUNDARY_X_M >= 0.0 {
            v -= self.w.boundary;
        }
        for o in &self.obstacles {
            let (dx, dy) = (x - o.x, y - o.y);
            let delta = dx * dx + dy * dy - o.r2;
            if delta < 0.0 {
                v += self.w.obstacle * (delta / o.r2 * o.d2);
            } else if delta > 0.0 {
                v += self.w.obstacle * (OUTSIDE_OBSTACLE_REWARD * o.d2);
            }
        }
        v
    }

    /// Segment `i` from `x = a` to `x = b`: R1 and R3 of it and R4–R6 of its
    /// samples `20i..20i+19`, computed exactly as docs/model.md §3 places them.
    #[inline]
    pub(super) fn segment(&self, i: usize, a: f64, b: f64) -> f64 {
        self.segment_base(a, b) + self.segment_obstacle(i, a, b)
    }

    /// The part of [`Chain::segment`] that does not depend on `i` (every
    /// segment spans `Δy = 2`): R1, R3, and R4–R5 of the samples.
    #[inline]
    pub(super) fn segment_base(&self, a: f64, b: f64) -> f64 {
        self.segment_evaluations
            .set(self.segment_evaluations.get() + 1);
        let dx = b - a;
        let dy = NODE_SPACING_M;
        let v = -self.w.shortest_path * (dx * dx + dy * dy) - self.w.parallel * dx.abs();
        // The sample terms, counted without visiting every sample: a sample's
        // x is monotone in its index, so each Heaviside count is found by
        // bisection on the exact sample formula of docs/model.md §3.
        let (wrong, boundary) = segment_heaviside_counts(a, dx, self.side);
        v - (self.w.walking_side * wrong as f64 + self.w.boundary * boundary as f64)
    }

    /// The rows (sample offsets in segment `i`) that can come within an
    /// obstacle at `y = o_y` of radius `r` in `y`.
    fn obstacle_rows(i: usize, oy: f64, r: f64) -> Option<(usize, usize)> {
        let (y0, n) = (node_y(i), SAMPLES_PER_SEGMENT as f64);
        let first = (floor((oy - r - y0) / NODE_SPACING_M * n) - 1.0).max(0.0);
        let last = (ceil((oy + r - y0) / NODE_SPACING_M * n) + 1.0).min(n - 1.0);
        (first <= last).then_some((first as usize, last as usize))
    }

    /// The R6 terms of segment `i`'s samples, weighted, summed over the
    /// obstacles: those that cannot reach the segment add their constant,
    /// the others are computed only on the rows where the segment can enter
    /// them.
    #[inline]
    fn segment_obstacle(&self, i: usize, a: f64, b: f64) -> f64 {
        let mut total = 0.0;
        for &k in self.near[i].as_slice() {
            total += Self::one_obstacle(i, a, b, &self.obstacles[k]);
        }
        self.far_constant[i] + self.w.obstacle * total
    }

    /// The R6 terms of segment `i`'s samples for one obstacle, unweighted.
    ///
    /// The samples' `δ(τ) = ‖(a + dx·τ, y_i + 2τ) - o‖² - r²` is a quadratic
    /// in `τ = t/20` with positive leading coefficient, so the rows where it
    /// falls below a margin `m` form one interval, found from its roots.
    /// Rows outside that interval (widened by one row for rounding) have
    /// `δ ≥ m > 0` and add `0.01·d²`; the rows inside are computed exactly.
    #[inline]
    fn one_obstacle(i: usize, a: f64, b: f64, o: &ChainObstacle) -> f64 {
        const MARGIN_M2: f64 = 1e-9;
        let n = SAMPLES_PER_SEGMENT;
        let outside = OUTSIDE_OBSTACLE_REWARD * o.d2;
        let all_outside = n as f64 * outside;
        let Some((first, last)) = o.rows[i] else {
            return all_outside;
        };
        // The samples of rows `first..=last` lie between these x (the
        // segment is straight): none can enter if they all miss the
        // obstacle's x-range.
        let (dx, y0) = (b - a, node_y(i));
        let (xf, xl) = (
            a + dx * (first as f64 / n as f64),
            a + dx * (last as f64 / n as f64),
        );
        let (lo, hi) = if xf < xl { (xf, xl) } else { (xl, xf) };
        if lo > o.x + o.r + 1e-9 || hi < o.x - o.r - 1e-9 {
            return all_outside;
        }
        let (p, q) = (a - o.x, y0 - o.y);
        let qa = dx * dx + NODE_SPACING_M * NODE_SPACING_M;
        let qb = 2.0 * (p * dx + NODE_SPACING_M * q);
        let qc = p * p + q * q - o.r2 - MARGIN_M2;
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return all_outside;
        }
        let s = disc.sqrt();
        // Roots in rows: t·n = (-qb ± s)·n / (2·qa).
        let scale = n as f64 * 0.5 / qa;
        let from = floor((-qb - s) * scale) - 1.0;
        let to = ceil((-qb + s) * scale) + 1.0;
        let from = if from > first as f64 {
            from as usize
        } else {
            first
        };
        let to = if to < last as f64 {
            if to < 0.0 {
                return all_outside;
            }
            to as usize
        } else {
            last
        };
        if from > to {
            return all_outside;
        }
        let mut obstacle = (n - (to - from + 1)) as f64 * outside;
        // Rows where δ < -m for certain (inside the inner roots, less one
        // row for rounding) are summed in closed form: Σ δ(t/20) over a run
        // of t is a polynomial in the run's ends.
        let (mut inner_from, mut inner_to) = (to + 1, to);
        let disc_in = disc - 8.0 * qa * MARGIN_M2;
        if disc_in > 0.0 {
            let s_in = disc_in.sqrt();
            let u1 = ceil((-qb - s_in) * scale) + 1.0;
            let u2 = floor((-qb + s_in) * scale) - 1.0;
            let (u1, u2) = (u1.max(from as f64), u2.min(to as f64));
            if u1 <= u2 {
                (inner_from, inner_to) = (u1 as usize, u2 as usize);
                let c0 = p * p + q * q - o.r2;
                let sum = delta_sum(inner_from as f64, inner_to as f64, qa, qb, c0);
                obstacle += sum / o.r2 * o.d2;
            }
        }
        for t in (from..inner_from.min(to + 1)).chain(inner_to.max(from) + 1..=to) {
            let t = t as f64 / n as f64;
            let (ex, ey) = (a + dx * t - o.x, y0 + NODE_SPACING_M * t - o.y);
            let delta = ex * ex + ey * ey - o.r2;
            if delta < 0.0 {
                obstacle += delta / o.r2 * o.d2;
            } else if delta > 0.0 {
                obstacle += outside;
            }
        }
        obstacle
    }

    /// [`Chain::one_obstacle`] for the grids of phase 1, which only pick
    /// the starts of the exact polish: every row strictly between the roots
    /// of `δ(τ) = 0` counts as inside, summed in closed form, without
    /// [`Chain::one_obstacle`]'s exact treatment of the rows next to the
    /// obstacle's edge. It differs from the exact terms only where a sample
    /// lies within rounding (about 1e-15) of an obstacle's edge.
    #[inline]
    pub(super) fn one_obstacle_grid(i: usize, a: f64, b: f64, o: &ChainObstacle) -> f64 {
        let n = SAMPLES_PER_SEGMENT as f64;
        let outside = OUTSIDE_OBSTACLE_REWARD * o.d2;
        let all_outside = n * outside;
        let Some((first, last)) = o.rows[i] else {
            return all_outside;
        };
        let (dx, y0) = (b - a, node_y(i));
        let (p, q, ex, ey) = (a - o.x, y0 - o.y, dx, NODE_SPACING_M);
        let qa = ex * ex + ey * ey;
        let qb = 2.0 * (p * ex + q * ey);
        let c0 = p * p + q * q - o.r2;
        let Some((i1, i2)) = rows_inside(qa, qb, c0, first as f64, last as f64) else {
            return all_outside;
        };
        let sum = delta_sum(i1, i2, qa, qb, c0);
        (n - (i2 - i1 + 1.0)) * outside + sum / o.r2 * o.d2
    }

    /// `-κ2` if the turn at the middle node exceeds 30°, else 0 (R2).
    #[inline]
    pub(super) fn turn(&self, i: usize, a: f64, b: f64, c: f64) -> f64 {
        let d1 = b - a;
        let d2 = c - b;
        let (e1, e2) = (node_y(i + 1) - node_y(i), node_y(i + 2) - node_y(i + 1));
        let dot = d1 * d2 + e1 * e2;
        // angle ≥ 30° ⟺ cos ≤ cos 30°.
        let bent =
            dot <= 0.0 || dot * dot <= self.cos2_limit * (d1 * d1 + e1 * e1) * (d2 * d2 + e2 * e2);
        if bent { -self.w.direction_change } else { 0.0 }
    }

    /// [`Chain::turn`] at node `i + 1` as a function of the first node `a`,
    /// for given `b` and `c`: the same arithmetic, with what does not
    /// depend on `a` done once.
    #[inline]
    pub(super) fn turn_into(&self, i: usize, b: f64, c: f64) -> impl Fn(f64) -> f64 {
        let d2 = c - b;
        let (e1, e2) = (node_y(i + 1) - node_y(i), node_y(i + 2) - node_y(i + 1));
        let second = d2 * d2 + e2 * e2;
        let (cos2, penalty) = (self.cos2_limit, -self.w.direction_change);
        move |a| {
            let d1 = b - a;
            let dot = d1 * d2 + e1 * e2;
            let bent = dot <= 0.0 || dot * dot <= cos2 * (d1 * d1 + e1 * e1) * second;
            if bent { penalty } else { 0.0 }
        }
    }

    pub(super) fn nodes(&self, u: &[f64; FREE_NODES]) -> [f64; NODE_COUNT] {
        std::array::from_fn(|k| match k {
            0 => self.start_x,
            k if k == NODE_COUNT - 1 => self.goal_x,
            k => u[k - 1],
        })
    }

    /// The total reward of `u` (equal to [`total_reward`] up to rounding):
    /// the moving obstacles' terms from the times of `u` itself.
    pub(super) fn value(&self, u: &[f64; FREE_NODES]) -> f64 {
        let x = self.nodes(u);
        let mut v = self.constant;
        for i in 0..SEGMENT_COUNT {
            v += self.segment(i, x[i], x[i + 1]);
        }
        for i in 0..SEGMENT_COUNT - 1 {
            v += self.turn(i, x[i], x[i + 1], x[i + 2]);
        }
        if !self.movers.is_empty() {
            let mut walked = 0.0;
            for i in 0..SEGMENT_COUNT {
                let length = segment_length(x[i + 1] - x[i]);
                v += self.mover_terms(i, x[i], x[i + 1], walked, length, false);
                walked += length;
            }
            v += self.goal_mover_terms(walked);
        }
        v
    }

    /// The moving obstacles' R6 terms of segment `i` from `x = a` to
    /// `x = b` (of length `length_m`), begun after `before_m` metres,
    /// weighted; `grid` takes [`Mover::segment_terms_grid`]'s closed form.
    #[inline]
    pub(super) fn mover_terms(
        &self,
        i: usize,
        a: f64,
        b: f64,
        before_m: f64,
        length_m: f64,
        grid: bool,
    ) -> f64 {
        let mut total = 0.0;
        for m in &self.movers {
            total += if grid {
                m.segment_terms_grid(i, a, b, before_m, length_m)
            } else {
                m.segment_terms(i, a, b, before_m, length_m)
            };
        }
        self.w.obstacle * total
    }

    /// The moving obstacles' weighted R6 terms of the goal sample, reached
    /// after `walked_m` metres.
    #[inline]
    pub(super) fn goal_mover_terms(&self, walked_m: f64) -> f64 {
        let mut total = 0.0;
        for m in &self.movers {
            total += m.point_term(self.goal_x, crate::scene::GOAL_Y_M, m.time_after(walked_m));
        }
        self.w.obstacle * total
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::optimizer::tests::scenes;
    use crate::personality::Preset;
    use crate::reward::total_reward;

    #[test]
    fn a_turn_as_a_function_of_its_first_node_is_the_turn_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let chain = Chain::new(&scenes()[1], &Preset::Hurried.personality());
        let mut bent = 0;
        for _ in 0..2000 {
            let i = rng.random_range(0..SEGMENT_COUNT - 1);
            let [a, b, c]: [f64; 3] = std::array::from_fn(|_| rng.random_range(-5.0..=5.0));
            let turn = chain.turn(i, a, b, c);
            assert_eq!(chain.turn_into(i, b, c)(a).to_bits(), turn.to_bits());
            bent += usize::from(turn != 0.0);
        }
        assert!(bent > 100 && bent < 1900, "{bent} of 2000 bent");
    }

    #[test]
    fn the_chain_form_equals_the_total_reward() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for scene in scenes() {
            for preset in Preset::ALL {
                let p = preset.personality();
                let chain = Chain::new(&scene, &p);
                for _ in 0..50 {
                    let u: [f64; FREE_NODES] = std::array::from_fn(|_| {
                        if rng.random_bool(0.2) {
                            [0.0, 4.5, -4.5, 5.0, -5.0][rng.random_range(0..5)]
                        } else {
                            rng.random_range(-5.0..=5.0)
                        }
                    });
                    let (a, b) = (chain.value(&u), total_reward(&scene, &p, &u));
                    assert!((a - b).abs() < 1e-12, "{a} vs {b}");
                }
            }
        }
    }
}
