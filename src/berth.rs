//! Keeping a berth from a moving obstacle.
//!
//! The exact reward hardly tells a path that grazes an obstacle from one
//! that keeps clear of it (docs/model.md §4): every sample outside earns the
//! same `0.01·d²`, however far outside. Where an obstacle moves, the
//! network's candidates miss it often, and the repairs that take a path
//! out of it (the pushes, the polish, the escape) stop at its edge. So the
//! answer passes a crossing cyclist at a centimetre, whatever its danger.
//! [`keep_berth`] widens such an answer: it pushes the path out of every
//! dangerous moving obstacle grown by [`berth_m`] (the more dangerous, the
//! wider), and answers the widened path when it collides with nothing and
//! gives up little of the exact reward ([`berth_budget`]); else the widest
//! share of that berth found by halving on the same terms; else the answer
//! as it was. Still obstacles keep the berth the network gives them
//! (docs/model.md §8.1); this step leaves scenes where nothing moves alone.

use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::polish::{COLLISION_DANGER, collides};
use crate::repair::push_out_of;
use crate::reward::{counting_obstacles, total_reward};
use crate::scene::{Obstacle, Scene};

/// The berth at danger 1, metres: [`berth_m`] is this times `d²`.
pub const BERTH_AT_DANGER_ONE_M: f64 = 0.4;

/// The berth kept from a moving obstacle of danger `d`, metres.
pub fn berth_m(danger: f64) -> f64 {
    BERTH_AT_DANGER_ONE_M * danger * danger
}

/// The share of a grown obstacle's whole R6 stake (`221 · 0.01 · d²`,
/// weighted) that widening may cost.
const BUDGET_SHARE: f64 = 0.1;

/// How much exact reward keeping the berth from `grown` may cost for `p`:
/// [`BUDGET_SHARE`] of the R6 that the most dangerous of them adds when
/// every sample stays outside it.
pub fn berth_budget(p: &Personality, grown: &[Obstacle]) -> f64 {
    let d2 = grown
        .iter()
        .map(|o| o.danger * o.danger)
        .fold(0.0, f64::max);
    let stake = crate::path::SAMPLE_COUNT as f64 * crate::reward::OUTSIDE_OBSTACLE_REWARD * d2;
    BUDGET_SHARE * p.weights.obstacle * stake
}

/// Halvings of the search for the widest berth within the budget: the
/// berth kept is within `2^-BISECTIONS` of the widest, of [`berth_m`].
const BISECTIONS: usize = 4;

/// `u`, or `u` pushed out to a berth from the moving obstacles of danger
/// ≥ [`COLLISION_DANGER`] that can change the reward: the widest share of
/// [`berth_m`] (the whole, or found by halving) whose path collides with
/// nothing ([`collides`]) and costs at most [`berth_budget`] of exact
/// reward. A `u` that collides is left as it is (the repairs answer for
/// it), and so is one that keeps the whole berth already.
pub fn keep_berth(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> [f64; FREE_NODES] {
    let movers: Vec<Obstacle> = counting_obstacles(scene, p.weights.obstacle)
        .filter(|o| o.is_moving() && o.danger >= COLLISION_DANGER)
        .copied()
        .collect();
    if movers.is_empty() || collides(scene, p, u) {
        return *u;
    }
    let floor = total_reward(scene, p, u) - berth_budget(p, &movers);
    // `u` pushed out to `share` of the berth, if that is within the budget
    // (`u` itself where it keeps that share already, or the walls leave no
    // room to widen it).
    let widened = |share: f64| -> Option<[f64; FREE_NODES]> {
        let grown: Vec<Obstacle> = movers
            .iter()
            .map(|o| Obstacle {
                radius_m: o.radius_m + share * berth_m(o.danger),
                ..*o
            })
            .collect();
        let Some(v) = push_out_of(scene, p, u, &grown) else {
            return Some(*u);
        };
        (!collides(scene, p, &v) && total_reward(scene, p, &v) >= floor).then_some(v)
    };
    if let Some(v) = widened(1.0) {
        return v;
    }
    let (mut best, mut lo, mut hi) = (*u, 0.0, 1.0);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        match widened(mid) {
            Some(v) => (best, lo) = (v, mid),
            None => hi = mid,
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Path;
    use crate::personality::{DEFAULT_SPEED_MPS, WalkingSide};
    use crate::polish::polish_collision;
    use crate::reward::evaluate;
    use crate::scene::Clock;

    /// A keep-left scene with an obstacle of danger `d` crossing (a)'s line
    /// `x = -1` at `y = 0` from the right at 1.5 m/s when the straight
    /// walker gets there.
    fn crossing(d: f64) -> Scene {
        let t = 12.0 / DEFAULT_SPEED_MPS;
        let o = Obstacle::moving(-1.0 + 1.5 * t, 0.0, 1.0, d, -1.5, 0.0).unwrap();
        Scene::timed(-1.0, -1.0, &[o], Clock::default(), "/obstacles", true).unwrap()
    }

    fn clearance(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> f64 {
        let path = Path::from_free_nodes(scene, u).unwrap();
        evaluate(scene, p, &path).metrics.min_clearance_m.unwrap()
    }

    /// The straight line polished out of the crossing obstacle: a graze.
    fn graze(scene: &Scene, p: &Personality) -> [f64; FREE_NODES] {
        let through = [-1.0; FREE_NODES];
        assert!(collides(scene, p, &through));
        let g = polish_collision(scene, p, &through);
        assert!(!collides(scene, p, &g));
        assert!(
            clearance(scene, p, &g) < 0.05,
            "{}",
            clearance(scene, p, &g)
        );
        g
    }

    #[test]
    fn a_graze_of_a_crossing_obstacle_is_widened_within_the_budget() {
        let p = Personality::default();
        for d in [0.5, 0.7, 0.9, 1.0] {
            let scene = crossing(d);
            let g = graze(&scene, &p);
            let w = keep_berth(&scene, &p, &g);
            let c = clearance(&scene, &p, &w);
            assert!(!collides(&scene, &p, &w));
            // Never narrower nor wider than the whole berth (and the
            // push's centimetre), at a cost within the budget; wider here
            // where the budget pays for it.
            assert!(c >= clearance(&scene, &p, &g), "danger {d}: {c}");
            if d <= 0.7 {
                assert!(c > clearance(&scene, &p, &g) + 0.02, "danger {d}: {c}");
            }
            assert!(c <= berth_m(d) + 0.02, "danger {d}: {c}");
            let budget = berth_budget(&p, scene.obstacles());
            let cost = total_reward(&scene, &p, &g) - total_reward(&scene, &p, &w);
            assert!(cost <= budget + 1e-12, "danger {d}: {cost} > {budget}");
        }
    }

    #[test]
    fn what_collides_keeps_still_or_harmless_obstacles_is_left_alone() {
        let p = Personality::default();
        let scene = crossing(0.9);
        let through = [-1.0; FREE_NODES];
        assert_eq!(keep_berth(&scene, &p, &through), through);
        // A path that keeps the whole berth already.
        let wide = [4.0; FREE_NODES];
        assert!(clearance(&scene, &p, &wide) > berth_m(0.9));
        assert_eq!(keep_berth(&scene, &p, &wide), wide);
        let g = graze(&scene, &p);
        // The same obstacle standing still where the walker meets it, or
        // moving with danger 0 (it cannot change the reward), or of a
        // danger below a collision's.
        let o = scene.obstacles()[0];
        let t = 12.0 / DEFAULT_SPEED_MPS;
        let still = Obstacle::new(o.center_at(t).x, 0.0, 1.0, 0.9).unwrap();
        for other in [
            still,
            Obstacle { danger: 0.0, ..o },
            Obstacle { danger: 0.2, ..o },
        ] {
            let s = scene.with_obstacles(&[other]).unwrap();
            assert_eq!(keep_berth(&s, &p, &g), g);
        }
        // Without the obstacle weight nothing counts.
        let mut blind = p;
        blind.weights.obstacle = 0.0;
        assert_eq!(keep_berth(&scene, &blind, &g), g);
    }

    #[test]
    fn keep_right_widens_to_the_mirror_image() {
        let left = Personality::default();
        let right = left.with_side(WalkingSide::Right);
        let scene = crossing(0.8);
        let g = graze(&scene, &left);
        let w = keep_berth(&scene, &left, &g);
        assert_ne!(w, g);
        let mirrored = keep_berth(&scene.mirrored(), &right, &g.map(|x| -x));
        assert_eq!(mirrored.map(f64::to_bits), w.map(|x| (-x).to_bits()));
    }
}
