//! Polishing a planned path that enters an obstacle, by the reward itself.
//!
//! Inside an obstacle R6 rises towards its edge (`g = (δ/r²)·d²`, docs/model.md
//! §4) and jumps to `+0.01·d²` just outside it, so from a path that grazes an
//! obstacle the reward's own slope leads out. [`polish`] follows it: a node,
//! a node with its neighbours, or the whole path at a time, small sideways
//! moves that raise the reward are kept, at three step sizes in turn, until
//! none does. [`polish_collision`] does the same with every node free, from
//! half-metre steps, for a path that still collides with a dangerous
//! obstacle; [`out_of_still_collision`] takes a lighter way out of a
//! still scene's collision. It knows nothing of networks or candidates.

use std::ops::Range;

use crate::path::{FREE_NODES, NODE_COUNT, Path, SAMPLES_PER_SEGMENT, SEGMENT_COUNT, Timing};
use crate::personality::{Personality, WalkingSide};
use crate::repair::{for_each_inside, pushes};
use crate::reward::{counting_obstacle_array, ranking_reward, total_reward};
use crate::scene::{Point, Scene, WALL_X_M};

/// The step sizes of the polish, metres, largest first.
const STEPS_M: [f64; 3] = [0.1, 0.03, 0.01];
/// At most this many sweeps over the ten nodes at one step size.
const SWEEPS: usize = 3;
/// The step sizes of the polish of a path that collides, metres: from half
/// a metre, so that a path caught against an obstacle can move off as a
/// whole before it settles.
const COLLISION_STEPS_M: [f64; 5] = [0.5, 0.2, 0.1, 0.03, 0.01];
/// Sweeps at one step size of the polish of a path that collides.
const COLLISION_SWEEPS: usize = 2;

/// Danger from which a sample inside an obstacle is a collision
/// (docs/model.md §8.3).
pub const COLLISION_DANGER: f64 = 0.3;

/// Whether `u` collides: a sample strictly inside an obstacle of danger ≥
/// [`COLLISION_DANGER`] that can change the reward, where it is at that
/// sample's time (docs/model.md §8.3, §13).
pub fn collides(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> bool {
    let mut hit = false;
    for_each_sample_inside(scene, p, u, COLLISION_DANGER, |_| hit = true);
    hit
}

/// Calls `f(j)` for each sample `j` of `u` strictly inside an obstacle of
/// danger ≥ `min_danger` that can change the reward, where it is at that
/// sample's time.
fn for_each_sample_inside(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    min_danger: f64,
    mut f: impl FnMut(usize),
) {
    let (list, n) = counting_obstacle_array(scene, p.weights.obstacle);
    let nodes: [Point; NODE_COUNT] = *Path::from_free_nodes_unchecked(scene, u).nodes();
    // Only a moving obstacle needs the samples' times.
    let timing = list[..n]
        .iter()
        .any(|o| o.is_moving())
        .then(|| Timing::of(&nodes, scene.clock()));
    for o in list[..n].iter().filter(|o| o.danger >= min_danger) {
        for_each_inside(o, &nodes, timing.as_ref(), |j, _, _| f(j));
    }
}

/// `u`, or where it collides ([`collides`]) `u` polished with every node
/// free, from steps of half a metre down to a centimetre
/// ([`COLLISION_STEPS_M`]), when that raises the exact reward: a graze the
/// entered nodes alone cannot leave, the path as a whole may. If that still
/// collides, the best push of it out of what it enters is polished the
/// same way without colliding again ([`polish_clear_of`]), and answered when
/// the exact reward prefers it: the way out of a graze can cost more than
/// a step at a time gains back.
pub fn polish_collision(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
) -> [f64; FREE_NODES] {
    if !collides(scene, p, u) {
        return *u;
    }
    let every = every_node_moves();
    let free = |_: &[f64; FREE_NODES]| true;
    let (v, _) = climb(
        scene,
        p,
        u,
        &every,
        &COLLISION_STEPS_M,
        COLLISION_SWEEPS,
        free,
    );
    let mut best = (*u, total_reward(scene, p, u));
    let r = total_reward(scene, p, &v);
    if r > best.1 {
        best = (v, r);
    }
    if !collides(scene, p, &best.0) {
        return best.0;
    }
    if let Some(c) = polish_clear_of(scene, p, pushes(scene, p, &best.0)) {
        let r = total_reward(scene, p, &c);
        if r > best.1 {
            best = (c, r);
        }
    }
    best.0
}

/// Of `starts`, the first best by the ranking reward that collides with
/// nothing, polished with every node free from half a metre down
/// ([`COLLISION_STEPS_M`]) without colliding again; `None` when every
/// start collides.
pub fn polish_clear_of(
    scene: &Scene,
    p: &Personality,
    starts: Vec<[f64; FREE_NODES]>,
) -> Option<[f64; FREE_NODES]> {
    let every = every_node_moves();
    climb_clear_of(
        scene,
        p,
        starts,
        &every,
        &COLLISION_STEPS_M,
        COLLISION_SWEEPS,
    )
    .map(|(w, _)| w)
}

/// The step sizes of the climb clear of a still scene's collision, metres.
const CLEAR_STEPS_M: [f64; 3] = [0.2, 0.05, 0.01];

/// Paths that may leave the collision ([`collides`]) of `u`, ranked `r`, in
/// a scene where no obstacle that counts moves, each with its ranking
/// reward, for the caller to score beside its other paths:
/// - `u` polished lightly: each free node at the ends of the segments
///   that enter an obstacle alone, then all ten together, by ±0.1, ±0.03
///   and ±0.01 m, one sweep each, every move that raises the ranking
///   reward kept (if any does);
/// - if that still collides, the best of its pushes ([`pushes`]) that
///   collides with nothing, moved the same way around those nodes and
///   their neighbours by ±0.2, ±0.05 and ±0.01 m ([`CLEAR_STEPS_M`]) with
///   every move that would collide again refused.
///
/// The reward prefers a graze to the push out of it when the push costs a
/// bend, a longer path or a boundary or centre line crossed; these find a
/// way out that costs less.
pub fn out_of_still_collision(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    r: f64,
) -> Vec<([f64; FREE_NODES], f64)> {
    let entered = nodes_inside(scene, p, u);
    let (v, rv) = climb(scene, p, u, &single_moves(&entered), &STEPS_M, 1, |_| true);
    let mut out = Vec::new();
    if rv > r {
        out.push((v, rv));
    }
    if !collides(scene, p, &v) {
        return out;
    }
    let mut around: Vec<usize> = entered.iter().flat_map(|&k| with_neighbours(k)).collect();
    around.sort_unstable();
    around.dedup();
    let starts = pushes(scene, p, &v);
    out.extend(climb_clear_of(
        scene,
        p,
        starts,
        &single_moves(&around),
        &CLEAR_STEPS_M,
        1,
    ));
    out
}

/// The moves of a light polish around the nodes `free`: each alone, then
/// all ten together.
fn single_moves(free: &[usize]) -> Vec<Range<usize>> {
    free.iter()
        .map(|&k| k..k + 1)
        .chain(std::iter::once(0..FREE_NODES))
        .collect()
}

/// Of `starts`, the first best by the ranking reward that collides with
/// nothing, climbed by `moves` at `steps` (at most `sweeps` sweeps at each)
/// without colliding again, with the ranking reward it reached; `None` when
/// every start collides.
fn climb_clear_of(
    scene: &Scene,
    p: &Personality,
    starts: Vec<[f64; FREE_NODES]>,
    moves: &[Range<usize>],
    steps: &[f64],
    sweeps: usize,
) -> Option<([f64; FREE_NODES], f64)> {
    let clear = |w: &[f64; FREE_NODES]| !collides(scene, p, w);
    let mut start: Option<(f64, [f64; FREE_NODES])> = None;
    for w in starts.into_iter().filter(|w| clear(w)) {
        let r = ranking_reward(scene, p, &w);
        if start.is_none_or(|(b, _)| r > b) {
            start = Some((r, w));
        }
    }
    let (_, w) = start?;
    Some(climb(scene, p, &w, moves, steps, sweeps, clear))
}

/// The free nodes (`0..10` for `u_1..u_10`) at the ends of the segments of
/// `u` that have a sample strictly inside an obstacle that can change the
/// reward, where it is at that sample's time; empty when it enters none.
pub fn nodes_inside(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Vec<usize> {
    let mut entered = [false; SEGMENT_COUNT];
    // Every obstacle that counts has danger > 0.
    for_each_sample_inside(scene, p, u, 0.0, |j| {
        entered[(j / SAMPLES_PER_SEGMENT).min(SEGMENT_COUNT - 1)] = true;
    });
    (0..FREE_NODES)
        .filter(|&k| entered[k] || entered[k + 1])
        .collect()
}

/// The moves of the polish around the nodes `free`: each node alone, each
/// with its two neighbours, then all ten nodes together (a graze that one
/// node cannot leave without a bend or a longer path costing more, a
/// stretch of the path leaves sideways as a whole).
fn moves(free: &[usize]) -> Vec<Range<usize>> {
    let alone = free.iter().map(|&k| k..k + 1);
    alone
        .chain(free.iter().map(|&k| with_neighbours(k)))
        .chain(std::iter::once(0..FREE_NODES))
        .collect()
}

/// Free node `k` with its two neighbours (one at the ends).
fn with_neighbours(k: usize) -> Range<usize> {
    k.saturating_sub(1)..(k + 2).min(FREE_NODES)
}

/// [`moves`] around all ten free nodes.
fn every_node_moves() -> Vec<Range<usize>> {
    moves(&(0..FREE_NODES).collect::<Vec<_>>())
}

/// `u` with the nodes of each move (around `free`: each alone, each with
/// its neighbours, all ten) shifted sideways together while the ranking
/// reward rises, at 0.1, 0.03 and 0.01 m ([`STEPS_M`]); with the reward it
/// reached.
pub fn polish(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    free: &[usize],
) -> ([f64; FREE_NODES], f64) {
    climb(scene, p, u, &moves(free), &STEPS_M, SWEEPS, |_| true)
}

/// `u` with the nodes of each of `moves` shifted sideways together while
/// the ranking reward rises, at each of `steps` in turn (at most `sweeps`
/// sweeps over the moves at each); with the reward it reached.
fn climb(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    moves: &[Range<usize>],
    steps: &[f64],
    sweeps: usize,
    allowed: impl Fn(&[f64; FREE_NODES]) -> bool,
) -> ([f64; FREE_NODES], f64) {
    // Both ways are tried and the better kept, the walking side's on a
    // tie, so a keep-right query is polished as the mirror image of the
    // keep-left one.
    let toward = match p.walking_side {
        WalkingSide::Left => -1.0,
        WalkingSide::Right => 1.0,
    };
    let mut v = *u;
    let mut best = ranking_reward(scene, p, &v);
    for &h in steps {
        // The last move that raised the reward in the sweep before: the
        // moves after it have failed against the path as it is now, so a
        // sweep that comes past it without a gain can stop there (it
        // would end without one).
        let mut last_gain: Option<usize> = None;
        for _ in 0..sweeps {
            let mut gain: Option<usize> = None;
            for (i, m) in moves.iter().enumerate() {
                if gain.is_none() && last_gain.is_some_and(|g| i > g) {
                    break;
                }
                let mut pick: Option<([f64; FREE_NODES], f64)> = None;
                for dir in [toward, -toward] {
                    let mut w = v;
                    for k in m.clone() {
                        w[k] = (w[k] + dir * h).clamp(-WALL_X_M, WALL_X_M);
                    }
                    if w == v || !allowed(&w) {
                        continue;
                    }
                    let r = ranking_reward(scene, p, &w);
                    if r > pick.map_or(best, |(_, b)| b) {
                        pick = Some((w, r));
                    }
                }
                if let Some((w, r)) = pick {
                    (v, best, gain) = (w, r, Some(i));
                }
            }
            if gain.is_none() {
                break;
            }
            last_gain = gain;
        }
    }
    (v, best)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::path::sample_of;
    use crate::personality::Preset;
    use crate::scene::{Clock, Obstacle};

    /// A crossing obstacle at (a)'s y = 0 when the straight walker gets
    /// there, and a straight path through it.
    fn crossing() -> (Scene, [f64; FREE_NODES]) {
        let clock = Clock::default();
        let t = 12.0 / clock.speed_mps;
        let o = Obstacle::moving(-1.2 + 1.5 * t, 0.0, 1.0, 0.9, -1.5, 0.0).unwrap();
        let scene = Scene::timed(-1.0, -1.0, &[o], clock, "/obstacles", true).unwrap();
        (scene, [-1.0; FREE_NODES])
    }

    /// A scene with one to three dangerous obstacles moving at up to 5 m/s
    /// where a random path of free nodes `u` meets them, and `u`; `None`
    /// when the draw puts the start inside one.
    pub(crate) fn random_moving_scene(
        rng: &mut impl rand::Rng,
    ) -> Option<(Scene, [f64; FREE_NODES])> {
        let clock = Clock::default();
        let obstacles: Vec<Obstacle> = (0..rng.random_range(1..4))
            .map(|_| {
                let (vx, vy) = (rng.random_range(-5.0..5.0), rng.random_range(-3.0..3.0));
                let t = rng.random_range(0.0..16.0);
                let (x, y) = (rng.random_range(-4.0..4.0), rng.random_range(-9.0..7.0));
                let r = rng.random_range(0.5..2.0);
                Obstacle::moving(x - t * vx, y - t * vy, r, 0.9, vx, vy).unwrap()
            })
            .collect();
        let (xs, xg) = (rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0));
        let scene = Scene::timed(xs, xg, &obstacles, clock, "/obstacles", true).ok()?;
        Some((scene, std::array::from_fn(|_| rng.random_range(-4.0..4.0))))
    }

    /// Of `n` draws of [`random_moving_scene`] from `seed`, the valid ones.
    pub(crate) fn random_moving_scenes(
        seed: u64,
        n: usize,
    ) -> impl Iterator<Item = (Scene, [f64; FREE_NODES])> {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).filter_map(move |_| random_moving_scene(&mut rng))
    }

    #[test]
    fn a_collision_the_steps_cannot_leave_is_left_from_a_push() {
        let p = Preset::Default.personality();
        let every = every_node_moves();
        let (mut stuck, mut freed) = (0, 0);
        for (scene, u) in random_moving_scenes(11, 300) {
            if !collides(&scene, &p, &u) {
                continue;
            }
            let reward = |v: &[f64; FREE_NODES]| total_reward(&scene, &p, v);
            let (c, _) = climb(
                &scene,
                &p,
                &u,
                &every,
                &COLLISION_STEPS_M,
                COLLISION_SWEEPS,
                |_| true,
            );
            let v = polish_collision(&scene, &p, &u);
            // Never below the path given or the one the steps alone reach.
            assert!(reward(&v) >= reward(&u).max(reward(&c)));
            if collides(&scene, &p, &c) {
                stuck += 1;
                if !collides(&scene, &p, &v) && reward(&v) > reward(&c).max(reward(&u)) {
                    freed += 1;
                }
            }
        }
        assert!(freed > 0, "{freed} of {stuck} freed");
    }

    /// Of `n` draws from `seed`, the valid still scenes with one to four
    /// dangerous obstacles and a random path of free nodes through them.
    pub(crate) fn random_still_scenes(
        seed: u64,
        n: usize,
    ) -> impl Iterator<Item = (Scene, [f64; FREE_NODES])> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).filter_map(move |_| {
            let obstacles: Vec<Obstacle> = (0..rng.random_range(1..5))
                .map(|_| {
                    let (x, y) = (rng.random_range(-4.0..4.0), rng.random_range(-8.0..6.0));
                    let (r, d) = (rng.random_range(0.5..2.0), rng.random_range(0.3..1.0));
                    Obstacle::new(x, y, r, d).unwrap()
                })
                .collect();
            let (xs, xg) = (rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0));
            let u = std::array::from_fn(|_| rng.random_range(-4.0..4.0));
            Some((Scene::new(xs, xg, &obstacles).ok()?, u))
        })
    }

    #[test]
    fn a_still_collision_is_left_for_more_reward_or_clear_as_a_mirror_image() {
        let left = Preset::Default.personality();
        let right = left.with_side(WalkingSide::Right);
        let (mut colliding, mut cleared) = (0, 0);
        for (scene, u) in random_still_scenes(17, 400) {
            if !collides(&scene, &left, &u) {
                continue;
            }
            colliding += 1;
            let r = ranking_reward(&scene, &left, &u);
            let out = out_of_still_collision(&scene, &left, &u, r);
            for (v, rv) in &out {
                // Each comes with its own ranking, and gains or is clear.
                assert_eq!(rv.to_bits(), ranking_reward(&scene, &left, v).to_bits());
                assert!(*rv > r || !collides(&scene, &left, v));
            }
            let gained = |v: &[f64; FREE_NODES]| {
                !collides(&scene, &left, v)
                    && total_reward(&scene, &left, v) > total_reward(&scene, &left, &u)
            };
            cleared += usize::from(out.iter().any(|(v, _)| gained(v)));
            // A keep-right query gets the mirror images, bit for bit.
            let (mirror, mu) = (scene.mirrored(), u.map(|x| -x));
            let mirrored = out_of_still_collision(&mirror, &right, &mu, r);
            let bits = |o: &[([f64; FREE_NODES], f64)], sign: f64| -> Vec<_> {
                o.iter()
                    .map(|(v, rv)| (v.map(|x| (sign * x).to_bits()), rv.to_bits()))
                    .collect()
            };
            assert_eq!(bits(&out, -1.0), bits(&mirrored, 1.0));
        }
        assert!(colliding > 200, "{colliding} colliding paths");
        assert!(cleared * 2 > colliding, "{cleared} of {colliding} cleared");
    }

    #[test]
    fn a_keep_right_query_is_polished_as_the_mirror_image_of_the_keep_left_one() {
        let mut polished = 0;
        for (scene, u) in random_moving_scenes(5, 300) {
            let left = Preset::Default.personality();
            let right = left.with_side(WalkingSide::Right);
            let free = nodes_inside(&scene, &left, &u);
            let (mirror, mu) = (scene.mirrored(), u.map(|x| -x));
            assert_eq!(nodes_inside(&mirror, &right, &mu), free);
            if free.is_empty() {
                continue;
            }
            let (v, r) = polish(&scene, &left, &u, &free);
            let (w, q) = polish(&mirror, &right, &mu, &free);
            assert_eq!(v.map(|x| (-x).to_bits()), w.map(f64::to_bits));
            assert_eq!(r.to_bits(), q.to_bits());
            let v = polish_collision(&scene, &left, &u);
            let w = polish_collision(&mirror, &right, &mu);
            assert_eq!(v.map(|x| (-x).to_bits()), w.map(f64::to_bits));
            polished += 1;
        }
        assert!(polished > 50, "{polished} polished");
    }

    #[test]
    fn the_nodes_of_the_entered_segments_are_found() {
        let (scene, u) = crossing();
        let p = Preset::Default.personality();
        // The obstacle is at y = 0 (node 6, u_6) when the walker gets there.
        assert!(nodes_inside(&scene, &p, &u).contains(&5));
        // As every sample, where the obstacle is then, says.
        let o = scene.obstacles()[0];
        for x in [-4.9, -3.0, -1.0, 0.0, 2.0, 4.9] {
            let u = [x; FREE_NODES];
            let nodes = *Path::from_free_nodes_unchecked(&scene, &u).nodes();
            let times = crate::reward::sample_times(&nodes, scene.clock());
            let mut entered = [false; SEGMENT_COUNT];
            for (j, t) in times.iter().enumerate() {
                if (sample_of(&nodes, j) - o.center_at(*t)).norm() < o.radius_m {
                    entered[(j / SAMPLES_PER_SEGMENT).min(SEGMENT_COUNT - 1)] = true;
                }
            }
            let want: Vec<usize> = (0..FREE_NODES)
                .filter(|&k| entered[k] || entered[k + 1])
                .collect();
            assert_eq!(nodes_inside(&scene, &p, &u), want, "x = {x}");
        }
    }

    #[test]
    fn a_collision_is_a_sample_inside_a_dangerous_obstacle_where_it_is_then() {
        let (scene, u) = crossing();
        let p = Preset::Default.personality();
        assert!(collides(&scene, &p, &u));
        // Far to the right of where the walker meets it, no sample is inside.
        assert!(!collides(&scene, &p, &[4.5; FREE_NODES]));
        // Below the collision danger, or where obstacles cannot change the
        // reward, entering is no collision.
        let o = scene.obstacles()[0];
        for (danger, weight) in [(COLLISION_DANGER - 0.01, 1.0), (0.9, 0.0)] {
            let soft = Obstacle::moving(o.center.x, 0.0, 1.0, danger, -1.5, 0.0).unwrap();
            let s = Scene::timed(-1.0, -1.0, &[soft], scene.clock(), "/obstacles", true).unwrap();
            let mut q = p;
            q.weights.obstacle = weight;
            assert!(!collides(&s, &q, &u), "danger {danger}, weight {weight}");
        }
    }

    #[test]
    fn a_path_that_collides_is_polished_from_every_node_and_one_that_does_not_is_kept() {
        let (scene, u) = crossing();
        let p = Preset::Default.personality();
        let clear = [4.5; FREE_NODES];
        assert_eq!(polish_collision(&scene, &p, &clear), clear);
        // A graze: the entered nodes shifted left until one more
        // centimetre would leave the obstacle.
        let free = nodes_inside(&scene, &p, &u);
        let mut graze = u;
        for shift in 1..400 {
            let w: [f64; FREE_NODES] = std::array::from_fn(|k| {
                u[k] - if free.contains(&k) {
                    0.01 * f64::from(shift)
                } else {
                    0.0
                }
            });
            if !collides(&scene, &p, &w) {
                break;
            }
            graze = w;
        }
        let u = graze;
        let v = polish_collision(&scene, &p, &u);
        assert!(total_reward(&scene, &p, &v) > total_reward(&scene, &p, &u));
        assert!(!collides(&scene, &p, &v));
        // Every node may move, not only those of the entered segments.
        assert!((0..FREE_NODES).any(|k| !free.contains(&k) && v[k] != u[k]));
    }

    #[test]
    fn a_polished_path_never_scores_lower_and_grazes_less() {
        let (scene, u) = crossing();
        let p = Preset::Default.personality();
        let free = nodes_inside(&scene, &p, &u);
        let (v, r) = polish(&scene, &p, &u, &free);
        assert!(r > ranking_reward(&scene, &p, &u));
        assert!((r - total_reward(&scene, &p, &v)).abs() < 1e-12);
        // A node that is neither given nor next to one moves only with the
        // whole path: all such nodes by the same amount.
        let far: Vec<usize> = (0..FREE_NODES)
            .filter(|k| free.iter().all(|f| f.abs_diff(*k) > 1))
            .collect();
        assert!(!far.is_empty());
        for k in &far {
            assert!((v[*k] - u[*k] - (v[far[0]] - u[far[0]])).abs() < 1e-9);
        }
        // From a path that grazes the edge, the polish leaves the obstacle.
        let (mut graze, mut best) = (u, f64::NEG_INFINITY);
        for shift in 0..400 {
            let mut w = u;
            for k in &free {
                w[*k] = u[*k] - 0.01 * f64::from(shift);
            }
            let f = nodes_inside(&scene, &p, &w);
            if f.is_empty() {
                break;
            }
            let r = ranking_reward(&scene, &p, &w);
            if r > best {
                (graze, best) = (w, r);
            }
        }
        let f = nodes_inside(&scene, &p, &graze);
        let (out, r) = polish(&scene, &p, &graze, &f);
        assert!(r >= best);
        assert!(r > best || nodes_inside(&scene, &p, &out).is_empty());
    }
}
