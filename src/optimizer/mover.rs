//! A moving obstacle as the chain sees it: its R6 terms on one segment,
//! scored against where it is at each sample's time (docs/model.md §13).
//!
//! A segment's samples are reached at `τ0 + (C + f·L)/v`, where `C` is the
//! length walked before the segment and `L` its own length, so a segment's
//! terms depend on the path before it only through `C`. The chain takes `C`
//! from the path itself ([`super::chain::Chain::value`]); the dynamic
//! programme carries it along as a label of each state, the length walked by
//! that state's best prefix (`dp/time.rs`).
//!
//! On one segment the sample and the centre both move linearly in `f`, so the
//! squared distance `δ(f) + r²` is a quadratic in `f`, and the rows inside
//! the disc form one interval, found from its roots as for a still obstacle.

use super::rows::{ceil, delta_sum, floor, rows_inside};
use crate::path::{NODE_SPACING_M, SAMPLES_PER_SEGMENT, node_y};
use crate::reward::OUTSIDE_OBSTACLE_REWARD;
use crate::scene::{Clock, Obstacle};

/// A moving obstacle that can change the reward, with the walker's clock.
#[derive(Debug, Clone, Copy)]
pub(super) struct Mover {
    /// Its centre at clock time 0.
    origin: (f64, f64),
    /// Its velocity, m/s.
    velocity: (f64, f64),
    /// How far it moves per metre walked, `w / v`.
    drift: (f64, f64),
    /// Radius, metres, and its square.
    r: f64,
    r2: f64,
    /// Danger squared.
    d2: f64,
    clock: Clock,
}

/// The offset of segment `i`'s sample at row fraction `τ` from the centre,
/// `(p + ex·τ, q + ey·τ)`, for a segment from `a` of run `dx` and length `L`
/// begun after `C` metres.
struct Relative {
    p: f64,
    q: f64,
    ex: f64,
    ey: f64,
}

impl Mover {
    /// `o` walked past on `clock`.
    pub(super) fn new(o: &Obstacle, clock: Clock) -> Self {
        let v = clock.speed_mps;
        let r = o.radius_m;
        Mover {
            origin: (o.center.x, o.center.y),
            velocity: (o.velocity.x, o.velocity.y),
            drift: (o.velocity.x / v, o.velocity.y / v),
            r,
            r2: r * r,
            d2: o.danger * o.danger,
            clock,
        }
    }

    /// The clock time after `walked_m` metres of the path.
    #[inline]
    pub(super) fn time_after(&self, walked_m: f64) -> f64 {
        self.clock.depart_s + walked_m / self.clock.speed_mps
    }

    /// Its centre at clock time `t`.
    #[inline]
    pub(super) fn centre_at(&self, t: f64) -> (f64, f64) {
        (
            self.origin.0 + t * self.velocity.0,
            self.origin.1 + t * self.velocity.1,
        )
    }

    /// Whether it can come within its radius of segment `i`'s band of `y`
    /// while the segment is walked, when the segment begins after between
    /// `lo_m` and `hi_m` metres (and lasts at most `longest_m`).
    pub(super) fn may_reach_rows(&self, i: usize, lo_m: f64, hi_m: f64, longest_m: f64) -> bool {
        let y_from = self.centre_at(self.time_after(lo_m)).1;
        let y_to = self.centre_at(self.time_after(hi_m + longest_m)).1;
        let (y0, y1) = (node_y(i), node_y(i + 1));
        y_from.max(y_to) + self.r + 1e-6 >= y0 && y_from.min(y_to) - self.r - 1e-6 <= y1
    }

    /// The range of `x` outside which no sample of a segment begun after
    /// between `lo_m` and `hi_m` metres (and lasting at most `longest_m`)
    /// can be inside it, with 1 µm to spare.
    pub(super) fn x_band(&self, lo_m: f64, hi_m: f64, longest_m: f64) -> (f64, f64) {
        let x_from = self.centre_at(self.time_after(lo_m)).0;
        let x_to = self.centre_at(self.time_after(hi_m + longest_m)).0;
        (
            x_from.min(x_to) - self.r - 1e-6,
            x_from.max(x_to) + self.r + 1e-6,
        )
    }

    /// Its R6 terms (unweighted) on a segment whose samples all stay
    /// outside it: `20 · 0.01·d²`.
    #[inline]
    pub(super) fn all_outside(&self) -> f64 {
        SAMPLES_PER_SEGMENT as f64 * OUTSIDE_OBSTACLE_REWARD * self.d2
    }

    #[inline]
    fn relative(&self, i: usize, a: f64, b: f64, before_m: f64, length_m: f64) -> Relative {
        let (cx, cy) = self.centre_at(self.time_after(before_m));
        Relative {
            p: a - cx,
            q: node_y(i) - cy,
            ex: (b - a) - length_m * self.drift.0,
            ey: NODE_SPACING_M - length_m * self.drift.1,
        }
    }

    /// Its R6 terms (unweighted) on the samples `20i..20i+19` of segment `i`
    /// from `x = a` to `x = b`, of length `length_m`, begun after
    /// `before_m` metres: every row strictly between the roots of `δ = 0`
    /// counts as inside, summed in closed form. It differs from
    /// [`Mover::segment_terms`] only where a sample lies within rounding
    /// of the edge; the grids of phase 1 use it.
    #[inline]
    pub(super) fn segment_terms_grid(
        &self,
        i: usize,
        a: f64,
        b: f64,
        before_m: f64,
        length_m: f64,
    ) -> f64 {
        let n = SAMPLES_PER_SEGMENT as f64;
        let outside = OUTSIDE_OBSTACLE_REWARD * self.d2;
        let all_outside = n * outside;
        let Relative { p, q, ex, ey } = self.relative(i, a, b, before_m, length_m);
        let qa = ex * ex + ey * ey;
        if qa < 1e-12 {
            // It moves with the walker: no quadratic to solve.
            return self.segment_terms(i, a, b, before_m, length_m);
        }
        let qb = 2.0 * (p * ex + q * ey);
        let c0 = p * p + q * q - self.r2;
        let Some((i1, i2)) = rows_inside(qa, qb, c0, 0.0, n - 1.0) else {
            return all_outside;
        };
        let sum = delta_sum(i1, i2, qa, qb, c0);
        (n - (i2 - i1 + 1.0)) * outside + sum / self.r2 * self.d2
    }

    /// Its R6 terms (unweighted) on the samples of segment `i`, as
    /// [`Mover::segment_terms_grid`] but with the rows next to the edge
    /// computed sample by sample as docs/model.md §13 places them: the rows
    /// where `δ` falls below a margin form one interval; those certainly
    /// inside are summed in closed form, the few at its ends one by one.
    pub(super) fn segment_terms(
        &self,
        i: usize,
        a: f64,
        b: f64,
        before_m: f64,
        length_m: f64,
    ) -> f64 {
        const MARGIN_M2: f64 = 1e-9;
        let n = SAMPLES_PER_SEGMENT;
        let outside = OUTSIDE_OBSTACLE_REWARD * self.d2;
        let all_outside = n as f64 * outside;
        let Relative { p, q, ex, ey } = self.relative(i, a, b, before_m, length_m);
        let qa = ex * ex + ey * ey;
        let (from, to, inner) = if qa < 1e-12 {
            (0, n - 1, None)
        } else {
            let qb = 2.0 * (p * ex + q * ey);
            let disc = qb * qb - 4.0 * qa * (p * p + q * q - self.r2 - MARGIN_M2);
            if disc < 0.0 {
                return all_outside;
            }
            let scale = n as f64 * 0.5 / qa;
            let s = disc.sqrt();
            let from = (floor((-qb - s) * scale) - 1.0).max(0.0);
            let to = (ceil((-qb + s) * scale) + 1.0).min((n - 1) as f64);
            if from > to {
                return all_outside;
            }
            // Rows certainly inside (δ < -m, less one row for rounding).
            let disc_in = disc - 8.0 * qa * MARGIN_M2;
            let inner = (disc_in > 0.0).then(|| {
                let s_in = disc_in.sqrt();
                let u1 = (ceil((-qb - s_in) * scale) + 1.0).max(from);
                let u2 = (floor((-qb + s_in) * scale) - 1.0).min(to);
                (u1, u2, qb)
            });
            (from as usize, to as usize, inner)
        };
        let mut total = (n - (to - from + 1)) as f64 * outside;
        let (mut inner_from, mut inner_to) = (to + 1, to);
        if let Some((u1, u2, qb)) = inner.filter(|&(u1, u2, _)| u1 <= u2) {
            (inner_from, inner_to) = (u1 as usize, u2 as usize);
            let c0 = p * p + q * q - self.r2;
            total += delta_sum(u1, u2, qa, qb, c0) / self.r2 * self.d2;
        }
        for t in (from..inner_from.min(to + 1)).chain(inner_to.max(from) + 1..=to) {
            total += self.sample_term(i, a, b, before_m, length_m, t);
        }
        total
    }

    /// The R6 term of row `t` of segment `i`, exactly as docs/model.md §13
    /// places the sample and the centre.
    #[inline]
    fn sample_term(&self, i: usize, a: f64, b: f64, before_m: f64, length_m: f64, t: usize) -> f64 {
        let f = t as f64 / SAMPLES_PER_SEGMENT as f64;
        let time = if t == 0 {
            self.time_after(before_m)
        } else {
            self.clock.depart_s + (before_m + f * length_m) / self.clock.speed_mps
        };
        let (x, y) = (a + (b - a) * f, node_y(i) + NODE_SPACING_M * f);
        self.point_term(x, y, time)
    }

    /// The R6 term (unweighted) of the point `(x, y)` reached at clock `t`
    /// (the goal sample's, for one).
    #[inline]
    pub(super) fn point_term(&self, x: f64, y: f64, t: f64) -> f64 {
        let (cx, cy) = self.centre_at(t);
        let (ex, ey) = (x - cx, y - cy);
        let delta = ex * ex + ey * ey - self.r2;
        if delta < 0.0 {
            delta / self.r2 * self.d2
        } else if delta > 0.0 {
            OUTSIDE_OBSTACLE_REWARD * self.d2
        } else {
            0.0
        }
    }
}
