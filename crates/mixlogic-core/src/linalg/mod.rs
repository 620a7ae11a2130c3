//! The small dense linear algebra of the core, one home for each idea: the Householder
//! reflector and the scaled norm every factorization here uses, the QR of Aᵀ and the
//! pseudo-inverse it gives ([`householder`]), the one-sided Jacobi SVD of the m × m factor
//! ([`small_svd`]), and the identity residual max|A·Kn − I| of eq. 6.5 in docs/method.md.

pub mod householder;
pub mod small_svd;

use faer::Mat;

/// Below this sum of squares a norm is computed with scaling, so that squaring tiny entries
/// cannot underflow; above [`NORM_SCALING_ABOVE`] likewise for overflow.
const NORM_SCALING_BELOW: f64 = f64::MIN_POSITIVE / f64::EPSILON;
/// See [`NORM_SCALING_BELOW`].
const NORM_SCALING_ABOVE: f64 = f64::MAX * f64::EPSILON;

/// Σ xᵢ·yᵢ over the common length.
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// ‖x‖₂, scaled by the largest entry only when squaring could underflow or overflow.
pub(crate) fn norm(x: &[f64]) -> f64 {
    let sum = dot(x, x);
    if sum > NORM_SCALING_BELOW && sum < NORM_SCALING_ABOVE {
        return sum.sqrt();
    }
    let largest = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if largest == 0.0 || !largest.is_finite() {
        return largest;
    }
    // Divided, not multiplied by 1/largest: the reciprocal of a subnormal overflows.
    largest * x.iter().map(|v| (v / largest).powi(2)).sum::<f64>().sqrt()
}

/// Below this |β| (2⁻⁹⁷⁰, LAPACK's safmin/ε) a reflector is made of its column scaled up
/// by [`REFLECTOR_RESCALE`], as LAPACK's `dlarfg` does: near subnormal size, 1/(α − β)
/// overflows. A power of two, so scaling is exact.
const REFLECTOR_SAFE_MINIMUM: f64 = NORM_SCALING_BELOW;
/// 1 / [`REFLECTOR_SAFE_MINIMUM`], 2⁹⁷⁰.
const REFLECTOR_RESCALE: f64 = f64::EPSILON / f64::MIN_POSITIVE;

/// Turns `x` into (β, v₁, …) with H·x = β·e₀ for H = I − τ·v·vᵀ, v = (1, v₁, …), as LAPACK's
/// `dlarfg`; returns τ (0 when x is already a multiple of e₀, H = I).
pub(crate) fn make_reflector(x: &mut [f64]) -> f64 {
    let (head, tail) = x.split_first_mut().expect("a column has an entry");
    let mut tail_norm = norm(tail);
    if tail_norm == 0.0 {
        return 0.0;
    }
    let mut alpha = *head;
    let mut beta = -alpha.signum() * alpha.hypot(tail_norm);
    // A column this small is scaled up once (from the smallest subnormal, 2⁻¹⁰⁷⁴, to 2⁻¹⁰⁴,
    // well above the threshold) and β scaled back at the end; v and τ do not depend on
    // the scale.
    let rescaled = beta.abs() < REFLECTOR_SAFE_MINIMUM;
    if rescaled {
        for entry in tail.iter_mut() {
            *entry *= REFLECTOR_RESCALE;
        }
        alpha *= REFLECTOR_RESCALE;
        tail_norm = norm(tail);
        beta = -alpha.signum() * alpha.hypot(tail_norm);
    }
    let scale = 1.0 / (alpha - beta);
    for entry in tail.iter_mut() {
        *entry *= scale;
    }
    let tau = (beta - alpha) / beta;
    *head = if rescaled {
        beta * REFLECTOR_SAFE_MINIMUM
    } else {
        beta
    };
    tau
}

/// y ← (I − τ·v·vᵀ)·y for the reflector stored in `reflector` (v₀ = 1 implied: the stored
/// first entry is β, R's diagonal, and is not read).
pub(crate) fn reflect(reflector: &[f64], tau: f64, y: &mut [f64]) {
    if tau == 0.0 {
        return;
    }
    let step = tau * (y[0] + dot(&reflector[1..], &y[1..]));
    y[0] -= step;
    for (entry, v) in y[1..].iter_mut().zip(&reflector[1..]) {
        *entry -= step * v;
    }
}

/// The open-loop check of eq. 6.5 in docs/method.md: max |A·Kn − I| over all entries, for A
/// m × n and Kn n × m.
pub(crate) fn identity_residual(a: &Mat<f64>, normalized: &Mat<f64>) -> f64 {
    let m = a.nrows();
    let product = a * normalized;
    (0..m)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| (product[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norm_survives_extreme_magnitudes() {
        for (x, expected) in [
            ([3e-200, 4e-200], 5e-200),
            ([3e200, 4e200], 5e200),
            ([3.0, 4.0], 5.0),
        ] {
            assert!((norm(&x) - expected).abs() <= 4.0 * f64::EPSILON * expected);
        }
        assert!(norm(&[0.0, 0.0]).abs() < f64::MIN_POSITIVE);
        // Subnormal entries, whose reciprocal overflows.
        let tiny = 5e-324;
        assert!((norm(&[3.0 * tiny, 4.0 * tiny]) - 5.0 * tiny).abs() <= tiny);
        assert!((norm(&[1e-309, 0.0]) - 1e-309).abs() <= 1e-309 * 1e-6);
    }

    #[test]
    fn a_column_of_subnormal_size_gets_a_finite_reflector() {
        for original in [
            [3e-309, 4e-309],
            [0.0, 1e-309],
            [5e-324, 5e-324],
            [-2e-310, 1e-311],
        ] {
            let mut x = original;
            let tau = make_reflector(&mut x);
            assert!(tau.is_finite() && x.iter().all(|v| v.is_finite()), "{x:?}");
            let expected = norm(&original);
            assert!(
                (x[0].abs() - expected).abs() <= 1e-6 * expected,
                "{original:?}: β = {}",
                x[0]
            );
            let mut y = original;
            reflect(&x, tau, &mut y);
            assert!(y[1].abs() <= 1e-6 * expected, "{original:?}: {y:?}");
        }
    }

    #[test]
    fn a_column_already_on_the_axis_needs_no_reflection() {
        let mut x = [-2.0, 0.0, 0.0];
        assert!(make_reflector(&mut x).abs() < f64::MIN_POSITIVE);
        assert!(
            x.iter()
                .zip([-2.0, 0.0, 0.0])
                .all(|(a, b)| (a - b).abs() < f64::MIN_POSITIVE)
        );
    }

    #[test]
    fn the_reflector_maps_its_column_onto_the_axis() {
        let original = [3.0, 1.0, -2.0, 0.5];
        let mut x = original;
        let tau = make_reflector(&mut x);
        let mut y = original;
        reflect(&x, tau, &mut y);
        assert!((y[0] - x[0]).abs() <= 4.0 * f64::EPSILON * norm(&original));
        assert!(
            y[1..]
                .iter()
                .all(|v| v.abs() <= 4.0 * f64::EPSILON * norm(&original))
        );
        assert!((x[0].abs() - norm(&original)).abs() <= 4.0 * f64::EPSILON * norm(&original));
    }
}
