//! A checked allocation request and its answer: the domain entry point of constrained
//! allocation, so that callers (the HTTP service) hold no maths.

use super::attainable::{AttainableVolume, AxisAuthority};
use super::failures::Failures;
use super::weights::Weights;
use super::what_if::{FailureWhatIf, failure_what_if};
use super::{Allocation, AllocationError, AllocationOptions, Allocator, Method};
use crate::effectiveness::{Effectiveness, effectiveness};
use crate::input_error::InputErrors;
use crate::mixing::MixingError;
use crate::{Adjustments, MixingProblem, ProblemSpec};

/// An allocation request as stated, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocationSpec {
    /// The vehicle, directions, demands (in the order of `dofs` as listed), failures,
    /// weights and rank settings.
    pub problem: ProblemSpec,
    pub method: Method,
    /// γ of weighted least squares; `None`: the default.
    pub wls_gamma: Option<f64>,
    /// Most active-set iterations of weighted least squares; `None`: the default.
    pub wls_max_iterations: Option<u64>,
    /// Whether the attainable accelerations are computed (and a missed demand is checked
    /// for attainability); `None`: yes.
    pub attainable: Option<bool>,
}

/// A checked allocation request.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocationProblem {
    /// The vehicle, directions, demands (canonical order), failures and weights.
    pub problem: MixingProblem,
    pub method: Method,
    /// The allocation settings; `check_attainability` also decides whether the attainable
    /// accelerations are computed.
    pub options: AllocationOptions,
}

impl AllocationProblem {
    /// Checks `spec`; every fault of the problem and of the allocation settings is reported
    /// at once, located from the request's root.
    pub fn new(spec: AllocationSpec) -> Result<Self, InputErrors> {
        let problem = MixingProblem::new(spec.problem);
        let mixing_options = problem
            .as_ref()
            .map(|problem| problem.options)
            .unwrap_or_default();
        let options = AllocationOptions::new(
            mixing_options,
            spec.wls_gamma,
            spec.wls_max_iterations,
            spec.attainable,
        );
        match (problem, options) {
            (Ok(problem), Ok(options)) => Ok(Self {
                problem,
                method: spec.method,
                options,
            }),
            (problem, options) => Err([problem.err(), options.err()]
                .into_iter()
                .flatten()
                .flatten()
                .collect()),
        }
    }
}

/// The attainable accelerations of the free effectors.
#[derive(Debug, Clone, PartialEq)]
pub struct Attainable {
    /// Per DOF (canonical order) the attainable maximum, the linear limit and their ratio.
    pub axes: Vec<AxisAuthority>,
    /// For 2 or 3 DOFs, the area or volume of the attainable set and the pseudo-inverse's
    /// share of it.
    pub volume: Option<AttainableVolume>,
}

/// Everything computed for an allocation request.
#[derive(Debug, Clone)]
pub struct AllocationReport {
    pub method: Method,
    /// The prepared allocator: the effectiveness and the reconfigured pseudo-inverse.
    pub allocator: Allocator,
    /// One allocation per demand, in request order.
    pub allocations: Vec<Allocation>,
    /// `None` when the request opted out.
    pub attainable: Option<Attainable>,
}

/// Why an allocation request has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum AllocateError {
    /// The effectors left do not span the DOFs, or the decomposition failed.
    Mixing(MixingError),
    /// A solver failed.
    Allocation(AllocationError),
}

impl From<MixingError> for AllocateError {
    fn from(error: MixingError) -> Self {
        AllocateError::Mixing(error)
    }
}

impl From<AllocationError> for AllocateError {
    fn from(error: AllocationError) -> Self {
        AllocateError::Allocation(error)
    }
}

/// The failures and weights of `problem`: its own, or none and uniform.
fn adjustments(problem: &MixingProblem) -> (Effectiveness, Adjustments) {
    let effectiveness = effectiveness(&problem.vehicle, problem.dofs);
    let adjustments = problem.adjustments.clone().unwrap_or_else(|| Adjustments {
        failures: Failures::none(&effectiveness),
        weights: Weights::uniform(&effectiveness),
    });
    (effectiveness, adjustments)
}

/// Allocates every demand of `problem` by its method, with the attainable accelerations
/// unless it opted out.
pub fn allocate(problem: &AllocationProblem) -> Result<AllocationReport, AllocateError> {
    let (effectiveness, Adjustments { failures, weights }) = adjustments(&problem.problem);
    let allocator = Allocator::new(effectiveness, &failures, &weights, &problem.options)?;
    let allocations = problem
        .problem
        .demands
        .iter()
        .map(|demand| allocator.allocate(problem.method, demand))
        .collect::<Result<Vec<_>, _>>()?;
    let attainable = if problem.options.check_attainability {
        Some(Attainable {
            axes: allocator.attainable_maxima()?,
            volume: allocator.attainable_volume(),
        })
    } else {
        None
    };
    Ok(AllocationReport {
        method: problem.method,
        allocator,
        allocations,
        attainable,
    })
}

/// A failure what-if request as stated, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct WhatIfSpec {
    /// The vehicle, directions and weights.
    pub problem: ProblemSpec,
    /// Whether every pair of failures is enumerated too.
    pub pairs: bool,
}

/// A checked failure what-if request.
#[derive(Debug, Clone, PartialEq)]
pub struct WhatIfProblem {
    /// The vehicle, directions and weights (no demands, no failures).
    pub problem: MixingProblem,
    /// Whether every pair of failures is enumerated too.
    pub pairs: bool,
}

impl WhatIfProblem {
    /// Checks `spec`; faults are located from the request's root.
    pub fn new(spec: WhatIfSpec) -> Result<Self, InputErrors> {
        Ok(Self {
            problem: MixingProblem::new(spec.problem)?,
            pairs: spec.pairs,
        })
    }
}

/// Every single-effector failure of the vehicle (and every pair with `pairs`) under its
/// weights, worst first.
pub fn what_if(request: &WhatIfProblem) -> Result<FailureWhatIf, MixingError> {
    let problem = &request.problem;
    let (effectiveness, Adjustments { weights, .. }) = adjustments(problem);
    failure_what_if(&effectiveness, &weights, &problem.options, request.pairs)
}
