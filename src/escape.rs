//! Leaving a collision that no local search from the answer reaches.
//!
//! The policy's answer, its repairs and their polish ([`crate::polish`])
//! stay near the paths the network proposed. Where an obstacle moves, the
//! way clear of it is often in another class of paths: behind it rather
//! than ahead, or around two obstacles rather than between them. For an
//! answer that still collides, [`escape_collision`] asks the optimiser's
//! dynamic programme on a coarse grid ([`grid_path`]) where to pass, and
//! polishes its path (pushed clear first if it collides) without colliding
//! again; the exact reward decides between that and the answer.

use crate::optimizer::grid_path;
use crate::path::FREE_NODES;
use crate::personality::{Personality, WalkingSide};
use crate::polish::{collides, polish_clear_of};
use crate::repair::pushes;
use crate::reward::total_reward;
use crate::scene::Scene;

/// Spacing of the grid of [`escape_collision`], metres: 43 points across
/// the corridor.
pub const ESCAPE_GRID_STEP_M: f64 = 0.24;

/// `u`, or where it collides ([`collides`]) and the path of a coarse grid
/// ([`grid_path`]), polished without colliding, scores a higher exact
/// reward, that path. A grid path that collides is first pushed out of
/// what it enters ([`pushes`]), and the best clear push is polished.
pub fn escape_collision(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
) -> [f64; FREE_NODES] {
    if !collides(scene, p, u) {
        return *u;
    }
    let g = keep_left_grid_path(scene, p);
    let starts = if collides(scene, p, &g) {
        pushes(scene, p, &g)
    } else {
        vec![g]
    };
    match polish_clear_of(scene, p, starts) {
        Some(c) if total_reward(scene, p, &c) > total_reward(scene, p, u) => c,
        _ => *u,
    }
}

/// The grid's path ([`grid_path`]) as a keep-left walker sees the scene:
/// for keep-right, the mirror image of the mirrored scene's, so that a
/// keep-right answer stays the mirror image of the keep-left one (the
/// programme itself breaks ties one way).
fn keep_left_grid_path(scene: &Scene, p: &Personality) -> [f64; FREE_NODES] {
    match p.walking_side {
        WalkingSide::Left => grid_path(scene, p, ESCAPE_GRID_STEP_M),
        WalkingSide::Right => {
            let left = p.with_side(WalkingSide::Left);
            grid_path(&scene.mirrored(), &left, ESCAPE_GRID_STEP_M).map(|x| -x)
        }
    }
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::personality::Preset;
    use crate::polish::polish_collision;
    use crate::polish::tests::random_moving_scenes;

    #[test]
    fn a_collision_no_polish_leaves_is_left_by_a_path_of_the_grid() {
        let p = Preset::Default.personality();
        let (mut stuck, mut freed) = (0, 0);
        for (scene, u) in random_moving_scenes(5, 300) {
            let v = polish_collision(&scene, &p, &u);
            let w = escape_collision(&scene, &p, &v);
            if !collides(&scene, &p, &v) {
                assert_eq!(w, v, "an answer that does not collide is kept");
                continue;
            }
            stuck += 1;
            if w != v {
                assert!(!collides(&scene, &p, &w));
                assert!(total_reward(&scene, &p, &w) > total_reward(&scene, &p, &v));
                freed += 1;
            }
        }
        assert!(freed >= 3, "freed {freed} of {stuck}");
    }

    #[test]
    fn a_keep_right_escape_is_the_mirror_image_of_the_keep_left_one() {
        let left = Preset::Default.personality();
        let right = left.with_side(WalkingSide::Right);
        let mut escaped = 0;
        for (scene, u) in random_moving_scenes(9, 300) {
            let w = escape_collision(&scene, &left, &u);
            let mirrored = escape_collision(&scene.mirrored(), &right, &u.map(|x| -x));
            assert_eq!(mirrored.map(|x| -x), w, "{scene:?} {u:?}");
            escaped += usize::from(w != u);
        }
        assert!(escaped >= 10, "{escaped} escaped");
    }
}
