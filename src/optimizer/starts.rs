//! Phase 2's heuristic starts: paths a person would try first (the straight
//! line, detours past either side of each obstacle that counts, their
//! combinations, the straight line on the walking side), for the polish to
//! improve beside the grids' optima.

use super::clamp_x;
use crate::path::{FREE_NODES, node_y, straight_free_nodes};
use crate::personality::{Personality, WalkingSide};
use crate::reward::counting_obstacles;
use crate::scene::Scene;

/// The straight line; detours around each side of each obstacle that can
/// change the reward; with several obstacles, the detours that pass each of
/// the (up to [`COMBINED_OBSTACLES`]) obstacles nearest the straight line on
/// a chosen side, every combination of sides; the straight line pushed onto
/// the preferred side.
pub(super) fn heuristic_starts(scene: &Scene, personality: &Personality) -> Vec<[f64; FREE_NODES]> {
    let straight = straight_free_nodes(scene);
    let mut out = vec![straight];
    // Near obstacle `o`, blend the straight line towards its passing line.
    let blend = |o: &crate::scene::Obstacle, side: f64, k: usize| -> Option<(f64, f64)> {
        let pass_x = o.center.x + side * (o.radius_m + 0.3);
        let dy = (node_y(k + 1) - o.center.y).abs();
        let reach = o.radius_m + 2.0;
        (dy < reach).then(|| {
            let w = 1.0 - dy / reach;
            (w, clamp_x(straight[k] + w * (pass_x - straight[k])))
        })
    };
    // A moving obstacle is taken where it is when the walker on the
    // straight line comes nearest to it (its predicted point of conflict).
    let counting: Vec<crate::scene::Obstacle> =
        counting_obstacles(scene, personality.weights.obstacle)
            .map(|o| crate::scene::Obstacle {
                center: o.center_at(scene.straight_line_conflict_s(o)),
                ..*o
            })
            .collect();
    for o in &counting {
        for side in [-1.0, 1.0] {
            out.push(std::array::from_fn(|k| {
                blend(o, side, k).map_or(straight[k], |(_, x)| x)
            }));
            out.push([clamp_x(o.center.x + side * (o.radius_m + 0.3)); FREE_NODES]);
        }
    }
    if counting.len() >= 2 {
        // The obstacles nearest the straight line (by clearance at its height).
        let line_x = |y: f64| {
            let (xs, xg) = (scene.start().x, scene.goal().x);
            xs + (xg - xs) * (y - crate::scene::START_Y_M)
                / (crate::scene::GOAL_Y_M - crate::scene::START_Y_M)
        };
        let mut near: Vec<&crate::scene::Obstacle> = counting.iter().collect();
        near.sort_by(|a, b| {
            let c =
                |o: &crate::scene::Obstacle| (line_x(o.center.y) - o.center.x).abs() - o.radius_m;
            c(a).total_cmp(&c(b))
        });
        near.truncate(COMBINED_OBSTACLES);
        for mask in 0..1usize << near.len() {
            out.push(std::array::from_fn(|k| {
                // Each node follows the obstacle that pulls it most.
                near.iter()
                    .enumerate()
                    .filter_map(|(j, o)| {
                        let side = if mask >> j & 1 == 1 { 1.0 } else { -1.0 };
                        blend(o, side, k)
                    })
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(straight[k], |(_, x)| x)
            }));
        }
    }
    let keep = match personality.walking_side {
        WalkingSide::Left => |x: f64| x.min(-0.05),
        WalkingSide::Right => |x: f64| x.max(0.05),
    };
    out.push(straight.map(keep));
    out
}

/// How many obstacles [`heuristic_starts`] combines the sides of.
const COMBINED_OBSTACLES: usize = 4;
