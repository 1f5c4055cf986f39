//! The moving obstacles' part of the dynamic programme: a moving obstacle's
//! terms on a segment depend on when the walker gets there, which depends on
//! the whole path before it. The programme approximates that on the grid:
//! each state carries a label, the length walked by its best prefix; a stage
//! takes each new state's predecessor first (from the terms that do not
//! depend on time), then scores the moving obstacles on the new segment from
//! that predecessor's label, and the new state's label is the label plus the
//! segment's length.
//!
//! So the path the programme returns is scored at its own times, exactly
//! (its value is [`Chain::value`]'s up to rounding), though a prefix that is
//! best at one state may arrive too early or too late for what follows; the
//! searches after the grids (the polish, the CEM restarts) score every path
//! at its own times, and the exact reward decides.

use super::Dp;
use crate::optimizer::chain::{Chain, LONGEST_SEGMENT_M, segment_length};
use crate::path::NODE_COUNT;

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
                let before = self.walked[self.back[k * gg + s] as usize * g + ib];
                let length = segment_length(c - b);
                let mut terms = constant;
                for &(j, xl, xr) in &bands {
                    let m = &chain.movers[j];
                    terms += if b.max(c) < xl || b.min(c) > xr {
                        m.all_outside()
                    } else if grid {
                        m.segment_terms_grid(k, b, c, before, length)
                    } else {
                        m.segment_terms(k, b, c, before, length)
                    };
                }
                self.next[s] += chain.w.obstacle * terms - self.lateness * before;
                if last {
                    self.next[s] += chain.goal_mover_terms(before + length);
                }
                self.walked_next[s] = before + length;
            }
        }
        std::mem::swap(&mut self.walked, &mut self.walked_next);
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
