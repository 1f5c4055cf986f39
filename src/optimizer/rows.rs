//! The row arithmetic of the closed forms: a sample's offset from an
//! obstacle's centre is affine in its row along a segment, so the rows inside
//! the disc lie between the roots of a quadratic, and the sum of `δ` over a
//! run of rows is a polynomial in the run's ends. The still obstacles'
//! (`chain.rs`), the grids' (`dp.rs`) and the moving obstacles' (`mover.rs`)
//! terms share it.

use crate::path::SAMPLES_PER_SEGMENT;

/// `x.floor()` for the row arithmetic (|x| far below 2⁶³), without the libm call that x86-64's baseline makes of it.
#[inline]
pub(super) fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// `x.ceil()`, as [`floor`].
#[inline]
pub(super) fn ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x { t + 1.0 } else { t }
}

/// `Σ δ(t/20)` over the rows `t = i1..=i2` of a segment, with
/// `δ(τ) = qa·τ² + qb·τ + c0`: a polynomial in the run's ends.
#[inline]
pub(super) fn delta_sum(i1: f64, i2: f64, qa: f64, qb: f64, c0: f64) -> f64 {
    let n = SAMPLES_PER_SEGMENT as f64;
    let count = i2 - i1 + 1.0;
    let s1 = (i1 + i2) * count / 2.0;
    let sq = |k: f64| k * (k + 1.0) * (2.0 * k + 1.0) / 6.0;
    let s2 = sq(i2) - sq(i1 - 1.0);
    qa * s2 / (n * n) + qb * s1 / n + c0 * count
}

/// The run of rows `t` strictly between the roots of
/// `δ(t/20) = qa·(t/20)² + qb·(t/20) + c0` (`qa > 0`), cut to `lo..=hi`:
/// the rows inside the disc but for those within rounding of its edge.
/// None when the run is empty.
#[inline]
pub(super) fn rows_inside(qa: f64, qb: f64, c0: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let disc = qb * qb - 4.0 * qa * c0;
    if disc <= 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let scale = SAMPLES_PER_SEGMENT as f64 * 0.5 / qa;
    let i1 = ceil((-qb - s) * scale).max(lo);
    let i2 = floor((-qb + s) * scale).min(hi);
    (i1 <= i2).then_some((i1, i2))
}
