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

/// The several-obstacle panels of the report, each drawn with the policy,
/// optimiser and SFM paths: a scene with two obstacles, one with three, and
/// two where obstacles move (drawn where each is when the straight-line
/// walker comes nearest, its track dotted).
pub(super) fn multi_obstacle_scenes() -> [(&'static str, &'static str, Scene); 4] {
    let o = |x, y, r, d| Obstacle::new(x, y, r, d).expect("valid");
    let moving = |x, y, r, d, vx, vy| Obstacle::moving(x, y, r, d, vx, vy).expect("valid");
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
        (
            "g",
            "(g) a cyclist crossing at 4 m/s and a pillar",
            // Right to left along y = 1, at x = -1.5 after 9.7 s, about when
            // a walker at 1.34 m/s gets there.
            Scene::new(
                -1.0,
                -2.0,
                &[
                    moving(37.3, 1.0, 1.2, 0.9, -4.0, 0.0),
                    o(-3.0, -5.0, 0.8, 1.0),
                ],
            )
            .expect("valid"),
        ),
        (
            "h",
            "(h) a cart coming down the corridor at 1 m/s, a runner overtaking",
            Scene::new(
                -1.0,
                -2.0,
                &[
                    moving(-1.5, 9.0, 1.0, 0.8, 0.0, -1.0),
                    moving(-0.5, -20.0, 0.6, 0.6, 0.0, 3.0),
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

/// Start and goal of the moving-obstacle behaviours' (a) (docs/model.md §13).
const MOVING_START_X: f64 = -1.0;
const MOVING_GOAL_X: f64 = -2.0;

/// The scenes of the moving-obstacle behaviours (m1)–(m3) of docs/model.md
/// §13, built around the policy's path in their (a): start `x = -1`, goal
/// `x = -2`, departing at clock 0 at the default 1.34 m/s; each obstacle of
/// radius 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingScenes {
    /// (a) of §13: no obstacle.
    pub a: Scene,
    /// Where (a)'s path is at `y = 0` and `y = 8`, and when (a)'s walker
    /// reaches `y = 0` (clock seconds).
    on_path_0: f64,
    on_path_8: f64,
    reach_0_s: f64,
}

impl MovingScenes {
    /// The (a) scene of §13, the one to plan first.
    pub fn scene_a() -> Scene {
        Scene::new(MOVING_START_X, MOVING_GOAL_X, &[]).expect("valid")
    }

    /// The scenes around (a)'s path `a_path`.
    pub fn new(a_path: &[f64; FREE_NODES]) -> Self {
        let a = Self::scene_a();
        let path = Path::from_free_nodes_unchecked(&a, a_path);
        let times = crate::reward::sample_times(path.nodes(), a.clock());
        let j0 = ((0.0 - crate::scene::START_Y_M) / 0.1).round() as usize;
        MovingScenes {
            a,
            on_path_0: path_x_at(&a, a_path, 0.0),
            on_path_8: path_x_at(&a, a_path, 8.0),
            reach_0_s: times[j0],
        }
    }

    fn with(&self, o: Obstacle) -> Scene {
        self.a.with_obstacles(&[o]).expect("valid")
    }

    /// (m1): danger 0.9, on (a)'s path at `y = 0` at clock 0, leaving
    /// across the corridor (towards `+x`) at 3 m/s.
    pub fn gone(&self) -> Scene {
        self.with(Obstacle::moving(self.on_path_0, 0.0, 1.0, 0.9, 3.0, 0.0).expect("valid"))
    }

    /// (m2): coming down the corridor at 1 m/s, on (a)'s path at `y = 8` at clock 0.
    pub fn head_on(&self, danger: f64) -> Scene {
        self.with(Obstacle::moving(self.on_path_8, 8.0, 1.0, danger, 0.0, -1.0).expect("valid"))
    }

    /// (m3): crossing along `y = 0` from right to left at 1.5 m/s, its
    /// centre on (a)'s path when (a)'s walker reaches `y = 0`.
    pub fn crossing(&self, danger: f64) -> Scene {
        let x0 = self.on_path_0 + 1.5 * self.reach_0_s;
        self.with(Obstacle::moving(x0, 0.0, 1.0, danger, -1.5, 0.0).expect("valid"))
    }
}
