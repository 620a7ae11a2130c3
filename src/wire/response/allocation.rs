//! The result documents of constrained allocation (`POST /v1/allocate`) and of the failure
//! what-if (`POST /v1/mixing/failures`).

use super::mixing::{OutputDocument, ReconfigurationDocument};
use mixlogic_core::allocation::Allocation;
use mixlogic_core::allocation::problem::{AllocationReport, Attainable};
use mixlogic_core::allocation::what_if::{FailureCase, FailureWhatIf};
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::mixing::Mixing;
use serde::Serialize;
use utoipa::ToSchema;

/// `POST /v1/allocate`: one allocation per demand and the attainable accelerations.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AllocateResponse {
    /// The method used: `pseudo_inverse`, `redistributed`, `wls` or `direct`.
    pub method: &'static str,
    /// The controlled directions in canonical order (roll, pitch, yaw, ax, ay, az): the
    /// order of every `demand`, `achieved` and `error`.
    pub dofs: Vec<&'static str>,
    /// One per command, in the order of every `commands` and `normalized`; failed ones
    /// marked.
    pub outputs: Vec<OutputDocument>,
    /// One allocation per demand, in request order.
    pub results: Vec<AllocationDocument>,
    /// The attainable accelerations of the free effectors; absent with
    /// `options.attainable: false`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attainable: Option<AttainableDocument>,
    /// The failures' held positions, disturbance and cancelling offset, and the weights;
    /// absent when the request gave neither failures nor weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reconfiguration: Option<ReconfigurationDocument>,
}

/// The allocation of one demand.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AllocationDocument {
    /// The demand, in the order of `dofs`, in each DOF's acceleration unit.
    pub demand: Vec<f64>,
    /// The commands per output, rad or fraction, each within its limit (a failed output at
    /// its held position).
    pub commands: Vec<f64>,
    /// The commands as shares of their limits, each in [−1, 1].
    pub normalized: Vec<f64>,
    /// A·u: the accelerations the commands achieve, in the order of `dofs` (a stuck
    /// effector's disturbance included).
    pub achieved: Vec<f64>,
    /// achieved − demand, in the order of `dofs`.
    pub error: Vec<f64>,
    /// ‖error‖₂ / ‖demand‖₂, dimensionless; null for a zero demand.
    pub relative_error: Option<f64>,
    /// Labels of the free outputs at a limit.
    pub saturated: Vec<String>,
    /// Iterations of the method: pseudo-inverse solves, active-set iterations (`wls`) or
    /// linear programs (`direct`).
    pub iterations: usize,
    /// False only when `wls` stopped at its iteration limit; the commands are then its last
    /// admissible iterate.
    pub converged: bool,
    /// Whether some admissible command achieves the demand; null when the method missed it
    /// and `options.attainable` is false.
    pub attainable: Option<bool>,
    /// `direct` only: the largest multiple of the demand (less a stuck effector's
    /// disturbance) that the free effectors reach, dimensionless.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub demand_scale: Option<f64>,
}

/// The authority along one DOF axis.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AxisAuthorityDocument {
    /// The DOF.
    pub dof: &'static str,
    /// The largest acceleration along the axis that admissible commands reach while the
    /// other DOFs stay zero (a linear program), in the DOF's acceleration unit.
    pub attainable: f64,
    /// The largest demand along the axis that Kmix serves before its first command
    /// saturates, in the DOF's acceleration unit.
    pub linear_limit: f64,
    /// attainable / linear_limit, ≥ 1: how much of the real authority Kmix leaves unused.
    pub ratio: f64,
}

/// The size of the attainable set, for 2 or 3 DOFs.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AttainableVolumeDocument {
    /// Area (2 DOFs) or volume (3 DOFs) of the attainable set, in the product of the DOFs'
    /// units.
    pub attainable: f64,
    /// Area or volume of the demands the pseudo-inverse serves unsaturated.
    pub pseudo_inverse: f64,
    /// pseudo_inverse / attainable, in (0, 1].
    pub share: f64,
}

/// The attainable accelerations.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AttainableDocument {
    /// Per DOF, in the order of `dofs`.
    pub axes: Vec<AxisAuthorityDocument>,
    /// For 2 or 3 DOFs, the area or volume of the attainable set and the pseudo-inverse's
    /// share of it; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume: Option<AttainableVolumeDocument>,
}

impl AllocationDocument {
    /// The document of `allocation`, naming outputs by `mixing`'s labels.
    fn new(mixing: &Mixing, allocation: &Allocation) -> Self {
        let outputs = &mixing.effectiveness.outputs;
        Self {
            demand: allocation.demand.clone(),
            commands: allocation.commands.clone(),
            normalized: allocation.normalized.clone(),
            achieved: allocation.achieved.clone(),
            error: allocation.error.clone(),
            relative_error: allocation.relative_error,
            saturated: allocation
                .saturated
                .iter()
                .map(|&i| outputs[i].label().to_string())
                .collect(),
            iterations: allocation.iterations,
            converged: allocation.converged,
            attainable: allocation.attainable,
            demand_scale: allocation.demand_scale,
        }
    }
}

impl AttainableDocument {
    fn new(attainable: &Attainable) -> Self {
        Self {
            axes: attainable
                .axes
                .iter()
                .map(|axis| AxisAuthorityDocument {
                    dof: axis.dof.name(),
                    attainable: axis.attainable,
                    linear_limit: axis.linear_limit,
                    ratio: axis.ratio,
                })
                .collect(),
            volume: attainable
                .volume
                .as_ref()
                .map(|volume| AttainableVolumeDocument {
                    attainable: volume.attainable,
                    pseudo_inverse: volume.pseudo_inverse,
                    share: volume.share,
                }),
        }
    }
}

impl AllocateResponse {
    /// The document of `report`; `reconfigured` says whether the request gave failures or
    /// weights (and so gets the reconfiguration section).
    pub fn new(report: &AllocationReport, reconfigured: bool) -> Self {
        let allocator = &report.allocator;
        let reconfiguration = allocator.reconfiguration();
        // The reconfigured pseudo-inverse as a mixing, for the output and label documents.
        let mixing = Mixing {
            effectiveness: allocator.effectiveness().clone(),
            normalized: reconfiguration.normalized.clone(),
            matrix: reconfiguration.matrix.clone(),
            diagnostics: reconfiguration.diagnostics.clone(),
        };
        Self {
            method: report.method.name(),
            dofs: mixing.dofs().iter().map(Dof::name).collect(),
            outputs: OutputDocument::all(&mixing, Some(reconfiguration), &[]),
            results: report
                .allocations
                .iter()
                .map(|allocation| AllocationDocument::new(&mixing, allocation))
                .collect(),
            attainable: report.attainable.as_ref().map(AttainableDocument::new),
            reconfiguration: reconfigured.then(|| {
                ReconfigurationDocument::new(&mixing, reconfiguration, allocator.weights(), &[])
            }),
        }
    }
}

/// `POST /v1/mixing/failures`: every failure case, worst first.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FailureWhatIfResponse {
    /// The controlled directions in canonical order: the order of every per-DOF list.
    pub dofs: Vec<&'static str>,
    /// Per DOF, the intact vehicle's largest demand before the first saturation, in the
    /// DOF's acceleration unit.
    pub intact_max_demand: Vec<f64>,
    /// One case per failed effector (and per pair with `pairs`), worst first: lowest rank,
    /// then lowest worst ratio, then highest condition number.
    pub cases: Vec<FailureCaseDocument>,
}

/// What one failure does to the pseudo-inverse.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FailureCaseDocument {
    /// The failed effectors' names (one, or two for a pair), switched off.
    pub effectors: Vec<String>,
    /// Rank of the effectiveness on the effectors left.
    pub rank: usize,
    /// σmax/σmin on the effectors left (scaled by the effector weights); null when
    /// infinite.
    pub condition_number: Option<f64>,
    /// Per DOF, the largest demand along that axis Kmix serves before the first saturation
    /// after the failure, in the DOF's acceleration unit; null when rank deficient.
    pub max_demand: Option<Vec<f64>>,
    /// Per DOF, max_demand over the intact vehicle's; null when rank deficient.
    pub max_demand_ratio: Option<Vec<f64>>,
    /// The smallest of `max_demand_ratio`; 0 when rank deficient.
    pub worst_ratio: f64,
    /// The directions no effector left reaches, in DOF terms (`roll`, `0.71 roll - 0.71
    /// yaw`); empty at full rank.
    pub unreachable: Vec<String>,
}

impl FailureWhatIfResponse {
    /// The document of `what_if` over `dofs`.
    pub fn new(dofs: DofSet, what_if: &FailureWhatIf) -> Self {
        Self {
            dofs: dofs.iter().map(Dof::name).collect(),
            intact_max_demand: what_if.intact_max_demand.clone(),
            cases: what_if.cases.iter().map(FailureCaseDocument::new).collect(),
        }
    }
}

impl FailureCaseDocument {
    fn new(case: &FailureCase) -> Self {
        Self {
            effectors: case.effectors.clone(),
            rank: case.rank,
            condition_number: case.condition_number,
            max_demand: case.max_demand.clone(),
            max_demand_ratio: case.max_demand_ratio.clone(),
            worst_ratio: case.worst_ratio,
            unreachable: case.unreachable_described.clone(),
        }
    }
}
