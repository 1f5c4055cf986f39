//! The box search's segment table, kept from one programme to the next.
//!
//! The box search (`search.rs`) solves one programme after another, each
//! over five candidates a node, `u_k + {0, ±h, ±2h}`. After a move by a
//! multiple of `h`, and after `h` halves, most of a node's candidates are
//! ones the last programme had; and a segment's terms that do not depend on
//! time ([`Chain::segment`]) are a function of its stage and its two ends
//! alone. So the last table is kept with the candidates it was made of,
//! and a pair of ends seen in it is copied rather than computed again: the
//! same numbers, bit for bit.

use crate::optimizer::chain::Chain;
use crate::path::NODE_COUNT;

/// The most candidates a node may have for its table to be kept.
const SLOTS: usize = 8;

/// Per candidate of a node, its index among the kept table's candidates.
pub(super) type Slots = [Option<usize>; SLOTS];

/// The last box search's segment table and the candidates it was made of.
#[derive(Default)]
pub(super) struct SegmentCache {
    /// The address of the chain the table was made for (0: none kept).
    chain: usize,
    /// The candidates of every node (S and G included).
    layers: [Vec<f64>; NODE_COUNT],
    /// Stage `i`, pair `(a, b)` at `i·g² + a·g + b`.
    seg: Vec<f64>,
    g: usize,
}

impl SegmentCache {
    /// Forgets the table unless it was made for `chain`.
    pub(super) fn check(&mut self, chain: &Chain) {
        if self.chain != address(chain) {
            self.clear();
        }
    }

    /// Forgets the table.
    pub(super) fn clear(&mut self) {
        self.chain = 0;
    }

    /// For each of `xs`, the candidates of node `k`, its index among the
    /// kept table's candidates of node `k` (`None` if it was not one).
    pub(super) fn slots(&self, k: usize, xs: &[f64]) -> Slots {
        let mut out = [None; SLOTS];
        if self.chain == 0 || xs.len() > SLOTS {
            return out;
        }
        for (slot, x) in out.iter_mut().zip(xs) {
            *slot = self.layers[k]
                .iter()
                .position(|y| y.to_bits() == x.to_bits());
        }
        out
    }

    /// The kept terms of stage `i` between kept candidates `a` and `b`.
    #[inline]
    pub(super) fn value(&self, i: usize, a: usize, b: usize) -> f64 {
        self.seg[i * self.g * self.g + a * self.g + b]
    }

    /// Keeps `seg`, the table of `layers` (at most `g` candidates a node)
    /// for `chain`.
    pub(super) fn keep(
        &mut self,
        chain: &Chain,
        layers: &[&[f64]; NODE_COUNT],
        seg: &[f64],
        g: usize,
    ) {
        if layers.iter().any(|l| l.len() > SLOTS) {
            self.clear();
            return;
        }
        for (kept, layer) in self.layers.iter_mut().zip(layers) {
            kept.clear();
            kept.extend_from_slice(layer);
        }
        self.seg.clear();
        self.seg.extend_from_slice(seg);
        self.g = g;
        self.chain = address(chain);
    }
}

fn address(chain: &Chain) -> usize {
    chain as *const Chain as usize
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::Dp;
    use crate::optimizer::chain::Chain;
    use crate::optimizer::tests::{moving_scene, scenes};
    use crate::path::FREE_NODES;
    use crate::personality::Preset;

    /// Box-search candidates around `u`: `u_k + {0, ±h, ±2h, ±4h}`.
    fn box_around(u: &[f64; FREE_NODES], h: f64) -> [Vec<f64>; FREE_NODES] {
        std::array::from_fn(|k| {
            [0.0, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0]
                .iter()
                .map(|o| (u[k] + o * h).clamp(-5.0, 5.0))
                .collect()
        })
    }

    #[test]
    fn a_programme_after_another_has_the_table_and_answer_of_a_fresh_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for scene in scenes().into_iter().chain([moving_scene()]) {
            let chain = Chain::new(&scene, &Preset::Cautious.personality());
            let computed = || chain.segment_evaluations.get();
            let (mut by_reused, mut by_fresh) = (0, 0);
            let mut reused = Dp::default();
            let mut u: [f64; FREE_NODES] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
            let mut h = 0.5;
            // Moves by whole steps and halvings, as the box search makes;
            // now and then a box elsewhere, and a grid in between.
            for round in 0..40 {
                if round % 13 == 7 {
                    let grid = crate::optimizer::grid_points(0.5);
                    reused.solve_grid(&chain, &grid, grid[1] - grid[0]);
                }
                let cands = box_around(&u, h);
                let before = computed();
                let again = reused.solve(&chain, &cands);
                by_reused += computed() - before;
                let mut fresh_dp = Dp::default();
                let before = computed();
                let fresh = fresh_dp.solve(&chain, &cands);
                by_fresh += computed() - before;
                assert_eq!(again.1.to_bits(), fresh.1.to_bits());
                assert_eq!(again.0.map(f64::to_bits), fresh.0.map(f64::to_bits));
                let bits = |s: &[f64]| s.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&reused.seg), bits(&fresh_dp.seg));
                match round % 5 {
                    0 => h *= 0.5,
                    4 => u = std::array::from_fn(|_| rng.random_range(-3.0..3.0)),
                    _ => u = again.0,
                }
            }
            // The kept table saved work.
            assert!(
                5 * by_reused < 4 * by_fresh,
                "{by_reused} segments computed with the kept table, {by_fresh} without"
            );
        }
    }
}
