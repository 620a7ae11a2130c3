//! The named tolerances and bounds of constrained allocation, in one place beside the
//! domain's own [`crate::tolerances`] (whose [`SATURATION_SLACK`] and
//! [`default_rank_tolerance`] are reused here).
//!
//! [`SATURATION_SLACK`]: crate::tolerances::SATURATION_SLACK
//! [`default_rank_tolerance`]: crate::tolerances::default_rank_tolerance

/// The attainability verdict, one for every method: a demand counts as attainable when the
/// largest multiple λ* of its direction that admissible commands reach (the direct-allocation
/// linear program, [`super::linear_program`]) is at least `1 − this`. λ* is a pure number,
/// the same in any unit system, so the verdict does not depend on the DOFs' units. It covers
/// the linear program's own tolerances (about 1e-9 on rows scaled to 1) with a margin; a
/// demand outside the attainable set by more than this share of its length along its own
/// direction is refused.
pub const ATTAINABLE_SCALE_SLACK: f64 = 1e-7;

/// Every method's raw command is checked against its box before the answer is assembled:
/// beyond a bound by more than this (in normalized commands, a share of δscale), it is a
/// fault of the method ([`super::AllocationError::OutsideLimits`]); within it, rounding,
/// and the command is set onto the bound. Equal to [`SATURATION_SLACK`], the slack by which
/// redistribution decides that a command exceeds a bound.
///
/// [`SATURATION_SLACK`]: crate::tolerances::SATURATION_SLACK
pub const BOUND_TOLERANCE: f64 = crate::tolerances::SATURATION_SLACK;

/// Default weight γ of the demand error against the effector effort in weighted least
/// squares (Härkegård 2002 uses 1e6). By default γ is made dimensionless (see
/// [`super::wls`]).
pub const DEFAULT_WLS_GAMMA: f64 = 1e6;

/// Accepted range of γ: below 1 effort is not dominated by demand error; above 1e12 the
/// stacked least-squares matrix √γ·W_v·A over W_u spans more than the 16 digits of an f64.
pub const WLS_GAMMA_RANGE: (f64, f64) = (1.0, 1e12);

/// Accepted range of γ taken as given (QCAT's form): QCAT's γ on physical commands becomes
/// γ/c² on normalized ones (c the common Wu_i·δscale_i, up to about 1e4), so it may lie well
/// below 1; at 1e-12 the demand term is still far above rounding of the effort term's.
pub const WLS_GAMMA_AS_GIVEN_RANGE: (f64, f64) = (1e-12, 1e12);

/// Default most active-set iterations of weighted least squares. Each iteration adds or
/// drops one bound, so 100 covers every vehicle up to 50 outputs from a cold start.
pub const DEFAULT_WLS_MAX_ITERATIONS: usize = 100;

/// Largest accepted iteration limit of weighted least squares.
pub const MAX_WLS_ITERATIONS: usize = 10_000;

/// Optimality of weighted least squares (the KKT conditions of [`super::wls`]): with
/// q = A_lsᵀ·(b_ls − A_ls·u), each free output needs |q_i| ≤ τ · s_i and each output at a
/// bound a multiplier of the right sign, ∓q_i ≤ τ · s_i, where
/// s_i = ‖A_ls[:, i]‖·(‖b_ls‖ + ‖A_ls·u‖) bounds |q_i|: computing u and q_i from it rounds
/// q_i by a few ε·s_i (a normwise scale, so that an output whose column is nearly zero on
/// the DOFs with a residual is not judged by rounding noise). τ is this, 64·ε, unless the
/// free gradient cannot get that small (then see [`WLS_FLOOR_MARGIN`]). Far outside the
/// attainable set with γ' near 1e10, a multiplier that matters (an effort term of order 1)
/// is about 1e-13·s_i: well above 64·ε.
pub const WLS_KKT_RELATIVE: f64 = 64.0 * f64::EPSILON;

/// Refinement of weighted least squares: after a full step the solver steps again on the
/// same working set while each step shrinks the free gradient (relative to s_i) below this
/// share of the one before; once it does not, the gradient has reached the rounding floor
/// of this problem's conditioning.
pub const WLS_REFINEMENT_GAIN: f64 = 0.5;

/// Where the free gradient's floor g lies above [`WLS_KKT_RELATIVE`], the multipliers are
/// known no better than g, and a multiplier counts as negative only below −this·g (so that
/// rounding never cycles a bound in and out).
pub const WLS_FLOOR_MARGIN: f64 = 4.0;

/// The largest rounding floor of the free gradient (relative to s_i) at which weighted least
/// squares still reports `converged: true`; above it the iterate is reported as
/// not converged.
pub const WLS_FREE_GRADIENT_LIMIT: f64 = 1e-8;

/// Accepted range of an effector or DOF weight. A ratio of up to 1e12 between weights is
/// more than any allocation needs and keeps the scaling A·W^(−1/2) from making A
/// numerically singular.
pub const WEIGHT_RANGE: (f64, f64) = (1e-6, 1e6);

/// Entries of the simplex tableau of the linear program (rows scaled to a largest magnitude
/// of 1) at or below this magnitude count as zero: they are never pivots, in the crash basis
/// or the ratio test, so that a basis never rests on a rounding residue. A relative 1e-9 is
/// far below any physical datum.
pub const LP_COEFFICIENT_FLOOR: f64 = 1e-9;

/// A reduced cost of the linear program's simplex (objective coefficients of magnitude 1)
/// must exceed this in magnitude for its variable to enter the basis; the optimum is
/// declared when none does, so λ* is optimal to about this relative.
pub const LP_OPTIMALITY_TOLERANCE: f64 = 1e-9;

/// Two step lengths of the simplex's ratio test within this of each other tie (steps are in
/// units of the command range, of order 1), and a step of at most this is degenerate (it
/// switches pricing to Bland's anti-cycling rule).
pub const LP_RATIO_TIE: f64 = 1e-12;

/// The simplex gives up after this many pivots per variable (structural and artificial), a
/// guard against numerical breakdown: an anti-cycling simplex on these programs needs about
/// one or two per variable.
pub const LP_PIVOTS_PER_VARIABLE: usize = 50;

/// A point belongs to the pseudo-inverse's reachable polytope {d : |Kn·d|∞ ≤ 1} when every
/// |Kn_i·d| ≤ 1 + this; the same slack decides which vertices lie on a facet.
pub const POLYTOPE_VERTEX_SLACK: f64 = 1e-9;

/// Two facet planes of that polytope (unit normal n, offset h) are one when their normals
/// agree to 1 − this in cosine and their offsets to this relative: identical rows of Kn
/// (symmetric engines) must not count one facet twice.
pub const POLYTOPE_PLANE_SLACK: f64 = 1e-9;
