//! The policy's observation (layout `pedplan-obs-v2`) and the mapping of its
//! output back to node positions.
//!
//! v2 gates the obstacle's geometry by its *effective danger*
//! `e = danger · sqrt(ρ_obstacle)` (R6 is proportional to `e²`): the geometry
//! features are multiplied by `min(1, 4e)`, so an obstacle that cannot change
//! the reward (danger 0, or obstacle weight 0) is observed exactly as no
//! obstacle, and the policy's path is then exactly the obstacle-free one.
//!
//! Keep-right is served by mirroring (SPEC §5): a keep-right query is mirrored
//! `x → -x` into the keep-left problem, planned, and its path mirrored back, so
//! the network only ever sees keep-left scenes.
//!
//! Only weight *ratios* matter (SPEC §5), so the weights enter the observation
//! as `ρ_i = (κ_i/κ_1) / (κ_i^default/κ_1^default)` for the five components
//! other than `shortest_path`: the default personality has every `ρ_i = 1`.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::error::ValidationError;
use crate::path::{FREE_NODES, node_y};
use crate::personality::{COMPONENT_KEYS, Personality, WalkingSide, Weights};
use crate::scene::{GOAL_Y_M, START_Y_M, Scene, WALL_X_M};

/// The observation layout this build understands.
pub const OBS_VERSION: &str = "pedplan-obs-v2";
/// Observation width `D`.
pub const OBS_DIM: usize = 16;
/// Names of the observation's entries, in order (written to model cards).
pub const OBS_LAYOUT: [&str; OBS_DIM] = [
    "start_x/5",
    "goal_x/5",
    "g * obstacle_present",
    "g * obstacle_x/5",
    "g * (obstacle_y+1)/11",
    "g * (radius-1.25)/0.75",
    "g * danger",
    "e^2 = rho_obstacle * danger^2",
    "g * (obstacle_x - straight_line_x(obstacle_y))/5",
    "g * (gap_left_of_obstacle_m)/10",
    "g * (gap_right_of_obstacle_m)/10",
    "rho_direction_change/2",
    "rho_parallel/2",
    "rho_walking_side/2",
    "rho_boundary/2",
    "rho_obstacle/2",
];

/// The ratio `ρ_i` of each of the five non-`shortest_path` weights to the
/// default ratio, or `None` when `κ_1 = 0` (no ratio exists).
pub fn weight_ratios(w: &Weights) -> Option<[f64; 5]> {
    let d = Weights::DEFAULT.as_array();
    let a = w.as_array();
    if a[0] <= 0.0 {
        return None;
    }
    Some(std::array::from_fn(|i| {
        (a[i + 1] / a[0]) / (d[i + 1] / d[0])
    }))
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
    pub fn as_array(&self) -> [RatioRange; 5] {
        [
            self.direction_change,
            self.parallel,
            self.walking_side,
            self.boundary,
            self.obstacle,
        ]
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
        let d = Weights::DEFAULT.as_array();
        for (i, range) in self.as_array().iter().enumerate() {
            let r = rho[i];
            if !(range.min..=range.max).contains(&r) {
                let key = COMPONENT_KEYS[i + 1];
                let scale = p.weights.shortest_path / d[0];
                e.push(
                    format!("/personality/weights/{key}"),
                    format!(
                        "model {model_id:?} was trained for {key} between {:.6} and {:.6} at this shortest_path weight ({}-{} x the default ratio {key}/shortest_path); got {}. Bring it into that range, or use \"planner\": \"optimizer\", which plans any personality",
                        range.min * d[i + 1] * scale,
                        range.max * d[i + 1] * scale,
                        range.min,
                        range.max,
                        p.weights.as_array()[i + 1]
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

/// The observation of a keep-left scene with weight ratios `rho`.
pub fn observe(scene: &Scene, rho: &[f64; 5]) -> [f32; OBS_DIM] {
    let mut o = [0f64; OBS_DIM];
    o[0] = scene.start().x / WALL_X_M;
    o[1] = scene.goal().x / WALL_X_M;
    if let Some(ob) = scene.obstacle() {
        let g = obstacle_gate(ob.danger, rho[4]);
        o[2] = g;
        o[3] = g * ob.center.x / WALL_X_M;
        o[4] = g * (ob.center.y + 1.0) / 11.0;
        o[5] = g * (ob.radius_m - 1.25) / 0.75;
        o[6] = g * ob.danger;
        o[7] = rho[4] * ob.danger * ob.danger;
        o[8] = g * (ob.center.x - straight_x(scene, ob.center.y)) / WALL_X_M;
        o[9] = g * (ob.center.x - ob.radius_m + WALL_X_M) / 10.0;
        o[10] = g * (WALL_X_M - ob.center.x - ob.radius_m) / 10.0;
    }
    for i in 0..5 {
        o[11 + i] = rho[i] / 2.0;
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
        let scene = Scene::new(2.0, -1.0, Some(o)).unwrap();
        let right = encode(&scene, &Preset::KeepRight.personality()).unwrap();
        let left = encode(&scene.mirrored(), &Preset::Default.personality()).unwrap();
        assert!(right.mirrored && !left.mirrored);
        assert_eq!(right.obs, left.obs);
        let out = [1.0f32; 10];
        assert_eq!(decode(&right, &out), [-1.0; 10]);
    }

    #[test]
    fn the_prior_map_reproduces_the_straight_line() {
        let scene = Scene::new(-3.0, 4.0, None).unwrap();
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
        let plain = Scene::new(-1.0, 2.0, None).unwrap();
        let rho = [1.0; 5];
        for (danger, rho_obstacle) in [(0.0, 1.0), (0.7, 0.0)] {
            let o = Obstacle::new(-0.5, 0.0, 1.0, danger).unwrap();
            let scene = plain.with_obstacle(Some(o)).unwrap();
            let mut r = rho;
            r[4] = rho_obstacle;
            assert_eq!(observe(&scene, &r), observe(&plain, &r));
        }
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
