//! Singular values and right singular vectors of a small square matrix by one-sided
//! (Hestenes) Jacobi rotations.
//!
//! The mixing problem's square factor is at most 6 × 6 (one row per controlled direction).
//! At that size faer's general SVD is nearly all fixed overhead; one-sided Jacobi computes
//! even the smallest singular values to high relative accuracy (Demmel & Veselić, 1992),
//! which is what rank decisions need. `benches/kernels.rs` times it against faer's and
//! nalgebra's SVD; the tests check it against faer's.

use crate::tolerances::{JACOBI_MAX_SWEEPS, JACOBI_ORTHOGONALITY};

/// Beyond this |ζ|, tan θ = 1/(2ζ) to working precision and ζ² would overflow.
const JACOBI_LARGE_ZETA: f64 = 1e150;

/// Beyond this magnitude of its largest entry (either way, 2^±256) a matrix is scaled by a
/// power of two near 1 before its rotations: they work with squared norms, which for
/// entries below about 1e-154 are subnormal (and lose the small singular values, which
/// rank decisions need) and above about 1e154 overflow.
const JACOBI_UNSCALED_RANGE: f64 = 1.157_920_892_373_162e77;

/// R = U·Σ·Vᵀ, with the singular values in nonincreasing order and V's columns matching.
#[derive(Debug, Clone, PartialEq)]
pub struct SmallSvd {
    /// σ₁ ≥ σ₂ ≥ … ≥ σₘ ≥ 0.
    pub singular_values: Vec<f64>,
    /// V, m × m, column-major: `right_vectors[k]` is the k-th right singular vector; empty
    /// unless asked for.
    pub right_vectors: Vec<Vec<f64>>,
}

/// Whether [`small_svd`] accumulates the right singular vectors (which doubles the work of
/// each rotation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RightVectors {
    Wanted,
    NotWanted,
}

/// The largest matrix decomposed: one row per controlled direction.
pub const MAX_ORDER: usize = 6;

/// Decomposes the m × m matrix given by `columns` (column-major: `columns[j][i]` is entry
/// (i, j)), m ≤ [`MAX_ORDER`]. Returns `None` for a larger matrix or if the rotations fail to
/// converge in [`JACOBI_MAX_SWEEPS`] sweeps, which does not happen for finite input.
///
/// Each sweep rotates every pair of columns (p, q) of W (initially R) so that they become
/// orthogonal, accumulating the rotations in V; at convergence R·V = W has orthogonal
/// columns, σₖ = ‖Wₖ‖ and R = (W·Σ⁻¹)·Σ·Vᵀ.
pub fn small_svd(columns: &[[f64; MAX_ORDER]], vectors: RightVectors) -> Option<SmallSvd> {
    // One instance per order, so that every inner loop has a length known at compile time.
    match columns.len() {
        0 => Some(SmallSvd {
            singular_values: Vec::new(),
            right_vectors: Vec::new(),
        }),
        1 => jacobi::<1>(columns, vectors),
        2 => jacobi::<2>(columns, vectors),
        3 => jacobi::<3>(columns, vectors),
        4 => jacobi::<4>(columns, vectors),
        5 => jacobi::<5>(columns, vectors),
        6 => jacobi::<6>(columns, vectors),
        _ => None,
    }
}

/// [`small_svd`] of an M × M matrix.
fn jacobi<const M: usize>(columns: &[[f64; MAX_ORDER]], vectors: RightVectors) -> Option<SmallSvd> {
    let norm_squared = |column: &[f64; M]| column.iter().map(|x| x * x).sum::<f64>();
    let mut given: [[f64; M]; M] = std::array::from_fn(|j| std::array::from_fn(|i| columns[j][i]));
    let largest = given.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    // Two factors, each a representable power of two (2^1074 is not), whose product brings
    // the largest entry near 1; exact, and undone on the singular values.
    let scale = (largest > 0.0
        && largest.is_finite()
        && !(1.0 / JACOBI_UNSCALED_RANGE..=JACOBI_UNSCALED_RANGE).contains(&largest))
    .then(|| {
        let exponent = largest.log2().round() as i32;
        let half = -exponent / 2;
        [2.0_f64.powi(half), 2.0_f64.powi(-exponent - half)]
    });
    if let Some([first, second]) = scale {
        for entry in given.iter_mut().flatten() {
            *entry = *entry * first * second;
        }
    }
    // Columns in order of decreasing norm converge in fewer sweeps (de Rijk, 1989); V starts
    // as the matching permutation.
    let given_norms: [f64; M] = std::array::from_fn(|k| norm_squared(&given[k]));
    let mut start: [usize; M] = std::array::from_fn(|k| k);
    start.sort_by(|&a, &b| given_norms[b].total_cmp(&given_norms[a]));
    let mut w = [[0.0; M]; M];
    let mut v = [[0.0; M]; M];
    for (k, &original) in start.iter().enumerate() {
        w[k] = given[original];
        v[k][original] = 1.0;
    }
    let threshold_squared = JACOBI_ORTHOGONALITY * JACOBI_ORTHOGONALITY;
    // ‖Wₖ‖², recomputed from W whenever a rotation changes column k (never updated by
    // formula, which would lose the small norms to cancellation).
    let mut norms_squared: [f64; M] = std::array::from_fn(|k| norm_squared(&w[k]));
    let mut converged = false;
    for _ in 0..JACOBI_MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..M {
            for q in p + 1..M {
                let (alpha, beta) = (norms_squared[p], norms_squared[q]);
                let gamma: f64 = (0..M).map(|i| w[p][i] * w[q][i]).sum();
                // |γ| ≤ tol·√(αβ), squared to spare a square root.
                if gamma == 0.0 || gamma * gamma <= threshold_squared * alpha * beta {
                    continue;
                }
                rotated = true;
                // The rotation angle θ with tan 2θ = 2γ / (β − α), taking the smaller root.
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = if zeta.abs() > JACOBI_LARGE_ZETA {
                    0.5 / zeta
                } else {
                    zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt())
                };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate(&mut w, p, q, c, s);
                norms_squared[p] = norm_squared(&w[p]);
                norms_squared[q] = norm_squared(&w[q]);
                if vectors == RightVectors::Wanted {
                    rotate(&mut v, p, q, c, s);
                }
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    let norms: [f64; M] = std::array::from_fn(|k| {
        let norm = norm_squared(&w[k]).sqrt();
        scale.map_or(norm, |[first, second]| norm / first / second)
    });
    let mut order: [usize; M] = std::array::from_fn(|k| k);
    order.sort_by(|&a, &b| norms[b].total_cmp(&norms[a]));
    Some(SmallSvd {
        singular_values: order.iter().map(|&k| norms[k]).collect(),
        right_vectors: match vectors {
            RightVectors::Wanted => order.iter().map(|&k| v[k].to_vec()).collect(),
            RightVectors::NotWanted => Vec::new(),
        },
    })
}

/// Columns p and q of `matrix` become c·p − s·q and s·p + c·q.
fn rotate<const M: usize>(matrix: &mut [[f64; M]; M], p: usize, q: usize, c: f64, s: f64) {
    for i in 0..M {
        let (x, y) = (matrix[p][i], matrix[q][i]);
        matrix[p][i] = c * x - s * y;
        matrix[q][i] = s * x + c * y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn check_against_faer(matrix: &Mat<f64>) {
        let m = matrix.nrows();
        let columns: Vec<[f64; MAX_ORDER]> = (0..m)
            .map(|j| std::array::from_fn(|i| if i < m { matrix[(i, j)] } else { 0.0 }))
            .collect();
        let ours = small_svd(&columns, RightVectors::Wanted).expect("converges");
        let values_only = small_svd(&columns, RightVectors::NotWanted).expect("converges");
        assert_eq!(values_only.singular_values, ours.singular_values);
        let reference = matrix.singular_values().expect("faer converges");
        let scale = reference[0].max(f64::MIN_POSITIVE);
        for (a, b) in ours.singular_values.iter().zip(&reference) {
            assert!((a - b).abs() <= 1e-13 * scale, "{a} vs {b}");
        }
        // R·v_k = σ_k·u_k with unit u_k, so ‖R·v_k‖ = σ_k, and V is orthogonal.
        for (k, vector) in ours.right_vectors.iter().enumerate() {
            let image: Vec<f64> = (0..m)
                .map(|i| (0..m).map(|j| matrix[(i, j)] * vector[j]).sum())
                .collect();
            let norm = image.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((norm - ours.singular_values[k]).abs() <= 1e-13 * scale);
            for other in &ours.right_vectors {
                let dot: f64 = vector.iter().zip(other).map(|(x, y)| x * y).sum();
                let expected = if std::ptr::eq(vector, other) {
                    1.0
                } else {
                    0.0
                };
                assert!((dot - expected).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn agrees_with_faer_on_assorted_matrices() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for m in 1..=6 {
            for _ in 0..20 {
                let upper = Mat::from_fn(m, m, |i, j| {
                    if j >= i {
                        next() * 10f64.powi((j % 4) as i32 - 2)
                    } else {
                        0.0
                    }
                });
                check_against_faer(&upper);
            }
        }
    }

    /// Scaling a matrix by s scales its singular values by s, down to entries of subnormal
    /// size and up to 1e300, where the squared norms the rotations use would underflow or
    /// overflow.
    #[test]
    fn singular_values_scale_with_the_matrix_at_any_magnitude() {
        let unit: [[f64; MAX_ORDER]; 3] = [
            [2.0, -1.0, 0.5, 0.0, 0.0, 0.0],
            [0.3, 1.5, -0.7, 0.0, 0.0, 0.0],
            [0.0, 0.2, 0.9, 0.0, 0.0, 0.0],
        ];
        let expected = small_svd(&unit, RightVectors::NotWanted).expect("converges");
        for scale in [1e-155, 1e-200, 1e-300, 1e-310, 1e100, 1e200, 1e300] {
            let scaled: Vec<[f64; MAX_ORDER]> = unit
                .iter()
                .map(|column| column.map(|x| x * scale))
                .collect();
            let ours = small_svd(&scaled, RightVectors::NotWanted).expect("converges");
            // Subnormal entries hold fewer digits: 1e-310 keeps about 13.
            let tolerance = if scale < f64::MIN_POSITIVE {
                1e-9
            } else {
                1e-13
            };
            for (sigma, reference) in ours.singular_values.iter().zip(&expected.singular_values) {
                let relative = (sigma / scale - reference).abs() / reference;
                assert!(
                    relative < tolerance,
                    "scale {scale}: {sigma} against {reference}"
                );
            }
        }
    }

    #[test]
    fn handles_rank_deficient_and_zero_matrices() {
        check_against_faer(&Mat::from_fn(3, 3, |i, j| ((i + 1) * (j + 1)) as f64));
        check_against_faer(&Mat::zeros(4, 4));
        let mut columns = [[0.0; MAX_ORDER]; 2];
        columns[0][0] = 1.0;
        let singular = small_svd(&columns, RightVectors::NotWanted).unwrap();
        assert_eq!(singular.singular_values, vec![1.0, 0.0]);
    }
}
