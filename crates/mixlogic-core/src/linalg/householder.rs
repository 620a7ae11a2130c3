//! Householder QR of Aᵀ for an A of at most [`MAX_ORDER`] rows, and the pseudo-inverse it
//! gives.
//!
//! The mixing problem's A is m × n with m ≤ 6 directions and n outputs (tens at most). At that
//! size faer's general QR, its blocked application of Q and the workspace they need are nearly
//! all fixed overhead; this kernel is the unblocked algorithm of LAPACK's `dgeqr2` on
//! contiguous columns, a few hundred floating-point operations, with the reflectors of
//! [`super`]. `benches/kernels.rs` times both; the tests check it against faer.

use super::small_svd::MAX_ORDER;
use super::{make_reflector, reflect};
use faer::{Mat, MatRef};

/// Aᵀ = Q·R with Q = H₀·H₁·…·H_{m−1}, Hₖ = I − τₖ·vₖ·vₖᵀ, and R m × m upper triangular.
///
/// Column j of Aᵀ (row j of A) is stored contiguously; after factoring, its entries above and
/// on the diagonal are column j of R and those below hold vⱼ (whose first entry, 1, is
/// implicit).
#[derive(Debug, Clone)]
pub struct TransposedQr {
    /// Rows of A: n.
    length: usize,
    /// Columns of Aᵀ: m ≤ [`MAX_ORDER`].
    count: usize,
    /// `count` columns of `length` entries each.
    columns: Vec<f64>,
    /// τₖ of each reflector; 0 for a reflector that is the identity.
    tau: [f64; MAX_ORDER],
}

impl TransposedQr {
    /// Factors Aᵀ for `a` with at most [`MAX_ORDER`] rows and at least as many columns as rows.
    ///
    /// # Panics
    /// If `a` has more than [`MAX_ORDER`] rows or fewer columns than rows (callers check both:
    /// a [`super::dof::DofSet`] has at most six directions, and n < m is refused before).
    pub fn new(a: MatRef<'_, f64>) -> Self {
        let (m, n) = a.shape();
        assert!(m <= MAX_ORDER && n >= m, "A is {m} × {n}");
        let mut columns = vec![0.0; m * n];
        for k in 0..n {
            for j in 0..m {
                columns[j * n + k] = a[(j, k)];
            }
        }
        let mut tau = [0.0; MAX_ORDER];
        for k in 0..m {
            let (done, rest) = columns.split_at_mut((k + 1) * n);
            let column = &mut done[k * n + k..];
            tau[k] = make_reflector(column);
            for other in rest.chunks_exact_mut(n) {
                reflect(column, tau[k], &mut other[k..]);
            }
        }
        Self {
            length: n,
            count: m,
            columns,
            tau,
        }
    }

    /// Column j of Aᵀ as factored: R's column j above the diagonal, vⱼ below.
    fn column(&self, j: usize) -> &[f64] {
        &self.columns[j * self.length..(j + 1) * self.length]
    }

    /// R's columns, zero below the diagonal and beyond m, in the layout of
    /// [`super::small_svd::small_svd`].
    pub fn r_columns(&self) -> [[f64; MAX_ORDER]; MAX_ORDER] {
        std::array::from_fn(|j| {
            std::array::from_fn(|i| {
                if i <= j && j < self.count {
                    self.column(j)[i]
                } else {
                    0.0
                }
            })
        })
    }

    /// Kn = Q·[R⁻ᵀ; 0], n × m: A·Kn = Rᵀ·Qᵀ·Q·[R⁻ᵀ; 0] = I, and Kn's columns lie in the row space
    /// of A, so Kn is A's pseudo-inverse Aᵀ(AAᵀ)⁻¹ (eq. 6.4 in docs/method.md). R must be
    /// nonsingular.
    pub fn pseudo_inverse(&self) -> Mat<f64> {
        let (m, n) = (self.count, self.length);
        let mut normalized = Mat::<f64>::zeros(n, m);
        for c in 0..m {
            let target = normalized.col_as_slice_mut(c);
            // Rᵀ·x = e_c by forward substitution; Rᵀ[i][k] = R[k][i] is entry k of column i.
            for i in c..m {
                let column = self.column(i);
                let mut sum = if i == c { 1.0 } else { 0.0 };
                for k in c..i {
                    sum -= column[k] * target[k];
                }
                target[i] = sum / column[i];
            }
            // Then Q·x = H₀·(H₁·(…·(H_{m−1}·x))).
            for k in (0..m).rev() {
                reflect(&self.column(k)[k..], self.tau[k], &mut target[k..]);
            }
        }
        normalized
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_matrix(m: usize, n: usize, seed: &mut u64) -> Mat<f64> {
        Mat::from_fn(m, n, |_, j| {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            ((*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((j % 5) as i32 - 2)
        })
    }

    /// faer's pseudo-inverse by its SVD, V·Σ⁻¹·Uᵀ.
    fn reference_pseudo_inverse(a: &Mat<f64>) -> Mat<f64> {
        let svd = a.thin_svd().expect("faer converges");
        let m = a.nrows();
        let mut inverse_sigma = Mat::<f64>::zeros(m, m);
        for k in 0..m {
            inverse_sigma[(k, k)] = 1.0 / svd.S().column_vector()[k];
        }
        svd.V() * &inverse_sigma * svd.U().transpose()
    }

    #[test]
    fn pseudo_inverse_agrees_with_faer() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        for m in 1..=MAX_ORDER {
            for n in [m, m + 1, 2 * m + 3, 24, 40] {
                let a = random_matrix(m, n, &mut seed);
                let ours = TransposedQr::new(a.as_ref()).pseudo_inverse();
                let reference = reference_pseudo_inverse(&a);
                let scale = (0..n)
                    .flat_map(|i| (0..m).map(move |j| (i, j)))
                    .fold(0.0_f64, |s, (i, j)| s.max(reference[(i, j)].abs()));
                for i in 0..n {
                    for j in 0..m {
                        let difference = (ours[(i, j)] - reference[(i, j)]).abs();
                        assert!(difference <= 1e-11 * scale, "{m}×{n} at ({i}, {j})");
                    }
                }
                // A·Kn = I to the accuracy of a backward-stable solution, of order m·n·κ(A)·ε.
                let sigma = a.singular_values().expect("faer converges");
                let condition = sigma[0] / sigma[m - 1];
                let product = &a * &ours;
                for i in 0..m {
                    for j in 0..m {
                        let expected = if i == j { 1.0 } else { 0.0 };
                        let bound = 10.0 * (m * n) as f64 * condition * f64::EPSILON;
                        assert!((product[(i, j)] - expected).abs() <= bound, "{m}×{n}");
                    }
                }
            }
        }
    }

    #[test]
    fn r_has_the_singular_values_of_a() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        for m in 1..=MAX_ORDER {
            let a = random_matrix(m, 3 * m, &mut seed);
            let r = TransposedQr::new(a.as_ref()).r_columns();
            let r = Mat::from_fn(m, m, |i, j| r[j][i]);
            let ours = r.singular_values().expect("faer converges");
            let reference = a.singular_values().expect("faer converges");
            for (x, y) in ours.iter().zip(&reference) {
                assert!((x - y).abs() <= 1e-13 * reference[0]);
            }
        }
    }
}
