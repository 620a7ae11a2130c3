//! How many heap bytes a report holds: what a cache charges for keeping it.
//!
//! Every struct is destructured without `..`, so a field added to a report fails to compile
//! here until it is counted. Sizes are those of the contents (lengths, not capacities, which
//! the values built by this crate equal), which is the accuracy a byte limit needs.

use crate::allocation::Reconfiguration;
use crate::allocation::failures::OutputState;
use crate::allocation::weights::Weights;
use crate::effectiveness::{Effectiveness, Output};
use crate::mixing::{Diagnostics, Mixing, RankReport};
use crate::saturation::SaturationCheck;
use crate::{MixingReport, Reconfigured};
use faer::Mat;
use std::mem::size_of;
use std::sync::Arc;

/// Bytes a value owns on the heap, beyond its own `size_of`.
pub trait HeapSize {
    /// The heap bytes owned by `self`.
    fn heap_bytes(&self) -> usize;
}

impl HeapSize for String {
    fn heap_bytes(&self) -> usize {
        self.len()
    }
}

impl HeapSize for f64 {
    fn heap_bytes(&self) -> usize {
        0
    }
}

impl HeapSize for bool {
    fn heap_bytes(&self) -> usize {
        0
    }
}

impl HeapSize for usize {
    fn heap_bytes(&self) -> usize {
        0
    }
}

impl HeapSize for OutputState {
    fn heap_bytes(&self) -> usize {
        0
    }
}

impl<T: HeapSize> HeapSize for Vec<T> {
    fn heap_bytes(&self) -> usize {
        self.len() * size_of::<T>() + self.iter().map(HeapSize::heap_bytes).sum::<usize>()
    }
}

/// A shared slice is charged in full to each holder: an overestimate where it is shared,
/// which keeps a weight independent of what else is held.
impl<T: HeapSize> HeapSize for Arc<[T]> {
    fn heap_bytes(&self) -> usize {
        2 * size_of::<usize>()
            + self.len() * size_of::<T>()
            + self.iter().map(HeapSize::heap_bytes).sum::<usize>()
    }
}

impl<T: HeapSize> HeapSize for Box<T> {
    fn heap_bytes(&self) -> usize {
        size_of::<T>() + T::heap_bytes(self)
    }
}

impl<T: HeapSize> HeapSize for Option<T> {
    fn heap_bytes(&self) -> usize {
        self.as_ref().map_or(0, HeapSize::heap_bytes)
    }
}

impl HeapSize for Mat<f64> {
    fn heap_bytes(&self) -> usize {
        self.nrows() * self.ncols() * size_of::<f64>()
    }
}

impl HeapSize for MixingReport {
    fn heap_bytes(&self) -> usize {
        let MixingReport {
            mixing,
            reconfiguration,
            off,
            saturation,
            warnings,
        } = self;
        off.len()
            + mixing.heap_bytes()
            + reconfiguration.heap_bytes()
            + saturation.heap_bytes()
            + warnings.heap_bytes()
    }
}

impl HeapSize for Mixing {
    fn heap_bytes(&self) -> usize {
        let Mixing {
            effectiveness,
            normalized,
            matrix,
            diagnostics,
        } = self;
        effectiveness.heap_bytes()
            + normalized.heap_bytes()
            + matrix.heap_bytes()
            + diagnostics.heap_bytes()
    }
}

impl HeapSize for Effectiveness {
    fn heap_bytes(&self) -> usize {
        let Effectiveness {
            dofs: _,
            outputs,
            matrix,
        } = self;
        outputs.heap_bytes() + matrix.heap_bytes()
    }
}

/// An output's effector name is shared with the vehicle and every other output of the
/// effector; it is charged to each output, an overestimate of a few bytes.
impl HeapSize for Output {
    fn heap_bytes(&self) -> usize {
        let Output {
            kind: _,
            effector: _,
            effector_name,
            max: _,
            bounds: _,
            limits: _,
            unit,
        } = self;
        effector_name.len() + unit.as_ref().map_or(0, |unit| unit.len())
    }
}

impl HeapSize for Diagnostics {
    fn heap_bytes(&self) -> usize {
        let Diagnostics {
            rank,
            condition_number: _,
            identity_residual: _,
            max_demand,
            limiting_output,
            max_demand_negative,
            limiting_output_negative,
        } = self;
        rank.heap_bytes()
            + max_demand.heap_bytes()
            + limiting_output.heap_bytes()
            + max_demand_negative.heap_bytes()
            + limiting_output_negative.heap_bytes()
    }
}

impl HeapSize for RankReport {
    fn heap_bytes(&self) -> usize {
        let RankReport {
            rank: _,
            singular_values,
            rank_threshold: _,
            condition_number: _,
        } = self;
        singular_values.heap_bytes()
    }
}

impl HeapSize for SaturationCheck {
    fn heap_bytes(&self) -> usize {
        let SaturationCheck {
            demand,
            commands,
            utilization,
            saturated,
            saturated_low,
            scale_to_first_saturation: _,
            achieved,
        } = self;
        saturated_low.heap_bytes()
            + demand.heap_bytes()
            + commands.heap_bytes()
            + utilization.heap_bytes()
            + saturated.heap_bytes()
            + achieved.heap_bytes()
    }
}

impl HeapSize for Reconfigured {
    fn heap_bytes(&self) -> usize {
        let Reconfigured {
            reconfiguration,
            weights,
        } = self;
        reconfiguration.heap_bytes() + weights.heap_bytes()
    }
}

impl HeapSize for Reconfiguration {
    fn heap_bytes(&self) -> usize {
        let Reconfiguration {
            states,
            normalized,
            matrix,
            diagnostics,
            disturbance,
            offset_normalized,
            offset_commands,
            offset_within_limits: _,
        } = self;
        states.heap_bytes()
            + normalized.heap_bytes()
            + matrix.heap_bytes()
            + diagnostics.heap_bytes()
            + disturbance.heap_bytes()
            + offset_normalized.heap_bytes()
            + offset_commands.heap_bytes()
    }
}

impl HeapSize for Weights {
    fn heap_bytes(&self) -> usize {
        let Weights {
            effort_sqrt,
            effort,
            dof,
        } = self;
        effort_sqrt.heap_bytes() + effort.heap_bytes() + dof.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_count_their_elements_and_what_they_own() {
        assert_eq!(vec![1.0_f64, 2.0, 3.0].heap_bytes(), 24);
        let texts = vec!["ab".to_string(), "cde".to_string()];
        assert_eq!(texts.heap_bytes(), 2 * size_of::<String>() + 5);
        assert_eq!(Mat::<f64>::zeros(4, 6).heap_bytes(), 192);
        assert_eq!(None::<Vec<f64>>.heap_bytes(), 0);
    }
}
