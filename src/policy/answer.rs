//! From the network's output to a query's answer, whatever runs the network
//! (ONNX Runtime when serving, the plain-Rust graph in the trainer): the
//! candidates decoded, the best of them chosen by the reward
//! ([`crate::candidates`]), and, where an obstacle moves, the second look
//! ([`look_again`], docs/model.md §7.1).

use rayon::prelude::*;

use crate::berth::keep_berth;
use crate::candidates::{best_path, climb_still_answer, leave_still_collision};
use crate::escape::escape_collision;
use crate::frozen::frozen_along;
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::policy::card::{ActionSpec, ModelCard};
use crate::policy::observation::{Encoded, Layout, decode, encode_as, weight_ratios};
use crate::polish::polish_collision;
use crate::scene::Scene;

/// Queries per rayon task when a batch's candidates are scored in parallel.
const CANDIDATE_QUERIES_PER_TASK: usize = 32;

/// The fewest queries whose candidates are scored in parallel on rayon's
/// global pool; a smaller batch is scored on the caller's thread alone.
pub const PARALLEL_SCORING_QUERIES: usize = 2 * CANDIDATE_QUERIES_PER_TASK;

/// `f(i)` for `i` in `0..n`, in order; on rayon's pool when `parallel` and
/// `n` is at least [`PARALLEL_SCORING_QUERIES`].
pub fn map_queries<T: Send>(
    n: usize,
    parallel: bool,
    f: impl Fn(usize) -> T + Sync + Send,
) -> Vec<T> {
    if parallel && n >= PARALLEL_SCORING_QUERIES {
        (0..n)
            .into_par_iter()
            .with_min_len(CANDIDATE_QUERIES_PER_TASK)
            .map(f)
            .collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// The best of the `K` candidates in `rows` (the graph's output for one
/// query, each candidate 10 wide, in the encoded frame), decoded: see
/// [`best_path`], which scores them (and with `repair` the repairs of the
/// best) with the exact reward; with `repair`, a still scene's answer that
/// collides is then left where a clear path scores higher
/// ([`leave_still_collision`]; the fused answer of a query planned through
/// windows gets the stronger collision polish instead). One candidate
/// without repair is decoded and answered as it is.
pub fn best_candidate(
    e: &Encoded,
    rows: &[f32],
    scene: &Scene,
    personality: &Personality,
    repair: bool,
) -> [f64; FREE_NODES] {
    if rows.len() <= FREE_NODES && !repair {
        return decode(e, &rows[..FREE_NODES]);
    }
    let paths = rows
        .chunks_exact(FREE_NODES)
        .map(|row| decode(e, row))
        .collect();
    let best = best_path(paths, scene, personality, repair);
    if repair {
        leave_still_collision(best, scene, personality)
    } else {
        best
    }
}

/// The answers to `queries` made of the network's output `out` for their
/// encodings `encoded` (of `layout`; `K × 10` numbers a query, row-major):
/// the best of the candidates `card` uses ([`best_candidate`]) and, for a
/// card that reads motion, the second look ([`look_again`], `infer` running
/// the network once more). Scored on rayon's pool when `parallel` and the
/// batch is large enough.
pub fn answers<E>(
    card: &ModelCard,
    layout: Layout,
    queries: &[(Scene, Personality)],
    encoded: &[Encoded],
    out: &[f32],
    parallel: bool,
    infer: impl FnOnce(&[f32], usize) -> Result<Vec<f32>, E>,
) -> Result<Vec<[f64; FREE_NODES]>, E> {
    let action = &card.action;
    let k = out.len() / (queries.len() * FREE_NODES).max(1);
    let mut answers = map_queries(queries.len(), parallel && (k > 1 || action.repair), |i| {
        let (scene, personality) = &queries[i];
        let used = candidates_used(action, scene, personality).min(k);
        let rows = &out[i * k * FREE_NODES..(i * k + used) * FREE_NODES];
        best_candidate(&encoded[i], rows, scene, personality, action.repair)
    });
    if card.moving_obstacles {
        look_again(layout, action, queries, &mut answers, parallel, infer)?;
    }
    Ok(answers)
}

/// `answers` to `queries` after the last step of a query's plan (after its
/// windows are fused), for a card that repairs: where an obstacle that can
/// change the reward moves, the berth kept from the moving obstacles
/// ([`keep_berth`], when `card` reads motion); elsewhere the answer
/// climbed ([`climb_still_answer`]). On rayon's pool when `parallel` and
/// the batch is large enough.
pub fn finish_answers(
    card: &ModelCard,
    queries: &[(Scene, Personality)],
    answers: Vec<[f64; FREE_NODES]>,
    parallel: bool,
) -> Vec<[f64; FREE_NODES]> {
    if !card.action.repair {
        return answers;
    }
    map_queries(queries.len(), parallel, |i| {
        let (scene, p) = &queries[i];
        if moving_obstacle_counts(scene, p) {
            if card.moving_obstacles {
                keep_berth(scene, p, &answers[i])
            } else {
                answers[i]
            }
        } else {
            climb_still_answer(answers[i], scene, p)
        }
    })
}

/// How many of a query's candidates are scored: all of them, or the card's
/// `still_candidates` when none of the obstacles that can change the
/// reward moves.
pub fn candidates_used(action: &ActionSpec, scene: &Scene, personality: &Personality) -> usize {
    match action.still_candidates {
        Some(m) if !moving_obstacle_counts(scene, personality) => m.min(action.candidates),
        _ => action.candidates,
    }
}

/// Whether an obstacle that can change the reward for `personality` moves.
pub fn moving_obstacle_counts(scene: &Scene, personality: &Personality) -> bool {
    let rho_obstacle = weight_ratios(&personality.weights).map_or(0.0, |r| r[4]);
    crate::reward::counting_obstacles(scene, rho_obstacle).any(|o| o.is_moving())
}

/// The `x` of the plain paths the second look scores beside the network's
/// candidates, metres.
const PLAIN_XS: [f64; 5] = [-4.0, -2.0, 0.0, 2.0, 4.0];

/// Plain paths along the corridor, every free node at one of [`PLAIN_XS`],
/// from the walking side across (so that a keep-right query lists the
/// mirror images of a keep-left one's, in the same order). Where a moving
/// obstacle is met depends on how far across the walker is, and pushed out
/// of what they enter, these find timings the network's candidates miss
/// (and, scored beside windows' answers, ways the windows do not see).
pub fn plain_paths(p: &Personality) -> impl Iterator<Item = [f64; FREE_NODES]> {
    let toward = match p.walking_side {
        crate::personality::WalkingSide::Left => 1.0,
        crate::personality::WalkingSide::Right => -1.0,
    };
    PLAIN_XS.into_iter().map(move |x| [toward * x; FREE_NODES])
}

/// One more look at each query of `queries` where an obstacle that can
/// change the reward moves, for a card with `repair`: its scene frozen
/// along its answer ([`frozen_along`]: each moving obstacle still where the
/// walker on that path meets it) goes through the network (`infer`:
/// row-major observations of `layout` and their count to `K × 10` numbers
/// per observation, one run for all of them), and its answer becomes the
/// best of itself, the network's candidates for the frozen scene and five
/// plain paths ([`plain_paths`]), all scored in space and time on the
/// query's own scene with the repairs ([`best_path`]). The answer can only
/// gain reward by it. Other queries keep their answers.
pub fn look_again<E>(
    layout: Layout,
    action: &ActionSpec,
    queries: &[(Scene, Personality)],
    answers: &mut [[f64; FREE_NODES]],
    parallel: bool,
    infer: impl FnOnce(&[f32], usize) -> Result<Vec<f32>, E>,
) -> Result<(), E> {
    let mut looked = Vec::new();
    let mut obs = Vec::new();
    for (i, (scene, personality)) in queries.iter().enumerate() {
        if !action.repair || !moving_obstacle_counts(scene, personality) {
            continue;
        }
        let frozen = frozen_along(scene, &answers[i]);
        // The first look passed this personality, so it encodes.
        if let Some(e) = encode_as(layout, &frozen, personality) {
            obs.extend_from_slice(e.features());
            looked.push((i, frozen, e));
        }
    }
    if looked.is_empty() {
        return Ok(());
    }
    let out = infer(&obs, looked.len())?;
    let k = action.candidates;
    let better = map_queries(looked.len(), parallel, |n| {
        let (i, frozen, e) = &looked[n];
        let (scene, personality) = &queries[*i];
        let used = candidates_used(action, frozen, personality);
        let rows = &out[n * k * FREE_NODES..(n * k + used) * FREE_NODES];
        let mut paths = vec![answers[*i]];
        paths.extend(rows.chunks_exact(FREE_NODES).map(|row| decode(e, row)));
        paths.extend(plain_paths(personality));
        let polished = polish_collision(
            scene,
            personality,
            &best_path(paths, scene, personality, true),
        );
        escape_collision(scene, personality, &polished)
    });
    for ((i, _, _), u) in looked.iter().zip(better) {
        answers[*i] = u;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reward::total_reward;
    use crate::scene::{Clock, Obstacle};

    /// A keep-left query with an obstacle crossing (a)'s path at y = 0 when
    /// the straight walker gets there, and one with a still obstacle.
    fn queries() -> Vec<(Scene, Personality)> {
        let t = 12.0 / crate::personality::DEFAULT_SPEED_MPS;
        let crossing = Obstacle::moving(-1.0 + 1.5 * t, 0.0, 1.0, 0.9, -1.5, 0.0).unwrap();
        let still = Obstacle::new(-1.0, 0.0, 1.0, 0.9).unwrap();
        let clock = Clock::default();
        let p = Personality::default();
        [crossing, still]
            .map(|o| {
                (
                    Scene::timed(-1.0, -1.0, &[o], clock, "/obstacles", true).unwrap(),
                    p,
                )
            })
            .to_vec()
    }

    #[test]
    fn a_moving_scene_is_looked_at_again_frozen_along_its_answer() {
        let queries = queries();
        let through = [-1.0; FREE_NODES];
        let mut answers = vec![through; 2];
        let action = ActionSpec {
            candidates: 2,
            repair: true,
            ..ActionSpec::default()
        };
        // The network's two candidates for the frozen scene: the straight
        // line, and a wide berth to the right of where it meets the walker.
        let around: [f32; FREE_NODES] = [-1.0, -0.5, 0.5, 1.5, 2.0, 2.0, 2.0, 1.5, 0.5, -0.5];
        let mut seen = Vec::new();
        look_again(
            Layout::V4,
            &action,
            &queries,
            &mut answers,
            false,
            |obs, n| {
                seen.push((obs.to_vec(), n));
                Ok::<_, ()>([[-1.0f32; FREE_NODES], around].concat().repeat(n))
            },
        )
        .unwrap();
        // One run, for the moving query alone, on its scene frozen along
        // its answer.
        let frozen = frozen_along(&queries[0].0, &through);
        let want = encode_as(Layout::V4, &frozen, &queries[0].1).unwrap();
        assert_eq!(seen, vec![(want.features().to_vec(), 1)]);
        // The still query keeps its answer; the moving one gets the best of
        // its answer, the candidates and their repairs.
        assert_eq!(answers[1], through);
        let (scene, p) = &queries[0];
        let reward = |u: &[f64; FREE_NODES]| total_reward(scene, p, u);
        assert!(reward(&answers[0]) >= reward(&around.map(f64::from)));
        assert!(reward(&answers[0]) > reward(&through));
        // Without repair the answers are the network's as they are.
        let plain = ActionSpec {
            repair: false,
            ..action
        };
        let mut untouched = vec![through; 2];
        look_again(
            Layout::V4,
            &plain,
            &queries,
            &mut untouched,
            false,
            |_, _| Err("not called"),
        )
        .unwrap();
        assert_eq!(untouched, vec![through; 2]);
    }

    #[test]
    fn a_keep_right_query_is_looked_at_again_as_the_mirror_image_of_the_keep_left_one() {
        use crate::personality::WalkingSide;
        let (scene, left) = queries()[0];
        let right = left.with_side(WalkingSide::Right);
        let mirrored = [(scene, left), (scene.mirrored(), right)];
        let u = [-1.0, -1.2, -0.8, -0.5, -1.0, -1.5, -1.0, -0.7, -1.1, -1.0];
        let mut answers = vec![u, u.map(|x| -x)];
        let action = ActionSpec {
            candidates: 2,
            repair: true,
            ..ActionSpec::default()
        };
        // The two observations are the same (keep-right is mirrored into
        // keep-left), so the network's rows are too.
        let rows: [f32; 2 * FREE_NODES] = std::array::from_fn(|k| (k as f32 * 0.37).sin() * 2.0);
        look_again(
            Layout::V4,
            &action,
            &mirrored,
            &mut answers,
            false,
            |obs: &[f32], n| {
                assert_eq!(obs[..obs.len() / 2], obs[obs.len() / 2..]);
                Ok::<_, ()>(rows.repeat(n))
            },
        )
        .unwrap();
        assert_ne!(answers[0], u);
        assert_eq!(
            answers[1].map(f64::to_bits),
            answers[0].map(|x| (-x).to_bits())
        );
    }

    #[test]
    fn still_scenes_score_the_still_candidates_and_moving_ones_all() {
        let action = ActionSpec {
            candidates: 8,
            still_candidates: Some(4),
            ..ActionSpec::default()
        };
        let p = Personality::default();
        let still = Obstacle::new(-1.0, 0.0, 1.0, 0.8).unwrap();
        let moving = Obstacle::moving(-1.0, 0.0, 1.0, 0.8, 1.0, 0.0).unwrap();
        let harmless = Obstacle::moving(-1.0, 0.0, 1.0, 0.0, 1.0, 0.0).unwrap();
        let scene = |o: &[Obstacle]| Scene::new(-1.0, -2.0, o).unwrap();
        assert_eq!(candidates_used(&action, &scene(&[]), &p), 4);
        assert_eq!(candidates_used(&action, &scene(&[still]), &p), 4);
        assert_eq!(candidates_used(&action, &scene(&[still, moving]), &p), 8);
        // An obstacle that cannot change the reward does not change the answer.
        assert_eq!(candidates_used(&action, &scene(&[still, harmless]), &p), 4);
        let all = ActionSpec {
            candidates: 8,
            ..ActionSpec::default()
        };
        assert_eq!(candidates_used(&all, &scene(&[still]), &p), 8);
    }
}
