//! Dynamic programming over the chain: the best path whose node `k` takes
//! one of a few candidate positions, exactly (phase 1's grids and phase 3's
//! box search of [`super`]).
//!
//! A state is a pair of neighbouring nodes, so each stage adds one turn and
//! one segment of the [`Chain`]: `O(11·G³)` for `G` candidates per node, and
//! `O(11·G²)` on one uniform grid, where a sliding-window maximum finds each
//! stage's best predecessors.

mod cache;
mod time;

use super::chain::Chain;
use super::rows::{ceil, floor};
use crate::path::{FREE_NODES, NODE_COUNT, SAMPLES_PER_SEGMENT, SEGMENT_COUNT};
use crate::reward::OUTSIDE_OBSTACLE_REWARD;
use crate::scene::WALL_X_M;
use cache::SegmentCache;

/// Dynamic programming over the chain: the best path whose node `k` takes one
/// of `cands[k]`. Buffers are kept between calls.
#[derive(Default)]
pub(super) struct Dp {
    /// Segment terms per stage, `[i][a][b]`, flattened.
    pub(super) seg: Vec<f64>,
    /// The stage-independent part of the middle stages' segment terms.
    base: Vec<f64>,
    value: Vec<f64>,
    next: Vec<f64>,
    back: Vec<u16>,
    /// Per second-segment grid offset, the interval of unbent first offsets.
    unbent: Vec<(i64, i64)>,
    /// The sliding window of one grid stage (indices of `a`).
    window: Vec<usize>,
    /// Per state `(a, b)` of the current stage, the length walked by its
    /// best prefix (read only when an obstacle moves; `time.rs`).
    walked: Vec<f64>,
    /// The next stage's labels.
    walked_next: Vec<f64>,
    /// The last box search's segment table, for the next one's (see
    /// [`SegmentCache`]).
    cache: SegmentCache,
    /// Reward per metre walked by which a stage's choice of predecessor
    /// favours the prefixes that arrive later (0: the best prefix; read
    /// only when an obstacle moves, `time.rs`).
    pub(super) lateness: f64,
    /// When an obstacle moves, off the uniform grid: a state whose segment
    /// a moving obstacle can reach takes the predecessor that is best with
    /// that segment's terms at the predecessor's own timing, not the best
    /// prefix before them (`time.rs`); for the box search, where a few
    /// candidates per node make scoring each affordable.
    pub(super) exact_choice: bool,
}

impl Dp {
    /// The best path with every node on one uniform grid of spacing `step`
    /// (e.g. [`super::grid_points`]), in `O(11·G²)`.
    pub(super) fn solve_grid(
        &mut self,
        chain: &Chain,
        grid: &[f64],
        step: f64,
    ) -> ([f64; FREE_NODES], f64) {
        let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| grid.to_vec());
        let g = grid.len();
        // Turn k is not bent iff the first segment's grid offset n lies in
        // [lo, hi] of the second's offset m (an interval around n = m).
        self.unbent.clear();
        for m in -(g as i64 - 1)..=(g as i64 - 1) {
            let d2 = m as f64 * step;
            let ok = |n: i64| chain.turn(0, 0.0, n as f64 * step, n as f64 * step + d2) == 0.0;
            let (mut lo, mut hi) = (m, m);
            while lo > -(g as i64 - 1) && ok(lo - 1) {
                lo -= 1;
            }
            while hi < g as i64 - 1 && ok(hi + 1) {
                hi += 1;
            }
            self.unbent.push((lo, hi));
        }
        // What the sliding window of `grid_stage` relies on.
        debug_assert!(
            self.unbent
                .windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1)
        );
        self.solve_inner(chain, &cands, Some(step))
    }

    /// The best path whose node `k` takes one of `cands[k]`, in `O(11·G³)`.
    pub(super) fn solve(
        &mut self,
        chain: &Chain,
        cands: &[Vec<f64>; FREE_NODES],
    ) -> ([f64; FREE_NODES], f64) {
        self.solve_inner(chain, cands, None)
    }

    /// One middle stage on a uniform grid: for each `(b, c)` the best `a` is
    /// the better of the best unbent `a` (a maximum over the interval of
    /// [`Dp::unbent`]) and the best `a` overall less `κ2`. The interval's
    /// ends never decrease as `c` falls (a turn's unbent range follows the
    /// second segment's direction), so a sliding-window maximum finds every
    /// `(b, c)`'s in `O(G)` per `b`. Ties go to the smallest `a`.
    fn grid_stage(&mut self, chain: &Chain, k: usize, g: usize, _step: f64) {
        let gg = g * g;
        let penalty = -chain.w.direction_change;
        self.window.resize(g, 0);
        for ib in 0..g {
            let value = |ia: usize| self.value[ia * g + ib];
            let mut overall = (f64::NEG_INFINITY, 0u16);
            for ia in 0..g {
                if value(ia) > overall.0 {
                    overall = (value(ia), ia as u16);
                }
            }
            // The window's candidates, values strictly falling from front to back.
            let (mut head, mut tail) = (0usize, 0usize);
            let mut pushed = 0usize;
            for ic in (0..g).rev() {
                let m = ic as i64 - ib as i64;
                let (lo, hi) = self.unbent[(m + g as i64 - 1) as usize];
                // a = b - n for n in [lo, hi], inside the grid.
                let a_lo = (ib as i64 - hi).max(0);
                let a_hi = (ib as i64 - lo).min(g as i64 - 1);
                let mut best = (overall.0 + penalty, overall.1);
                if a_lo <= a_hi {
                    let (a_lo, a_hi) = (a_lo as usize, a_hi as usize);
                    while pushed <= a_hi {
                        let v = value(pushed);
                        while tail > head && value(self.window[tail - 1]) < v {
                            tail -= 1;
                        }
                        self.window[tail] = pushed;
                        tail += 1;
                        pushed += 1;
                    }
                    while self.window[head] < a_lo {
                        head += 1;
                    }
                    let ia = self.window[head];
                    if value(ia) >= best.0 {
                        best = (value(ia), ia as u16);
                    }
                }
                self.next[ib * g + ic] = best.0 + self.seg[k * gg + ib * g + ic];
                self.back[k * gg + ib * g + ic] = best.1;
            }
        }
    }

    /// The segment table of middle stage `i` on one uniform grid `grid` of
    /// spacing `step`: the shared R1–R5 terms plus every obstacle's R6
    /// terms, each obstacle visiting only the pairs `(a, b)` whose samples
    /// in its rows can reach its x-range (the others add its constant).
    fn grid_segment(&mut self, chain: &Chain, i: usize, g: usize, step: f64, grid: &[f64]) {
        let n = SAMPLES_PER_SEGMENT as f64;
        let gg = g * g;
        let w6 = chain.w.obstacle;
        let near = chain.near[i].as_slice();
        let outside: f64 = chain.far_constant[i]
            + w6 * near
                .iter()
                .map(|&k| n * OUTSIDE_OBSTACLE_REWARD * chain.obstacles[k].d2)
                .sum::<f64>();
        let table = &mut self.seg[i * gg..(i + 1) * gg];
        for (t, b) in table.iter_mut().zip(&self.base[..gg]) {
            *t = b + outside;
        }
        let index = |x: f64| (x + WALL_X_M) / step;
        for &k in near {
            let o = &chain.obstacles[k];
            let all_outside = n * OUTSIDE_OBSTACLE_REWARD * o.d2;
            let Some((first, last)) = o.rows[i] else {
                continue;
            };
            let (xl, xr) = o.x_band();
            let taus = [first as f64 / n, last as f64 / n];
            for (ia, &a) in grid.iter().enumerate() {
                // The b whose samples at the rows' ends, a + (b − a)·τ,
                // reach past xl at either end and below xr at either end.
                let (mut b_lo, mut b_hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for tau in taus {
                    if tau > 0.0 {
                        b_lo = b_lo.min(a + (xl - a) / tau);
                        b_hi = b_hi.max(a + (xr - a) / tau);
                    } else {
                        if a >= xl {
                            b_lo = f64::NEG_INFINITY;
                        }
                        if a <= xr {
                            b_hi = f64::INFINITY;
                        }
                    }
                }
                let lo = (floor(index(b_lo).max(-2.0)) - 1.0).max(0.0) as usize;
                let hi = ceil(index(b_hi).min(g as f64 + 1.0)) + 1.0;
                if hi < 0.0 {
                    continue;
                }
                let hi = (hi as usize).min(g - 1);
                for ib in lo..=hi {
                    let v = Chain::one_obstacle_grid(i, a, grid[ib], o);
                    if v != all_outside {
                        table[ia * g + ib] += w6 * (v - all_outside);
                    }
                }
            }
        }
    }

    fn solve_inner(
        &mut self,
        chain: &Chain,
        cands: &[Vec<f64>; FREE_NODES],
        uniform: Option<f64>,
    ) -> ([f64; FREE_NODES], f64) {
        let g = cands.iter().map(|c| c.len()).max().unwrap_or(1).max(1);
        let (start, goal) = ([chain.start_x], [chain.goal_x]);
        // The candidates of every node, S and G included.
        let layers: [&[f64]; NODE_COUNT] = std::array::from_fn(|k| match k {
            0 => &start[..],
            k if k == NODE_COUNT - 1 => &goal[..],
            k => &cands[k - 1][..],
        });
        self.segment_tables(chain, &layers, g, uniform);
        self.forward(chain, &layers, g, uniform);
        let (idx, best) = self.backtrack(&layers, g);
        let u = std::array::from_fn(|k| cands[k][idx[k + 1]]);
        (u, best + chain.constant)
    }

    /// The segment tables: stage `i` between layers `i` and `i+1`, stride `g`.
    fn segment_tables(
        &mut self,
        chain: &Chain,
        layers: &[&[f64]; NODE_COUNT],
        g: usize,
        uniform: Option<f64>,
    ) {
        let gg = g * g;
        self.seg.clear();
        self.seg.resize(SEGMENT_COUNT * gg, 0.0);
        self.cache.check(chain);
        // On one grid the middle stages share their R1–R5 terms: compute them
        // once, then add each stage's R6 terms (a constant away from the
        // obstacle's rows).
        let shared = uniform.is_some() && (1..SEGMENT_COUNT - 1).all(|i| layers[i].len() == g);
        if shared {
            let grid = layers[1];
            self.base.resize(gg, 0.0);
            for (ia, &a) in grid.iter().enumerate() {
                for (ib, &b) in grid.iter().enumerate() {
                    self.base[ia * g + ib] = chain.segment_base(a, b);
                }
            }
        }
        for i in 0..SEGMENT_COUNT {
            let (la, lb) = (layers[i], layers[i + 1]);
            if let Some(step) = uniform.filter(|_| shared && (1..SEGMENT_COUNT - 1).contains(&i)) {
                self.grid_segment(chain, i, g, step, la);
                continue;
            }
            let (from_a, from_b) = (self.cache.slots(i, la), self.cache.slots(i + 1, lb));
            for (ia, &a) in la.iter().enumerate() {
                for (ib, &b) in lb.iter().enumerate() {
                    let kept = (
                        from_a.get(ia).copied().flatten(),
                        from_b.get(ib).copied().flatten(),
                    );
                    self.seg[i * gg + ia * g + ib] = match kept {
                        (Some(ja), Some(jb)) => self.cache.value(i, ja, jb),
                        _ => chain.segment(i, a, b),
                    };
                }
            }
        }
        if uniform.is_none() {
            self.cache.keep(chain, layers, &self.seg, g);
        } else {
            self.cache.clear();
        }
    }

    /// The forward pass: `value[a][b]` becomes the best prefix ending with
    /// nodes `(k-1, k) = (a, b)`, stage by stage, with its back pointers.
    fn forward(
        &mut self,
        chain: &Chain,
        layers: &[&[f64]; NODE_COUNT],
        g: usize,
        uniform: Option<f64>,
    ) {
        let gg = g * g;
        self.value.clear();
        self.value.resize(gg, f64::NEG_INFINITY);
        for ib in 0..layers[1].len() {
            self.value[ib] = self.seg[ib];
        }
        let timed = !chain.movers.is_empty();
        if timed {
            self.first_timed_stage(chain, layers[1], uniform.is_some());
        }
        self.back.clear();
        self.back.resize(NODE_COUNT * gg, 0);
        for k in 1..NODE_COUNT - 1 {
            // From states (k-1, k) to (k, k+1), adding turn k-1 and segment k.
            let (la, lb, lc) = (layers[k - 1], layers[k], layers[k + 1]);
            self.next.clear();
            self.next.resize(gg, f64::NEG_INFINITY);
            if timed && self.lateness != 0.0 {
                self.favour_lateness();
            }
            if let Some(step) = uniform.filter(|_| la.len() == g && lc.len() == g) {
                self.grid_stage(chain, k, g, step);
            } else {
                for (ib, &b) in lb.iter().enumerate() {
                    for (ic, &c) in lc.iter().enumerate() {
                        let mut best = f64::NEG_INFINITY;
                        let mut arg = 0u16;
                        for (ia, &a) in la.iter().enumerate() {
                            let v = self.value[ia * g + ib] + chain.turn(k - 1, a, b, c);
                            if v > best {
                                best = v;
                                arg = ia as u16;
                            }
                        }
                        self.next[ib * g + ic] = best + self.seg[k * gg + ib * g + ic];
                        self.back[k * gg + ib * g + ic] = arg;
                    }
                }
            }
            if timed {
                self.timed_stage(chain, k, layers, g, uniform.is_some());
            }
            std::mem::swap(&mut self.value, &mut self.next);
        }
    }

    /// The best final state and the candidate index of every node on the
    /// way to it, from the back pointers; with its value (less the chain's
    /// constant).
    fn backtrack(&self, layers: &[&[f64]; NODE_COUNT], g: usize) -> ([usize; NODE_COUNT], f64) {
        let gg = g * g;
        // The last state is (10, 11) with node 11 = G (index 0).
        let mut best = f64::NEG_INFINITY;
        let mut last = 0usize;
        for ib in 0..layers[NODE_COUNT - 2].len() {
            let v = self.value[ib * g];
            if v > best {
                best = v;
                last = ib;
            }
        }
        // Walk the back pointers: state (k, k+1) = (idx[k], idx[k+1]).
        let mut idx = [0usize; NODE_COUNT];
        idx[NODE_COUNT - 2] = last;
        for k in (1..NODE_COUNT - 1).rev() {
            idx[k - 1] = self.back[k * gg + idx[k] * g + idx[k + 1]] as usize;
        }
        (idx, best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimizer::grid_points;
    use crate::optimizer::tests::scenes;
    use crate::personality::Preset;
    use crate::scene::{Obstacle, Scene};

    #[test]
    fn the_grid_tables_equal_the_segment_terms() {
        // Every grid pair of every stage, with several obstacles (some
        // overlapping, on the walls, covering part of a segment). The grid
        // terms may differ from the exact ones only where a sample lies on
        // an obstacle's edge (δ = 0 adds 0, the grid may count it outside,
        // and a δ within rounding of 0 may fall on either side): by about
        // one such sample's 0.01·d² each, in few pairs.
        let scene = Scene::new(
            -1.0,
            2.0,
            &[
                Obstacle::new(-1.2, -6.3, 1.0, 0.8).unwrap(),
                Obstacle::new(-3.0, 0.0, 1.2, 0.6).unwrap(),
                Obstacle::new(0.5, 0.5, 1.5, 1.0).unwrap(),
                Obstacle::new(5.0, 5.1, 0.5, 0.3).unwrap(),
                Obstacle::new(-4.4, 7.9, 2.0, 1.0).unwrap(),
            ],
        )
        .unwrap();
        let p = Preset::Default.personality();
        let chain = Chain::new(&scene, &p);
        let edge = p.weights.obstacle * OUTSIDE_OBSTACLE_REWARD;
        for step in [0.06, 0.171, 0.5] {
            let grid = grid_points(step);
            let g = grid.len();
            let mut dp = Dp::default();
            dp.solve_grid(&chain, &grid, grid[1] - grid[0]);
            let mut on_edge = 0;
            for i in 1..SEGMENT_COUNT - 1 {
                for (ia, &a) in grid.iter().enumerate() {
                    for (ib, &b) in grid.iter().enumerate() {
                        let table = dp.seg[i * g * g + ia * g + ib];
                        let direct = chain.segment(i, a, b);
                        let gap = table - direct;
                        if gap.abs() > 1e-12 {
                            on_edge += 1;
                            assert!(
                                gap.abs() <= 2.0 * edge + 1e-12,
                                "segment {i} from {a} to {b}: {table} vs {direct}"
                            );
                        }
                    }
                }
            }
            assert!(
                on_edge * 100 <= g * g * (SEGMENT_COUNT - 2),
                "{on_edge} pairs differ"
            );
        }
    }

    #[test]
    fn the_grid_programme_finds_the_best_grid_path() {
        // Three candidates per node: compare with all 3^10 combinations.
        let scene = scenes()[1];
        let p = Preset::Cautious.personality();
        let chain = Chain::new(&scene, &p);
        let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| vec![-2.5, -1.0, 0.5]);
        let (u, v) = Dp::default().solve(&chain, &cands);
        let mut best = f64::NEG_INFINITY;
        for code in 0..3usize.pow(10) {
            let mut c = code;
            let w: [f64; FREE_NODES] = std::array::from_fn(|_| {
                let x = cands[0][c % 3];
                c /= 3;
                x
            });
            best = best.max(chain.value(&w));
        }
        assert!((v - best).abs() < 1e-12, "{v} vs {best}");
        assert!((chain.value(&u) - v).abs() < 1e-12);
    }

    #[test]
    fn the_range_maximum_grid_programme_agrees_with_the_cubic_one() {
        for (scene, preset) in
            scenes()
                .into_iter()
                .zip([Preset::Hurried, Preset::Default, Preset::LawAbiding])
        {
            let chain = Chain::new(&scene, &preset.personality());
            let grid = grid_points(0.5);
            let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| grid.clone());
            let (_, cubic) = Dp::default().solve(&chain, &cands);
            let (u, fast) = Dp::default().solve_grid(&chain, &grid, 0.5);
            assert!((cubic - fast).abs() < 1e-12, "{cubic} vs {fast}");
            assert!((chain.value(&u) - fast).abs() < 1e-12);
        }
    }
}
