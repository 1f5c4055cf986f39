//! Pushing a planned path out of the obstacles it enters.
//!
//! The reward of docs/model.md §4 hardly tells a path that grazes an obstacle
//! from one that passes just outside it: a sample just inside costs almost
//! nothing, one just outside earns `0.01·d²`. The best path therefore often
//! runs along an obstacle's edge, and a network that lands a few centimetres
//! off it lands inside half the time. [`push_out`] moves the nodes next to
//! every sample inside an obstacle that can change the reward sideways until
//! each sample clears the edge by [`MARGIN_M`]; the policy planner scores the
//! result with the exact reward beside its own candidates and answers the
//! best, so a pushed path is answered only when the reward prefers it.

use crate::path::{FREE_NODES, N, NODE_COUNT, Path, SAMPLES_PER_SEGMENT, Timing, sample_of};
use crate::personality::{Personality, WalkingSide};
use crate::reward::moving_runs;
use crate::scene::{MAX_OBSTACLES, Obstacle, Point, START_Y_M, Scene, WALL_X_M};

/// How far outside an obstacle's edge a pushed sample lands, metres.
pub const MARGIN_M: f64 = 0.01;
/// From this speed across the corridor (m/s) a moving obstacle crosses it.
const CROSSING_MPS: f64 = 0.1;

/// Whether `o` moves across the corridor (faster than [`CROSSING_MPS`]).
fn crosses(o: &Obstacle) -> bool {
    o.velocity.x.abs() > CROSSING_MPS
}
/// Rounds of pushing (one round moves every node next to a sample inside).
const ROUNDS: usize = 6;
/// The largest single move of a node, metres (the corridor's width).
const MAX_MOVE_M: f64 = 2.0 * WALL_X_M;
/// Nodes this close to the centre or a boundary line are snapped onto it
/// ([`snap_to_lines`]), metres.
pub const SNAP_BAND_M: f64 = 1.0;

/// Which side of each entered obstacle the pushed path passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sides {
    /// Each obstacle on the side where most of the path's samples inside it
    /// already are (the walking side when they balance).
    Nearest,
    /// As `Nearest`, but an obstacle that moves across the corridor
    /// ([`crosses`]) behind it, on the side it comes from.
    Behind,
    /// As `Nearest`, but the obstacle entered by the most samples on its
    /// other side.
    FlipDeepest,
}

/// The paths the policy planner scores beside the network's best candidate
/// `u` (docs/model.md §7.1): `u` pushed out of the obstacles it enters, on the
/// nearest sides, with the most entered one flipped, and (with an obstacle
/// that crosses the corridor) behind the crossing ones; `u` with its nodes
/// snapped onto the centre and boundary lines ([`snap_to_lines`], the nodes
/// on the wrong side only, and all in the band), each also pushed out. At
/// most seven; none when nothing moves.
pub fn repairs(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Vec<[f64; FREE_NODES]> {
    let mut out: Vec<[f64; FREE_NODES]> = Vec::new();
    let add = |v: [f64; FREE_NODES], out: &mut Vec<[f64; FREE_NODES]>| {
        if v != *u && !out.contains(&v) {
            out.push(v);
        }
    };
    for v in pushes(scene, p, u) {
        add(v, &mut out);
    }
    for both_sides in [false, true] {
        if let Some(v) = snap_to_lines(p, u, SNAP_BAND_M, both_sides) {
            if out.contains(&v) {
                continue;
            }
            if let Some(w) = push_out(scene, p, &v, Sides::Nearest) {
                add(w, &mut out);
            }
            add(v, &mut out);
        }
    }
    out
}

/// `u` pushed out of the obstacles it enters ([`push_out`]): on the nearest
/// sides, with the most entered one flipped, and (with an obstacle that
/// crosses the corridor) behind the crossing ones. None when it enters none.
pub fn pushes(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Vec<[f64; FREE_NODES]> {
    // The three start from the same samples inside: found once.
    let Some(pusher) = Pusher::new(scene, p) else {
        return Vec::new();
    };
    let first = pusher.hits(u);
    let (Some(v), nearest_is_behind) = pusher.push(u, &first, Sides::Nearest) else {
        return Vec::new();
    };
    let mut out = vec![v];
    let (flipped, flip_is_behind) = pusher.push(u, &first, Sides::FlipDeepest);
    out.extend(flipped);
    // A push that gave every obstacle the side `Behind` would have given
    // it made the same moves: `Behind`'s push is that one again.
    if scene.obstacles().iter().any(crosses) && !nearest_is_behind && !flip_is_behind {
        out.extend(pusher.push(u, &first, Sides::Behind).0);
    }
    out
}

/// Calls `f(j, sample, centre)` for the samples (docs/model.md §3) that lie
/// strictly inside `o` where it is at their time (`timing`, docs/model.md
/// §13, needed for a moving `o`; `centre` is where it is then). For a still obstacle only the samples
/// of the segments that come within its radius are computed.
pub(crate) fn for_each_inside(
    o: &Obstacle,
    nodes: &[Point; NODE_COUNT],
    timing: Option<&Timing>,
    mut f: impl FnMut(usize, Point, Point),
) {
    if let (true, Some(timing)) = (o.is_moving(), timing) {
        let r2 = o.radius_m * o.radius_m;
        for run in moving_runs(nodes, timing, o) {
            for j in run {
                let (s, c) = (sample_of(nodes, j), o.center_at(timing.at(j)));
                if (s - c).norm_squared() < r2 {
                    f(j, s, c);
                }
            }
        }
        return;
    }
    let (r, r2) = (o.radius_m, o.radius_m * o.radius_m);
    let seg_len = crate::path::NODE_SPACING_M;
    let first = (((o.center.y - r - START_Y_M) / seg_len).floor().max(0.0) as usize).min(N);
    let last = ((o.center.y + r - START_Y_M) / seg_len).floor().max(0.0) as usize;
    for i in first..=last.min(NODE_COUNT - 2) {
        let (a, b) = (nodes[i], nodes[i + 1]);
        if a.x.min(b.x) > o.center.x + r
            || a.x.max(b.x) < o.center.x - r
            || crate::reward::segment_clear_of(&a, &b, o)
        {
            continue;
        }
        let p = b - a;
        let end = if i == NODE_COUNT - 2 {
            SAMPLES_PER_SEGMENT
        } else {
            SAMPLES_PER_SEGMENT - 1
        };
        for k in 0..=end {
            let j = i * SAMPLES_PER_SEGMENT + k;
            // As `sample_of` computes it.
            let s = if j >= N {
                b
            } else {
                a + p * (k as f64 / SAMPLES_PER_SEGMENT as f64)
            };
            if (s - o.center).norm_squared() < r2 {
                f(j, s, o.center);
            }
        }
    }
}

/// Fixes the side of each obstacle the path enters for the first time
/// (`lean[k]`: the sum of the inside samples' `dx` from its centre, and
/// their count): behind an obstacle that moves across the corridor for
/// [`Sides::Behind`] (ahead of it, a sideways push chases it), else where the
/// samples inside already lean (`preferred`, the walking side, when they
/// balance); [`Sides::FlipDeepest`] flips the most entered one in the first
/// round.
/// Returns whether [`Sides::Behind`] would have fixed the same sides.
fn choose_sides(
    obstacles: &[Obstacle],
    lean: &[(f64, usize)],
    sides: Sides,
    preferred: f64,
    first_round: bool,
    side: &mut [Option<f64>; MAX_OBSTACLES],
) -> bool {
    let deepest = (0..obstacles.len())
        .filter(|&k| side[k].is_none() && lean[k].1 > 0)
        .max_by_key(|&k| lean[k].1);
    let mut as_behind = true;
    for (k, l) in lean.iter().enumerate() {
        if side[k].is_some() || l.1 == 0 {
            continue;
        }
        let o = &obstacles[k];
        let nearest = if l.0.abs() > 1e-9 {
            l.0.signum()
        } else {
            preferred
        };
        let behind = if crosses(o) {
            -o.velocity.x.signum()
        } else {
            nearest
        };
        let s = match sides {
            Sides::Behind => behind,
            Sides::FlipDeepest if Some(k) == deepest && first_round => -nearest,
            _ => nearest,
        };
        as_behind &= s == behind;
        side[k] = Some(s);
    }
    as_behind
}

/// The move of each node that takes the samples inside (`hits`: obstacle,
/// sample index, sample, centre) out of their obstacles on the chosen
/// `side`s: the largest that a sample next to it needs (both ends of its
/// segment move by that much; a free node next to the fixed start or goal
/// moves that much more).
fn node_shifts(
    obstacles: &[Obstacle],
    side: &[Option<f64>; MAX_OBSTACLES],
    hits: &[(usize, usize, Point, Point)],
) -> [f64; NODE_COUNT] {
    let mut shift = [0.0f64; NODE_COUNT];
    for &(k, j, p, c) in hits {
        let Some(s) = side[k] else { continue };
        let r2 = obstacles[k].radius_m * obstacles[k].radius_m;
        let (i, t) = if j >= N {
            (NODE_COUNT - 2, 1.0)
        } else {
            let i = j / SAMPLES_PER_SEGMENT;
            (
                i,
                (j % SAMPLES_PER_SEGMENT) as f64 / SAMPLES_PER_SEGMENT as f64,
            )
        };
        let dy = p.y - c.y;
        let need = s * ((r2 - dy * dy).max(0.0).sqrt() + MARGIN_M) - (p.x - c.x);
        for (node, w, other) in [(i, 1.0 - t, i + 1), (i + 1, t, i)] {
            if node == 0 || node == NODE_COUNT - 1 || w <= 1e-12 {
                continue;
            }
            let other_fixed = other == 0 || other == NODE_COUNT - 1;
            let amount = if other_fixed { need / w } else { need }.clamp(-MAX_MOVE_M, MAX_MOVE_M);
            if amount.abs() > shift[node].abs() {
                shift[node] = amount;
            }
        }
    }
    shift
}

/// `u` pushed out of every obstacle it enters that can change the reward, or
/// `None` when it enters none. Walls can keep a sample inside (an obstacle
/// against a wall has no room on that side); the path is then answered as
/// far as it got, and the exact reward judges it like any other.
pub fn push_out(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    sides: Sides,
) -> Option<[f64; FREE_NODES]> {
    let pusher = Pusher::new(scene, p)?;
    let first = pusher.hits(u);
    pusher.push(u, &first, sides).0
}

/// `u` pushed on the nearest sides ([`Sides::Nearest`]) out of `grown`:
/// obstacles of the scene that can change the reward for `p`, each
/// listed as the caller wants it seen (a berth added to its radius);
/// `None` when `u` enters none of them, or the walls hold every node that
/// would move.
pub fn push_out_of(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    grown: &[Obstacle],
) -> Option<[f64; FREE_NODES]> {
    let n = grown.len().min(MAX_OBSTACLES);
    let mut obstacles = [*grown.first()?; MAX_OBSTACLES];
    obstacles[..n].copy_from_slice(&grown[..n]);
    let pusher = Pusher {
        scene,
        obstacles,
        n,
        preferred: preferred_side(p),
        moving: grown.iter().any(Obstacle::is_moving),
    };
    let first = pusher.hits(u);
    pusher.push(u, &first, Sides::Nearest).0
}

/// The sign of `x` on `p`'s walking side.
fn preferred_side(p: &Personality) -> f64 {
    match p.walking_side {
        WalkingSide::Left => -1.0,
        WalkingSide::Right => 1.0,
    }
}

/// A sample inside an obstacle: (obstacle, sample index, sample, centre).
type Hit = (usize, usize, Point, Point);

/// What pushing a path out in one scene for one personality needs: the
/// obstacles that can change the reward and the walking side.
struct Pusher<'a> {
    scene: &'a Scene,
    obstacles: [Obstacle; MAX_OBSTACLES],
    n: usize,
    preferred: f64,
    moving: bool,
}

impl<'a> Pusher<'a> {
    /// `None` when no obstacle can change the reward.
    fn new(scene: &'a Scene, p: &Personality) -> Option<Self> {
        let (obstacles, n) = crate::reward::counting_obstacle_array(scene, p.weights.obstacle);
        let preferred = preferred_side(p);
        let moving = obstacles[..n].iter().any(Obstacle::is_moving);
        (n > 0).then_some(Pusher {
            scene,
            obstacles,
            n,
            preferred,
            moving,
        })
    }

    /// The samples of the path with free nodes `v` strictly inside an
    /// obstacle that counts, where it is at their time.
    fn hits(&self, v: &[f64; FREE_NODES]) -> Vec<Hit> {
        let nodes = *Path::from_free_nodes_unchecked(self.scene, v).nodes();
        let timing = self.moving.then(|| Timing::of(&nodes, self.scene.clock()));
        let mut hits = Vec::new();
        for (k, o) in self.obstacles[..self.n].iter().enumerate() {
            for_each_inside(o, &nodes, timing.as_ref(), |j, s, c| {
                hits.push((k, j, s, c))
            });
        }
        hits
    }

    /// `u`, whose samples inside are `first`, pushed out on `sides` (see
    /// [`push_out`]), and whether every side it fixed is the one
    /// [`Sides::Behind`] would have fixed (then its push is this one).
    fn push(
        &self,
        u: &[f64; FREE_NODES],
        first: &[Hit],
        sides: Sides,
    ) -> (Option<[f64; FREE_NODES]>, bool) {
        let obstacles = &self.obstacles[..self.n];
        // The side of each obstacle, fixed the first time the path enters it.
        let mut side = [None::<f64>; MAX_OBSTACLES];
        let mut v = *u;
        let mut moved = false;
        let mut as_behind = true;
        let mut later;
        let mut hits = first;
        for round in 0..=ROUNDS {
            if round > 0 {
                later = self.hits(&v);
                hits = &later;
            }
            if hits.is_empty() || round == ROUNDS {
                break;
            }
            // Per obstacle: the sum of dx and the count of the samples inside.
            let mut lean = [(0.0, 0usize); MAX_OBSTACLES];
            for &(k, _, s, c) in hits {
                lean[k].0 += s.x - c.x;
                lean[k].1 += 1;
            }
            let first_round = round == 0;
            as_behind &= choose_sides(
                obstacles,
                &lean[..self.n],
                sides,
                self.preferred,
                first_round,
                &mut side,
            );
            let shift = node_shifts(obstacles, &side, hits);
            let mut this_round = false;
            for (k, x) in v.iter_mut().enumerate() {
                if shift[k + 1] != 0.0 {
                    let to = (*x + shift[k + 1]).clamp(-WALL_X_M, WALL_X_M);
                    this_round |= to != *x;
                    *x = to;
                }
            }
            // A round that moves nothing (the walls hold every node) would
            // find the same samples inside and move nothing again.
            if !this_round {
                break;
            }
            moved = true;
        }
        (moved.then_some(v), as_behind)
    }
}

/// How far a snapped node stays on the good side of its line, metres: far
/// enough that the world frame's rounding (1e-9 m) cannot move it across.
pub const SNAP_EPS_M: f64 = 1e-6;

/// `u` with the nodes near the centre line (within `band` metres; only those
/// on the wrong side unless `both_sides`) put just on the walking side, and
/// those near a boundary line (`|x| = 4.5`) just inside it: where the
/// Heaviside terms R4 and R5 count samples, the best path runs along
/// their lines. `None` when no node moves.
pub fn snap_to_lines(
    p: &Personality,
    u: &[f64; FREE_NODES],
    band: f64,
    both_sides: bool,
) -> Option<[f64; FREE_NODES]> {
    let w = &p.weights;
    let good = match p.walking_side {
        WalkingSide::Left => -1.0,
        WalkingSide::Right => 1.0,
    };
    let edge = crate::reward::BOUNDARY_X_M;
    let mut v = *u;
    let mut moved = false;
    for x in v.iter_mut() {
        let to = if w.walking_side > 0.0 && x.abs() < band && (both_sides || *x * good <= 0.0) {
            good * SNAP_EPS_M
        } else if w.boundary > 0.0
            && (x.abs() - edge).abs() < band
            && (both_sides || x.abs() >= edge)
        {
            x.signum() * (edge - SNAP_EPS_M)
        } else {
            continue;
        };
        if to != *x {
            *x = to;
            moved = true;
        }
    }
    moved.then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Path;
    use crate::personality::Preset;
    use crate::reward::evaluate;
    use rand::{Rng, SeedableRng};

    fn clearances(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Vec<f64> {
        let path = Path::from_free_nodes(scene, u).unwrap();
        evaluate(scene, p, &path).metrics.obstacle_clearances_m
    }

    #[test]
    fn a_path_through_an_obstacle_is_pushed_just_outside_it() {
        let o = Obstacle::new(0.3, -1.0, 1.2, 0.8).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[o]).unwrap();
        let p = Preset::Default.personality();
        let u = [-1.0, -0.8, -0.5, -0.2, 0.0, -0.2, -0.5, -0.8, -1.0, -1.0];
        assert!(clearances(&scene, &p, &u)[0] < -0.5);
        let v = push_out(&scene, &p, &u, Sides::Nearest).unwrap();
        let c = clearances(&scene, &p, &v)[0];
        assert!(c > 0.0 && c < 0.2, "clearance {c}");
        // The nearest side is the left (the path's samples lie left of the
        // centre); flipped, it passes on the right.
        assert!(v.iter().all(|&x| x <= 0.0), "{v:?}");
        let w = push_out(&scene, &p, &u, Sides::FlipDeepest).unwrap();
        assert!(clearances(&scene, &p, &w)[0] > 0.0);
        assert!(w.iter().any(|&x| x > o.center.x + o.radius_m), "{w:?}");
    }

    #[test]
    fn a_path_through_a_moving_obstacle_is_pushed_out_where_it_is_then() {
        // The straight line x = -1 reaches y = 0 after 12 m, 8.96 s at 1.34
        // m/s; an obstacle crossing y = 0 at 2 m/s is at x = -1 then, and at
        // clock 0 far to the right, where a still obstacle would never be met.
        let t = 12.0 / crate::personality::DEFAULT_SPEED_MPS;
        let o = Obstacle::moving(-1.0 + 2.0 * t, 0.0, 1.0, 0.9, -2.0, 0.0).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[o]).unwrap();
        let p = Preset::Default.personality();
        let u = [-1.0; FREE_NODES];
        assert!(clearances(&scene, &p, &u)[0] < -0.5);
        // Pushed on the nearest side (the walking side here: the samples
        // balance), ahead of the obstacle, the path chases it to the wall.
        let ahead = push_out(&scene, &p, &u, Sides::Nearest).unwrap();
        assert!(clearances(&scene, &p, &ahead)[0] < 0.0);
        // Behind it, the path clears it.
        let v = push_out(&scene, &p, &u, Sides::Behind).unwrap();
        let c = clearances(&scene, &p, &v)[0];
        assert!(
            (0.0..1.0).contains(&c),
            "clearance in space and time {c}: {v:?}"
        );
        // Both are among the repairs the planner scores.
        let all = repairs(&scene, &p, &u);
        assert!(all.contains(&v) && all.contains(&ahead));
        let frozen = Obstacle::new(-1.0, 0.0, 1.0, 0.9).unwrap();
        let still = Scene::new(-1.0, -1.0, &[frozen]).unwrap();
        assert_ne!(push_out(&still, &p, &u, Sides::Nearest), Some(v));
    }

    #[test]
    fn only_obstacles_that_can_change_the_reward_push() {
        let u = [0.0; FREE_NODES];
        let harmless = Obstacle::new(0.0, 0.0, 1.5, 0.0).unwrap();
        let scene = Scene::new(0.0, 0.0, &[harmless]).unwrap();
        let p = Preset::Default.personality();
        assert_eq!(push_out(&scene, &p, &u, Sides::Nearest), None);
        let dangerous = Obstacle::new(0.0, 0.0, 1.5, 0.9).unwrap();
        let scene = Scene::new(0.0, 0.0, &[dangerous]).unwrap();
        let mut blind = p;
        blind.weights.obstacle = 0.0;
        assert_eq!(push_out(&scene, &blind, &u, Sides::Nearest), None);
        assert!(push_out(&scene, &p, &u, Sides::Nearest).is_some());
        // A path that stays out is left alone.
        let away = [-4.0; FREE_NODES];
        assert_eq!(push_out(&scene, &p, &away, Sides::Nearest), None);
    }

    #[test]
    fn pushed_paths_clear_every_obstacle_they_can_and_mirror_exactly() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut pushed = 0;
        for _ in 0..2000 {
            let obstacles: Vec<Obstacle> = (0..rng.random_range(1..5))
                .map(|_| {
                    Obstacle::new(
                        rng.random_range(-3.0..3.0),
                        rng.random_range(-9.0..7.0),
                        rng.random_range(0.5..1.5),
                        rng.random_range(0.1..1.0),
                    )
                    .unwrap()
                })
                .collect();
            let Ok(scene) = Scene::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                &obstacles,
            ) else {
                continue;
            };
            let u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
            let p = Preset::Default.personality();
            let Some(v) = push_out(&scene, &p, &u, Sides::Nearest) else {
                assert!(clearances(&scene, &p, &u).iter().all(|&c| c >= 0.0));
                continue;
            };
            pushed += 1;
            let mirrored = push_out(
                &scene.mirrored(),
                &p.with_side(WalkingSide::Right),
                &u.map(|x| -x),
                Sides::Nearest,
            )
            .unwrap();
            assert_eq!(mirrored, v.map(|x| -x));
            // Away from the walls there is always room: every sample ends
            // outside (obstacles of danger 0 do not count; none here).
            if v.iter().all(|x| x.abs() < WALL_X_M) && obstacles.len() == 1 {
                let c = clearances(&scene, &p, &v)[0];
                assert!(c >= 0.0, "{u:?} -> {v:?}: clearance {c}");
            }
        }
        assert!(pushed > 500, "only {pushed} paths entered an obstacle");
    }

    #[test]
    fn a_push_behind_is_left_out_only_when_another_push_is_the_same_path() {
        use crate::polish::tests::random_moving_scenes;
        let p = Preset::Default.personality();
        let (mut left_out, mut computed) = (0, 0);
        for (scene, u) in random_moving_scenes(3, 2000) {
            let all = pushes(&scene, &p, &u);
            let Some(behind) = push_out(&scene, &p, &u, Sides::Behind) else {
                continue;
            };
            if !scene.obstacles().iter().any(crosses) {
                continue;
            }
            // Behind's path is always among the pushes: computed, or the
            // same as the nearest or the flipped one.
            assert!(all.contains(&behind), "{scene:?} {u:?}");
            if all.len() == 3 {
                computed += 1;
            } else {
                left_out += 1;
            }
        }
        assert!(
            left_out >= 50 && computed >= 50,
            "{left_out} left out, {computed} computed"
        );
    }

    #[test]
    fn nodes_near_the_centre_and_boundary_lines_snap_onto_them() {
        let p = Preset::Default.personality();
        let u = [0.4, -0.3, 0.05, 2.0, 4.3, 4.7, -4.6, -4.2, 1.5, -2.0];
        let wrong_only = snap_to_lines(&p, &u, SNAP_BAND_M, false).unwrap();
        assert_eq!(
            wrong_only,
            [
                -SNAP_EPS_M,
                -0.3,
                -SNAP_EPS_M,
                2.0,
                4.3,
                4.5 - SNAP_EPS_M,
                -(4.5 - SNAP_EPS_M),
                -4.2,
                1.5,
                -2.0
            ]
        );
        let all = snap_to_lines(&p, &u, SNAP_BAND_M, true).unwrap();
        assert_eq!(
            all,
            [
                -SNAP_EPS_M,
                -SNAP_EPS_M,
                -SNAP_EPS_M,
                2.0,
                4.5 - SNAP_EPS_M,
                4.5 - SNAP_EPS_M,
                -(4.5 - SNAP_EPS_M),
                -(4.5 - SNAP_EPS_M),
                1.5,
                -2.0
            ]
        );
        let right = p.with_side(WalkingSide::Right);
        assert_eq!(
            snap_to_lines(&right, &u.map(|x| -x), SNAP_BAND_M, true).unwrap(),
            all.map(|x| -x)
        );
        assert_eq!(
            snap_to_lines(&p, &[-2.0; FREE_NODES], SNAP_BAND_M, true),
            None
        );
    }
}
