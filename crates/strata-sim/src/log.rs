//! The run log (rows of named columns, written as CSV) and the streaming energy audit.

use std::io::{self, Write};

/// Per-step rises of the audited energy below this (J) are integration noise: they do
/// not open an active interval (they still count in `energy_generated`).
pub const NOISE_THRESHOLD: f64 = 1e-9;

/// Logged rows, row-major, with named columns.
#[derive(Clone, Debug)]
pub struct Log {
    columns: Vec<String>,
    data: Vec<f64>,
}

impl Log {
    /// An empty log with these columns.
    pub fn with_capacity(columns: Vec<String>, rows: usize) -> Self {
        let n = columns.len();
        Self {
            columns,
            data: Vec::with_capacity(rows * n),
        }
    }

    /// Column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Appends a row (`columns().len()` numbers).
    pub fn push_row(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.data.extend_from_slice(row);
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len() / self.columns.len().max(1)
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.columns.len();
        &self.data[i * n..(i + 1) * n]
    }

    /// Index of a column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// A column by name (copied), `None` if there is none.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index(name)?;
        let n = self.columns.len();
        Some(self.data.iter().skip(j).step_by(n).copied().collect())
    }

    /// Writes CSV: a header line, then one line per row.
    pub fn write_csv(&self, w: &mut impl Write) -> io::Result<()> {
        writeln!(w, "{}", self.columns.join(","))?;
        let mut line = String::with_capacity(self.columns.len() * 24);
        for i in 0..self.rows() {
            line.clear();
            for (k, x) in self.row(i).iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                push_number(&mut line, *x);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}

/// Shortest round-trip decimal (exponent notation for very small or large magnitudes),
/// via `ryu`.
pub fn push_number(s: &mut String, x: f64) {
    if x == 0.0 {
        s.push('0');
    } else if !x.is_finite() {
        s.push_str(if x.is_nan() {
            "nan"
        } else if x > 0.0 {
            "inf"
        } else {
            "-inf"
        });
    } else {
        let mut b = ryu::Buffer::new();
        s.push_str(b.format_finite(x));
    }
}

/// Streaming audit of one energy signal `a(t)` sampled once per control period.
#[derive(Clone, Debug)]
pub struct Audit {
    noise: f64,
    prev: Option<(f64, f64)>,
    lo: f64,
    /// Largest `a(t1) − a(t0)` over `t0 ≤ t1`.
    pub max_rise: f64,
    /// Sum of all increases.
    pub generated: f64,
    /// Sum of the increases above the noise threshold.
    pub generated_above_noise: f64,
    /// Merged intervals of rises above the noise threshold.
    pub intervals: Vec<[f64; 2]>,
    /// The rise within each interval (J, the sum of its per-sample rises).
    pub rises: Vec<f64>,
    /// Largest value.
    pub max_value: f64,
    /// Last value.
    pub last: f64,
}

impl Audit {
    /// An audit that ignores per-sample rises up to `noise` for its intervals.
    pub fn new(noise: f64) -> Self {
        Self {
            noise,
            prev: None,
            lo: f64::INFINITY,
            max_rise: 0.0,
            generated: 0.0,
            generated_above_noise: 0.0,
            intervals: Vec::new(),
            rises: Vec::new(),
            max_value: f64::NEG_INFINITY,
            last: 0.0,
        }
    }

    /// Adds the sample `a` at time `t`.
    pub fn push(&mut self, t: f64, a: f64) {
        if let Some((tp, ap)) = self.prev {
            let d = a - ap;
            if d > 0.0 {
                self.generated += d;
            }
            if d > self.noise {
                self.generated_above_noise += d;
                match (self.intervals.last_mut(), self.rises.last_mut()) {
                    (Some(last), Some(rise)) if last[1] >= tp => {
                        last[1] = t;
                        *rise += d;
                    }
                    _ => {
                        self.intervals.push([tp, t]);
                        self.rises.push(d);
                    }
                }
            }
        }
        self.lo = self.lo.min(a);
        self.max_rise = self.max_rise.max(a - self.lo);
        self.max_value = self.max_value.max(a);
        self.last = a;
        self.prev = Some((t, a));
    }
}

/// Audit of a whole series (same rules as the streaming audit).
pub fn audit_series(t: &[f64], a: &[f64], noise: f64) -> Audit {
    let mut au = Audit::new(noise);
    for (t, a) in t.iter().zip(a) {
        au.push(*t, *a);
    }
    au
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn audit_merges_and_measures() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let a = [1.0, 2.0, 3.0, 1.0, 1.5, 1.5];
        let au = audit_series(&t, &a, 1e-9);
        assert_eq!(au.intervals, vec![[0.0, 2.0], [3.0, 4.0]]);
        assert!((au.generated - 2.5).abs() < 1e-15);
        assert!((au.max_rise - 2.0).abs() < 1e-15);
        assert_eq!(au.max_value, 3.0);
    }

    #[test]
    fn numbers_round_trip() {
        for x in [0.0, 1.5, -2.25e-7, 1e20, 0.1, -123456.789] {
            let mut s = String::new();
            push_number(&mut s, x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
    }
}
