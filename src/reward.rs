//! The reward of docs/model.md §4 (paper §6), broken down per component, and the
//! metrics of docs/model.md §5.
//!
//! This module is the project's ground truth: it follows docs/model.md §4 literally,
//! Heaviside edges included (`θ(0) = 1`), with samples computed by index. The
//! optimiser and the trainer call [`total_reward`], which computes the same
//! sums in the same order without building the breakdown.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use utoipa::openapi::{Ref, RefOr, schema::Schema};
use utoipa::{PartialSchema, ToSchema};

use crate::components::{PerComponent, object_schema};
use crate::path::{
    FREE_NODES, N, NODE_COUNT, NODE_SPACING_M, Path, SAMPLE_COUNT, SAMPLES_PER_SEGMENT,
    SEGMENT_COUNT, Timing, sample_of,
};
use crate::personality::{Personality, WalkingSide};
use crate::scene::{Clock, MAX_OBSTACLES, Obstacle, Point, START_Y_M, Scene};

/// Direction changes above this many degrees are penalised (R2).
pub const DIRECTION_CHANGE_DEG: f64 = 30.0;
/// Samples with `|x| ≥` this are "near the boundary" (R5).
pub const BOUNDARY_X_M: f64 = 4.5;
/// The reward per sample outside the obstacle, times `d²` (R6).
pub const OUTSIDE_OBSTACLE_REWARD: f64 = 0.01;

/// Whether obstacle `o` can change the reward under the obstacle weight
/// `obstacle_weight` (`κ6`, or a positive multiple of it such as the
/// policy's ratio `ρ6`): danger > 0 and weight > 0. R6 is `κ6·Σ d²·…`, so
/// any other obstacle adds exactly 0 to every path's reward; the optimiser,
/// the repair and the policy's observation leave it out.
#[inline]
pub fn obstacle_counts(o: &Obstacle, obstacle_weight: f64) -> bool {
    o.danger > 0.0 && obstacle_weight > 0.0
}

/// The obstacles of `scene` that can change which path is best under
/// `obstacle_weight` ([`obstacle_counts`], and for a moving obstacle
/// [`reaches_corridor`]), in the scene's order.
pub fn counting_obstacles(
    scene: &Scene,
    obstacle_weight: f64,
) -> impl Iterator<Item = &Obstacle> + '_ {
    let clock = scene.clock();
    scene
        .obstacles()
        .iter()
        .filter(move |o| obstacle_counts(o, obstacle_weight) && reaches_corridor(o, clock))
}

/// [`counting_obstacles`] copied into a fixed array (no allocation), with
/// their count; the slots past it hold an obstacle of danger 0.
pub fn counting_obstacle_array(
    scene: &Scene,
    obstacle_weight: f64,
) -> ([Obstacle; MAX_OBSTACLES], usize) {
    let mut list = [Obstacle {
        center: Point::origin(),
        radius_m: 1.0,
        danger: 0.0,
        velocity: crate::scene::Velocity::zeros(),
    }; MAX_OBSTACLES];
    let mut n = 0;
    for o in counting_obstacles(scene, obstacle_weight) {
        list[n] = *o;
        n += 1;
    }
    (list, n)
}

/// The longest a path can be: eleven segments of at most `√(10² + 2²)` m.
pub const LONGEST_PATH_M: f64 = 11.0 * 10.198_039_027_185_569;

/// Whether obstacle `o` can come within its radius of the corridor
/// `[-5, 5] × [-12, 10]` while the walker on `clock` may still be in it
/// (from the departure for [`LONGEST_PATH_M`] at its speed). A still
/// obstacle always can (its centre lies within the corridor's bounds); a
/// moving one that cannot adds the same `0.01·d²` to every sample of every
/// path, so it cannot change which path is best (docs/model.md §13).
pub fn reaches_corridor(o: &Obstacle, clock: Clock) -> bool {
    if !o.is_moving() {
        return true;
    }
    let end = clock.depart_s + LONGEST_PATH_M / clock.speed_mps;
    segment_corridor_distance(o.center_at(clock.depart_s), o.center_at(end)) <= o.radius_m
}

/// The distance from the segment `a`–`b` to the corridor rectangle (0 if
/// they meet): between a segment and a convex polygon that do not meet, the
/// nearest points are an end of the segment or a corner of the polygon.
fn segment_corridor_distance(a: Point, b: Point) -> f64 {
    use crate::scene::{GOAL_Y_M, WALL_X_M};
    let (x0, x1, y0, y1) = (-WALL_X_M, WALL_X_M, START_Y_M, GOAL_Y_M);
    // Liang–Barsky: does the segment cross the rectangle?
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let mut meets = true;
    for (p, q) in [
        (-d.x, a.x - x0),
        (d.x, x1 - a.x),
        (-d.y, a.y - y0),
        (d.y, y1 - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                meets = false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if meets && t0 <= t1 {
        return 0.0;
    }
    let to_rect = |p: Point| {
        let dx = (x0 - p.x).max(0.0).max(p.x - x1);
        let dy = (y0 - p.y).max(0.0).max(p.y - y1);
        dx.hypot(dy)
    };
    let to_segment = |c: Point| {
        let len2 = d.norm_squared();
        let t = if len2 > 0.0 {
            ((c - a).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + d * t - c).norm()
    };
    let corners = [
        Point::new(x0, y0),
        Point::new(x1, y0),
        Point::new(x0, y1),
        Point::new(x1, y1),
    ];
    corners
        .into_iter()
        .map(to_segment)
        .chain([to_rect(a), to_rect(b)])
        .fold(f64::INFINITY, f64::min)
}

/// Heaviside step, `θ(n) = 1` for `n ≥ 0`, as in the paper.
#[inline]
pub fn heaviside(n: f64) -> f64 {
    if n >= 0.0 { 1.0 } else { 0.0 }
}

/// Unsigned angle between two vectors, degrees in `[0, 180]`.
#[inline]
pub fn angle_deg(a: (f64, f64), b: (f64, f64)) -> f64 {
    let cross = a.0 * b.1 - a.1 * b.0;
    let dot = a.0 * b.0 + a.1 * b.1;
    cross.abs().atan2(dot).to_degrees()
}

/// One component: its raw value `R_i`, its weight `κ_i` and `κ_i·R_i`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Component {
    #[schema(example = -4.2)]
    pub raw: f64,
    #[schema(example = 0.004)]
    pub weight: f64,
    #[schema(example = -0.0168)]
    pub weighted: f64,
}

impl Component {
    fn new(raw: f64, weight: f64) -> Self {
        Component {
            raw,
            weight,
            weighted: raw * weight,
        }
    }
}

/// The six components, keyed as in the API.
pub type Components = PerComponent<Component>;

/// The `Components` schema of the OpenAPI document: six required [`Component`]s.
impl PartialSchema for Components {
    fn schema() -> RefOr<Schema> {
        let component = || Ref::from_schema_name(Component::name()).into();
        object_schema(
            "The six components, keyed as in the API.",
            PerComponent::from_fn(|_| component()),
        )
    }
}

impl ToSchema for Components {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("Components")
    }

    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        schemas.push((Component::name().into(), Component::schema()));
        Component::schemas(schemas);
    }
}

/// The total reward `R = Σ κ_i R_i` with its breakdown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Reward {
    #[schema(example = -0.31)]
    pub total: f64,
    pub components: Components,
}

/// Plain-language measures of a path. Distances are
/// measured at the path's 221 samples, one every 0.1 m along the corridor
/// from the start line to the goal line, the same points the reward looks at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Metrics {
    /// Length of the path (the polyline through its 12 points), metres.
    #[schema(example = 22.1)]
    pub length_m: f64,
    /// How close the path comes to any obstacle: the smallest distance from a
    /// sample to an obstacle's edge over every obstacle, metres; negative when
    /// the path enters an obstacle (down to minus its radius, at its centre);
    /// `null` without obstacles. The smallest of `obstacle_clearances_m`.
    #[schema(example = 0.4)]
    pub min_clearance_m: Option<f64>,
    /// How close the path comes to each obstacle, one entry per obstacle in
    /// the request's order: the smallest distance from a sample to that
    /// obstacle's edge, metres, negative inside it. `[]` without obstacles.
    #[schema(example = json!([2.9, 0.4, 1.7]))]
    pub obstacle_clearances_m: Vec<f64>,
    /// Turns of 30° or more between consecutive segments (0 to 10).
    pub direction_changes: u32,
    /// Samples on the wrong side of the centre line (`x ≥ 0` keeping left,
    /// `x ≤ 0` keeping right), of 221.
    pub wrong_side_samples: u32,
    /// Samples within 0.5 m of a wall (`|x| ≥ 4.5`), of 221.
    pub boundary_samples: u32,
}

/// Reward and metrics of one path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Evaluation {
    pub reward: Reward,
    pub metrics: Metrics,
}

/// The raw `R1..R6` of a path (unweighted; `R1` includes the bias).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawRewards {
    /// `R1..R6`.
    pub components: PerComponent<f64>,
    /// The smallest squared distance of a sample to each obstacle's centre,
    /// in the scene's order (slots past the obstacle count are `+∞`), for the
    /// clearance metrics.
    pub min_center_dist2_m2: [f64; MAX_OBSTACLES],
}

#[inline]
fn obstacle_term(s: &Point, o: &Obstacle) -> (f64, f64) {
    obstacle_term_at(s, &o.center, o)
}

/// [`obstacle_term`] against the obstacle's centre at `center` (where a
/// moving obstacle is at the sample's time).
#[inline]
fn obstacle_term_at(s: &Point, center: &Point, o: &Obstacle) -> (f64, f64) {
    let dx = s.x - center.x;
    let dy = s.y - center.y;
    let r2 = o.radius_m * o.radius_m;
    let dist2 = dx * dx + dy * dy;
    let delta = dist2 - r2;
    let d2 = o.danger * o.danger;
    let g = if delta < 0.0 {
        delta / r2 * d2
    } else if delta > 0.0 {
        OUTSIDE_OBSTACLE_REWARD * d2
    } else {
        0.0
    };
    (g, dist2)
}

/// The samples (indices `j`) whose `y` lies within `r` plus 1 mm of the
/// obstacle's centre: every other sample is outside its disc. Samples are
/// 0.1 m apart in `y`, `y_j = -12 + 0.1·j`, whatever the path (the 1 mm
/// covers the rounding of the sample formula).
fn obstacle_rows(o: &Obstacle) -> std::ops::Range<usize> {
    let step = NODE_SPACING_M / SAMPLES_PER_SEGMENT as f64;
    let reach = o.radius_m + 1e-3;
    let lo = ((o.center.y - reach - START_Y_M) / step).floor().max(0.0) as usize;
    let hi = (((o.center.y + reach - START_Y_M) / step).ceil().max(0.0) as usize).min(N);
    lo..(hi + 1).max(lo)
}

/// Whether the segment from `a` to `b` stays more than `r + 1 µm` from the
/// centre of `o`, so that every sample on it (the samples lie on it up to
/// rounding, about 1e-15 m) is strictly outside the disc.
#[inline]
pub(crate) fn segment_clear_of(a: &Point, b: &Point, o: &Obstacle) -> bool {
    let (px, py) = (b.x - a.x, b.y - a.y);
    let (cx, cy) = (o.center.x - a.x, o.center.y - a.y);
    let t = ((cx * px + cy * py) / (px * px + py * py)).clamp(0.0, 1.0);
    let (dx, dy) = (px * t - cx, py * t - cy);
    let reach = o.radius_m + 1e-6;
    dx * dx + dy * dy > reach * reach
}

/// The smallest `‖s_j − o‖²` over all samples (`xs`, `ys`, computed as in
/// [`raw_rewards`]). Along a segment the squared distance is a convex
/// quadratic in the sample index whose curvature is at least
/// `Δy²/20² = 0.01 m²`, far above the rounding of its values, so its
/// smallest sample is one of the two around the quadratic's minimum: those
/// (and one more on each side) are computed instead of all 221, giving
/// the same minimum bit for bit.
fn nearest_sample_dist2(
    nodes: &[Point; NODE_COUNT],
    xs: &[f64; SAMPLE_COUNT],
    ys: &[f64; SAMPLE_COUNT],
    o: &Obstacle,
) -> f64 {
    let (ox, oy) = (o.center.x, o.center.y);
    let d2 = |j: usize| {
        let (dx, dy) = (xs[j] - ox, ys[j] - oy);
        dx * dx + dy * dy
    };
    let mut m = d2(N);
    for i in 0..SEGMENT_COUNT {
        let (a, b) = (nodes[i], nodes[i + 1]);
        let (px, py) = (b.x - a.x, b.y - a.y);
        let t = -((a.x - ox) * px + (a.y - oy) * py) / (px * px + py * py);
        let k = (t * SAMPLES_PER_SEGMENT as f64).floor();
        let last = (SAMPLES_PER_SEGMENT - 1) as f64;
        let lo = (k - 1.0).clamp(0.0, last) as usize;
        let hi = (k + 2.0).clamp(0.0, last) as usize;
        for kk in lo..=hi {
            m = m.min(d2(i * SAMPLES_PER_SEGMENT + kk));
        }
    }
    m
}

/// The clock time at which the walker on `clock` reaches each sample of the
/// 12-point polyline `nodes` (docs/model.md §13): with `L_i = ‖p_i‖` and
/// `C_i` the length before segment `i`, sample `j = 20i + k` at
/// `τ0 + (C_i + (k/20)·L_i) / v`, the goal sample at `τ0 + C_11 / v`.
pub fn sample_times(nodes: &[Point; NODE_COUNT], clock: Clock) -> [f64; SAMPLE_COUNT] {
    let timing = Timing::of(nodes, clock);
    std::array::from_fn(|j| timing.at(j))
}

/// The runs of samples (indices `j`, one per segment, possibly empty) that
/// can lie inside the moving obstacle `o` on the polyline `nodes` walked
/// with `timing`: every sample
/// outside them is strictly outside the obstacle where it is at that
/// sample's time.
///
/// On segment `i` the sample and the obstacle's centre both move linearly
/// in the sample's index `k` (`s = P_i + (k/20)·p_i` and
/// `τ = τ_{20i} + (k/20)·L_i/v`), so their squared distance is a quadratic
/// in `k`; a run is the `k` where it falls below `(r + 1 µm)²`, widened by a
/// sample at each end for the rounding of the sample and time formulas (a
/// segment whose box lies farther from that of the centre's places than
/// the reach is passed over without it).
pub(crate) fn moving_runs(
    nodes: &[Point; NODE_COUNT],
    timing: &Timing,
    o: &Obstacle,
) -> [std::ops::Range<usize>; SEGMENT_COUNT] {
    let per_sample_s = 1.0 / (SAMPLES_PER_SEGMENT as f64 * timing.clock().speed_mps);
    let reach = o.radius_m + 1e-6;
    let n = SAMPLES_PER_SEGMENT as f64;
    // Where the obstacle is as the walker starts each segment (and arrives).
    let at: [Point; NODE_COUNT] = std::array::from_fn(|i| o.center_at(timing.segment_start(i)));
    std::array::from_fn(|i| {
        let base = i * SAMPLES_PER_SEGMENT;
        // Over the segment the samples stay in the box of its ends, the
        // centre in the box of its two places: boxes farther apart than the
        // reach in x or y leave every sample outside.
        let apart = |s0: f64, s1: f64, c0: f64, c1: f64| {
            s0.min(s1) > c0.max(c1) + reach || s0.max(s1) < c0.min(c1) - reach
        };
        let (a, b, c0, c1) = (nodes[i], nodes[i + 1], at[i], at[i + 1]);
        if apart(a.y, b.y, c0.y, c1.y) || apart(a.x, b.x, c0.x, c1.x) {
            return base..base;
        }
        // The last segment also holds the goal sample, at k = 20.
        let k_max = if i == SEGMENT_COUNT - 1 { n } else { n - 1.0 };
        let p = b - a;
        let rel = a - c0;
        // (The rounding of p·(1/20) against p/20 is far inside the widening.)
        let step = p * (1.0 / n) - o.velocity * (timing.length(i) * per_sample_s);
        let (qa, qb) = (step.norm_squared(), rel.dot(&step));
        let qc = rel.norm_squared() - reach * reach;
        let (k1, k2) = if qa > 0.0 {
            let disc = qb * qb - qa * qc;
            if disc < 0.0 {
                return base..base;
            }
            let root = disc.sqrt();
            ((-qb - root) / qa, (-qb + root) / qa)
        } else if qc < 0.0 {
            (0.0, k_max)
        } else {
            return base..base;
        };
        if k2 < -1.0 || k1 > k_max + 1.0 {
            return base..base;
        }
        let lo = (k1.floor() - 1.0).clamp(0.0, k_max) as usize;
        let hi = (k2.ceil() + 1.0).clamp(0.0, k_max) as usize;
        base + lo..base + hi + 1
    })
}

/// A moving obstacle's R6 terms summed over every sample, each against
/// where the obstacle is at the sample's time, and the smallest squared
/// distance of a sample to the centre (in space and time).
fn moving_obstacle_terms(
    xs: &[f64; SAMPLE_COUNT],
    ys: &[f64; SAMPLE_COUNT],
    times: &[f64; SAMPLE_COUNT],
    o: &Obstacle,
) -> (f64, f64) {
    let (mut sum, mut min_d2) = (0.0, f64::INFINITY);
    for j in 0..SAMPLE_COUNT {
        let (g, dist2) = obstacle_term_at(&Point::new(xs[j], ys[j]), &o.center_at(times[j]), o);
        sum += g;
        min_d2 = min_d2.min(dist2);
    }
    (sum, min_d2)
}

/// `R1..R6` of the 12-point polyline `nodes`, exactly as docs/model.md §4 defines them;
/// R6 is `Σ_o Σ_j g_j(o)`, summed obstacle by obstacle in the given order,
/// a moving obstacle's against where it is at each sample's time on `clock`.
pub fn raw_rewards(
    nodes: &[Point; NODE_COUNT],
    obstacles: &[Obstacle],
    clock: Clock,
    bias: f64,
    side: WalkingSide,
) -> RawRewards {
    let seg: [(f64, f64); SEGMENT_COUNT] = std::array::from_fn(|i| {
        let p = nodes[i + 1] - nodes[i];
        (p.x, p.y)
    });
    let mut r1 = 0.0;
    for p in &seg {
        r1 -= p.0 * p.0 + p.1 * p.1;
    }
    r1 += bias;
    let mut r2 = 0.0;
    for i in 0..SEGMENT_COUNT - 1 {
        // `bent` is this Heaviside term exactly, without the arc tangent
        // away from 30°.
        r2 -= f64::from(u8::from(bent(seg[i], seg[i + 1])));
    }
    // Samples j = 0..N in order, segment by segment: the same points as
    // `sample_of` (s_j = P_i + t·p_i, t = (j mod 20)/20, from a table of the
    // same quotients), without the per-sample division. For j = 0 the R3 term
    // is |x_0 - x_0| = 0. The counts of R4 and R5 are kept as integers and
    // the loop is specialised for the walking side and the obstacle.
    const T: [f64; SAMPLES_PER_SEGMENT] = {
        let mut t = [0.0; SAMPLES_PER_SEGMENT];
        let mut k = 0;
        while k < SAMPLES_PER_SEGMENT {
            t[k] = k as f64 / SAMPLES_PER_SEGMENT as f64;
            k += 1;
        }
        t
    };
    let sign = match side {
        WalkingSide::Left => 1.0,
        WalkingSide::Right => -1.0,
    };
    let (mut r3, mut wrong, mut boundary) = (0.0, 0u32, 0u32);
    let mut prev_x = nodes[0].x;
    let mut xs = [0.0; SAMPLE_COUNT];
    let mut ys = [0.0; SAMPLE_COUNT];
    for i in 0..SEGMENT_COUNT {
        let (a, p) = (nodes[i], nodes[i + 1] - nodes[i]);
        for (k, t) in T.iter().enumerate() {
            xs[i * SAMPLES_PER_SEGMENT + k] = a.x + p.x * t;
            ys[i * SAMPLES_PER_SEGMENT + k] = a.y + p.y * t;
        }
    }
    let last = sample_of(nodes, N);
    (xs[N], ys[N]) = (last.x, last.y);
    for &x in &xs {
        r3 -= (x - prev_x).abs();
        prev_x = x;
        wrong += u32::from(sign * x >= 0.0);
        boundary += u32::from(x.abs() - BOUNDARY_X_M >= 0.0);
    }
    let (r6, min_dist2) = obstacle_rewards(nodes, &xs, &ys, obstacles, clock);
    let (r4, r5) = (-f64::from(wrong), -f64::from(boundary));
    RawRewards {
        components: PerComponent {
            shortest_path: r1,
            direction_change: r2,
            parallel: r3,
            walking_side: r4,
            boundary: r5,
            obstacle: r6,
        },
        min_center_dist2_m2: min_dist2,
    }
}

/// R6 of the polyline `nodes` whose samples are at `xs`, `ys`, summed
/// obstacle by obstacle in the given order, and each obstacle's smallest
/// squared distance from a sample (slots past the obstacles: `+∞`).
fn obstacle_rewards(
    nodes: &[Point; NODE_COUNT],
    xs: &[f64; SAMPLE_COUNT],
    ys: &[f64; SAMPLE_COUNT],
    obstacles: &[Obstacle],
    clock: Clock,
) -> (f64, [f64; MAX_OBSTACLES]) {
    // Only the samples in an obstacle's rows can be inside it; every
    // other one adds 0.01·d² (counted, not computed). The smallest distance
    // is found among the rows unless none comes within r + 1 mm, the
    // nearest any other sample can be.
    let mut r6 = 0.0;
    let mut min_dist2 = [f64::INFINITY; MAX_OBSTACLES];
    let times = obstacles
        .iter()
        .any(Obstacle::is_moving)
        .then(|| sample_times(nodes, clock));
    for (o, min_d2) in obstacles.iter().zip(min_dist2.iter_mut()) {
        if let (true, Some(times)) = (o.is_moving(), &times) {
            let (sum, m) = moving_obstacle_terms(xs, ys, times, o);
            *min_d2 = m;
            r6 += sum;
            continue;
        }
        let rows = obstacle_rows(o);
        let (mut sum, mut m) = (0.0, f64::INFINITY);
        for j in rows.clone() {
            let (g, dist2) = obstacle_term(&Point::new(xs[j], ys[j]), o);
            sum += g;
            m = m.min(dist2);
        }
        let outside = OUTSIDE_OBSTACLE_REWARD * o.danger * o.danger;
        sum += (SAMPLE_COUNT - rows.len()) as f64 * outside;
        let reach = o.radius_m + 1e-3;
        if m > reach * reach {
            m = m.min(nearest_sample_dist2(nodes, xs, ys, o));
        }
        *min_d2 = m;
        r6 += sum;
    }
    (r6, min_dist2)
}

/// `R = Σ κ_i R_i`, summed in the order of docs/model.md §4.
fn weighted_total(raw: &PerComponent<f64>, p: &Personality) -> f64 {
    p.weights.dot(raw)
}

/// The total reward of the path with free nodes `u`, computed faster for
/// ranking candidate paths: equal to [`total_reward`] up to the rounding of
/// a differently ordered sum (about 1e-15 relative), not bit for bit.
///
/// Segment by segment instead of sample by sample: R1 as in [`raw_rewards`];
/// R2 by comparing `|cross|` with `tan 30°·dot` (the exact angle where the
/// two come within 1e-9 of each other); R3 as `-Σ|Δx|` of the segments (the
/// samples of one segment are monotone in x, so their steps add up to it);
/// the Heaviside counts of R4 and R5 found by bisection on the exact sample
/// formula ([`count_samples_where`]). For R6, every sample whose `y` lies
/// farther than `r` (plus 1 mm) from an obstacle's centre is outside its
/// disc, so it adds `0.01·d²`: those are counted, and only the samples within
/// the obstacle's rows are computed (about a fifth of them for the largest
/// radius). Samples are 0.1 m apart in `y`, `y_j = -12 + 0.1·j`, whatever
/// the path.
pub fn ranking_reward(scene: &Scene, personality: &Personality, u: &[f64; FREE_NODES]) -> f64 {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let nodes = path.nodes();
    let seg: [(f64, f64); SEGMENT_COUNT] = std::array::from_fn(|i| {
        let p = nodes[i + 1] - nodes[i];
        (p.x, p.y)
    });
    let mut r1 = 0.0;
    let mut r3 = 0.0;
    let (mut wrong, mut boundary) = (0usize, 0usize);
    for (i, p) in seg.iter().enumerate() {
        r1 -= p.0 * p.0 + p.1 * p.1;
        r3 -= p.0.abs();
        let (w, b) = segment_heaviside_counts(nodes[i].x, p.0, personality.walking_side);
        wrong += w;
        boundary += b;
    }
    let g = sample_of(nodes, N).x;
    wrong += usize::from(match personality.walking_side {
        WalkingSide::Left => g >= 0.0,
        WalkingSide::Right => -g >= 0.0,
    });
    boundary += usize::from(g.abs() - BOUNDARY_X_M >= 0.0);
    let mut r2 = 0.0;
    for i in 0..SEGMENT_COUNT - 1 {
        if bent(seg[i], seg[i + 1]) {
            r2 -= 1.0;
        }
    }
    let mut r6 = 0.0;
    let timing = scene
        .has_moving_obstacles()
        .then(|| Timing::of(nodes, scene.clock()));
    for o in scene.obstacles() {
        if let (true, Some(timing)) = (o.is_moving(), &timing) {
            // Only the samples of its runs can be inside; the others add
            // 0.01·d² each (counted, not computed).
            let mut computed = 0;
            for run in moving_runs(nodes, timing, o) {
                computed += run.len();
                for j in run {
                    r6 += obstacle_term_at(&sample_of(nodes, j), &o.center_at(timing.at(j)), o).0;
                }
            }
            r6 += (SAMPLE_COUNT - computed) as f64 * OUTSIDE_OBSTACLE_REWARD * o.danger * o.danger;
            continue;
        }
        let rows = obstacle_rows(o);
        // Samples known to be outside the disc (all but the rows, and the
        // rows of a segment whose x-range stays more than r + 1 µm away).
        let mut outside = SAMPLE_COUNT - rows.len();
        let mut inside = 0.0;
        let (lo_x, hi_x) = (
            o.center.x - o.radius_m - 1e-6,
            o.center.x + o.radius_m + 1e-6,
        );
        let mut j = rows.start;
        while j < rows.end {
            let i = (j / SAMPLES_PER_SEGMENT).min(SEGMENT_COUNT - 1);
            let seg_end = ((i + 1) * SAMPLES_PER_SEGMENT).min(rows.end);
            let seg_end = if i == SEGMENT_COUNT - 1 {
                rows.end
            } else {
                seg_end
            };
            let (a, b) = (nodes[i].x, nodes[i + 1].x);
            if a.min(b) > hi_x || a.max(b) < lo_x || segment_clear_of(&nodes[i], &nodes[i + 1], o) {
                outside += seg_end - j;
            } else {
                for jj in j..seg_end {
                    inside += obstacle_term(&sample_of(nodes, jj), o).0;
                }
            }
            j = seg_end;
        }
        r6 += inside + outside as f64 * OUTSIDE_OBSTACLE_REWARD * o.danger * o.danger;
    }
    let raw = PerComponent {
        shortest_path: r1 + personality.bias,
        direction_change: r2,
        parallel: r3,
        walking_side: -(wrong as f64),
        boundary: -(boundary as f64),
        obstacle: r6,
    };
    weighted_total(&raw, personality)
}

/// Whether R2 counts the turn between segments `a` and `b`
/// (`angle_deg(a, b) ≥ 30`), without the arc tangent unless the turn is
/// within about 1e-9 of 30°.
#[inline]
fn bent(a: (f64, f64), b: (f64, f64)) -> bool {
    const TAN_30: f64 = 0.577_350_269_189_625_8;
    let cross = (a.0 * b.1 - a.1 * b.0).abs();
    let dot = a.0 * b.0 + a.1 * b.1;
    let limit = TAN_30 * dot;
    if dot > 0.0 && (cross - limit).abs() > 1e-9 * (cross + limit) {
        cross > limit
    } else {
        heaviside(angle_deg(a, b) - DIRECTION_CHANGE_DEG) == 1.0
    }
}

/// The Heaviside counts of R4 (wrong side for `side`) and R5 (at or past
/// a boundary line) among the 20 samples of the segment from `x = a` by
/// `dx`, by bisection on the exact sample formula.
#[inline]
pub(crate) fn segment_heaviside_counts(a: f64, dx: f64, side: WalkingSide) -> (usize, usize) {
    let wrong = match side {
        WalkingSide::Left => count_samples_where(a, dx, |x| x >= 0.0),
        WalkingSide::Right => count_samples_where(a, dx, |x| -x >= 0.0),
    };
    let boundary = count_samples_where(a, dx, |x| x >= BOUNDARY_X_M)
        + count_samples_where(a, dx, |x| x <= -BOUNDARY_X_M);
    (wrong, boundary)
}

/// How many of a segment's samples `a + dx·t`, `t = 0, 1/20, …, 19/20`
/// (computed as [`raw_rewards`] and the sample formula of docs/model.md §3
/// compute them), satisfy `pred`, for a `pred` that holds on a half-line of
/// `x` (so on a prefix or a suffix of the samples, which are monotone).
#[inline]
fn count_samples_where(a: f64, dx: f64, pred: impl Fn(f64) -> bool) -> usize {
    let n = SAMPLES_PER_SEGMENT;
    let x = |t: usize| a + dx * (t as f64 / n as f64);
    let (first, last) = (pred(x(0)), pred(x(n - 1)));
    if first == last {
        return if first { n } else { 0 };
    }
    // The predicate flips once between 0 and n-1: find the first flipped index.
    let (mut lo, mut hi) = (0, n - 1);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if pred(x(mid)) == first {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if first { hi } else { n - hi }
}

/// The total reward of the path with free nodes `u` in `scene`: the optimiser's
/// and trainer's objective. Equal to `evaluate(..).reward.total`.
pub fn total_reward(scene: &Scene, personality: &Personality, u: &[f64; FREE_NODES]) -> f64 {
    total_reward_and_distances(scene, personality, u).0
}

/// [`total_reward`] and, from the same pass over the samples, each
/// obstacle's smallest squared distance from a sample to its centre (in the
/// scene's order): what the trainer needs to score a path, see whether it
/// entered an obstacle and shape its reward, without a second pass.
pub fn total_reward_and_distances(
    scene: &Scene,
    personality: &Personality,
    u: &[f64; FREE_NODES],
) -> (f64, [f64; MAX_OBSTACLES]) {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let rewards = raw_rewards(
        path.nodes(),
        scene.obstacles(),
        scene.clock(),
        personality.bias,
        personality.walking_side,
    );
    (
        weighted_total(&rewards.components, personality),
        rewards.min_center_dist2_m2,
    )
}

/// The breakdown and metrics of `path` in `scene` for `personality`.
pub fn evaluate(scene: &Scene, personality: &Personality, path: &Path) -> Evaluation {
    let nodes = path.nodes();
    let RawRewards {
        components: raw,
        min_center_dist2_m2,
    } = raw_rewards(
        nodes,
        scene.obstacles(),
        scene.clock(),
        personality.bias,
        personality.walking_side,
    );
    let components = raw
        .zip(personality.weights)
        .map(|(raw, weight)| Component::new(raw, weight));
    let length_m = (0..SEGMENT_COUNT)
        .map(|i| (nodes[i + 1] - nodes[i]).norm())
        .sum();
    // sqrt is monotone, so this is min_j (‖s_j − o‖ − r) exactly.
    let obstacle_clearances_m: Vec<f64> = scene
        .obstacles()
        .iter()
        .zip(min_center_dist2_m2)
        .map(|(o, d2)| d2.sqrt() - o.radius_m)
        .collect();
    let min_clearance_m = obstacle_clearances_m.iter().copied().reduce(f64::min);
    Evaluation {
        reward: Reward {
            total: weighted_total(&raw, personality),
            components,
        },
        metrics: Metrics {
            length_m,
            min_clearance_m,
            obstacle_clearances_m,
            direction_changes: (-raw.direction_change).round() as u32,
            wrong_side_samples: (-raw.walking_side).round() as u32,
            boundary_samples: (-raw.boundary).round() as u32,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::{Preset, Weights};

    const EPS: f64 = 1e-12;

    fn default() -> Personality {
        Preset::Default.personality()
    }

    fn eval(
        start: f64,
        goal: f64,
        obs: Option<Obstacle>,
        u: [f64; 10],
        p: &Personality,
    ) -> Evaluation {
        let scene = Scene::new(start, goal, obs.as_slice()).unwrap();
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        evaluate(&scene, p, &path)
    }

    #[test]
    fn bent_is_the_direction_change_heaviside_exactly() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let tan30 = 30f64.to_radians().tan();
        for case in 0..200_000 {
            let a = (rng.random_range(-10.0..10.0), 2.0);
            // Every fourth pair turns by 30° up to a few ulps.
            let b = if case % 4 == 0 {
                let (ax, ay) = a;
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let t = tan30 * (1.0 + rng.random_range(-4.0..4.0) * f64::EPSILON);
                // Rotate a by ±atan(t), then rescale to Δy = 2.
                let (c, s) = (1.0 / (1.0 + t * t).sqrt(), sign * t / (1.0 + t * t).sqrt());
                let (bx, by) = (ax * c - ay * s, ax * s + ay * c);
                if by <= 0.0 {
                    continue;
                }
                (bx * 2.0 / by, 2.0)
            } else {
                (rng.random_range(-10.0..10.0), 2.0)
            };
            assert_eq!(
                bent(a, b),
                heaviside(angle_deg(a, b) - DIRECTION_CHANGE_DEG) == 1.0,
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn the_nearest_sample_is_found_among_few_as_among_all() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20_000 {
            let nodes: [Point; NODE_COUNT] = std::array::from_fn(|k| {
                Point::new(rng.random_range(-5.0..5.0), crate::path::node_y(k))
            });
            let o = Obstacle {
                center: Point::new(rng.random_range(-7.0..7.0), rng.random_range(-14.0..12.0)),
                radius_m: rng.random_range(0.5..2.0),
                danger: 1.0,
                velocity: crate::scene::Velocity::zeros(),
            };
            let samples: Vec<Point> = (0..SAMPLE_COUNT).map(|j| sample_of(&nodes, j)).collect();
            let xs: [f64; SAMPLE_COUNT] = std::array::from_fn(|j| samples[j].x);
            let ys: [f64; SAMPLE_COUNT] = std::array::from_fn(|j| samples[j].y);
            let all = samples
                .iter()
                .map(|s| {
                    let (dx, dy) = (s.x - o.center.x, s.y - o.center.y);
                    dx * dx + dy * dy
                })
                .fold(f64::INFINITY, f64::min);
            assert_eq!(nearest_sample_dist2(&nodes, &xs, &ys, &o), all);
        }
    }

    #[test]
    fn with_moving_obstacles_the_ranking_reward_is_the_total_reward_to_rounding() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut checked = 0;
        while checked < 500 {
            let clock = Clock {
                depart_s: rng.random_range(0.0..100.0),
                speed_mps: rng.random_range(0.5..2.0),
            };
            let obstacles: Vec<Obstacle> = (0..rng.random_range(1..4))
                .map(|_| {
                    let (vx, vy) = (rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
                    let t = clock.depart_s + rng.random_range(0.0..16.0);
                    let (x, y) = (rng.random_range(-5.0..5.0), rng.random_range(-12.0..10.0));
                    Obstacle::moving(x - t * vx, y - t * vy, 1.0, 0.9, vx, vy).unwrap()
                })
                .collect();
            let Ok(scene) = Scene::timed(0.0, -1.0, &obstacles, clock, "/obstacles", true) else {
                continue;
            };
            let u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
            let p = Preset::Default.personality();
            let (exact, fast) = (total_reward(&scene, &p, &u), ranking_reward(&scene, &p, &u));
            assert!((exact - fast).abs() < 1e-12, "{exact} vs {fast}");
            checked += 1;
        }
    }

    #[test]
    fn every_sample_on_or_inside_a_moving_obstacle_lies_in_its_runs() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let mut near_edge = 0;
        for case in 0..4000 {
            let clock = Clock {
                depart_s: rng.random_range(0.0..5_000.0),
                speed_mps: rng.random_range(0.3..2.5),
            };
            let u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
            let scene = Scene::timed(0.0, -1.0, &[], clock, "/obstacles", true).unwrap();
            let nodes = *Path::from_free_nodes_unchecked(&scene, &u).nodes();
            let timing = Timing::of(&nodes, clock);
            let times = sample_times(&nodes, clock);
            // A velocity up to 15 m/s; every fourth case moves with the
            // walker along a segment (the distance is then constant in k).
            let j = rng.random_range(0..SAMPLE_COUNT);
            let w = if case % 4 == 0 {
                let i = (j / SAMPLES_PER_SEGMENT).min(SEGMENT_COUNT - 1);
                let p = nodes[i + 1] - nodes[i];
                p * (clock.speed_mps / p.norm())
            } else {
                let (a, m) = (
                    rng.random_range(0.0..std::f64::consts::TAU),
                    rng.random_range(0.0..15.0),
                );
                nalgebra::Vector2::new(m * a.cos(), m * a.sin())
            };
            // Its centre at sample j's time: about r away from the sample,
            // exactly r up to rounding in half the cases.
            let r = rng.random_range(0.5..2.0);
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = if case % 2 == 0 {
                r
            } else {
                r * rng.random_range(0.5..1.5)
            };
            let s = sample_of(&nodes, j);
            let at = s + nalgebra::Vector2::new(a.cos(), a.sin()) * d;
            let o = Obstacle::moving(
                at.x - times[j] * w.x,
                at.y - times[j] * w.y,
                r,
                0.9,
                w.x,
                w.y,
            )
            .unwrap();
            let runs = moving_runs(&nodes, &timing, &o);
            for (k, t) in times.iter().enumerate() {
                let c = o.center_at(*t);
                let delta = (sample_of(&nodes, k) - c).norm_squared() - r * r;
                near_edge += usize::from(delta.abs() < 1e-9);
                if delta <= 0.0 {
                    assert!(
                        runs.iter().any(|run| run.contains(&k)),
                        "case {case}: sample {k} (δ = {delta:e}) outside every run {runs:?}"
                    );
                }
            }
        }
        assert!(near_edge > 1000, "{near_edge} samples near an edge");
    }

    #[test]
    fn a_moving_obstacle_that_cannot_reach_the_corridor_in_time_does_not_count() {
        let clock = Clock::default();
        // Crossing y = 0 from far right at 2 m/s: it reaches the corridor
        // long after the walker has left it.
        let late = Obstacle::moving(1_000.0, 0.0, 1.0, 0.9, -2.0, 0.0).unwrap();
        assert!(!reaches_corridor(&late, clock));
        // The same, timed to cross while the walker is in the corridor.
        let timely = Obstacle::moving(20.0, 0.0, 1.0, 0.9, -2.0, 0.0).unwrap();
        assert!(reaches_corridor(&timely, clock));
        // Moving away from the corridor, starting inside it.
        let leaving = Obstacle::moving(0.0, 0.0, 1.0, 0.9, 15.0, 0.0).unwrap();
        assert!(reaches_corridor(&leaving, clock));
        // Just out of reach: parallel to the wall, 1.001 m beyond it.
        let beside = Obstacle::moving(7.001, -50.0, 1.0, 0.9, 0.0, 3.0).unwrap();
        assert!(!reaches_corridor(&beside, clock));
        let touching = Obstacle::moving(6.0, -50.0, 1.0, 0.9, 0.0, 3.0).unwrap();
        assert!(reaches_corridor(&touching, clock));
        let scene = Scene::timed(0.0, 0.0, &[late, timely], clock, "/obstacles", true).unwrap();
        assert_eq!(counting_obstacles(&scene, 0.1).count(), 1);
    }

    #[test]
    fn the_ranking_reward_is_the_total_reward_to_rounding() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for case in 0..2000 {
            let obstacles: Vec<Obstacle> = (0..case % 6)
                .map(|_| Obstacle {
                    center: Point::new(rng.random_range(-5.0..5.0), rng.random_range(-12.0..10.0)),
                    radius_m: rng.random_range(0.5..2.0),
                    danger: rng.random_range(0.0..1.0),
                    velocity: crate::scene::Velocity::zeros(),
                })
                .collect();
            let Ok(scene) = Scene::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                &obstacles,
            ) else {
                continue;
            };
            // Nodes on the centre line, the boundary lines and the walls
            // (where the Heaviside counts flip), and paths with turns of
            // exactly 30° (where R2 flips), besides random ones.
            let mut u: [f64; 10] = std::array::from_fn(|_| {
                if rng.random_bool(0.3) {
                    [0.0, 4.5, -4.5, 5.0, -5.0, 1e-17, -1e-17][rng.random_range(0..7)]
                } else {
                    rng.random_range(-5.0..5.0)
                }
            });
            if case % 5 == 0 {
                // Segment k+1 turned by 30° from segment k (Δy = 2 each).
                let k = rng.random_range(1..8);
                let phi = (u[k] - u[k - 1]).atan2(2.0) + 30f64.to_radians();
                u[k + 1] = (u[k] + 2.0 * phi.tan()).clamp(-5.0, 5.0);
            }
            let p = default().with_side(if case % 2 == 0 {
                WalkingSide::Left
            } else {
                WalkingSide::Right
            });
            let (exact, fast) = (total_reward(&scene, &p, &u), ranking_reward(&scene, &p, &u));
            assert!(
                (exact - fast).abs() <= 1e-12 * exact.abs().max(1.0),
                "case {case}: {exact} vs {fast}"
            );
        }
    }

    #[test]
    fn a_straight_centre_path_counts_every_sample_as_wrong_side_for_keep_left() {
        let e = eval(0.0, 0.0, None, [0.0; 10], &default());
        let c = e.reward.components;
        // R1 = -11·4 + 40 = -4.
        assert!((c.shortest_path.raw - -4.0).abs() < EPS);
        assert_eq!(c.direction_change.raw, 0.0);
        assert_eq!(c.parallel.raw, 0.0);
        // θ(0) = 1: all 221 samples on the centre line are on the wrong side.
        assert_eq!(c.walking_side.raw, -221.0);
        assert_eq!(c.boundary.raw, 0.0);
        assert_eq!(c.obstacle.raw, 0.0);
        let total = 0.004 * -4.0 + 0.002 * -221.0;
        assert!((e.reward.total - total).abs() < EPS);
        assert!((e.metrics.length_m - 22.0).abs() < EPS);
        assert_eq!(e.metrics.min_clearance_m, None);
        assert!(e.metrics.obstacle_clearances_m.is_empty());
    }

    #[test]
    fn several_obstacles_add_their_terms_and_report_each_clearance_in_order() {
        let a = Obstacle::new(-1.0, 0.0, 1.0, 0.5).unwrap();
        let b = Obstacle::new(2.0, 4.0, 1.5, 0.9).unwrap();
        let c = Obstacle::new(-1.2, -6.0, 0.5, 0.0).unwrap();
        let u = [-1.0, -0.5, 0.0, 0.3, 0.8, 1.0, 1.4, 1.1, 0.2, -0.4];
        let p = default();
        let one = |o: Obstacle| eval(-1.0, -1.0, Some(o), u, &p);
        let all = {
            let scene = Scene::new(-1.0, -1.0, &[a, b, c]).unwrap();
            evaluate(&scene, &p, &Path::from_free_nodes(&scene, &u).unwrap())
        };
        let (ea, eb, ec) = (one(a), one(b), one(c));
        let sum = ea.reward.components.obstacle.raw
            + eb.reward.components.obstacle.raw
            + ec.reward.components.obstacle.raw;
        assert!((all.reward.components.obstacle.raw - sum).abs() < 1e-12);
        let each: Vec<f64> = [&ea, &eb, &ec]
            .iter()
            .map(|e| e.metrics.min_clearance_m.unwrap())
            .collect();
        assert_eq!(all.metrics.obstacle_clearances_m, each);
        let min = each.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(all.metrics.min_clearance_m, Some(min));
        // Everything but R6 ignores the obstacles.
        assert_eq!(
            all.reward.components.walking_side,
            ea.reward.components.walking_side
        );
    }

    #[test]
    fn keep_right_counts_the_centre_line_as_wrong_too_and_the_left_half_as_wrong() {
        let right = default().with_side(WalkingSide::Right);
        let e = eval(0.0, 0.0, None, [0.0; 10], &right);
        assert_eq!(e.reward.components.walking_side.raw, -221.0);
        let e = eval(-1.0, -1.0, None, [-1.0; 10], &right);
        assert_eq!(e.reward.components.walking_side.raw, -221.0);
        let e = eval(-1.0, -1.0, None, [-1.0; 10], &default());
        assert_eq!(e.reward.components.walking_side.raw, 0.0);
    }

    #[test]
    fn a_path_hugging_the_wall_counts_every_sample_near_the_boundary() {
        let e = eval(-5.0, -5.0, None, [-5.0; 10], &default());
        assert_eq!(e.reward.components.boundary.raw, -221.0);
        assert_eq!(e.metrics.boundary_samples, 221);
        // Exactly at 4.5 counts (θ(0) = 1); just inside does not.
        let e = eval(-4.5, -4.5, None, [-4.5; 10], &default());
        assert_eq!(e.reward.components.boundary.raw, -221.0);
        let e = eval(-4.49, -4.49, None, [-4.49; 10], &default());
        assert_eq!(e.reward.components.boundary.raw, 0.0);
    }

    #[test]
    fn a_zig_zag_triggers_direction_changes_and_lateral_movement() {
        // Nodes alternate -2, -4: each segment has |dx| = 2 after the first.
        let u = [-2.0, -4.0, -2.0, -4.0, -2.0, -4.0, -2.0, -4.0, -2.0, -4.0];
        let e = eval(-2.0, -4.0, None, u, &default());
        let c = e.reward.components;
        // Segments: (0,2), then (-2,2),(2,2) alternating ×9, then (0,2) to the goal.
        // Angle (0,2)->(-2,2) = 45°; (-2,2)->(2,2) = 90°; last (-2,2)->(0,2) = 45°.
        assert_eq!(c.direction_change.raw, -10.0);
        assert_eq!(e.metrics.direction_changes, 10);
        // R3 = Σ|dx| over segments = 9·2 = 18.
        assert!((c.parallel.raw - -18.0).abs() < 1e-9);
        // R1 = -(2·4 + 9·8) + 40 = -40.
        assert!((c.shortest_path.raw - -40.0).abs() < 1e-9);
    }

    #[test]
    fn an_angle_of_exactly_ninety_degrees_or_a_straight_continuation_are_handled() {
        assert!((angle_deg((1.0, 0.0), (0.0, 2.0)) - 90.0).abs() < 1e-12);
        assert_eq!(angle_deg((0.0, 2.0), (0.0, 2.0)), 0.0);
        assert!((angle_deg((1.0, 1.0), (-1.0, -1.0)) - 180.0).abs() < 1e-12);
    }

    #[test]
    fn an_obstacle_crossed_at_its_centre_costs_the_hand_computed_sum() {
        // Straight path x = -1 through an obstacle centred at (-1, 0), r = 1, d = 0.5.
        let o = Obstacle::new(-1.0, 0.0, 1.0, 0.5).unwrap();
        let e = eval(-1.0, -1.0, Some(o), [-1.0; 10], &default());
        // Samples at y = -12 + 0.1 j; inside when |y| < 1 (j = 111..=129), on the
        // edge (δ = 0) at y = ±1 (j = 110, 130: exactly ±1 only up to rounding).
        let mut expect = 0.0;
        for j in 0..=220 {
            let s = Path::from_free_nodes(&Scene::new(-1.0, -1.0, &[]).unwrap(), &[-1.0; 10])
                .unwrap()
                .sample(j);
            let delta = s.y * s.y - 1.0;
            expect += if delta < 0.0 {
                delta * 0.25
            } else if delta > 0.0 {
                0.01 * 0.25
            } else {
                0.0
            };
        }
        assert!((e.reward.components.obstacle.raw - expect).abs() < 1e-12);
        // Some 19 samples inside, the deepest (y = 0) worth -1·d² = -0.25.
        assert!(expect < -2.0 && expect > -5.0, "{expect}");
        assert!((e.metrics.min_clearance_m.unwrap() - -1.0).abs() < 1e-9);
    }

    #[test]
    fn an_obstacle_touched_at_its_edge_adds_nothing_for_that_sample() {
        // Obstacle at (0, -2), r = 1: the straight path x = -1 touches it at
        // sample j = 100 (y = -2), where δ = 0 exactly.
        let o = Obstacle::new(0.0, -2.0, 1.0, 1.0).unwrap();
        let e = eval(-1.0, -1.0, Some(o), [-1.0; 10], &default());
        let mut outside = 0;
        let scene = Scene::new(-1.0, -1.0, &[]).unwrap();
        let path = Path::from_free_nodes(&scene, &[-1.0; 10]).unwrap();
        for j in 0..=220 {
            let s = path.sample(j);
            let delta = s.x * s.x + (s.y + 2.0).powi(2) - 1.0;
            assert!(delta >= 0.0);
            if delta > 0.0 {
                outside += 1;
            }
        }
        assert_eq!(outside, 220);
        assert!((e.reward.components.obstacle.raw - 220.0 * 0.01).abs() < 1e-12);
        assert!(e.metrics.min_clearance_m.unwrap().abs() < 1e-12);
    }

    #[test]
    fn danger_zero_makes_the_obstacle_worth_nothing() {
        let o = Obstacle::new(-1.0, 0.0, 2.0, 0.0).unwrap();
        let e = eval(-1.0, -1.0, Some(o), [-1.0; 10], &default());
        assert_eq!(e.reward.components.obstacle.raw, 0.0);
    }

    #[test]
    fn total_reward_equals_the_breakdown_total() {
        let o = Obstacle::new(0.5, 1.0, 1.5, 0.7).unwrap();
        let scene = Scene::new(2.0, -3.0, &[o]).unwrap();
        let u = [1.0, 0.5, -0.2, -1.5, -2.5, -3.0, -3.1, -2.0, -4.7, -3.3];
        let p = Personality::new(
            Weights {
                obstacle: 0.3,
                ..Weights::DEFAULT
            },
            12.0,
            WalkingSide::Right,
        )
        .unwrap();
        let path = Path::from_free_nodes(&scene, &u).unwrap();
        let e = evaluate(&scene, &p, &path);
        assert_eq!(total_reward(&scene, &p, &u), e.reward.total);
        let c = e.reward.components;
        let sum = c.shortest_path.weighted
            + c.direction_change.weighted
            + c.parallel.weighted
            + c.walking_side.weighted
            + c.boundary.weighted
            + c.obstacle.weighted;
        assert!((sum - e.reward.total).abs() < 1e-12);
    }
}
