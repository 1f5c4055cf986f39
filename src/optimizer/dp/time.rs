//! The moving obstacles' part of the dynamic programme: a moving obstacle's
//! terms on a segment depend on when the walker gets there, which depends on
//! the whole path before it. The programme approximates that on the grid:
//! each state carries a label, the length walked by its best prefix; a stage
//! takes each new state's predecessor first (from the terms that do not
//! depend on time), then scores the moving obstacles on the new segment from
//! that predecessor's label, and the new state's label is the label plus the
//! segment's length.
//!
//! With [`Dp::exact_choice`] (the box search's programmes, a few candidates
//! per node), a new state whose segment a moving obstacle can reach scores
//! every predecessor with that segment's terms at the predecessor's own
//! label and keeps the best, rather than the predecessor best before them.
//!
//! So the path the programme returns is scored at its own times, exactly
//! (its value is [`Chain::value`]'s up to rounding), though a prefix that is
//! best at one state may arrive too early or too late for what follows; the
//! searches after the grids (the polish, the CEM restarts) score every path
//! at its own times, and the exact reward decides.

use super::Dp;
use crate::optimizer::chain::{Chain, LONGEST_SEGMENT_M, segment_length};
use crate::path::NODE_COUNT;

/// A new segment of a timed stage: segment `k` from `b` to `c`, of length
/// `length`, on the grid's closed form or not, the last or not, and what
/// the moving obstacles that cannot reach it add.
#[derive(Clone, Copy)]
struct Step {
    k: usize,
    b: f64,
    c: f64,
    length: f64,
    grid: bool,
    last: bool,
    constant: f64,
}

impl Step {
    /// What the moving obstacles add on this segment begun after `before`
    /// metres (weighted), less the `lateness` the choice of predecessor was
    /// favoured by; then, at the last stage, the goal sample's terms.
    #[inline(always)]
    fn terms(
        &self,
        chain: &Chain,
        bands: &[(usize, f64, f64)],
        before: f64,
        lateness: f64,
    ) -> (f64, f64) {
        let Step {
            k,
            b,
            c,
            length,
            grid,
            ..
        } = *self;
        let mut terms = self.constant;
        for &(j, xl, xr) in bands {
            let m = &chain.movers[j];
            terms += if b.max(c) < xl || b.min(c) > xr {
                m.all_outside()
            } else if grid {
                m.segment_terms_grid(k, b, c, before, length)
            } else {
                m.segment_terms(k, b, c, before, length)
            };
        }
        (
            chain.w.obstacle * terms - lateness * before,
            if self.last {
                chain.goal_mover_terms(before + length)
            } else {
                0.0
            },
        )
    }

    /// `value`, a prefix's value plus the segment's still terms, plus
    /// [`Step::terms`], added in the order the programme always has.
    #[inline(always)]
    fn add_terms(
        &self,
        value: f64,
        chain: &Chain,
        bands: &[(usize, f64, f64)],
        before: f64,
        lateness: f64,
    ) -> f64 {
        let (terms, goal) = self.terms(chain, bands, before, lateness);
        let mut v = value;
        v += terms;
        if self.last {
            v += goal;
        }
        v
    }
}

impl Dp {
    /// The first stage's moving-obstacle terms (states `(S, b)`, begun
    /// after 0 m) and its labels.
    pub(super) fn first_timed_stage(&mut self, chain: &Chain, lb: &[f64], grid: bool) {
        self.walked.clear();
        self.walked.resize(self.value.len(), 0.0);
        for (ib, &b) in lb.iter().enumerate() {
            let length = segment_length(b - chain.start_x);
            self.value[ib] += chain.mover_terms(0, chain.start_x, b, 0.0, length, grid);
            self.walked[ib] = length;
        }
    }

    /// Middle or last stage `k` (from states `(k-1, k)` to `(k, k+1)`, the
    /// predecessors already chosen in `back`): adds the moving obstacles'
    /// terms of segment `k` to `next` from each chosen predecessor's label,
    /// and the goal sample's at the last stage; then the labels move on.
    ///
    /// For each node `b`, a moving obstacle that cannot reach segment `k`'s
    /// rows while any of `b`'s states walks it adds its constant; one that
    /// can is computed only for the `c` whose segment can reach its band of
    /// `x` over that time.
    pub(super) fn timed_stage(
        &mut self,
        chain: &Chain,
        k: usize,
        layers: &[&[f64]; NODE_COUNT],
        g: usize,
        grid: bool,
    ) {
        let gg = g * g;
        let (la, lb, lc) = (layers[k - 1], layers[k], layers[k + 1]);
        let last = k == NODE_COUNT - 2;
        self.walked_next.clear();
        self.walked_next.resize(gg, 0.0);
        let mut bands: Vec<(usize, f64, f64)> = Vec::with_capacity(chain.movers.len());
        for (ib, &b) in lb.iter().enumerate() {
            let Some((lo, hi)) = self.walked_range(la.len(), g, ib) else {
                continue;
            };
            // The movers that can reach this segment from b, with their bands.
            bands.clear();
            let mut constant = 0.0;
            for (j, m) in chain.movers.iter().enumerate() {
                if m.may_reach_rows(k, lo, hi, LONGEST_SEGMENT_M) {
                    let (xl, xr) = m.x_band(lo, hi, LONGEST_SEGMENT_M);
                    bands.push((j, xl, xr));
                } else {
                    constant += m.all_outside();
                }
            }
            for (ic, &c) in lc.iter().enumerate() {
                let s = ib * g + ic;
                let chosen = self.back[k * gg + s] as usize;
                let before = self.walked[chosen * g + ib];
                let length = segment_length(c - b);
                let at = Step {
                    k,
                    b,
                    c,
                    length,
                    grid,
                    last,
                    constant,
                };
                let v = at.add_terms(self.next[s], chain, &bands, before, self.lateness);
                self.next[s] = v;
                self.walked_next[s] = before + length;
                let reached = bands
                    .iter()
                    .any(|&(_, xl, xr)| b.max(c) >= xl && b.min(c) <= xr);
                if self.exact_choice && !grid && (reached || last) {
                    self.every_predecessor(chain, &at, (la, ib, ic, g), chosen, &bands);
                }
            }
        }
        std::mem::swap(&mut self.walked, &mut self.walked_next);
    }

    /// [`Dp::exact_choice`]: every predecessor `(a, b)` of state `(b, c)`
    /// besides the `chosen` one, scored with segment `k`'s moving-obstacle
    /// terms at its own timing; the best is kept. A predecessor that could
    /// not win even with every sample outside the moving obstacles is not
    /// scored.
    fn every_predecessor(
        &mut self,
        chain: &Chain,
        at: &Step,
        (la, ib, ic, g): (&[f64], usize, usize, usize),
        chosen: usize,
        bands: &[(usize, f64, f64)],
    ) {
        let (gg, s) = (g * g, ib * g + ic);
        let most = chain.w.obstacle
            * (at.constant
                + bands
                    .iter()
                    .map(|&(m, _, _)| chain.movers[m].all_outside())
                    .sum::<f64>());
        let turn = chain.turn_into(at.k - 1, at.b, at.c);
        for (ia, &a) in la.iter().enumerate() {
            let prefix = self.value[ia * g + ib];
            if ia == chosen || prefix == f64::NEG_INFINITY {
                continue;
            }
            let before = self.walked[ia * g + ib];
            let v = prefix + turn(a) + self.seg[at.k * gg + s];
            if !at.last && v + most - self.lateness * before < self.next[s] - 1e-9 {
                continue;
            }
            let v = at.add_terms(v, chain, bands, before, self.lateness);
            if v > self.next[s] {
                self.next[s] = v;
                self.back[at.k * gg + s] = ia as u16;
                self.walked_next[s] = before + at.length;
            }
        }
    }

    /// Adds [`Dp::lateness`] per metre of each state's label to its value,
    /// so that the stage's choice of predecessors favours later arrivals
    /// ([`Dp::timed_stage`] takes it off again).
    pub(super) fn favour_lateness(&mut self) {
        for (v, w) in self.value.iter_mut().zip(&self.walked) {
            *v += self.lateness * w;
        }
    }

    /// The shortest and longest label among the reachable states `(a, b)`
    /// of node `b` (index `ib`); `None` if none is reachable.
    fn walked_range(&self, la: usize, g: usize, ib: usize) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for ia in 0..la {
            if self.value[ia * g + ib] > f64::NEG_INFINITY {
                let w = self.walked[ia * g + ib];
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::optimizer::tests::moving_scene;
    use crate::path::FREE_NODES;
    use crate::personality::Preset;

    /// Two random candidates per node, and the best exact value (the
    /// chain's) of the 2¹⁰ paths through them.
    fn candidates_and_best(chain: &Chain, rng: &mut ChaCha8Rng) -> ([Vec<f64>; FREE_NODES], f64) {
        let cands: [Vec<f64>; FREE_NODES] = std::array::from_fn(|_| {
            let x: f64 = rng.random_range(-4.0..=4.0);
            vec![x, (x + rng.random_range(-1.5..=1.5)).clamp(-5.0, 5.0)]
        });
        let best = (0..1usize << FREE_NODES)
            .map(|code| {
                let u: [f64; FREE_NODES] = std::array::from_fn(|k| cands[k][code >> k & 1]);
                chain.value(&u)
            })
            .fold(f64::NEG_INFINITY, f64::max);
        (cands, best)
    }

    #[test]
    fn scoring_every_predecessor_at_its_own_timing_finds_the_best_path_more_often() {
        let scene = moving_scene();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut plain_best, mut exact_best, mut exact_higher) = (0, 0, 0);
        for preset in Preset::ALL {
            let chain = Chain::new(&scene, &preset.personality());
            for _ in 0..40 {
                let (cands, best) = candidates_and_best(&chain, &mut rng);
                let mut dp = Dp::default();
                let (u_plain, plain) = dp.solve(&chain, &cands);
                dp.exact_choice = true;
                let (u_exact, exact) = dp.solve(&chain, &cands);
                // Either way the value is the path's own, at its own times.
                assert!((chain.value(&u_plain) - plain).abs() < 1e-9);
                assert!((chain.value(&u_exact) - exact).abs() < 1e-9);
                assert!(plain <= best + 1e-9 && exact <= best + 1e-9);
                plain_best += usize::from(plain >= best - 1e-9);
                exact_best += usize::from(exact >= best - 1e-9);
                exact_higher += usize::from(exact > plain + 1e-9);
            }
        }
        let trials = 40 * Preset::ALL.len();
        assert!(
            exact_best > plain_best && exact_higher > 0,
            "best path found: {exact_best} scoring every predecessor, {plain_best} not, of {trials}; {exact_higher} higher"
        );
    }
}
