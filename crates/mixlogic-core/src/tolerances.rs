//! Every numerical tolerance and input bound of the domain, in one place.

/// Largest magnitude accepted for any input number (mass, thrust, lengths, inertia,
/// coefficients). Values beyond it are not physical in any consistent unit system and would
/// push the products of eq. 2.1 to 6.3 in docs/method.md towards overflow.
pub const MAX_ABS_INPUT: f64 = 1e15;

/// Smallest accepted value of a positive input (mass, moments of inertia, reference area, chord,
/// span): with every other input within [`MAX_ABS_INPUT`], no acceleration of eq. 6.3 in
/// docs/method.md can overflow. A subnormal mass made the accelerations infinite and the SVD fail.
pub const MIN_POSITIVE_INPUT: f64 = 1.0 / MAX_ABS_INPUT;

/// Largest accepted magnitude of an engine's fixed mounting angle ΔE or ΔZ, in degrees.
pub const MAX_MOUNTING_ANGLE_DEG: f64 = 360.0;

/// Gimbal and surface deflection limits lie in (0, this) degrees, both ends open: a limit of
/// 90° or more would turn the thrust or the surface past its perpendicular.
pub const MAX_DEFLECTION_DEG: f64 = 90.0;

/// A throttle's authority, the thrust's variation as a fraction of nominal, lies in
/// (0, this].
pub const MAX_THROTTLE_FRACTION: f64 = 1.0;

/// A throttle's lower bound, the thrust's variation as a fraction of nominal, lies in
/// [this, 0]: at −1 the engine may throttle down to no thrust, and nominal thrust (0, the
/// point eq. 6.4 in docs/method.md linearizes about) stays admissible.
pub const MIN_THROTTLE_FRACTION: f64 = -1.0;

/// The relative rank tolerance of a request lies in (0, this), both ends open.
pub const MAX_RANK_TOLERANCE: f64 = 1.0;

/// A requested condition-number warning level must exceed this: no matrix is better
/// conditioned than 1.
pub const MIN_CONDITION_WARNING: f64 = 1.0;

/// Trajectory continuity: a requested dominant-gain fraction lies in (0, this].
pub const MAX_DOMINANT_GAIN_FRACTION: f64 = 1.0;

/// Most effectors (engines plus surfaces) in one vehicle.
pub const MAX_EFFECTORS: usize = 256;

/// Relative tolerance of the positive-definiteness check on the inertia matrix: every
/// Cholesky pivot must exceed this times the largest diagonal moment.
pub const INERTIA_PIVOT_RELATIVE: f64 = 1e-12;

/// Default relative rank tolerance factor: a singular value counts when it exceeds
/// `max(m, n) · ε · σmax` (the LAPACK / numpy convention), ε the f64 machine epsilon.
pub fn default_rank_tolerance(rows: usize, columns: usize) -> f64 {
    rows.max(columns) as f64 * f64::EPSILON
}

/// Default condition number above which a result carries an ill-conditioning warning.
pub const DEFAULT_CONDITION_WARNING: f64 = 1e6;

/// An output counts as saturated when its utilization |δ|/δmax exceeds `1 + this`; the
/// slack keeps an effector sitting exactly at its limit (utilization 1 up to rounding) from
/// being reported.
pub const SATURATION_SLACK: f64 = 1e-9;

/// A component of an unreachable direction smaller than this (the direction being a unit
/// vector) is left out of its description.
pub const DIRECTION_COMPONENT_SHOWN: f64 = 5e-3;

/// One-sided Jacobi SVD: columns p and q count as orthogonal once |wₚ·w_q| ≤ this ·
/// ‖wₚ‖·‖w_q‖, a few units of round-off.
pub const JACOBI_ORTHOGONALITY: f64 = 4.0 * f64::EPSILON;

/// One-sided Jacobi SVD: sweeps allowed before giving up. Convergence is quadratic; a 6 × 6
/// matrix needs well under ten.
pub const JACOBI_MAX_SWEEPS: usize = 60;

/// Trajectory continuity: default relative Frobenius change of Kmix between consecutive
/// points above which the step is flagged as a jump (the schedule may need denser points).
pub const DEFAULT_JUMP_RELATIVE_CHANGE: f64 = 0.25;

/// Trajectory continuity: default share of its column's largest gain above which an entry
/// of Kmix counts as dominant for the sign-change check.
pub const DEFAULT_DOMINANT_GAIN_FRACTION: f64 = 0.5;

/// Trajectory continuity: a row of Kmix whose norm is at least this share of the largest
/// row's is significant, and its own relative change is checked against the jump threshold.
pub const SIGNIFICANT_ROW_FRACTION: f64 = 0.1;

/// A gain of Kn, or a command, counts as 0 where only its sign matters (which limit it heads
/// for; whether an output with a limit of 0 is asked past it) when its magnitude is within
/// this many ε per output of the largest in its column of Kn (or among the commands): an
/// engine mounted at 90° leaves cos(π/2)·T ≈ 6e-17·T in A, and gains of that relative size
/// in Kn, of either sign by chance.
pub const ROUND_OFF_EPSILONS_PER_OUTPUT: f64 = 4.0;

/// Whether `value` is round-off beside `largest`, the largest magnitude among the `outputs`
/// values it is one of ([`ROUND_OFF_EPSILONS_PER_OUTPUT`]).
pub fn is_round_off(value: f64, largest: f64, outputs: usize) -> bool {
    value.abs() <= round_off_threshold(largest, outputs)
}

/// The magnitude up to which a value is round-off beside `largest` ([`is_round_off`]), for
/// a loop that tests many against one: −1 (nothing is) when `largest` is not finite.
pub fn round_off_threshold(largest: f64, outputs: usize) -> f64 {
    if largest.is_finite() {
        ROUND_OFF_EPSILONS_PER_OUTPUT * outputs as f64 * f64::EPSILON * largest
    } else {
        -1.0
    }
}

/// The least singular value of A that counts towards its rank, whatever the relative
/// tolerance: 2⁻⁹⁷⁰ (about 1e-292). Kn's entries are about 1/σ, so a smaller one would make
/// Kn (and Kmix, up to 1e15 times Kn) overflow; A is then as good as rank deficient.
pub const MIN_INVERTIBLE_SINGULAR_VALUE: f64 = f64::MIN_POSITIVE / f64::EPSILON;
