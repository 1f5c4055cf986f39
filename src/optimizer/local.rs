//! A path of a still scene climbed on the chain, keeping its berth: its free
//! nodes moved sideways one at a time while the reward rises, never nearer
//! to an obstacle than the path already passes it (up to a berth). A try
//! scores only the two segments and three turns its node changes, so a
//! climb costs a few whole-path scores where scoring every try whole would
//! cost dozens.

use super::chain::{Chain, ChainObstacle};
use super::clamp_x;
use super::rows::floor;
use crate::path::{
    FREE_NODES, NODE_COUNT, NODE_SPACING_M, SAMPLES_PER_SEGMENT, SEGMENT_COUNT, node_y,
};
use crate::personality::{Personality, WalkingSide};
use crate::scene::{MAX_OBSTACLES, Scene};

/// The least gain a move must bring to be kept (the chain's sums differ
/// from one another by rounding about this much).
const MIN_GAIN: f64 = 1e-12;

/// `u` climbed: at each of `steps` (metres) in turn, one sweep over the ten
/// free nodes, each moved by that step the way that raises the chain's
/// reward more (if either does by more than [`MIN_GAIN`]; the walking
/// side's on a tie, so a keep-right query is climbed as the mirror image of
/// the keep-left one). A move is refused when it takes the path nearer to
/// an obstacle that can change the reward than it passed it before the
/// move, unless the path stays at least `berth_m` clear of it.
///
/// Returns the path and the chain's gain over `u` (the sum of the moves'
/// gains).
///
/// # Panics
/// When an obstacle that can change the reward moves (its terms on a
/// segment depend on the whole path before it, which a try does not score).
pub fn climb_still(
    scene: &Scene,
    p: &Personality,
    u: &[f64; FREE_NODES],
    steps: &[f64],
    berth_m: f64,
) -> ([f64; FREE_NODES], f64) {
    let chain = Chain::new(scene, p);
    assert!(chain.movers.is_empty(), "climb_still: a moving obstacle");
    let mut path = Climb::new(&chain, chain.nodes(u), berth_m);
    let toward = match p.walking_side {
        WalkingSide::Left => -1.0,
        WalkingSide::Right => 1.0,
    };
    for &h in steps {
        for k in 1..NODE_COUNT - 1 {
            path.move_node(k, [toward * h, -toward * h]);
        }
    }
    (std::array::from_fn(|k| path.x[k + 1]), path.gain)
}

/// A path being climbed: its nodes, its segment and turn terms, and each
/// segment's squared distance from its nearest sample to each obstacle.
struct Climb<'a> {
    chain: &'a Chain,
    x: [f64; NODE_COUNT],
    segment: [f64; SEGMENT_COUNT],
    turn: [f64; SEGMENT_COUNT - 1],
    near2: [[f64; MAX_OBSTACLES]; SEGMENT_COUNT],
    /// Per obstacle, `berth + r` and its square: a path this far from its
    /// centre is clear of it by the berth.
    reach: [f64; MAX_OBSTACLES],
    berth2: [f64; MAX_OBSTACLES],
    /// The sum of the gains of the moves made.
    gain: f64,
}

impl<'a> Climb<'a> {
    fn new(chain: &'a Chain, x: [f64; NODE_COUNT], berth_m: f64) -> Self {
        let (mut reach, mut berth2) = ([0.0; MAX_OBSTACLES], [0.0; MAX_OBSTACLES]);
        for (j, o) in chain.obstacles.iter().enumerate() {
            reach[j] = berth_m + o.r;
            berth2[j] = reach[j] * reach[j];
        }
        let mut climb = Climb {
            chain,
            x,
            segment: std::array::from_fn(|i| chain.segment(i, x[i], x[i + 1])),
            turn: std::array::from_fn(|i| chain.turn(i, x[i], x[i + 1], x[i + 2])),
            near2: [[f64::INFINITY; MAX_OBSTACLES]; SEGMENT_COUNT],
            reach,
            berth2,
            gain: 0.0,
        };
        for i in 0..SEGMENT_COUNT {
            for j in 0..chain.obstacles.len() {
                climb.near2[i][j] = climb.segment_dist2(i, x[i], x[i + 1], j);
            }
        }
        climb
    }

    /// [`nearest_sample_dist2`] of segment `i` from `a` to `b` and obstacle
    /// `j`, or ∞ when the segment's rows cannot come within the berth of it
    /// (a berth kept there whatever the nodes do).
    fn segment_dist2(&self, i: usize, a: f64, b: f64, j: usize) -> f64 {
        let o = &self.chain.obstacles[j];
        let (reach, y0) = (self.reach[j], node_y(i));
        if o.y + reach < y0 || o.y - reach > y0 + NODE_SPACING_M {
            return f64::INFINITY;
        }
        nearest_sample_dist2(i, a, b, o)
    }

    /// Node `k`'s terms with it at `xk`: the segments into and out of it
    /// and the turns at it and at its neighbours (segment `i` joins nodes
    /// `i` and `i + 1`, turn `i` bends at node `i + 1`; a missing turn is 0).
    fn node_terms(&self, k: usize, xk: f64) -> [f64; 5] {
        let (c, x) = (self.chain, &self.x);
        [
            c.segment(k - 1, x[k - 1], xk),
            c.segment(k, xk, x[k + 1]),
            if k >= 2 {
                c.turn(k - 2, x[k - 2], x[k - 1], xk)
            } else {
                0.0
            },
            c.turn(k - 1, x[k - 1], xk, x[k + 1]),
            if k + 2 < NODE_COUNT {
                c.turn(k, xk, x[k + 1], x[k + 2])
            } else {
                0.0
            },
        ]
    }

    /// The terms [`Climb::node_terms`] lists, as they are now, summed.
    fn node_sum(&self, k: usize) -> f64 {
        let turn = |i: usize| self.turn.get(i).copied().unwrap_or(0.0);
        let before = if k >= 2 { turn(k - 2) } else { 0.0 };
        self.segment[k - 1] + self.segment[k] + before + turn(k - 1) + turn(k)
    }

    /// Node `k` moved by the better of `moves` (metres, held between the
    /// walls) that gains more than [`MIN_GAIN`] and keeps the berth
    /// ([`Climb::near_with`]), the first on a tie.
    fn move_node(&mut self, k: usize, moves: [f64; 2]) {
        let now = self.node_sum(k);
        type Pick = (f64, [f64; 5], f64, [[f64; MAX_OBSTACLES]; 2]);
        let mut pick: Option<Pick> = None;
        for dx in moves {
            let xk = clamp_x(self.x[k] + dx);
            if xk == self.x[k] {
                continue;
            }
            let t = self.node_terms(k, xk);
            let gain = t.iter().sum::<f64>() - now;
            if gain <= pick.as_ref().map_or(MIN_GAIN, |p| p.2) {
                continue;
            }
            if let Some(near) = self.near_with(k, xk) {
                pick = Some((xk, t, gain, near));
            }
        }
        let Some((xk, t, gain, near)) = pick else {
            return;
        };
        self.gain += gain;
        self.x[k] = xk;
        [self.segment[k - 1], self.segment[k]] = [t[0], t[1]];
        if k >= 2 {
            self.turn[k - 2] = t[2];
        }
        self.turn[k - 1] = t[3];
        if k + 2 < NODE_COUNT {
            self.turn[k] = t[4];
        }
        [self.near2[k - 1], self.near2[k]] = near;
    }

    /// The squared distances of the segments into and out of node `k` with
    /// it at `xk`, unless that takes the path nearer to an obstacle than it
    /// passes it now and within the berth of it.
    fn near_with(&self, k: usize, xk: f64) -> Option<[[f64; MAX_OBSTACLES]; 2]> {
        let mut near = [[f64::INFINITY; MAX_OBSTACLES]; 2];
        for j in 0..self.chain.obstacles.len() {
            let into = self.segment_dist2(k - 1, self.x[k - 1], xk, j);
            let out = self.segment_dist2(k, xk, self.x[k + 1], j);
            [near[0][j], near[1][j]] = [into, out];
            let moved = into.min(out);
            if moved >= self.berth2[j] {
                continue;
            }
            let now = self
                .near2
                .iter()
                .map(|row| row[j])
                .fold(f64::INFINITY, f64::min);
            if moved < now {
                return None;
            }
        }
        Some(near)
    }
}

/// The squared distance from `o`'s centre to the nearest sample of segment
/// `i` from `x = a` to `x = b` (docs/model.md §3: the samples at `f = t/20`,
/// `t = 0..19`; the squared distance is a quadratic in `f`, so the nearest
/// sample is one of the four around its vertex).
fn nearest_sample_dist2(i: usize, a: f64, b: f64, o: &ChainObstacle) -> f64 {
    let dx = b - a;
    let (p, q) = (a - o.x, node_y(i) - o.y);
    let qa = dx * dx + NODE_SPACING_M * NODE_SPACING_M;
    let vertex = -(p * dx + NODE_SPACING_M * q) / qa;
    let n = SAMPLES_PER_SEGMENT as f64;
    let row = floor(vertex * n);
    let first = (row - 1.0).clamp(0.0, n - 1.0) as usize;
    let last = (row + 2.0).clamp(0.0, n - 1.0) as usize;
    (first..=last)
        .map(|t| {
            let f = t as f64 / n;
            let (ex, ey) = (p + dx * f, q + NODE_SPACING_M * f);
            ex * ex + ey * ey
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Path;
    use crate::personality::Preset;
    use crate::polish::tests::random_still_scenes;
    use crate::reward::{evaluate, total_reward};
    use crate::scene::Obstacle;

    const STEPS: [f64; 2] = [0.3, 0.1];

    fn clearances(scene: &Scene, p: &Personality, u: &[f64; FREE_NODES]) -> Vec<f64> {
        let path = Path::from_free_nodes(scene, u).unwrap();
        evaluate(scene, p, &path).metrics.obstacle_clearances_m
    }

    #[test]
    fn a_climb_gains_what_it_says_and_never_comes_nearer_than_it_was_within_the_berth() {
        let p = Preset::Default.personality();
        let (mut climbed, mut nearer) = (0, 0);
        for (scene, u) in random_still_scenes(31, 300) {
            let (v, gain) = climb_still(&scene, &p, &u, &STEPS, 1.0);
            let exact = total_reward(&scene, &p, &v) - total_reward(&scene, &p, &u);
            assert!(gain >= 0.0);
            assert!((exact - gain).abs() < 1e-9, "gain {gain}, exact {exact}");
            if v != u {
                climbed += 1;
            }
            let (before, after) = (clearances(&scene, &p, &u), clearances(&scene, &p, &v));
            for (b, a) in before.iter().zip(&after) {
                assert!(*a >= b.min(1.0) - 1e-9, "clearance {b} -> {a}");
                if a < b {
                    nearer += 1;
                }
            }
        }
        // Random paths gain from nearly every climb, and some come nearer
        // to an obstacle they passed more than the berth away.
        assert!(climbed > 250, "{climbed} of 300 climbed");
        assert!(nearer > 0);
    }

    #[test]
    fn without_a_berth_a_climb_comes_nearer() {
        // A path 0.5 m clear of a dangerous obstacle with the walking side
        // beyond it: the reward would take it to the edge, the berth keeps
        // it where it is.
        let p = Preset::Default.personality();
        let o = Obstacle::new(-1.0, 0.0, 1.0, 0.9).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[o]).unwrap();
        let u = [-1.0, -1.3, -2.0, -2.5, -2.5, -2.5, -2.0, -1.3, -1.0, -1.0];
        let near = |v: &[f64; FREE_NODES]| clearances(&scene, &p, v)[0];
        let (kept, _) = climb_still(&scene, &p, &u, &STEPS, 1.0);
        let (free, _) = climb_still(&scene, &p, &u, &STEPS, 0.0);
        assert!(near(&kept) >= near(&u) - 1e-12);
        assert!(
            near(&free) < near(&u) - 0.05,
            "{} vs {}",
            near(&free),
            near(&u)
        );
    }

    #[test]
    fn a_keep_right_query_is_climbed_as_the_mirror_image_of_the_keep_left_one() {
        let left = Preset::Default.personality();
        let right = left.with_side(WalkingSide::Right);
        for (scene, u) in random_still_scenes(37, 100) {
            let (v, gain) = climb_still(&scene, &left, &u, &STEPS, 1.0);
            let (w, mirrored_gain) =
                climb_still(&scene.mirrored(), &right, &u.map(|x| -x), &STEPS, 1.0);
            assert_eq!(w.map(f64::to_bits), v.map(|x| (-x).to_bits()));
            assert_eq!(gain.to_bits(), mirrored_gain.to_bits());
        }
    }

    #[test]
    #[should_panic(expected = "moving obstacle")]
    fn a_moving_obstacle_is_refused() {
        let o = Obstacle::moving(-1.0, 0.0, 1.0, 0.9, 1.0, 0.0).unwrap();
        let scene = Scene::new(-1.0, -1.0, &[o]).unwrap();
        let p = Preset::Default.personality();
        climb_still(&scene, &p, &[-1.0; FREE_NODES], &STEPS, 1.0);
    }
}
