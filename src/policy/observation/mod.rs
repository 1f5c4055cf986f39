//! The policy's observation (layout `pedplan-obs-v4`) and the mapping of its
//! output back to node positions.
//!
//! v4 sees up to [`OBS_SLOTS`] obstacles, each in a slot of thirteen
//! features, slots filled in order along the corridor, unused slots all zero.
//!
//! An obstacle is seen where it is when the straight-line walker S→G comes
//! nearest to it (the authors' predicted point of conflict, for a still
//! obstacle its centre), with its velocity in the walker's own units and the
//! offset from that walker to it at that moment. Only these matter: a sample
//! `arc` metres along a path is reached at `τ0 + arc/v`, where the obstacle
//! is at `o + τ0·w + arc·(w/v)`, so the departure and the walking speed enter
//! only through the centre at departure and the ratio `w/v` (metres the
//! obstacle moves per metre walked). Slots are ordered by that point's `y`,
//! then `x`. Only obstacles that can change the reward *count*
//! (danger > 0 and obstacle weight > 0; see [`counting_obstacles`]): the
//! others never reach the network, so they cannot change the policy's path.
//!
//! Each slot's geometry is gated by the obstacle's *effective danger*
//! `e = danger · sqrt(ρ_obstacle)` (R6 is proportional to `e²`): the features
//! are multiplied by `g = min(1, 4e)`, so an obstacle whose danger falls to 0
//! fades continuously into an empty slot.
//!
//! Keep-right is served by mirroring (docs/model.md §6): a keep-right query is
//! mirrored `x → -x` into the keep-left problem, planned, and its path
//! mirrored back, so the network only ever sees keep-left scenes.
//!
//! Only weight *ratios* matter (docs/model.md §6), so the weights enter the
//! observation as `ρ_i = (κ_i/κ_1) / (κ_i^default/κ_1^default)` for the five
//! components other than `shortest_path`: the default personality has every
//! `ρ_i = 1`.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::components::PerComponent;
use crate::error::ValidationError;
use crate::path::{FREE_NODES, node_y};
use crate::personality::{Personality, WalkingSide, Weights};
use crate::scene::{GOAL_Y_M, MAX_OBSTACLES, Obstacle, Point, START_Y_M, Scene, WALL_X_M};

type Vector = nalgebra::Vector2<f64>;

pub mod v3;

/// The observation layout this build writes (and reads, beside [`v3`]).
pub const OBS_VERSION: &str = "pedplan-obs-v4";
/// Obstacle slots of the observation: the most counting obstacles a v4
/// model takes (`max_obstacles` of its card).
pub const OBS_SLOTS: usize = 4;
/// Features per obstacle slot.
pub const SLOT_DIM: usize = 13;
/// Where the slots begin.
pub const SLOT_BASE: usize = 2;
/// Where the five weight ratios begin.
const RHO_BASE: usize = SLOT_BASE + OBS_SLOTS * SLOT_DIM;
/// Observation width `D`.
pub const OBS_DIM: usize = RHO_BASE + 5;
/// Names of one slot's features (`g` the slot's gate).
/// `c` is the obstacle's still image when the straight-line walker comes
/// nearest ([`Sighting::image`]; a still obstacle's centre), clamped to
/// [-15, 15] × [-24, 22]; `u = w/v` its velocity over the walking speed,
/// `squash(u) = u / (1 + |u|/4)`, and `rel` the offset from that walker to
/// the obstacle's centre then (each coordinate clamped to ±20 m).
const SLOT_LAYOUT: [&str; SLOT_DIM] = [
    "g",
    "g * c_x/5",
    "g * (c_y+1)/11",
    "g * (radius-1.25)/0.75",
    "g * danger",
    "e^2 = rho_obstacle * danger^2",
    "g * (c_x - straight_line_x(c_y))/5",
    "g * (gap_left_of_c_m)/10",
    "g * (gap_right_of_c_m)/10",
    "g * squash(u)_x/2",
    "g * squash(u)_y/2",
    "g * rel_x/5",
    "g * rel_y/5",
];

/// Names of the observation's entries, in order (written to model cards).
pub fn obs_layout() -> Vec<String> {
    layout_of(&SLOT_LAYOUT)
}

/// The entries' names of a layout whose slots hold `slot` (v3 and v4 share
/// the start and goal before the slots and the weight ratios after them).
pub(super) fn layout_of(slot: &[&str]) -> Vec<String> {
    let mut names = vec!["start_x/5".to_string(), "goal_x/5".to_string()];
    for k in 0..OBS_SLOTS {
        for f in slot {
            names.push(format!("obstacle slot {k} (by y): {f}"));
        }
    }
    for key in PerComponent::KEYS.without_shortest_path() {
        names.push(format!("rho_{key}/2"));
    }
    names
}

/// Whether an obstacle can change the reward for weight ratio
/// `rho_obstacle` (the one rule of [`crate::reward::obstacle_counts`]).
pub use crate::reward::obstacle_counts as counts;

/// The obstacles of `scene` that can change the reward for `personality`,
/// in slot order (along the corridor: by the `y` of where each is when the
/// straight-line walker comes nearest ([`Sighting`]), then its `x`, then the
/// client's order), each with its sighting. Only these count against a
/// model's `max_obstacles`.
pub fn counting_obstacles(
    scene: &Scene,
    rho_obstacle: f64,
) -> ([(Obstacle, Sighting); MAX_OBSTACLES], usize) {
    let (list, n) = crate::reward::counting_obstacle_array(scene, rho_obstacle);
    // Only the counting obstacles are sighted; the slots past them stay unseen.
    let unseen = Sighting {
        center: Point::origin(),
        image: Point::origin(),
        out_of_reach: true,
        offset: Vector::zeros(),
        per_metre: Vector::zeros(),
    };
    let mut out = list.map(|o| (o, unseen));
    for (o, seen) in out[..n].iter_mut() {
        *seen = Sighting::of(scene, o);
    }
    // A stable sort keeps the client's order among equal (y, x).
    out[..n].sort_by(|(_, a), (_, b)| {
        (a.out_of_reach.cmp(&b.out_of_reach))
            .then(a.image.y.total_cmp(&b.image.y))
            .then(a.image.x.total_cmp(&b.image.x))
    });
    (out, n)
}

/// An obstacle as the walker on the straight line S→G (at the clock's
/// speed) sees it when it comes nearest: the authors' predicted point of
/// conflict, for a still obstacle its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// The obstacle's centre at that moment.
    pub center: Point,
    /// Its still image: the point beside the walker then, on the obstacle's
    /// side of the walk (the right when straight ahead or behind), as far
    /// from the walker as the obstacle is. A still obstacle passed at that
    /// place would come exactly as near; for a still obstacle it is the
    /// centre itself. The slot's position entries read it, so a moving
    /// obstacle that never comes near looks like a still one far beside the
    /// path, not one on it. Held between the walls (where the policy's still
    /// obstacles are).
    pub image: Point,
    /// Whether the image lies wholly beyond a wall: the obstacle never comes
    /// near the walk, and its slot is left empty (after the others). Never
    /// for a still obstacle.
    pub out_of_reach: bool,
    /// The offset from the walker to that centre then.
    pub offset: Vector,
    /// The obstacle's velocity over the walking speed (`w/v`).
    pub per_metre: Vector,
}

impl Sighting {
    /// Where the straight-line walker of `scene` comes nearest to `o`
    /// within its walk, and what it sees then.
    pub fn of(scene: &Scene, o: &Obstacle) -> Self {
        let clock = scene.clock();
        let (s, g) = (scene.start(), scene.goal());
        let length = (g - s).norm();
        let per_metre = o.velocity / clock.speed_mps;
        // At `a` metres along: the walker at s + a·(g − s)/length, the
        // obstacle at its departure centre + a·w/v; the offset is affine in `a`.
        let at_departure = o.center_at(clock.depart_s);
        let rel0 = at_departure - s;
        let rel_v = per_metre - (g - s) / length;
        let a = (-rel0.dot(&rel_v) / rel_v.norm_squared().max(1e-12)).clamp(0.0, length);
        let (center, offset) = (at_departure + per_metre * a, rel0 + rel_v * a);
        let image = if o.is_moving() {
            still_image(center - offset, offset, (g - s) / length)
        } else {
            center
        };
        Sighting {
            center,
            image: Point::new(image.x.clamp(-WALL_X_M, WALL_X_M), image.y),
            out_of_reach: o.is_moving() && image.x.abs() >= WALL_X_M + o.radius_m,
            offset,
            per_metre,
        }
    }
}

/// The point `‖offset‖` from `walker`, square to the walk's direction `d`,
/// on the side `offset` points to (the right of the walk when along it).
fn still_image(walker: Point, offset: Vector, d: Vector) -> Point {
    let right = Vector::new(d.y, -d.x);
    let side = if right.dot(&offset) < 0.0 { -1.0 } else { 1.0 };
    walker + right * (side * offset.norm())
}

/// How many obstacles of `scene` count for personality `p` (see [`counts`]).
pub fn counting_obstacle_count(scene: &Scene, p: &Personality) -> usize {
    let rho_obstacle = weight_ratios(&p.weights).map_or(0.0, |r| r[4]);
    crate::reward::counting_obstacles(scene, rho_obstacle).count()
}

/// The ratio `ρ_i` of each of the five non-`shortest_path` weights to the
/// default ratio, or `None` when `κ_1 = 0` (no ratio exists).
pub fn weight_ratios(w: &Weights) -> Option<[f64; 5]> {
    let d = Weights::DEFAULT;
    if w.shortest_path <= 0.0 {
        return None;
    }
    let rho = w
        .zip(d)
        .map(|(w_i, d_i)| (w_i / w.shortest_path) / (d_i / d.shortest_path));
    Some(rho.without_shortest_path())
}

/// The declared range of each ratio `ρ_i` a model was trained for (model card).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RatioRange {
    pub min: f64,
    pub max: f64,
}

/// The ranges of `ρ_i`, keyed as the weights are.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WeightRanges {
    pub direction_change: RatioRange,
    pub parallel: RatioRange,
    pub walking_side: RatioRange,
    pub boundary: RatioRange,
    pub obstacle: RatioRange,
}

impl WeightRanges {
    /// The ranges in the order of the ratios `ρ_2..ρ_6`.
    pub fn as_array(&self) -> [RatioRange; 5] {
        [
            self.direction_change,
            self.parallel,
            self.walking_side,
            self.boundary,
            self.obstacle,
        ]
    }

    /// Each range with its weight's API key, in the order of the ratios.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, RatioRange)> {
        PerComponent::KEYS
            .without_shortest_path()
            .into_iter()
            .zip(self.as_array())
    }

    /// Checks a personality against the ranges; errors name
    /// `/personality/weights/<key>` and point at the optimiser.
    pub fn check(&self, model_id: &str, p: &Personality) -> Result<(), ValidationError> {
        let Some(rho) = weight_ratios(&p.weights) else {
            return Err(ValidationError::single(
                "/personality/weights/shortest_path",
                format!(
                    "model {model_id:?} needs shortest_path > 0 (the other weights are read as ratios to it); use \"planner\": \"optimizer\" for this personality"
                ),
            ));
        };
        let mut e = ValidationError::new();
        let d = Weights::DEFAULT;
        let scale = p.weights.shortest_path / d.shortest_path;
        let (d, w) = (d.without_shortest_path(), p.weights.without_shortest_path());
        for (i, (key, range)) in self.iter().enumerate() {
            let r = rho[i];
            if !(range.min..=range.max).contains(&r) {
                e.push(
                    format!("/personality/weights/{key}"),
                    format!(
                        "model {model_id:?} was trained for {key} between {:.6} and {:.6} at this shortest_path weight ({}-{} x the default ratio {key}/shortest_path); got {}. Bring it into that range, or use \"planner\": \"optimizer\", which plans any personality",
                        range.min * d[i] * scale,
                        range.max * d[i] * scale,
                        range.min,
                        range.max,
                        w[i]
                    ),
                );
            }
        }
        e.into_result(())
    }
}

/// An observation layout this build reads: the one it writes, or v3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `pedplan-obs-v3`: still obstacles only.
    V3,
    /// `pedplan-obs-v4` ([`OBS_VERSION`]): obstacles and their motion.
    V4,
}

impl Layout {
    /// The layout of a version string, if this build reads it.
    pub fn from_version(version: &str) -> Option<Self> {
        match version {
            v3::VERSION => Some(Layout::V3),
            OBS_VERSION => Some(Layout::V4),
            _ => None,
        }
    }

    pub fn version(self) -> &'static str {
        match self {
            Layout::V3 => v3::VERSION,
            Layout::V4 => OBS_VERSION,
        }
    }

    /// Its width `D`.
    pub fn dim(self) -> usize {
        match self {
            Layout::V3 => v3::DIM,
            Layout::V4 => OBS_DIM,
        }
    }

    /// The names of its entries.
    pub fn names(self) -> Vec<String> {
        match self {
            Layout::V3 => v3::layout(),
            Layout::V4 => obs_layout(),
        }
    }

    /// Whether it reads obstacles' motion.
    pub fn reads_motion(self) -> bool {
        self == Layout::V4
    }
}

/// One encoded query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoded {
    /// The observation in its first `dim` entries (the rest zero).
    pub obs: [f32; OBS_DIM],
    /// The layout's width.
    pub dim: usize,
    /// Whether the query was mirrored (keep-right) and the output must be too.
    pub mirrored: bool,
}

impl Encoded {
    /// The observation, as wide as its layout.
    pub fn features(&self) -> &[f32] {
        &self.obs[..self.dim]
    }
}

/// The straight line S→G at height `y`.
pub(super) fn straight_x(scene: &Scene, y: f64) -> f64 {
    let (xs, xg) = (scene.start().x, scene.goal().x);
    xs + (xg - xs) * (y - START_Y_M) / (GOAL_Y_M - START_Y_M)
}

/// The gate `g = min(1, 4e)` of the obstacle's geometry features, `e` the
/// effective danger `danger · sqrt(ρ_obstacle)`.
pub fn obstacle_gate(danger: f64, rho_obstacle: f64) -> f64 {
    (4.0 * danger * rho_obstacle.max(0.0).sqrt()).min(1.0)
}

/// One obstacle's slot (the layout of [`SLOT_LAYOUT`]).
fn slot_features(
    scene: &Scene,
    ob: &Obstacle,
    seen: &Sighting,
    rho_obstacle: f64,
) -> [f64; SLOT_DIM] {
    let g = obstacle_gate(ob.danger, rho_obstacle);
    let (cx, cy) = (
        seen.image.x.clamp(-15.0, 15.0),
        seen.image.y.clamp(-24.0, 22.0),
    );
    let u = seen.per_metre / (1.0 + seen.per_metre.norm() / 4.0);
    let rel = seen.offset.map(|d| d.clamp(-20.0, 20.0));
    [
        g,
        g * cx / WALL_X_M,
        g * (cy + 1.0) / 11.0,
        g * (ob.radius_m - 1.25) / 0.75,
        g * ob.danger,
        rho_obstacle * ob.danger * ob.danger,
        g * (cx - straight_x(scene, cy)) / WALL_X_M,
        g * (cx - ob.radius_m + WALL_X_M) / 10.0,
        g * (WALL_X_M - cx - ob.radius_m) / 10.0,
        g * u.x / 2.0,
        g * u.y / 2.0,
        g * rel.x / WALL_X_M,
        g * rel.y / WALL_X_M,
    ]
}

/// The observation of a keep-left scene with weight ratios `rho`. Counting
/// obstacles past [`OBS_SLOTS`] are not seen (callers refuse such queries
/// first: [`counting_obstacle_count`]).
pub fn observe(scene: &Scene, rho: &[f64; 5]) -> [f32; OBS_DIM] {
    let mut o = [0f64; OBS_DIM];
    o[0] = scene.start().x / WALL_X_M;
    o[1] = scene.goal().x / WALL_X_M;
    let (slots, n) = counting_obstacles(scene, rho[4]);
    let shown = slots[..n.min(OBS_SLOTS)]
        .iter()
        .filter(|(_, seen)| !seen.out_of_reach);
    for (slot, (ob, seen)) in shown.enumerate() {
        let b = SLOT_BASE + slot * SLOT_DIM;
        o[b..b + SLOT_DIM].copy_from_slice(&slot_features(scene, ob, seen, rho[4]));
    }
    for i in 0..5 {
        o[RHO_BASE + i] = rho[i] / 2.0;
    }
    o.map(|v| v as f32)
}

/// Encodes a query in this build's layout; `None` when the weights have no
/// ratio (`κ_1 = 0`).
pub fn encode(scene: &Scene, p: &Personality) -> Option<Encoded> {
    encode_as(Layout::V4, scene, p)
}

/// Encodes a query in `layout`; `None` when the weights have no ratio.
pub fn encode_as(layout: Layout, scene: &Scene, p: &Personality) -> Option<Encoded> {
    let rho = weight_ratios(&p.weights)?;
    let mirrored = p.walking_side == WalkingSide::Right;
    let scene = if mirrored { scene.mirrored() } else { *scene };
    let obs = match layout {
        Layout::V4 => observe(&scene, &rho),
        Layout::V3 => {
            let mut obs = [0f32; OBS_DIM];
            v3::observe_into(&scene, &rho, &mut obs);
            obs
        }
    };
    Some(Encoded {
        obs,
        dim: layout.dim(),
        mirrored,
    })
}

/// The node positions for an encoded query from the graph's output.
pub fn decode(e: &Encoded, out: &[f32]) -> [f64; FREE_NODES] {
    std::array::from_fn(|k| {
        let x = (out[k] as f64).clamp(-WALL_X_M, WALL_X_M);
        if e.mirrored { -x } else { x }
    })
}

/// The prior path the action is parameterised around, as the linear map
/// `obs · A + c` of `PolicyGraph` (row-major `OBS_DIM × 10`, and `c`): the
/// straight line S→G, `u_k = x_s·(1 - k/11) + x_g·k/11`.
pub fn straight_line_prior() -> (Vec<f32>, Vec<f32>) {
    let mut a = vec![0f32; OBS_DIM * FREE_NODES];
    for k in 0..FREE_NODES {
        let t = (node_y(k + 1) - START_Y_M) / (GOAL_Y_M - START_Y_M);
        a[k] = (WALL_X_M * (1.0 - t)) as f32; // row 0: start_x/5
        a[FREE_NODES + k] = (WALL_X_M * t) as f32; // row 1: goal_x/5
    }
    (a, vec![0f32; FREE_NODES])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::Preset;
    use crate::scene::Obstacle;

    #[test]
    fn the_default_personality_has_unit_ratios() {
        let r = weight_ratios(&Weights::DEFAULT).unwrap();
        for v in r {
            assert!((v - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_keep_right_query_is_the_mirrored_keep_left_one() {
        let o = Obstacle::new(1.0, 0.0, 1.0, 0.5).unwrap();
        let scene = Scene::new(2.0, -1.0, &[o]).unwrap();
        let right = encode(&scene, &Preset::KeepRight.personality()).unwrap();
        let left = encode(&scene.mirrored(), &Preset::Default.personality()).unwrap();
        assert!(right.mirrored && !left.mirrored);
        assert_eq!(right.obs, left.obs);
        let out = [1.0f32; 10];
        assert_eq!(decode(&right, &out), [-1.0; 10]);
    }

    #[test]
    fn the_prior_map_reproduces_the_straight_line() {
        let scene = Scene::new(-3.0, 4.0, &[]).unwrap();
        let e = encode(&scene, &Personality::default()).unwrap();
        let (a, c) = straight_line_prior();
        let want = crate::path::straight_free_nodes(&scene);
        for k in 0..10 {
            let x: f32 = (0..OBS_DIM).map(|i| e.obs[i] * a[i * 10 + k]).sum::<f32>() + c[k];
            assert!((x as f64 - want[k]).abs() < 1e-5);
        }
    }

    #[test]
    fn an_obstacle_that_cannot_change_the_reward_is_observed_as_none() {
        let plain = Scene::new(-1.0, 2.0, &[]).unwrap();
        let rho = [1.0; 5];
        for (danger, rho_obstacle) in [(0.0, 1.0), (0.7, 0.0)] {
            let o = Obstacle::new(-0.5, 0.0, 1.0, danger).unwrap();
            let scene = plain.with_obstacles(&[o]).unwrap();
            let mut r = rho;
            r[4] = rho_obstacle;
            assert_eq!(observe(&scene, &r), observe(&plain, &r));
        }
        // Among others too: a harmless obstacle changes nothing.
        let a = Obstacle::new(2.0, -4.0, 1.0, 0.6).unwrap();
        let harmless = Obstacle::new(-0.5, 0.0, 1.0, 0.0).unwrap();
        let with = plain.with_obstacles(&[harmless, a]).unwrap();
        let without = plain.with_obstacles(&[a]).unwrap();
        assert_eq!(observe(&with, &rho), observe(&without, &rho));
    }

    #[test]
    fn slots_follow_the_corridor_whatever_the_clients_order() {
        let plain = Scene::new(-1.0, 2.0, &[]).unwrap();
        let a = Obstacle::new(2.0, 4.0, 1.0, 0.6).unwrap();
        let b = Obstacle::new(-2.0, -4.0, 0.5, 0.9).unwrap();
        let ab = observe(&plain.with_obstacles(&[a, b]).unwrap(), &[1.0; 5]);
        let ba = observe(&plain.with_obstacles(&[b, a]).unwrap(), &[1.0; 5]);
        assert_eq!(ab, ba);
        // b (y = -4) takes slot 0.
        assert!((ab[SLOT_BASE + 1] - (-2.0f32 / 5.0)).abs() < 1e-6);
        assert_eq!(obs_layout().len(), OBS_DIM);
    }

    /// A scene with one obstacle, the walker on `clock`.
    fn timed(o: Obstacle, depart_s: f64, speed_mps: f64) -> Scene {
        let clock = crate::scene::Clock {
            depart_s,
            speed_mps,
        };
        Scene::timed(-1.0, -2.0, &[o], clock, "/obstacles", true).unwrap()
    }

    #[test]
    fn a_crossing_obstacle_is_seen_where_it_meets_the_straight_line_walker() {
        // The straight-line walker from (-1, -12) to (-2, 10) at 1.1 m/s
        // reaches y = 0 after 12/22 of its walk; the obstacle crosses y = 0
        // right to left at 2 m/s and is on that line then.
        let (s, g) = (Point::new(-1.0, -12.0), Point::new(-2.0, 10.0));
        let t_meet = 3.0 + (12.0 / 22.0) * (g - s).norm() / 1.1;
        let meet_x = -1.0 - 12.0 / 22.0;
        let o = Obstacle::moving(meet_x + 2.0 * t_meet, 0.0, 1.0, 0.8, -2.0, 0.0).unwrap();
        let seen = Sighting::of(&timed(o, 3.0, 1.1), &o);
        assert!(
            (seen.center - Point::new(meet_x, 0.0)).norm() < 1e-9,
            "{seen:?}"
        );
        assert!(seen.offset.norm() < 1e-9);
        assert!((seen.per_metre - Vector::new(-2.0 / 1.1, 0.0)).norm() < 1e-12);
        // A still obstacle is seen at its centre, off the line by its offset.
        let still = Obstacle::new(2.0, 0.0, 1.0, 0.8).unwrap();
        let seen = Sighting::of(&timed(still, 3.0, 1.1), &still);
        assert_eq!(seen.center, still.center);
        assert!(seen.per_metre.norm() == 0.0 && seen.offset.x > 2.9);
    }

    #[test]
    fn a_moving_obstacle_is_drawn_beside_the_walk_as_near_as_it_comes() {
        // It passes 2 m ahead of the walker (from (-1, -12) at 1 m/s, leaving
        // at 0), crossing y = 0 right to left: nearest when the walker is at
        // y = -2, the obstacle 2 m ahead on the line. Its image stands 2 m to
        // the walker's right then (the right when straight ahead).
        let (s, g) = (Point::new(-1.0, -12.0), Point::new(-2.0, 10.0));
        let d = (g - s) / (g - s).norm();
        let walk_10 = s + d * 10.0;
        let ahead = walk_10 + d * 2.0;
        // At 10 s it is 2 m ahead of the walker, moving along x at 0.2 m/s.
        let o = Obstacle::moving(ahead.x - 2.0, ahead.y, 1.0, 0.8, 0.2, 0.0).unwrap();
        let seen = Sighting::of(&timed(o, 0.0, 1.0), &o);
        let walker = seen.center - seen.offset;
        let dist = seen.offset.norm();
        assert!((seen.image - walker).norm() - dist < 1e-9);
        assert!(
            (seen.image - walker).dot(&d).abs() < 1e-9,
            "square to the walk"
        );
        assert!(seen.image.x > walker.x && !seen.out_of_reach, "{seen:?}");
        // One that never comes within 9 m lies beyond the wall: its slot is empty.
        let gone = Obstacle::moving(-1.0, 0.0, 1.0, 0.9, 3.0, 0.0).unwrap();
        let scene = timed(gone, 0.0, 1.34);
        assert!(Sighting::of(&scene, &gone).out_of_reach);
        let none = Scene::timed(-1.0, -2.0, &[], scene.clock(), "/obstacles", true).unwrap();
        assert_eq!(observe(&scene, &[1.0; 5]), observe(&none, &[1.0; 5]));
    }

    #[test]
    fn departure_and_speed_enter_only_through_the_centre_at_departure_and_w_over_v() {
        // Two walkers, one leaving 10 s later at twice the speed, against
        // obstacles twice as fast that are where the first one's is at each
        // one's departure: the same problem, the same observation.
        let o1 = Obstacle::moving(6.0, 1.0, 1.0, 0.7, -1.0, 0.5).unwrap();
        let o2 = Obstacle::moving(6.0 + 20.0, 1.0 - 10.0, 1.0, 0.7, -2.0, 1.0).unwrap();
        let (a, b) = (timed(o1, 0.0, 1.0), timed(o2, 10.0, 2.0));
        assert!((o2.center_at(10.0) - o1.center_at(0.0)).norm() < 1e-12);
        let (oa, ob) = (observe(&a, &[1.0; 5]), observe(&b, &[1.0; 5]));
        for (x, y) in oa.iter().zip(&ob) {
            assert!((x - y).abs() < 1e-6, "{oa:?} vs {ob:?}");
        }
        // And motion is seen: the same centre standing still is another scene.
        let still = Obstacle::new(5.0, 1.0, 1.0, 0.7).unwrap();
        assert_ne!(observe(&timed(still, 0.0, 1.0), &[1.0; 5]), oa);
        // Keep-right with a moving obstacle is the mirrored keep-left query.
        let right = encode(&a, &Preset::KeepRight.personality()).unwrap();
        let left = encode(&a.mirrored(), &Preset::Default.personality()).unwrap();
        assert_eq!(right.obs, left.obs);
    }

    #[test]
    fn out_of_range_ratios_name_the_weight() {
        let range = RatioRange { min: 0.0, max: 4.0 };
        let ranges = WeightRanges {
            direction_change: range,
            parallel: range,
            walking_side: range,
            boundary: range,
            obstacle: range,
        };
        let mut p = Personality::default();
        assert!(ranges.check("m", &p).is_ok());
        p.weights.obstacle = 1.0; // 10x the default ratio
        let err = ranges.check("m", &p).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/personality/weights/obstacle");
        p.weights.shortest_path = 0.0;
        let err = ranges.check("m", &p).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/personality/weights/shortest_path");
    }
}
