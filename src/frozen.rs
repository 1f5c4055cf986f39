//! A moving scene frozen along one path: each moving obstacle stood still
//! where it is when that path's walker comes nearest to it.
//!
//! Where a walker meets a moving obstacle depends on the path it walks
//! (docs/model.md §13). Frozen along a path, a scene is the still scene that
//! path's walker would see at the moments that matter, in the form a
//! still-scene planner reads; the policy's second look plans it
//! (docs/model.md §7.1). It is a view, not a plan: the paths planned on it
//! are scored in space and time on the scene itself.

use crate::path::{FREE_NODES, N, Path, Timing};
use crate::scene::{GOAL_Y_M, Obstacle, START_Y_M, Scene, WALL_X_M};

/// `scene` with every moving obstacle replaced by a still one of the same
/// radius and danger, centred where it is at the sample of the path with
/// free nodes `u` that comes nearest to it in space and time (the first of
/// equals). An obstacle whose frozen centre lies outside the corridor's
/// bounds for a still centre (docs/model.md §1) is left out, as it is away
/// from the corridor then, and so is one that would hold the start or the
/// goal, which a still scene cannot. Still obstacles stay as they are, in
/// the client's order.
pub fn frozen_along(scene: &Scene, u: &[f64; FREE_NODES]) -> Scene {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let timing = Timing::of(path.nodes(), scene.clock());
    let (start, goal) = (scene.start(), scene.goal());
    let still: Vec<Obstacle> = scene
        .obstacles()
        .iter()
        .filter_map(|o| {
            if !o.is_moving() {
                return Some(*o);
            }
            let mut nearest = (f64::INFINITY, 0);
            for j in 0..=N {
                let d2 = (path.sample(j) - o.center_at(timing.at(j))).norm_squared();
                if d2 < nearest.0 {
                    nearest = (d2, j);
                }
            }
            let c = o.center_at(timing.at(nearest.1));
            let inside = |x: f64, lo: f64, hi: f64| (lo..=hi).contains(&x);
            if !inside(c.x, -WALL_X_M, WALL_X_M) || !inside(c.y, START_Y_M, GOAL_Y_M) {
                return None;
            }
            let frozen = Obstacle::new(c.x, c.y, o.radius_m, o.danger).ok()?;
            let holds = |p| frozen.clearance_m(p) < 0.0;
            (!holds(&start) && !holds(&goal)).then_some(frozen)
        })
        .collect();
    Scene::timed(start.x, goal.x, &still, scene.clock(), "/obstacles", true)
        .expect("a frozen scene keeps its ends outside every obstacle")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::DEFAULT_SPEED_MPS;
    use crate::scene::Clock;

    #[test]
    fn a_crossing_obstacle_is_frozen_where_the_walker_meets_it() {
        // The straight line x = -1 reaches y = 0 after 12 m; an obstacle
        // crossing y = 0 at 2 m/s is at x = -1 then.
        let t = 12.0 / DEFAULT_SPEED_MPS;
        let o = Obstacle::moving(-1.0 + 2.0 * t, 0.0, 1.0, 0.9, -2.0, 0.0).unwrap();
        let still = Obstacle::new(3.0, -6.0, 0.8, 0.4).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[still, o]).unwrap();
        let frozen = frozen_along(&scene, &[-1.0; FREE_NODES]);
        assert_eq!(frozen.obstacles()[0], still);
        let f = frozen.obstacles()[1];
        assert!(!f.is_moving());
        assert!(
            (f.center.x + 1.0).abs() < 0.05 && f.center.y.abs() < 1e-12,
            "{f:?}"
        );
        assert_eq!((f.radius_m, f.danger), (1.0, 0.9));
        // A walker who leaves a second later comes nearest to it at
        // s = 1.34²/(2² + 1.34²) s after the straight walker would have met
        // it, 2·s metres further left.
        let clock = Clock {
            depart_s: 1.0,
            speed_mps: DEFAULT_SPEED_MPS,
        };
        let later = Scene::timed(-1.0, -1.0, &[o], clock, "/obstacles", true).unwrap();
        let f = frozen_along(&later, &[-1.0; FREE_NODES]).obstacles()[0];
        let v2 = DEFAULT_SPEED_MPS * DEFAULT_SPEED_MPS;
        let want = -1.0 - 2.0 * v2 / (4.0 + v2);
        assert!((f.center.x - want).abs() < 0.1, "{f:?}, want x = {want}");
    }

    #[test]
    fn an_obstacle_away_from_the_walk_then_is_left_out_and_mirroring_is_exact() {
        // Far beside the corridor at every moment of the walk.
        let away = Obstacle::moving(40.0, 0.0, 1.0, 0.9, 0.0, 1.0).unwrap();
        let clock = Clock {
            depart_s: 5.0,
            speed_mps: 1.1,
        };
        let o = Obstacle::moving(6.0, -3.0, 1.5, 0.7, -0.8, 0.3).unwrap();
        let scene = Scene::timed(0.5, -2.0, &[away, o], clock, "/obstacles", true).unwrap();
        let u = [0.3, -0.2, 1.0, 2.0, 1.5, 0.0, -1.0, -2.0, -2.5, -2.2];
        let frozen = frozen_along(&scene, &u);
        assert_eq!(frozen.obstacles().len(), 1);
        assert_eq!(frozen.clock(), clock);
        let mirrored = frozen_along(&scene.mirrored(), &u.map(|x| -x));
        assert_eq!(mirrored, frozen.mirrored());
    }
}
