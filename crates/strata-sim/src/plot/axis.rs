//! Axis ranges, tick positions and the text of numbers in figures.
//!
//! Ticks are chosen here rather than by plotters so that their labels are formatted with
//! the precision of the tick step (distinct, no `0.000e0`), and a constant signal gets a
//! range around its value instead of a span of zero.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use std::ops::Range;

/// A range with its ticks and the decimals that tell them apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Tick positions inside `[lo, hi]`.
    pub ticks: Vec<f64>,
    /// Distance between ticks.
    pub step: f64,
}

/// Spans below this fraction of the values' magnitude (or below 1e-300) count as a
/// constant signal.
const FLAT: f64 = 1e-12;

impl Axis {
    /// An axis over `[lo, hi]` with about `n` ticks. A constant value `c` gets `c ± 10 %`
    /// (`± 1` for zero), so that its ticks are distinct and the line sits mid-panel.
    pub fn new(lo: f64, hi: f64, n: usize) -> Self {
        let (lo, hi) = if !(lo.is_finite() && hi.is_finite()) {
            (0.0, 1.0)
        } else if hi - lo <= FLAT * lo.abs().max(hi.abs()) || hi - lo < 1e-300 {
            let c = 0.5 * (lo + hi);
            let d = if c.abs() < 1e-300 { 1.0 } else { 0.1 * c.abs() };
            (c - d, c + d)
        } else {
            (lo, hi)
        };
        let step = nice_step((hi - lo) / n.max(2) as f64);
        let first = (lo / step).ceil();
        let ticks = (0..)
            .map(|k| (first + k as f64) * step)
            .take_while(|v| *v <= hi + 1e-9 * step)
            .map(|v| if v.abs() < 1e-9 * step { 0.0 } else { v })
            .collect();
        Axis {
            lo,
            hi,
            ticks,
            step,
        }
    }

    /// The text of tick `v`: as many decimals as the step needs, in scientific notation
    /// for very small or large magnitudes.
    pub fn label(&self, v: f64) -> String {
        tick_label(v, self.step, self.lo.abs().max(self.hi.abs()))
    }
}

/// The value range of `ys` (finite values only), including 0 if `with_zero`, widened by
/// 8 % at the top and at the bottom (except at a bottom of exactly 0, where norms and
/// energies start), so that no curve or bound runs along the frame.
pub fn data_range<'a>(ys: impl IntoIterator<Item = &'a [f64]>, with_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for y in ys {
        for &v in y.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 0.0);
    }
    if with_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    let span = hi - lo;
    let lo = if lo != 0.0 { lo - 0.08 * span } else { lo };
    (lo, hi + 0.08 * span)
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// A tick value formatted to the precision of `step`; `mag` is the axis' largest
/// magnitude (scientific notation below 1e-3 and from 1e5).
pub fn tick_label(v: f64, step: f64, mag: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&mag) {
        let e = v.abs().log10().floor() as i32;
        let m = v / 10f64.powi(e);
        let digits = (e as f64 - step.log10().floor()).clamp(0.0, 6.0) as usize;
        let s = format!("{m:.digits$}e{e}");
        return s;
    }
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Plotters draws grid lines and tick labels exactly at [`Axis::ticks`] (no light
/// lines); the labels' text comes from the panel's formatter ([`Axis::label`]).
impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.lo..self.hi).map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// An energy for a title: `0 J`, three significant digits in plain notation between
/// 0.01 and 10⁴ J, else scientific (`2.8e-10 J`).
pub fn energy(v: f64) -> String {
    format!("{} J", significant(v))
}

/// Three significant digits, plain between 0.01 and 10⁴, scientific outside.
pub fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let a = v.abs();
    if (0.01..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        s
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        // Rounding may give 10.0: renormalise.
        if (m.abs() * 10.0).round() / 10.0 >= 10.0 {
            format!("{:.1}e{}", m / 10.0, e + 1)
        } else {
            format!("{m:.1}e{e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(a: &Axis) -> Vec<String> {
        a.ticks.iter().map(|v| a.label(*v)).collect()
    }

    #[test]
    fn a_constant_gets_distinct_ticks() {
        for c in [0.0, 3.5, -2e-4, 1e6] {
            let a = Axis::new(c, c, 5);
            let l = labels(&a);
            assert!(l.len() >= 3, "{c}: {l:?}");
            let mut d = l.clone();
            d.dedup();
            assert_eq!(d, l, "{c}");
            assert!(a.lo < c && c < a.hi);
        }
    }

    #[test]
    fn ticks_are_distinct_and_readable() {
        for (lo, hi) in [
            (0.0, 12.0),
            (0.0, 10.0),
            (-0.1, 0.1),
            (0.0, 2.8e-10),
            (12.9, 32.1),
        ] {
            let a = Axis::new(lo, hi, 6);
            let l = labels(&a);
            let mut d = l.clone();
            d.dedup();
            assert_eq!(d, l, "{lo}..{hi}");
            assert!(l.iter().all(|s| !s.contains("0.000e")), "{l:?}");
            assert!(a.ticks.iter().all(|v| *v >= a.lo && *v <= a.hi));
        }
        assert_eq!(
            labels(&Axis::new(0.0, 12.0, 6)),
            ["0", "2", "4", "6", "8", "10", "12"]
        );
    }

    #[test]
    fn energies_read_as_numbers() {
        assert_eq!(energy(0.0), "0 J");
        assert_eq!(energy(2.8e-10), "2.8e-10 J");
        assert_eq!(energy(12.24), "12.2 J");
        assert_eq!(energy(0.0123), "0.0123 J");
        assert_eq!(energy(9.99e-3), "1.0e-2 J");
    }
}
