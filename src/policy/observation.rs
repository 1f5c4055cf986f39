//! The policy's observation (layout `pedplan-obs-v3`) and the mapping of its
//! output back to node positions.
//!
//! v3 sees up to [`OBS_SLOTS`] obstacles, each in a slot of nine features,
//! slots filled in order along the corridor (by centre `y`, then `x`), unused
//! slots all zero. Only obstacles that can change the reward *count*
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
use crate::scene::{GOAL_Y_M, MAX_OBSTACLES, Obstacle, START_Y_M, Scene, WALL_X_M};

/// The observation layout this build understands.
pub const OBS_VERSION: &str = "pedplan-obs-v3";
/// Obstacle slots of the observation: the most counting obstacles a v3
/// model takes (`max_obstacles` of its card).
pub const OBS_SLOTS: usize = 4;
/// Features per obstacle slot.
pub const SLOT_DIM: usize = 9;
/// Where the slots begin.
const SLOT_BASE: usize = 2;
/// Where the five weight ratios begin.
const RHO_BASE: usize = SLOT_BASE + OBS_SLOTS * SLOT_DIM;
/// Observation width `D`.
pub const OBS_DIM: usize = RHO_BASE + 5;
/// Names of one slot's features (`g` the slot's gate).
const SLOT_LAYOUT: [&str; SLOT_DIM] = [
    "g",
    "g * obstacle_x/5",
    "g * (obstacle_y+1)/11",
    "g * (radius-1.25)/0.75",
    "g * danger",
    "e^2 = rho_obstacle * danger^2",
    "g * (obstacle_x - straight_line_x(obstacle_y))/5",
    "g * (gap_left_of_obstacle_m)/10",
    "g * (gap_right_of_obstacle_m)/10",
];

/// Names of the observation's entries, in order (written to model cards).
pub fn obs_layout() -> Vec<String> {
    let mut names = vec!["start_x/5".to_string(), "goal_x/5".to_string()];
    for slot in 0..OBS_SLOTS {
        for f in SLOT_LAYOUT {
            names.push(format!("obstacle slot {slot} (by y): {f}"));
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
/// in slot order (along the corridor: by `y`, then `x`, then the client's
/// order). Only these count against a model's `max_obstacles`.
pub fn counting_obstacles(scene: &Scene, rho_obstacle: f64) -> ([Obstacle; MAX_OBSTACLES], usize) {
    let mut out = [scene.obstacles().first().copied().unwrap_or(Obstacle {
        center: crate::scene::Point::new(0.0, 0.0),
        radius_m: 1.0,
        danger: 0.0,
        velocity: crate::scene::Velocity::zeros(),
    }); MAX_OBSTACLES];
    let mut n = 0;
    for o in crate::reward::counting_obstacles(scene, rho_obstacle) {
        out[n] = *o;
        n += 1;
    }
    // A stable sort keeps the client's order among equal (y, x).
    out[..n].sort_by(|a, b| {
        a.center
            .y
            .total_cmp(&b.center.y)
            .then(a.center.x.total_cmp(&b.center.x))
    });
    (out, n)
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

/// One encoded query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoded {
    pub obs: [f32; OBS_DIM],
    /// Whether the query was mirrored (keep-right) and the output must be too.
    pub mirrored: bool,
}

/// The straight line S→G at height `y`.
fn straight_x(scene: &Scene, y: f64) -> f64 {
    let (xs, xg) = (scene.start().x, scene.goal().x);
    xs + (xg - xs) * (y - START_Y_M) / (GOAL_Y_M - START_Y_M)
}

/// The gate `g = min(1, 4e)` of the obstacle's geometry features, `e` the
/// effective danger `danger · sqrt(ρ_obstacle)`.
pub fn obstacle_gate(danger: f64, rho_obstacle: f64) -> f64 {
    (4.0 * danger * rho_obstacle.max(0.0).sqrt()).min(1.0)
}

/// The observation of a keep-left scene with weight ratios `rho`. Counting
/// obstacles past [`OBS_SLOTS`] are not seen (callers refuse such queries
/// first: [`counting_obstacle_count`]).
pub fn observe(scene: &Scene, rho: &[f64; 5]) -> [f32; OBS_DIM] {
    let mut o = [0f64; OBS_DIM];
    o[0] = scene.start().x / WALL_X_M;
    o[1] = scene.goal().x / WALL_X_M;
    let (slots, n) = counting_obstacles(scene, rho[4]);
    for (slot, ob) in slots[..n.min(OBS_SLOTS)].iter().enumerate() {
        let b = SLOT_BASE + slot * SLOT_DIM;
        let g = obstacle_gate(ob.danger, rho[4]);
        o[b] = g;
        o[b + 1] = g * ob.center.x / WALL_X_M;
        o[b + 2] = g * (ob.center.y + 1.0) / 11.0;
        o[b + 3] = g * (ob.radius_m - 1.25) / 0.75;
        o[b + 4] = g * ob.danger;
        o[b + 5] = rho[4] * ob.danger * ob.danger;
        o[b + 6] = g * (ob.center.x - straight_x(scene, ob.center.y)) / WALL_X_M;
        o[b + 7] = g * (ob.center.x - ob.radius_m + WALL_X_M) / 10.0;
        o[b + 8] = g * (WALL_X_M - ob.center.x - ob.radius_m) / 10.0;
    }
    for i in 0..5 {
        o[RHO_BASE + i] = rho[i] / 2.0;
    }
    o.map(|v| v as f32)
}

/// Encodes a query; `None` when the weights have no ratio (`κ_1 = 0`).
pub fn encode(scene: &Scene, p: &Personality) -> Option<Encoded> {
    let rho = weight_ratios(&p.weights)?;
    let mirrored = p.walking_side == WalkingSide::Right;
    let scene = if mirrored { scene.mirrored() } else { *scene };
    Some(Encoded {
        obs: observe(&scene, &rho),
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
