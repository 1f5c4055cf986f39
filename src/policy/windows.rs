//! Scenes with more obstacles than the network has slots, planned through
//! windows (docs/model.md §7.1, "More obstacles than slots").
//!
//! The network sees [`OBS_SLOTS`] obstacles, in slot order: along the
//! corridor, as the straight-line walker meets them. A card with
//! `obstacle_windows` takes more: each run of [`OBS_SLOTS`] consecutive
//! slots ([`window_scenes`]) is planned as a query of its own, all of them
//! in the same network runs as the rest of the batch, and the whole scene's
//! exact reward chooses among their answers, repairs them against every
//! obstacle and, where one still collides, polishes it and looks for an
//! escape ([`fuse`]). A query whose obstacles fit the slots is planned as
//! it is, bit for bit as without windows.

use crate::candidates::best_path;
use crate::escape::escape_collision;
use crate::path::FREE_NODES;
use crate::personality::{Personality, WalkingSide};
use crate::policy::answer::{map_queries, plain_paths};
use crate::policy::observation::{OBS_SLOTS, counting_obstacles, weight_ratios};
use crate::polish::polish_collision;
use crate::scene::{Obstacle, Scene};

/// The scenes `scene` is planned through for `p`: `None` when the
/// obstacles the network would see fit its slots (the query is planned as
/// it is), else one scene per window of [`OBS_SLOTS`] consecutive slots,
/// first to last, each holding that window's obstacles alone. Slots are
/// those of the keep-left scene the network reads (a keep-right scene
/// mirrored), so a keep-right query's windows mirror a keep-left one's.
/// Obstacles that cannot change the reward, and moving ones that never
/// come near the walk (no slot shows them), are in no window.
pub fn window_scenes(scene: &Scene, p: &Personality) -> Option<Vec<Scene>> {
    // Fewer obstacles than slots cannot count past them: most queries.
    if scene.obstacles().len() <= OBS_SLOTS {
        return None;
    }
    let rho_obstacle = weight_ratios(&p.weights)?[4];
    let mirrored = p.walking_side == WalkingSide::Right;
    let read = if mirrored { scene.mirrored() } else { *scene };
    let (slots, n) = counting_obstacles(&read, rho_obstacle);
    let shown: Vec<Obstacle> = slots[..n]
        .iter()
        .filter(|(_, seen)| !seen.out_of_reach)
        .map(|(o, _)| if mirrored { o.mirrored() } else { *o })
        .collect();
    if shown.len() <= OBS_SLOTS {
        return None;
    }
    // A window's obstacles are some of a valid scene's, so it is valid too.
    shown
        .windows(OBS_SLOTS)
        .map(|w| scene.with_obstacles(w).ok())
        .collect()
}

/// The answer to the query (`scene`, `p`) planned through windows, from
/// the windows' answers `answers`: the best of them by the whole scene's
/// exact reward ([`best_path`]; with `repair` beside the five plain paths
/// of the second look, with the repairs against every obstacle), then,
/// where it still collides, polished and given the escape
/// ([`polish_collision`], [`escape_collision`]). A window's answer knows
/// nothing of the obstacles outside it; this is where they are seen.
pub fn fuse(
    scene: &Scene,
    p: &Personality,
    mut answers: Vec<[f64; FREE_NODES]>,
    repair: bool,
) -> [f64; FREE_NODES] {
    if repair {
        answers.extend(plain_paths(p));
    }
    let best = best_path(answers, scene, p, repair);
    if !repair {
        return best;
    }
    escape_collision(scene, p, &polish_collision(scene, p, &best))
}

/// Plans `queries` with `plan` (called once, for every query and window):
/// with `windows`, each query whose obstacles do not fit the slots through
/// its windows ([`window_scenes`]), fused into one answer ([`fuse`], on
/// rayon's pool when `parallel` and there are many); every other query as
/// it is.
pub fn plan_windowed<E>(
    queries: &[(Scene, Personality)],
    windows: bool,
    repair: bool,
    parallel: bool,
    plan: impl FnOnce(&[(Scene, Personality)]) -> Result<Vec<[f64; FREE_NODES]>, E>,
) -> Result<Vec<[f64; FREE_NODES]>, E> {
    let split: Vec<Option<Vec<Scene>>> = match windows {
        true => queries.iter().map(|(s, p)| window_scenes(s, p)).collect(),
        false => Vec::new(),
    };
    if split.iter().all(Option::is_none) {
        return plan(queries);
    }
    // Each query's first row in `expanded`, and how many it has.
    let mut spans = Vec::with_capacity(queries.len());
    let mut expanded = Vec::with_capacity(queries.len());
    for ((scene, p), w) in queries.iter().zip(split) {
        let first = expanded.len();
        match w {
            None => expanded.push((*scene, *p)),
            Some(ws) => expanded.extend(ws.into_iter().map(|s| (s, *p))),
        }
        spans.push(first..expanded.len());
    }
    let answers = plan(&expanded)?;
    Ok(map_queries(queries.len(), parallel, |i| {
        let rows = &answers[spans[i].clone()];
        match rows {
            // A query within the slots (windows come two or more).
            [one] => *one,
            _ => fuse(&queries[i].0, &queries[i].1, rows.to_vec(), repair),
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::Preset;
    use crate::reward::total_reward;

    /// Six still obstacles along the corridor, staggered across it, and one
    /// of danger 0.
    fn six() -> Scene {
        let o = |x: f64, y: f64, d: f64| Obstacle::new(x, y, 0.8, d).unwrap();
        Scene::new(
            -1.0,
            -2.0,
            &[
                o(2.0, 6.0, 0.9),
                o(-2.0, -8.0, 0.6),
                o(1.0, -4.0, 0.8),
                o(0.0, 0.0, 0.0),
                o(-1.5, 2.0, 0.7),
                o(3.0, -1.0, 0.5),
                o(-3.0, 8.5, 0.9),
            ],
        )
        .unwrap()
    }

    fn ys(s: &Scene) -> Vec<f64> {
        s.obstacles().iter().map(|o| o.center.y).collect()
    }

    #[test]
    fn a_scene_with_more_obstacles_than_slots_is_read_through_runs_of_consecutive_slots() {
        let p = Preset::Default.personality();
        let w = window_scenes(&six(), &p).unwrap();
        // Six count (not the one of danger 0): three windows of four, by y.
        let got: Vec<Vec<f64>> = w.iter().map(ys).collect();
        assert_eq!(
            got,
            [
                vec![-8.0, -4.0, -1.0, 2.0],
                vec![-4.0, -1.0, 2.0, 6.0],
                vec![-1.0, 2.0, 6.0, 8.5]
            ]
        );
        assert!(
            w.iter()
                .all(|s| s.start() == six().start() && s.goal() == six().goal())
        );
        // Keep-right reads the mirrored scene: the same windows.
        let right = p.with_side(WalkingSide::Right);
        assert_eq!(window_scenes(&six(), &right).unwrap(), w);
        // Four that count fit the slots.
        let four = six().with_obstacles(&six().obstacles()[..5]).unwrap();
        assert_eq!(window_scenes(&four, &p), None);
    }

    #[test]
    fn windows_answers_are_fused_by_the_whole_scenes_reward() {
        let scene = six();
        let p = Preset::Default.personality();
        let queries = [(scene, p), (scene.with_obstacles(&[]).unwrap(), p)];
        let mut asked = Vec::new();
        // Each window's "answer": a plain path at an x of its own.
        let out = plan_windowed(&queries, true, true, false, |q| {
            asked = q.to_vec();
            Ok::<_, ()>((0..q.len()).map(|k| [k as f64 - 1.5; FREE_NODES]).collect())
        })
        .unwrap();
        // One call: three windows, then the query without obstacles as it is.
        assert_eq!(asked.len(), 4);
        assert_eq!(asked[3], queries[1]);
        assert_eq!(out[1], [1.5; FREE_NODES]);
        let r = |u: &[f64; FREE_NODES]| total_reward(&scene, &p, u);
        for k in 0..3 {
            assert!(r(&out[0]) >= r(&[k as f64 - 1.5; FREE_NODES]));
        }
        // Without windows every query is planned as it is.
        let plain = plan_windowed(&queries, false, true, false, |q| {
            Ok::<_, ()>(vec![[0.25; FREE_NODES]; q.len()])
        })
        .unwrap();
        assert_eq!(plain, vec![[0.25; FREE_NODES]; 2]);
    }
}
