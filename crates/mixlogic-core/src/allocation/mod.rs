//! Constrained control allocation beyond the linear Kmix of eq. 6.4 in docs/method.md: allocation
//! inside every effector limit, attainable accelerations, effector failures and weights.
//!
//! Everything works in normalized commands u (u_i = δ_i/δ_i,scale, the input of eq. 6.3 in
//! docs/method.md, δscale = max(|δmin|, |δmax|)), so that the limits are a box inside [−1, 1]ⁿ
//! ([`limits`]: position limits, tightened by rate limits) and A is the normalized effectiveness of
//! [`crate::effectiveness`]; physical commands δ_i = u_i·δ_i,scale (rad or fraction) are reported
//! beside them.
//!
//! The flow: check the request's [`failures::FailureSpec`]s and [`weights::WeightsSpec`]
//! against an [`Effectiveness`](crate::effectiveness::Effectiveness), prepare an
//! [`Allocator`] (which reconfigures Kn on the effectors left and fails with
//! [`MixingError::RankDeficient`](crate::mixing::MixingError) when they no longer
//! span the DOFs), then allocate demands by a [`Method`], ask for the [`attainable`]
//! accelerations, or enumerate failures with [`what_if::failure_what_if`].

pub mod allocator;
pub mod attainable;
pub mod direct;
pub mod failures;
pub mod limits;
mod linear_algebra;
pub mod linear_program;
pub mod problem;
pub mod pseudo_inverse;
pub mod redistributed;
pub mod tolerances;
pub mod weights;
pub mod what_if;
pub mod wls;

pub use allocator::{Allocation, Allocator, Reconfiguration, SaturatedOutput, Side};
pub use limits::{CommandLimits, Setting};

use crate::input_error::{Faults, FieldPath, InputErrors};
use crate::mixing::MixingOptions;
use tolerances::{
    DEFAULT_WLS_GAMMA, DEFAULT_WLS_MAX_ITERATIONS, MAX_WLS_ITERATIONS, WLS_GAMMA_AS_GIVEN_RANGE,
    WLS_GAMMA_RANGE,
};

/// How a demand is turned into commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Kn·d, then every command clipped to its limit: the linear Kmix of eq. 6.4 in docs/method.md
    /// (the baseline).
    PseudoInverse,
    /// The redistributed pseudo-inverse: effectors past a bound are fixed at it and the rest
    /// of the demand is re-solved with the others, until no command passes a bound. Meets
    /// what the pseudo-inverse meets and often more, but can stop short of an attainable
    /// demand (see [`redistributed`]).
    Redistributed,
    /// Weighted least squares with box constraints by an active-set method (Härkegård 2002).
    Wls,
    /// Direction-preserving direct allocation (Durham): the largest multiple of the demand
    /// that admissible commands reach, the demand itself when it is attainable.
    Direct,
}

impl Method {
    /// All four, in the order above.
    pub const ALL: [Method; 4] = [
        Method::PseudoInverse,
        Method::Redistributed,
        Method::Wls,
        Method::Direct,
    ];

    /// The contract name (`pseudo_inverse`, `redistributed`, `wls`, `direct`).
    pub fn name(self) -> &'static str {
        match self {
            Method::PseudoInverse => "pseudo_inverse",
            Method::Redistributed => "redistributed",
            Method::Wls => "wls",
            Method::Direct => "direct",
        }
    }
}

/// How the γ of a request becomes the γ' weighted least squares uses (see [`wls`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum GammaScaling {
    /// γ' = γ / (min_j w_v,j · σ_min(A_F·W_u⁻¹))²: γ is a pure number, and on an attainable
    /// demand the answer differs from the weighted pseudo-inverse's by a relative bias of at
    /// most 1/γ whatever the vehicle's units.
    #[default]
    Dimensionless,
    /// γ' = γ: QCAT's `wls_alloc` objective exactly, with A the normalized effectiveness.
    AsGiven,
}

impl GammaScaling {
    /// The contract name (`dimensionless`, `as_given`).
    pub fn name(self) -> &'static str {
        match self {
            GammaScaling::Dimensionless => "dimensionless",
            GammaScaling::AsGiven => "as_given",
        }
    }
}

/// Numerical settings of allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllocationOptions {
    /// Rank decisions and the condition warning of the (reconfigured) pseudo-inverse.
    pub mixing: MixingOptions,
    /// γ of weighted least squares (see [`wls`]).
    pub wls_gamma: f64,
    /// How γ is scaled into the solver's γ'.
    pub wls_gamma_scaling: GammaScaling,
    /// Most active-set iterations of weighted least squares.
    pub wls_max_iterations: usize,
    /// Whether every allocation runs the linear program that decides whether its demand is
    /// attainable (the verdict and λ*); when false, allocations other than `direct` report
    /// `attainable: None`.
    pub check_attainability: bool,
}

impl Default for AllocationOptions {
    fn default() -> Self {
        Self {
            mixing: MixingOptions::default(),
            wls_gamma: DEFAULT_WLS_GAMMA,
            wls_gamma_scaling: GammaScaling::Dimensionless,
            wls_max_iterations: DEFAULT_WLS_MAX_ITERATIONS,
            check_attainability: true,
        }
    }
}

impl AllocationOptions {
    /// Checks the allocation settings of a request (`None`: the default); faults are located
    /// at `options/wls_gamma` and `options/wls_max_iterations`.
    pub fn new(
        mixing: MixingOptions,
        wls_gamma: Option<f64>,
        wls_gamma_scaling: Option<GammaScaling>,
        wls_max_iterations: Option<u64>,
        check_attainability: Option<bool>,
    ) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let at = FieldPath::root().key("options");
        let mut options = Self {
            mixing,
            wls_gamma_scaling: wls_gamma_scaling.unwrap_or_default(),
            check_attainability: check_attainability.unwrap_or(true),
            ..Self::default()
        };
        if let Some(gamma) = wls_gamma
            && faults.finite(|| at.clone().key("wls_gamma"), gamma)
        {
            let (low, high) = match options.wls_gamma_scaling {
                GammaScaling::Dimensionless => WLS_GAMMA_RANGE,
                GammaScaling::AsGiven => WLS_GAMMA_AS_GIVEN_RANGE,
            };
            if (low..=high).contains(&gamma) {
                options.wls_gamma = gamma;
            } else {
                faults.push(
                    at.clone().key("wls_gamma"),
                    format!(
                        "must be in [{low:e}, {high:e}] with `wls_gamma_scaling: {}`, got {gamma}",
                        options.wls_gamma_scaling.name()
                    ),
                );
            }
        }
        if let Some(iterations) = wls_max_iterations {
            match usize::try_from(iterations) {
                Ok(count) if (1..=MAX_WLS_ITERATIONS).contains(&count) => {
                    options.wls_max_iterations = count;
                }
                _ => faults.push(
                    at.key("wls_max_iterations"),
                    format!("must be in [1, {MAX_WLS_ITERATIONS}], got {iterations}"),
                ),
            }
        }
        faults.finish(|| options)
    }
}

/// Why an allocation could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AllocationError {
    /// The demand does not have one value per DOF.
    #[error("the demand has {actual} values; it has one per DOF ({expected})")]
    DemandLength { expected: usize, actual: usize },
    /// A demand value is NaN or infinite (its index, canonical DOF order).
    #[error("demand value {index} is not a finite number")]
    NonFiniteDemand { index: usize },
    /// A warm start or preferred command does not have one finite value per output, or
    /// one active bound per output.
    #[error("the {what} must have one finite value per output, each within its bounds")]
    BadStart { what: &'static str },
    /// A singular value decomposition did not converge.
    #[error("the singular value decomposition did not converge")]
    NoConvergence,
    /// The linear-program solver failed; its message.
    #[error("the linear program failed: {0}")]
    LinearProgram(String),
    /// A method's command left its box by more than [`tolerances::BOUND_TOLERANCE`]: a
    /// fault of the method, never clipped away.
    #[error(
        "`{}` commanded output {output} to {value} (normalized), outside its bounds [{lower}, {upper}]",
        method.name()
    )]
    OutsideLimits {
        method: Method,
        /// The output (index into the effectiveness outputs).
        output: usize,
        /// The normalized command, and the bounds it left.
        value: f64,
        lower: f64,
        upper: f64,
    },
}
