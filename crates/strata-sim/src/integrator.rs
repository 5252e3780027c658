//! The classical fixed-step Runge–Kutta method (RK4), written once for every closed
//! loop of the crate (continuous mode, the plant under a held torque in sampled mode,
//! the integrator check).

/// A first-order system `ẏ = f(t, y)` on a flat state vector.
pub trait System {
    /// What an evaluation of `f` can fail with.
    type Error;
    /// Writes `f(t, y)` into `dy` (same length as `y`).
    fn derivative(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error>;

    /// Called with `true` before the last stage of a step (at its end time) and with
    /// `false` after it: inputs that switch in time (loads) are then taken as their limits
    /// from inside the step, so a switch on a step boundary is integrated exactly.
    fn at_step_end(&mut self, _at_end: bool) {}
}

/// RK4 with its stage buffers.
///
/// A step is [`Rk4::first_stage`] then [`Rk4::finish_step`] ([`Rk4::step`] does both):
/// the first stage evaluates the system at the state the step starts from, so a caller
/// can read the system there (log a row) before the remaining stages move it on.
#[derive(Clone, Debug)]
pub struct Rk4 {
    ys: Vec<f64>,
    k: [Vec<f64>; 4],
}

impl Rk4 {
    /// Buffers for a state of `len` numbers.
    pub fn new(len: usize) -> Self {
        Self {
            ys: vec![0.0; len],
            k: [
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
            ],
        }
    }

    /// `k₁ = f(t, y)`.
    pub fn first_stage<S: System>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
    ) -> Result<(), S::Error> {
        sys.derivative(t, y, &mut self.k[0])
    }

    /// The stages `k₂ … k₄` after [`Rk4::first_stage`] at `(t, y)`, then
    /// `y ← y + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`.
    pub fn finish_step<S: System>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &mut [f64],
    ) -> Result<(), S::Error> {
        for (stage, (c, dt)) in [(0usize, 0.5), (1, 0.5), (2, 1.0)].iter().enumerate() {
            for ((ys, y), k) in self.ys.iter_mut().zip(y.iter()).zip(&self.k[*c]) {
                *ys = y + dt * h * k;
            }
            let (_, dst) = self.k.split_at_mut(stage + 1);
            let last = stage == 2;
            if last {
                sys.at_step_end(true);
            }
            let r = sys.derivative(t + dt * h, &self.ys, &mut dst[0]);
            if last {
                sys.at_step_end(false);
            }
            r?;
        }
        let [k1, k2, k3, k4] = &self.k;
        for (i, y) in y.iter_mut().enumerate() {
            *y += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }

    /// One step of length `h` from `(t, y)`.
    pub fn step<S: System>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &mut [f64],
    ) -> Result<(), S::Error> {
        self.first_stage(sys, t, y)?;
        self.finish_step(sys, t, h, y)
    }
}

/// Whether every number is finite.
pub fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ẏ = λ y`: one step is the degree-4 Taylor polynomial of `e^{λh}`.
    #[test]
    fn one_step_is_the_fourth_order_taylor_polynomial() {
        struct Linear(f64);
        impl System for Linear {
            type Error = ();
            fn derivative(&mut self, _: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
                dy[0] = self.0 * y[0];
                Ok(())
            }
        }
        let (l, h) = (-0.7, 0.1);
        let mut y = [1.0];
        Rk4::new(1).step(&mut Linear(l), 0.0, h, &mut y).unwrap();
        let z = l * h;
        let taylor = 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
        assert!((y[0] - taylor).abs() < 1e-15);
    }
}
