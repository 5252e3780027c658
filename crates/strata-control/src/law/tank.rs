//! An energy tank (Section III-A): its energy `E`, the clutch `β` (15) bounded so that
//! one control period cannot empty it, and the overflow valve `α` at `E_max`. The local
//! law keeps one per level 2…r, the global law one for all of them.

use crate::config::{Clutch, TankParams};

/// One tank and what the last evaluation decided for it.
#[derive(Clone, Debug)]
pub(crate) struct Tank {
    pub(crate) params: TankParams,
    /// Energy `E` (J).
    pub(crate) energy: f64,
    /// `Ė = (1 − α) flow` of the last evaluation.
    pub(crate) rate: f64,
    /// Overflow valve of the last evaluation (1 open).
    pub(crate) alpha: f64,
    /// Clutch of the last evaluation.
    pub(crate) beta: f64,
    /// Clutch switches (`β` crossing ½) so far.
    pub(crate) switches: u64,
    last_on: Option<bool>,
    /// `β(E)` held by [`Tank::latch`] until [`Tank::release`].
    latched: Option<f64>,
}

impl Tank {
    pub(crate) fn new(params: TankParams) -> Self {
        Self {
            params,
            energy: params.initial,
            rate: 0.0,
            alpha: 0.0,
            beta: 1.0,
            switches: 0,
            last_on: None,
            latched: None,
        }
    }

    /// Refills the tank to its initial energy and forgets the switch count.
    pub(crate) fn reset(&mut self) {
        self.energy = self.params.initial;
        self.switches = 0;
        self.last_on = None;
    }

    /// Sets `β` for tank-flow coefficients `flow(β) = base + β c`: the latched (or
    /// current) clutch value (15), lowered so that one period `h` cannot empty the tank
    /// (`E + h·flow(β) ≥ 0`, explicit since the flow is affine in `β`).
    #[inline(always)]
    pub(crate) fn set_clutch(&mut self, clutch: Clutch, h: f64, base: f64, c: f64) -> f64 {
        let mut beta = self
            .latched
            .unwrap_or_else(|| clutch.value(self.energy, &self.params));
        if c < 0.0 {
            beta = beta.min(((self.energy + h * base) / (h * -c)).max(0.0));
        }
        self.beta = beta;
        beta
    }

    /// The overflow valve `α` for this evaluation's `flow` and the rate
    /// `Ė = (1 − α) flow`: a full tank takes no more energy.
    #[inline(always)]
    pub(crate) fn open_valve(&mut self, flow: f64) {
        self.alpha = if self.energy >= self.params.max && flow > 0.0 {
            1.0
        } else {
            0.0
        };
        self.rate = (1.0 - self.alpha) * flow;
    }

    /// Advances `E` by one period with the last rate (explicit Euler), kept in
    /// `[0, E_max]` (or at a higher initial energy, which only drains).
    pub(crate) fn advance(&mut self, h: f64) {
        self.energy = (self.energy + h * self.rate).clamp(0.0, self.params.max.max(self.energy));
    }

    /// Clamps `E` to `[0, E_max]`; returns the energy added (> 0) or removed (< 0).
    pub(crate) fn clamp(&mut self) -> f64 {
        let c = self.energy.clamp(0.0, self.params.max);
        let delta = c - self.energy;
        self.energy = c;
        delta
    }

    /// Holds `β` at its value for the current energy until [`Tank::release`].
    pub(crate) fn latch(&mut self, clutch: Clutch) {
        self.latched = Some(clutch.value(self.energy, &self.params));
    }

    /// Whether `β(E)` is more than 0.1 away from the latched clutch value.
    pub(crate) fn switch_pending(&self, clutch: Clutch) -> bool {
        self.latched
            .is_some_and(|b| (b - clutch.value(self.energy, &self.params)).abs() > 0.1)
    }

    /// Ends [`Tank::latch`].
    pub(crate) fn release(&mut self) {
        self.latched = None;
    }

    /// Counts a clutch switch if `β` crossed ½ since the last call.
    pub(crate) fn count_switch(&mut self) {
        let on = self.beta > 0.5;
        if self.last_on.is_some_and(|p| p != on) {
            self.switches += 1;
        }
        self.last_on = Some(on);
    }
}
