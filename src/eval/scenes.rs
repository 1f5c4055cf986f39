//! The fixed scenes of the behaviours and the report's figures: paper
//! Figure 4's (a)–(d), built around the policy's own path in (a), the "among
//! others" obstacles and the several-obstacle panels.

use crate::path::{FREE_NODES, Path};
use crate::scene::{Obstacle, Scene};

/// The scenes of docs/model.md §8 / paper Figure 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureScenes {
    /// (a) no obstacle, start and goal on the left half.
    pub a: Scene,
    /// (b) an obstacle well away from (a)'s path.
    pub b: Scene,
    /// (c) an obstacle on (a)'s path, danger 0.1.
    pub c: Scene,
    /// (d) the same obstacle, danger 1.
    pub d: Scene,
}

/// Start and goal of (a), and the obstacle radius and height of (c)/(d).
const FIG_START_X: f64 = -1.5;
const FIG_GOAL_X: f64 = -2.5;
const FIG_OBSTACLE_Y: f64 = 0.0;
const FIG_RADIUS_M: f64 = 1.0;

impl FigureScenes {
    /// Scene (a), the one to plan first: the others are built around its path.
    pub fn scene_a() -> Scene {
        Scene::new(FIG_START_X, FIG_GOAL_X, &[]).expect("valid")
    }

    /// The scenes, the (c)/(d) obstacle centred on (a)'s path `a_path`.
    pub fn new(a_path: &[f64; FREE_NODES]) -> Self {
        let a = Self::scene_a();
        let b = a
            .with_obstacles(&[Obstacle::new(3.0, 2.0, 1.0, 0.8).expect("valid")])
            .expect("valid");
        let x = path_x_at(&a, a_path, FIG_OBSTACLE_Y);
        let on = |d| {
            a.with_obstacles(&[Obstacle::new(x, FIG_OBSTACLE_Y, FIG_RADIUS_M, d).expect("valid")])
                .expect("valid")
        };
        FigureScenes {
            a,
            b,
            c: on(0.1),
            d: on(1.0),
        }
    }

    /// The (c)/(d) scene at another danger.
    pub fn at_danger(&self, danger: f64) -> Scene {
        let o = self.c.obstacles()[0];
        self.c
            .with_obstacles(&[
                Obstacle::new(o.center.x, o.center.y, o.radius_m, danger).expect("valid")
            ])
            .expect("valid")
    }
}

/// Two obstacles of the "among others" check, off (a)'s path: one behind
/// the swept obstacle on the far side, one ahead near the other wall.
pub(super) fn among_others(fig: &FigureScenes) -> [Obstacle; 2] {
    let o = fig.c.obstacles()[0];
    let far = if o.center.x < 0.0 { 3.2 } else { -3.2 };
    [
        Obstacle::new(far, -6.0, 1.0, 0.6).expect("valid"),
        Obstacle::new(far * 0.9, 6.0, 0.8, 0.9).expect("valid"),
    ]
}

/// `scene` with `others` added after its own obstacles.
pub(super) fn with_others(scene: &Scene, others: &[Obstacle]) -> Scene {
    let mut all = scene.obstacles().to_vec();
    all.extend_from_slice(others);
    scene.with_obstacles(&all).expect("valid")
}

/// The several-obstacle panels of the report: a scene with two obstacles
/// and one with three, each drawn with the policy, optimiser and SFM paths.
pub(super) fn multi_obstacle_scenes() -> [(&'static str, &'static str, Scene); 2] {
    let o = |x, y, r, d| Obstacle::new(x, y, r, d).expect("valid");
    [
        (
            "e",
            "(e) two obstacles: a bin and a puddle",
            Scene::new(
                -1.0,
                -1.5,
                &[o(-1.2, -4.0, 1.0, 0.9), o(-2.5, 4.0, 1.5, 0.4)],
            )
            .expect("valid"),
        ),
        (
            "f",
            "(f) three obstacles: two pillars and a scooter",
            Scene::new(
                -2.0,
                -1.0,
                &[
                    o(-2.0, -6.0, 0.8, 1.0),
                    o(-0.5, 0.0, 1.2, 0.7),
                    o(-3.5, 5.0, 1.0, 0.5),
                ],
            )
            .expect("valid"),
        ),
    ]
}

/// `x` of the path at height `y` (linear between nodes).
fn path_x_at(scene: &Scene, u: &[f64; FREE_NODES], y: f64) -> f64 {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let j = ((y - crate::scene::START_Y_M) / 0.1).round() as usize;
    path.sample(j).x
}
