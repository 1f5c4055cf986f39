//! Choosing among candidate paths: the one with the best exact reward.
//!
//! A policy with `K` candidate paths per query (docs/model.md §9) leaves the
//! choice among the ways around the obstacles to the reward itself: every
//! candidate is scored, and with repair the repairs of the best of them
//! ([`crate::repair::repairs`]) are scored beside them (in a scene where an
//! obstacle moves, more: [`best_path`]). This is planning, not
//! inference: it knows paths, scenes, personalities and the reward, and
//! nothing of the network that proposed the candidates.

use crate::optimizer::climb_still;
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::polish::{collides, nodes_inside, out_of_still_collision, polish};
use crate::repair::{pushes, repairs};
use crate::reward::{counting_obstacles, ranking_reward, total_reward};
use crate::scene::{Obstacle, Scene};

/// Of the candidate `paths` (the free nodes' x in `scene`'s frame), the one
/// with the best exact reward; the first of equals. With `repair`, the
/// repairs of the best of them are scored too, after the candidates; where
/// an obstacle that counts moves, also the other candidates pushed out of
/// the obstacles they enter ([`pushes`]) and, when the best of all still
/// enters one, that path polished ([`polish`]). One candidate without
/// repair is answered as it is, unscored.
///
/// The paths are ranked by [`ranking_reward`] (the exact reward up to
/// about 1e-15 relative, several times faster with obstacles); when other
/// paths come within 1e-9 of the best, those and the best are scored again
/// with [`total_reward`] and the exact best is kept, so the answer is always
/// the one the exact reward picks.
///
/// # Panics
/// When `paths` is empty.
pub fn best_path(
    mut paths: Vec<[f64; FREE_NODES]>,
    scene: &Scene,
    personality: &Personality,
    repair: bool,
) -> [f64; FREE_NODES] {
    assert!(!paths.is_empty(), "best_path: no candidate");
    if paths.len() == 1 && !repair {
        return paths[0];
    }
    let mut fast: Vec<f64> = paths
        .iter()
        .map(|u| ranking_reward(scene, personality, u))
        .collect();
    if !repair {
        return pick_exact(&paths, &fast, scene, personality);
    }
    let best = first_best(&fast);
    let moving = moves(scene, personality);
    let mut extra = repairs(scene, personality, &paths[best]);
    // Where an obstacle that counts moves, the other candidates are pushed
    // out too: a moving obstacle is passed ahead of it or behind it, and
    // the best candidate may be on the wrong one.
    if moving {
        for (i, u) in paths.iter().enumerate() {
            if i != best {
                extra.extend(pushes(scene, personality, u));
            }
        }
    }
    for u in extra {
        fast.push(ranking_reward(scene, personality, &u));
        paths.push(u);
    }
    // And the best of all, if it still enters an obstacle, is polished
    // by the reward's own slope out of it (crate::polish).
    let best = first_best(&fast);
    let free = if moving {
        nodes_inside(scene, personality, &paths[best])
    } else {
        Vec::new()
    };
    if !free.is_empty() {
        let (v, r) = polish(scene, personality, &paths[best], &free);
        if r > fast[best] {
            fast.push(r);
            paths.push(v);
        }
    }
    pick_exact(&paths, &fast, scene, personality)
}

/// The answer `u` of [`best_path`] with repair, kept unless nothing that
/// counts moves and `u` collides ([`collides`]); then the best by the exact
/// reward of `u` and the paths that may leave the collision
/// ([`out_of_still_collision`]: `u` polished lightly and, if that still
/// collides, its best clear push moved without colliding again). A moving
/// scene's `u` has had the moving scene's steps already.
pub fn leave_still_collision(
    u: [f64; FREE_NODES],
    scene: &Scene,
    personality: &Personality,
) -> [f64; FREE_NODES] {
    if moves(scene, personality) || !collides(scene, personality, &u) {
        return u;
    }
    let r = ranking_reward(scene, personality, &u);
    let (mut paths, mut fast) = (vec![u], vec![r]);
    for (v, rv) in out_of_still_collision(scene, personality, &u, r) {
        paths.push(v);
        fast.push(rv);
    }
    pick_exact(&paths, &fast, scene, personality)
}

/// The step sizes of the climb of a still scene's answer, metres.
pub const CLIMB_STEPS_M: [f64; 2] = [0.3, 0.1];
/// The climb never takes an answer nearer to an obstacle than it passes
/// it, unless it stays this far clear of it, metres.
pub const CLIMB_BERTH_M: f64 = 1.0;

/// The answer `u` (of [`best_path`] with repair, windows fused), kept where
/// an obstacle that counts moves; else the better by the exact reward of
/// `u` and `u` climbed ([`climb_still`]: one sweep over the free nodes at
/// each of [`CLIMB_STEPS_M`], a node at a time, keeping the berth of
/// [`CLIMB_BERTH_M`]). The network lands near a good path, seldom on its
/// best: a bend a node too sharp, a stretch a little long.
pub fn climb_still_answer(
    u: [f64; FREE_NODES],
    scene: &Scene,
    personality: &Personality,
) -> [f64; FREE_NODES] {
    if moves(scene, personality) {
        return u;
    }
    let (v, gain) = climb_still(scene, personality, &u, &CLIMB_STEPS_M, CLIMB_BERTH_M);
    if v == u {
        return u;
    }
    // The chain's reward is the exact reward to about 1e-15 relative: a
    // climb that gained much more than that gained exactly too.
    if gain > CLEAR_GAIN {
        return v;
    }
    let fast = [u, v].map(|w| ranking_reward(scene, personality, &w));
    pick_exact(&[u, v], &fast, scene, personality)
}

/// A climb's gain past which its path is the better by the exact reward
/// without scoring both again: the two differ by rounding, about 1e-15 of
/// rewards that stay below 10⁴ in size.
const CLEAR_GAIN: f64 = 1e-9;

/// Whether an obstacle that can change the reward for `personality` moves.
fn moves(scene: &Scene, personality: &Personality) -> bool {
    counting_obstacles(scene, personality.weights.obstacle).any(Obstacle::is_moving)
}

/// Of `paths` ranked `fast`, the one the exact reward picks (see [`best_path`]).
fn pick_exact(
    paths: &[[f64; FREE_NODES]],
    fast: &[f64],
    scene: &Scene,
    personality: &Personality,
) -> [f64; FREE_NODES] {
    let best = first_best(fast);
    let tol = 1e-9 * fast[best].abs().max(1.0);
    let close: Vec<usize> = (0..paths.len())
        .filter(|&i| fast[best] - fast[i] <= tol)
        .collect();
    if close.len() == 1 {
        return paths[best];
    }
    // Only paths within the ranking's rounding of the best can be the
    // exact best: those are scored exactly, the first of equals kept.
    let mut pick = (close[0], total_reward(scene, personality, &paths[close[0]]));
    for &i in &close[1..] {
        let r = total_reward(scene, personality, &paths[i]);
        if r > pick.1 {
            pick = (i, r);
        }
    }
    paths[pick.0]
}

/// The index of the largest value, the first of equals.
fn first_best(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate().skip(1) {
        if *v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_collision_the_repairs_keep_is_left_when_a_clear_path_scores_higher() {
        let p = crate::personality::Preset::Default.personality();
        let (mut kept, mut left) = (0, 0);
        for (scene, u) in crate::polish::tests::random_still_scenes(23, 1500) {
            // The best of the path and its repairs, as without the step.
            let mut before = vec![u];
            before.extend(repairs(&scene, &p, &u));
            let reward = |v: &[f64; FREE_NODES]| total_reward(&scene, &p, v);
            let old = before
                .iter()
                .copied()
                .max_by(|a, b| reward(a).total_cmp(&reward(b)))
                .unwrap();
            if !collides(&scene, &p, &old) {
                continue;
            }
            kept += 1;
            let v = leave_still_collision(best_path(vec![u], &scene, &p, true), &scene, &p);
            assert!(reward(&v) >= reward(&old));
            left += usize::from(!collides(&scene, &p, &v) && reward(&v) > reward(&old));
        }
        assert!(kept > 100, "{kept} collisions kept by the repairs");
        assert!(left * 2 > kept, "{left} of {kept} left");
    }

    #[test]
    fn a_still_answer_is_climbed_to_more_exact_reward_and_a_moving_one_is_kept() {
        let p = crate::personality::Preset::Default.personality();
        let mut gained = 0;
        let scenes: Vec<_> = crate::polish::tests::random_still_scenes(41, 200).collect();
        for (scene, u) in &scenes {
            // The answer of the candidate and its repairs, then climbed.
            let before = leave_still_collision(best_path(vec![*u], scene, &p, true), scene, &p);
            let after = climb_still_answer(before, scene, &p);
            let reward = |v: &[f64; FREE_NODES]| total_reward(scene, &p, v);
            assert!(reward(&after) >= reward(&before));
            gained += usize::from(reward(&after) > reward(&before));
        }
        assert!(
            gained * 2 > scenes.len(),
            "{gained} of {} gained",
            scenes.len()
        );
        let moving = Obstacle::moving(-1.0, 0.0, 1.0, 0.9, 1.0, 0.0).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[moving]).unwrap();
        let u = [-1.0, -1.3, -2.0, -2.5, -2.5, -2.5, -2.0, -1.3, -1.0, -1.0];
        assert_eq!(climb_still_answer(u, &scene, &p), u);
    }

    #[test]
    fn the_first_of_equal_values_is_the_best() {
        assert_eq!(first_best(&[1.0, 3.0, 2.0, 3.0]), 1);
        assert_eq!(first_best(&[-1.0]), 0);
        assert_eq!(first_best(&[2.0, 2.0]), 0);
    }
}
