//! The named tolerances and bounds of constrained allocation, in one place beside the
//! domain's own [`crate::tolerances`] (whose [`SATURATION_SLACK`] and
//! [`default_rank_tolerance`] are reused here).
//!
//! [`SATURATION_SLACK`]: crate::tolerances::SATURATION_SLACK
//! [`default_rank_tolerance`]: crate::tolerances::default_rank_tolerance

/// A demand counts as attainable when the largest multiple λ of it that admissible commands
/// reach (the direct-allocation linear program) is at least `1 − this`: λ·d then lies within
/// this·‖d‖ of d, the same relative miss as [`ATTAINED_RELATIVE_ERROR`]. It covers the linear
/// program's own feasibility tolerance (about 1e-7 on scaled rows) with a margin.
pub const ATTAINABLE_SCALE_SLACK: f64 = 1e-5;

/// A method's answer proves its demand attainable, without a linear program, when its
/// relative demand error ‖A·u − d‖₂ / ‖d‖₂ is at most this. It admits weighted least
/// squares' Tikhonov bias (1/γ = 1e-6 relative with every output free, a few times that
/// once some saturate), so that a met demand never pays for the linear program.
pub const ATTAINED_RELATIVE_ERROR: f64 = 1e-5;

/// Default weight γ of the demand error against the effector effort in weighted least
/// squares (Härkegård 2002 uses 1e6). Here γ is dimensionless (see [`super::wls`]).
pub const DEFAULT_WLS_GAMMA: f64 = 1e6;

/// Accepted range of γ: below 1 effort is not dominated by demand error; above 1e12 the
/// stacked least-squares matrix √γ·W_v·A over W_u spans more than the 16 digits of an f64.
pub const WLS_GAMMA_RANGE: (f64, f64) = (1.0, 1e12);

/// Default most active-set iterations of weighted least squares. Each iteration adds or
/// drops one bound, so 100 covers every vehicle up to 50 outputs from a cold start.
pub const DEFAULT_WLS_MAX_ITERATIONS: usize = 100;

/// Largest accepted iteration limit of weighted least squares.
pub const MAX_WLS_ITERATIONS: usize = 10_000;

/// A Lagrange multiplier of an active bound counts as negative (so the bound is dropped)
/// only below `−this · ‖b‖₂ · max column norm of the stacked matrix`, the scale of A_lsᵀ·b;
/// the slack keeps rounding from cycling a bound in and out.
pub const WLS_MULTIPLIER_RELATIVE: f64 = 1e-12;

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
