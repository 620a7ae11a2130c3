//! The hand-written kernels of the core against the crates they stand in for, on the
//! effectiveness matrices of the shipped fixtures (`fixtures/*.expected.json`):
//!
//! - `pinv`: the pseudo-inverse Kn = Q·R⁻ᵀ from the Householder QR of Aᵀ
//!   ([`TransposedQr`]) against faer's QR (`Mat::qr`, thin Q, a triangular solve);
//! - `svd`: the singular values of the m × m factor R by one-sided Jacobi ([`small_svd`])
//!   against faer's `singular_values` and nalgebra's fixed-size `SMatrix::singular_values`;
//! - `lp`: the largest multiple of the first DOF axis within the unit box
//!   ([`largest_multiple`]) against `microlp` building and solving the same program.

use criterion::{Criterion, criterion_group, criterion_main};
use faer::{Mat, Par};
use mixlogic_core::allocation::linear_program::largest_multiple;
use mixlogic_core::linalg::householder::TransposedQr;
use mixlogic_core::linalg::small_svd::{MAX_ORDER, RightVectors, small_svd};
use serde_json::Value;
use std::hint::black_box;

/// Each fixture's name and effectiveness matrix A.
fn fixtures() -> Vec<(String, Mat<f64>)> {
    let directory = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures");
    let mut found: Vec<(String, Mat<f64>)> = std::fs::read_dir(directory)
        .expect("fixtures directory")
        .filter_map(|entry| {
            let path = entry.ok()?.path();
            let name = path
                .file_name()?
                .to_str()?
                .strip_suffix(".expected.json")?
                .to_string();
            let document: Value =
                serde_json::from_slice(&std::fs::read(&path).ok()?).expect("expected file is JSON");
            let rows: Vec<Vec<f64>> = document["effectiveness"]
                .as_array()?
                .iter()
                .map(|row| {
                    row.as_array()
                        .expect("row")
                        .iter()
                        .map(|x| x.as_f64().expect("number"))
                        .collect()
                })
                .collect();
            let (m, n) = (rows.len(), rows[0].len());
            Some((name, Mat::from_fn(m, n, |i, j| rows[i][j])))
        })
        .collect();
    found.sort_by(|a, b| a.0.cmp(&b.0));
    found
}

/// Kn by faer: Aᵀ = Q·R, Kn = Q·R⁻ᵀ.
fn faer_pseudo_inverse(a: &Mat<f64>) -> Mat<f64> {
    let m = a.nrows();
    let qr = a.transpose().to_owned().qr();
    let q = qr.compute_thin_Q();
    let mut inverse_transpose = Mat::<f64>::identity(m, m);
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        qr.thin_R().transpose(),
        inverse_transpose.as_mut(),
        Par::Seq,
    );
    q * inverse_transpose
}

/// The largest singular value of the m × m `columns` by nalgebra's fixed-size SVD (the
/// dimension fixed at compile time, one instance per m).
fn nalgebra_svd(m: usize, columns: &[[f64; MAX_ORDER]; MAX_ORDER]) -> f64 {
    macro_rules! fixed {
        ($size:literal) => {
            nalgebra::SMatrix::<f64, $size, $size>::from_fn(|i, j| columns[j][i])
                .singular_values()
                .max()
        };
    }
    match m {
        1 => fixed!(1),
        2 => fixed!(2),
        3 => fixed!(3),
        4 => fixed!(4),
        5 => fixed!(5),
        _ => fixed!(6),
    }
}

/// λ* by microlp: maximize λ with A·u = λ·e₀, −1 ≤ u ≤ 1.
fn microlp_axis(a: &Mat<f64>) -> f64 {
    use microlp::{ComparisonOp, OptimizationDirection, Problem};
    let (m, n) = a.shape();
    let mut problem = Problem::new(OptimizationDirection::Maximize);
    let variables: Vec<_> = (0..n).map(|_| problem.add_var(0.0, (-1.0, 1.0))).collect();
    let multiple = problem.add_var(1.0, (0.0, f64::INFINITY));
    for row in 0..m {
        let mut terms: Vec<(microlp::Variable, f64)> = variables
            .iter()
            .enumerate()
            .map(|(column, &variable)| (variable, a[(row, column)]))
            .collect();
        terms.push((multiple, if row == 0 { -1.0 } else { 0.0 }));
        problem.add_constraint(terms.as_slice(), ComparisonOp::Eq, 0.0);
    }
    problem
        .solve()
        .expect("microlp solves")
        .into_solution()
        .map_or(f64::INFINITY, |solution| solution.var_value(multiple))
}

fn kernels(criterion: &mut Criterion) {
    for (name, a) in fixtures() {
        let (m, n) = a.shape();
        let label = format!("{name} ({m}×{n})");
        let mut group = criterion.benchmark_group("pinv");
        group.bench_function(format!("{label}/householder"), |b| {
            b.iter(|| TransposedQr::new(black_box(&a).as_ref()).pseudo_inverse())
        });
        group.bench_function(format!("{label}/faer"), |b| {
            b.iter(|| faer_pseudo_inverse(black_box(&a)))
        });
        group.finish();

        let r = TransposedQr::new(a.as_ref()).r_columns();
        let r_matrix = Mat::from_fn(m, m, |i, j| r[j][i]);
        let mut group = criterion.benchmark_group("svd");
        group.bench_function(format!("{label}/jacobi"), |b| {
            b.iter(|| small_svd(black_box(&r[..m]), RightVectors::NotWanted))
        });
        group.bench_function(format!("{label}/faer"), |b| {
            b.iter(|| black_box(&r_matrix).singular_values())
        });
        group.bench_function(format!("{label}/nalgebra"), |b| {
            b.iter(|| nalgebra_svd(m, black_box(&r)))
        });
        group.finish();

        let columns: Vec<usize> = (0..n).collect();
        let axis: Vec<f64> = (0..m).map(|row| if row == 0 { 1.0 } else { 0.0 }).collect();
        let (lower, upper) = (vec![-1.0; n], vec![1.0; n]);
        let mut group = criterion.benchmark_group("lp");
        group.bench_function(format!("{label}/simplex"), |b| {
            b.iter(|| largest_multiple(black_box(&a), &columns, &axis, &lower, &upper))
        });
        group.bench_function(format!("{label}/microlp"), |b| {
            b.iter(|| microlp_axis(black_box(&a)))
        });
        group.finish();
    }
}

criterion_group!(benches, kernels);
criterion_main!(benches);
