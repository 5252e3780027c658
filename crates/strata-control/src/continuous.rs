//! The controller as a continuous-time system, for simulators that integrate its state
//! (`x̂_i`, tank energies) together with the plant (the paper's idealised system).
//!
//! State layout: for every level with tank dynamics, its `x̂_i` coordinates (rotations
//! as 9 row-major numbers); then every local tank energy; then the global tank energy.
//! A step of an integrator: [`Controller::read_state`] at the stage state,
//! [`Controller::evaluate`], [`Controller::write_state_derivative`]; around the whole
//! step, [`Controller::latch_clutch`] and [`Controller::release_clutch`]; after it,
//! [`Controller::clamp_state`].

use crate::controller::Controller;
use crate::error::{ControlError, Result};
use crate::geometry::{rot, rotation_retract, write_rot};
use crate::task::Geometry;

impl Controller {
    /// Length of the controller state vector.
    pub fn state_len(&self) -> usize {
        let xs: usize = self
            .levels
            .iter()
            .filter(|l| l.tanked)
            .map(|l| l.x_hat.len())
            .sum();
        let tanks = self.levels.iter().filter(|l| l.tank.is_some()).count();
        xs + tanks + usize::from(self.global.is_some())
    }

    /// Writes the controller state into `out` (`state_len` numbers). Before the first
    /// evaluation `x̂` is not initialised yet: call [`Controller::evaluate`] first.
    pub fn write_state(&self, out: &mut [f64]) -> Result<()> {
        self.check_state_len(out.len())?;
        let mut k = 0;
        for l in self.levels.iter().filter(|l| l.tanked) {
            out[k..k + l.x_hat.len()].copy_from_slice(l.x_hat.as_slice());
            k += l.x_hat.len();
        }
        let tanks = self.levels.iter().filter_map(|l| l.tank.as_ref());
        for (o, tank) in out[k..].iter_mut().zip(tanks.chain(self.global.as_ref())) {
            *o = tank.energy;
        }
        Ok(())
    }

    /// Sets the controller state from `s` (as written by [`Controller::write_state`]).
    pub fn read_state(&mut self, s: &[f64]) -> Result<()> {
        self.check_state_len(s.len())?;
        if s.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "controller state",
            });
        }
        let mut k = 0;
        for l in self.levels.iter_mut().filter(|l| l.tanked) {
            let len = l.x_hat.len();
            l.x_hat.as_mut_slice().copy_from_slice(&s[k..k + len]);
            k += len;
        }
        for (tank, v) in self.tanks_mut().zip(&s[k..]) {
            tank.energy = *v;
        }
        self.initialised = true;
        Ok(())
    }

    /// Writes the time derivative of the state at the last evaluation: `x̂̇_i` (for a
    /// rotation `Ṙ̂ = [ω̂] R̂`) and the tank rates `Ė = (1 − α) flow`.
    pub fn write_state_derivative(&self, out: &mut [f64]) -> Result<()> {
        self.check_state_len(out.len())?;
        let mut k = 0;
        for l in self.levels.iter().filter(|l| l.tanked) {
            for b in &l.blocks {
                match b.geometry {
                    Geometry::Euclidean => {
                        out[k..k + b.dim]
                            .copy_from_slice(&l.x_hat_dot.as_slice()[b.vel..b.vel + b.dim]);
                        k += b.dim;
                    }
                    Geometry::Rotation => {
                        let w = &l.x_hat_dot.as_slice()[b.vel..b.vel + 3];
                        let wx = nalgebra::Matrix3::new(
                            0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0,
                        );
                        let r = rot(&l.x_hat.as_slice()[b.coord..b.coord + 9]);
                        write_rot(&(wx * r), &mut out[k..k + 9]);
                        k += 9;
                    }
                }
            }
        }
        let tanks = self.levels.iter().filter_map(|l| l.tank.as_ref());
        for (o, tank) in out[k..].iter_mut().zip(tanks.chain(self.global.as_ref())) {
            *o = tank.rate;
        }
        Ok(())
    }

    fn check_state_len(&self, got: usize) -> Result<()> {
        let expected = self.state_len();
        if got != expected {
            return Err(ControlError::Dimension {
                what: "controller state".into(),
                expected,
                got,
            });
        }
        Ok(())
    }

    /// Holds every clutch `β` at its value for the current tank energies until
    /// [`Controller::release_clutch`] (the simulator's continuous mode holds β over an
    /// integration step because it is discontinuous in `E`). The valve is still evaluated
    /// in every evaluation, and the `E ≥ 0` bound on β still applies.
    pub fn latch_clutch(&mut self) {
        let clutch = self.clutch;
        for tank in self.tanks_mut() {
            tank.latch(clutch);
        }
    }

    /// Whether, at the tank energies last read ([`Controller::read_state`]), some latched
    /// clutch would now take a value more than 0.1 away from the one it holds: a switch
    /// happened inside the step, which an integrator should locate (for example by
    /// redoing the step in shorter ones).
    pub fn clutch_switch_pending(&self) -> bool {
        let clutch = self.clutch;
        self.levels
            .iter()
            .filter_map(|l| l.tank.as_ref())
            .chain(self.global.as_ref())
            .any(|t| t.switch_pending(clutch))
    }

    /// Ends [`Controller::latch_clutch`]; also counts clutch switches.
    pub fn release_clutch(&mut self) {
        self.count_switches();
        for tank in self.tanks_mut() {
            tank.release();
        }
    }

    /// Clamps every tank to `[0, E_max]` after an integration step (round-off of the
    /// integrator near the bounds) and re-orthonormalises rotation coordinates of `x̂`.
    /// Returns the energy added (> 0) or removed (< 0) by the clamp, for the audit.
    pub fn clamp_state(&mut self) -> f64 {
        let mut delta = 0.0;
        for l in self.levels.iter_mut() {
            if let Some(tank) = l.tank.as_mut() {
                delta += tank.clamp();
            }
            for b in l.blocks.iter().filter(|b| b.geometry == Geometry::Rotation) {
                rotation_retract(
                    &mut l.x_hat.as_mut_slice()[b.coord..b.coord + 9],
                    &nalgebra::Vector3::zeros(),
                );
            }
        }
        if let Some(g) = self.global.as_mut() {
            delta += g.clamp();
        }
        delta
    }
}
