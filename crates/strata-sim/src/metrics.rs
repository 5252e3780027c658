//! Convergence metrics of a level, from its task coordinates and set-points at every
//! control period (not from the log, which may be decimated).

use crate::scenario::{LevelDef, TaskKind};
use strata_control::Stiffness;

/// Settling time (2 % band) and overshoot of one level, fed every control period.
///
/// Settling time: the last time at which `‖x − x^d‖` exceeds 2 % of its initial value.
/// Overshoot: how far the error goes past zero along its initial direction, relative to
/// the initial error. Both are `None` for levels with a rotation or a unilateral task,
/// or a zero initial error.
#[derive(Clone, Debug)]
pub struct Settling {
    plain: bool,
    e0: Vec<f64>,
    n0: Option<f64>,
    settle: f64,
    over: f64,
}

impl Settling {
    /// For level `def` with `m` task coordinates.
    pub fn new(def: &LevelDef, m: usize) -> Self {
        let plain = m > 0
            && def.tasks.iter().all(|t| {
                !matches!(t.stiffness, Stiffness::Unilateral { .. })
                    && !matches!(t.kind, TaskKind::Orientation { .. })
            });
        Self {
            plain,
            e0: Vec::with_capacity(m),
            n0: None,
            settle: 0.0,
            over: 0.0,
        }
    }

    /// The level's coordinates `x` and set-points `xd` at time `t`.
    pub fn push(&mut self, t: f64, x: &[f64], xd: &[f64]) {
        if !self.plain {
            return;
        }
        let n0 = match self.n0 {
            Some(n0) => n0,
            None => {
                self.e0.extend(x.iter().zip(xd).map(|(a, b)| a - b));
                let n0 = self.e0.iter().map(|v| v * v).sum::<f64>().sqrt();
                self.n0 = Some(n0);
                n0
            }
        };
        if n0 < 1e-12 {
            return;
        }
        let (mut norm2, mut along) = (0.0, 0.0);
        for ((a, b), e0) in x.iter().zip(xd).zip(&self.e0) {
            let e = a - b;
            norm2 += e * e;
            along += e * e0;
        }
        if norm2.sqrt() > 0.02 * n0 {
            self.settle = t;
        }
        self.over = self.over.max(-along / (n0 * n0));
    }

    /// `(settling time, overshoot)`.
    pub fn result(&self) -> (Option<f64>, Option<f64>) {
        match self.n0 {
            Some(n0) if self.plain && n0 >= 1e-12 => (Some(self.settle), Some(self.over)),
            _ => (None, None),
        }
    }
}
