//! Effector and DOF weights.
//!
//! An effector weight w_e > 0 makes that effector's normalized commands cost w_e·u² in the
//! effort ‖W_u·u‖² with W = W_u² = diag(w) per output (every output of an effector gets its
//! weight). The weighted minimum-effort pseudo-inverse
//!
//! Kn_w = W⁻¹Aᵀ(AW⁻¹Aᵀ)⁻¹ = W^(−1/2)·pinv(A·W^(−1/2)),
//!
//! is formed from the right-hand side through [`crate::mixing::mix`] (its SVD, never the normal
//! equations), and Kmix_w = D_max·Kn_w. It still satisfies A·Kn_w = I (eq. 6.5 in docs/method.md):
//! weights only redistribute effort, so a heavily weighted effector (an RCS jet that wastes
//! propellant) is used less without being removed.
//!
//! A DOF weight w_v > 0 scales that direction's demand error in ‖W_v(A·u − d)‖. For a
//! full-rank A the exact solution has zero error on every axis, so DOF weights change
//! nothing there (W_v cancels from pinv(W_v·A·W_u⁻¹)·W_v). They matter only where the
//! demand cannot be met exactly: in weighted least squares (W_v of Härkegård 2002) and in
//! the redistributed pseudo-inverse once the free effectors no longer span every DOF.

use crate::dof::{Dof, DofSet};
use crate::effectiveness::Effectiveness;
use crate::input_error::{Faults, FieldPath, InputErrors};

use super::tolerances::WEIGHT_RANGE;

/// Weights as a request states them, pairs in request order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WeightsSpec {
    /// (effector name, weight) pairs; unlisted effectors weigh 1.
    pub effector_weights: Vec<(String, f64)>,
    /// (DOF, weight) pairs; unlisted DOFs weigh 1.
    pub dof_weights: Vec<(Dof, f64)>,
}

/// Checked weights, resolved to the outputs and DOFs of one effectiveness matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// w per output (the diagonal of W), in output order, as stated.
    pub(crate) effort: Vec<f64>,
    /// √w per output (the diagonal of W_u = W^(1/2)), in output order.
    pub(crate) effort_sqrt: Vec<f64>,
    /// w_v per DOF (the diagonal of W_v), canonical order.
    pub(crate) dof: Vec<f64>,
}

impl Weights {
    /// Every weight 1: the plain pseudo-inverse of eq. 6.4 in docs/method.md.
    pub fn uniform(effectiveness: &Effectiveness) -> Self {
        Self {
            effort: vec![1.0; effectiveness.outputs.len()],
            effort_sqrt: vec![1.0; effectiveness.outputs.len()],
            dof: vec![1.0; effectiveness.dofs.len()],
        }
    }

    /// Checks `spec` against the effectors and DOFs of `effectiveness`. Faults are located
    /// at `options/effector_weights/NAME` and `options/dof_weights/DOF`: each weight must lie
    /// in [`WEIGHT_RANGE`], name an effector with commands (a gimbal, throttle or surface)
    /// or a requested DOF, and appear once.
    pub fn new(effectiveness: &Effectiveness, spec: &WeightsSpec) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let options = FieldPath::root().key("options");
        let mut weights = Self::uniform(effectiveness);
        let mut seen_effectors: Vec<&str> = Vec::new();
        for (name, weight) in &spec.effector_weights {
            let at = options.clone().key("effector_weights").key(name.clone());
            if seen_effectors.contains(&name.as_str()) {
                faults.push(at, "is listed twice");
                continue;
            }
            seen_effectors.push(name);
            let outputs: Vec<usize> = effectiveness
                .outputs
                .iter()
                .enumerate()
                .filter(|(_, output)| *output.effector_name == **name)
                .map(|(index, _)| index)
                .collect();
            if outputs.is_empty() {
                faults.push(
                    at,
                    format!("`{name}` is no effector with commands (gimbal, throttle or surface) of this vehicle"),
                );
                continue;
            }
            if check_weight(&mut faults, at, *weight) {
                for index in outputs {
                    weights.effort[index] = *weight;
                    weights.effort_sqrt[index] = weight.sqrt();
                }
            }
        }
        check_dof_weights(
            &mut faults,
            &options,
            effectiveness.dofs,
            &spec.dof_weights,
            &mut weights.dof,
        );
        faults.finish(|| weights)
    }

    /// The weight w of each output (the diagonal of W), in output order, as stated.
    pub fn effector_weights(&self) -> &[f64] {
        &self.effort
    }

    /// The weight of each DOF (the diagonal of W_v), canonical order.
    pub fn dof_weights(&self) -> &[f64] {
        &self.dof
    }
}

fn check_dof_weights(
    faults: &mut Faults,
    options: &FieldPath,
    dofs: DofSet,
    listed: &[(Dof, f64)],
    resolved: &mut [f64],
) {
    let mut seen: Vec<Dof> = Vec::new();
    for (dof, weight) in listed {
        let at = options.clone().key("dof_weights").key(dof.name());
        if seen.contains(dof) {
            faults.push(at, "is listed twice");
            continue;
        }
        seen.push(*dof);
        match dofs.position(*dof) {
            None => faults.push(
                at,
                format!("`{}` is not among the requested dofs", dof.name()),
            ),
            Some(position) => {
                if check_weight(faults, at, *weight) {
                    resolved[position] = *weight;
                }
            }
        }
    }
}

fn check_weight(faults: &mut Faults, at: FieldPath, weight: f64) -> bool {
    let (low, high) = WEIGHT_RANGE;
    if !faults.finite(|| at.clone(), weight) {
        return false;
    }
    if (low..=high).contains(&weight) {
        true
    } else {
        faults.push(at, format!("must be in [{low:e}, {high:e}], got {weight}"));
        false
    }
}
