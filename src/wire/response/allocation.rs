//! The result documents of constrained allocation (`POST /v1/allocate`) and of the failure
//! what-if (`POST /v1/mixing/failures`).
//!
//! Conventions: a per-DOF scalar (one number per DOF) is an object keyed by DOF name; a
//! vector that follows the result's `dofs` (a demand, what was achieved, the error) is an
//! array in that order; a vector over the outputs is an array in the order of `outputs`.

use super::mixing::{
    OutputDocument, PerDof, ReconfigurationDocument, per_dof, per_dof_numbers,
    per_dof_numbers_or_null, per_dof_numbers_or_nulls, per_dof_ratios_or_null, stated,
};
use mixlogic_core::allocation::attainable::AxisAuthority;
use mixlogic_core::allocation::problem::{AllocationReport, Attainable};
use mixlogic_core::allocation::what_if::{FailureCase, FailureWhatIf};
use mixlogic_core::allocation::{Allocation, Side};
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::mixing::Mixing;
use serde::Serialize;
use utoipa::ToSchema;

/// `POST /v1/allocate`: one allocation per demand and the attainable set.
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
    /// The attainable set of the free effectors within their position limits; absent with
    /// `options.check_attainability: false`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attainable_set: Option<AttainableSetDocument>,
    /// The failures' held positions, disturbance and cancelling offset, and the weights;
    /// absent when the request gave neither failures (but for engines that are off, which
    /// `outputs` marks) nor weights other than 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reconfiguration: Option<ReconfigurationDocument>,
}

/// A free output at a bound of its box.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SaturatedOutputDocument {
    /// The output's label.
    pub output: String,
    /// `min` or `max`: which bound it sits at.
    pub limit: &'static str,
    /// True when that bound is a rate bound (previous ± rate·dt), not a position limit.
    pub rate_limited: bool,
}

/// The allocation of one demand.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AllocationDocument {
    /// The demand, in the order of `dofs`, in each DOF's acceleration unit.
    pub demand: Vec<f64>,
    /// The commands per output, rad or fraction, each within its limits (and rate bounds);
    /// a failed output at its held position.
    pub commands: Vec<f64>,
    /// The commands normalized, command / max(|min|, max), each in [−1, 1].
    pub normalized: Vec<f64>,
    /// A·u: the accelerations the commands achieve, in the order of `dofs` (a stuck
    /// effector's disturbance included).
    pub achieved: Vec<f64>,
    /// achieved − demand, in the order of `dofs`, in each DOF's unit: how far from the
    /// demand the answer is, axis by axis.
    pub error: Vec<f64>,
    /// ‖error‖₂ / ‖demand‖₂, a summary that mixes the DOFs' units (never the verdict); null
    /// for a zero demand.
    pub relative_error: Option<f64>,
    /// The free outputs at a bound of their box.
    pub saturated: Vec<SaturatedOutputDocument>,
    /// Iterations of the method: pseudo-inverse solves, active-set iterations (`wls`) or
    /// linear programs (`direct`).
    pub iterations: usize,
    /// Whether the answer is the method's optimum; false only when `wls` stopped at its
    /// iteration limit before its optimality conditions held (the commands are then its
    /// last admissible iterate).
    pub converged: bool,
    /// `wls` only: the largest violation of its optimality (KKT) conditions, each relative
    /// to the size of the terms its gradient entry sums; about 1e-14 (64 ε) on
    /// well-conditioned problems, at most 1e-8 when converged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kkt_residual: Option<f64>,
    /// The attainability verdict, the same for every method: whether some admissible
    /// command (within this demand's limits and rate bounds) achieves the demand, decided by
    /// `demand_scale` ≥ 1 − 1e-7. Null with `options.check_attainability: false` (except
    /// for `direct`).
    pub demand_attainable: Option<bool>,
    /// λ*: the largest multiple of the demand's direction that admissible commands reach
    /// (a linear program; the direction from the accelerations of the previous commands
    /// under rate limits), dimensionless, the same in any unit system; null when the
    /// direction is zero (reached by doing nothing) or not computed.
    pub demand_scale: Option<f64>,
}

/// The size of the attainable set, for 2 or 3 DOFs.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AttainableSizeDocument {
    /// Area (2 DOFs) or volume (3 DOFs) of the attainable set, in the product of the DOFs'
    /// units.
    pub attainable_area_or_volume: f64,
    /// Area or volume of the demands the pseudo-inverse serves unsaturated.
    pub pseudo_inverse_area_or_volume: f64,
    /// pseudo_inverse_area_or_volume / attainable_area_or_volume, in [0, 1].
    pub share: f64,
}

/// The attainable set of the free effectors: per DOF axis (both ways) how far admissible
/// commands reach and how far Kmix reaches unsaturated.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AttainableSetDocument {
    /// Per DOF, the largest positive acceleration along the axis that admissible commands
    /// reach while the other DOFs stay zero (a linear program), in the DOF's unit.
    #[schema(schema_with = per_dof_numbers)]
    pub maximum_positive: PerDof<f64>,
    /// Per DOF, the largest magnitude of a negative acceleration along the axis; equal to
    /// `maximum_positive` for symmetric limits.
    #[schema(schema_with = per_dof_numbers)]
    pub maximum_negative: PerDof<f64>,
    /// Per DOF, the largest positive demand along the axis that Kmix serves before its
    /// first command reaches a limit.
    #[schema(schema_with = per_dof_numbers)]
    pub linear_limit_positive: PerDof<f64>,
    /// Per DOF, the same for a negative demand (its magnitude).
    #[schema(schema_with = per_dof_numbers)]
    pub linear_limit_negative: PerDof<f64>,
    /// Per DOF, maximum_positive / linear_limit_positive, ≥ 1: how much of the real
    /// authority Kmix leaves unused (null where the linear limit is 0).
    #[schema(schema_with = per_dof_numbers_or_nulls)]
    pub ratio_positive: PerDof<Option<f64>>,
    /// Per DOF, maximum_negative / linear_limit_negative (null where the linear limit is 0).
    #[schema(schema_with = per_dof_numbers_or_nulls)]
    pub ratio_negative: PerDof<Option<f64>>,
    /// For 2 or 3 DOFs, the area or volume of the attainable set and the pseudo-inverse's
    /// share of it; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<AttainableSizeDocument>,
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
                .map(|saturated| SaturatedOutputDocument {
                    output: outputs[saturated.output].label().to_string(),
                    limit: match saturated.side {
                        Side::Lower => "min",
                        Side::Upper => "max",
                    },
                    rate_limited: saturated.rate_bound,
                })
                .collect(),
            iterations: allocation.iterations,
            converged: allocation.converged,
            kkt_residual: allocation.kkt_residual,
            demand_attainable: allocation.attainable,
            demand_scale: allocation.demand_scale.filter(|scale| scale.is_finite()),
        }
    }
}

/// `value` when finite, else null.
fn finite(value: f64) -> Option<f64> {
    value.is_finite().then_some(value)
}

impl AttainableSetDocument {
    fn new(dofs: DofSet, attainable: &Attainable) -> Self {
        let axes = &attainable.axes;
        let each = |value: fn(&AxisAuthority) -> f64| per_dof(dofs, axes.iter().map(value));
        let each_finite =
            |value: fn(&AxisAuthority) -> f64| per_dof(dofs, axes.iter().map(|a| finite(value(a))));
        Self {
            maximum_positive: each(|axis| axis.attainable_positive),
            maximum_negative: each(|axis| axis.attainable_negative),
            linear_limit_positive: each(|axis| axis.linear_limit_positive),
            linear_limit_negative: each(|axis| axis.linear_limit_negative),
            ratio_positive: each_finite(AxisAuthority::ratio_positive),
            ratio_negative: each_finite(AxisAuthority::ratio_negative),
            size: attainable
                .volume
                .as_ref()
                .map(|volume| AttainableSizeDocument {
                    attainable_area_or_volume: volume.attainable_set,
                    pseudo_inverse_area_or_volume: volume.pseudo_inverse,
                    share: volume.share,
                }),
        }
    }
}

impl AllocateResponse {
    /// The document of `report`, with the reconfiguration section when the request stated
    /// failures or weights (an engine off is said by `outputs`, as in a mixing result).
    pub fn new(report: &AllocationReport) -> Self {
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
            outputs: OutputDocument::all(&mixing, Some(reconfiguration), &report.off),
            results: report
                .allocations
                .iter()
                .map(|allocation| AllocationDocument::new(&mixing, allocation))
                .collect(),
            attainable_set: report
                .attainable
                .as_ref()
                .map(|attainable| AttainableSetDocument::new(mixing.dofs(), attainable)),
            reconfiguration: stated(
                reconfiguration,
                allocator.weights(),
                &mixing.effectiveness,
                &report.off,
            )
            .then(|| {
                ReconfigurationDocument::new(
                    &mixing,
                    reconfiguration,
                    allocator.weights(),
                    &report.off,
                )
            }),
        }
    }
}

/// `POST /v1/mixing/failures`: every failure case, worst first.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FailureWhatIfResponse {
    /// The controlled directions in canonical order.
    pub dofs: Vec<&'static str>,
    /// Per DOF, the intact vehicle's largest positive demand before the first saturation,
    /// in the DOF's acceleration unit.
    #[schema(schema_with = per_dof_numbers)]
    pub intact_max_demand: PerDof<f64>,
    /// Per DOF, the same for a negative demand (its magnitude); present only when some
    /// output's limits are not symmetric (else it equals `intact_max_demand`), as are the
    /// cases' negative members.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = per_dof_numbers)]
    pub intact_max_demand_negative: Option<PerDof<f64>>,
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
    /// Per DOF, the largest positive demand along that axis Kmix serves before the first
    /// saturation after the failure, in the DOF's acceleration unit; null when rank
    /// deficient.
    #[schema(schema_with = per_dof_numbers_or_null)]
    pub max_demand: Option<PerDof<f64>>,
    /// Per DOF, the same for a negative demand; null when rank deficient; absent when
    /// every limit is symmetric.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = per_dof_numbers_or_null)]
    pub max_demand_negative: Option<Option<PerDof<f64>>>,
    /// Per DOF, max_demand over the intact vehicle's; null when rank deficient.
    #[schema(schema_with = per_dof_ratios_or_null)]
    pub max_demand_ratio: Option<PerDof<Option<f64>>>,
    /// Per DOF, max_demand_negative over the intact vehicle's; null when rank deficient;
    /// absent when every limit is symmetric.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = per_dof_ratios_or_null)]
    pub max_demand_negative_ratio: Option<Option<PerDof<Option<f64>>>>,
    /// The smallest ratio over every DOF and both signs that has one (1 when none has); 0
    /// when rank deficient.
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
            intact_max_demand: per_dof(dofs, what_if.intact_max_demand.iter().copied()),
            intact_max_demand_negative: (!what_if.symmetric_limits)
                .then(|| per_dof(dofs, what_if.intact_max_demand_negative.iter().copied())),
            cases: what_if
                .cases
                .iter()
                .map(|case| FailureCaseDocument::new(dofs, case, what_if.symmetric_limits))
                .collect(),
        }
    }
}

impl FailureCaseDocument {
    fn new(dofs: DofSet, case: &FailureCase, symmetric_limits: bool) -> Self {
        let each = |values: &Option<Vec<f64>>| {
            values
                .as_ref()
                .map(|values| per_dof(dofs, values.iter().copied()))
        };
        let each_ratio = |values: &Option<Vec<Option<f64>>>| {
            values
                .as_ref()
                .map(|values| per_dof(dofs, values.iter().copied()))
        };
        Self {
            effectors: case.effectors.clone(),
            rank: case.rank,
            condition_number: case.condition_number,
            max_demand: each(&case.max_demand),
            max_demand_negative: (!symmetric_limits).then(|| each(&case.max_demand_negative)),
            max_demand_ratio: each_ratio(&case.max_demand_ratio),
            max_demand_negative_ratio: (!symmetric_limits)
                .then(|| each_ratio(&case.max_demand_negative_ratio)),
            worst_ratio: case.worst_ratio,
            unreachable: case.unreachable_described.clone(),
        }
    }
}
