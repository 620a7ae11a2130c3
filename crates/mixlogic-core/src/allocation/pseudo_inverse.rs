//! The baseline: the seed's linear mixing (eq. 6.4) with every command clipped to its limit.

use super::allocator::Progress;
use super::{Allocation, AllocationError, Allocator, Method};

impl Allocator {
    /// u = clip(Kn_w·(d − disturbance), −1, 1) on the free outputs: exact while no command
    /// exceeds its limit, and past that the direction of the achieved acceleration drifts
    /// from the demand's. One iteration.
    pub fn pseudo_inverse(&self, demand: &[f64]) -> Result<Allocation, AllocationError> {
        let remaining = self.remaining_demand(demand)?;
        let commands = self.linear_commands(&remaining);
        self.answer(
            Method::PseudoInverse,
            demand,
            &commands,
            Progress::converged(1),
        )
    }
}
