//! The baseline: the linear mixing of eq. 6.4 in docs/method.md with every command clipped to its
//! box.

use super::allocator::SolverOutcome;
use super::limits::Setting;
use super::{Allocation, AllocationError, Allocator, Method};

impl Allocator {
    /// u = clip(Kn_w·(d − disturbance)) into the box of `setting`, on the free outputs: exact
    /// while no command passes a bound, and past that the direction of the achieved
    /// acceleration drifts from the demand's. The clip is the method itself (it is what a
    /// saturating actuator does to Kmix's command); the preferred command is not used. One
    /// iteration.
    pub fn pseudo_inverse(
        &self,
        demand: &[f64],
        setting: &Setting,
    ) -> Result<Allocation, AllocationError> {
        let remaining = self.remaining_demand(demand)?;
        let commands: Vec<f64> = self
            .linear_commands(&remaining)
            .iter()
            .zip(&self.free)
            .map(|(u, &i)| u.clamp(setting.limits.lower[i], setting.limits.upper[i]))
            .collect();
        self.answer(
            Method::PseudoInverse,
            demand,
            setting,
            &commands,
            SolverOutcome::converged(1),
        )
    }
}
