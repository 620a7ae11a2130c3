//! The mixing-logic matrix by pseudo-inversion (eq. 6.4) and its diagnostics.
//!
//! With A the normalized effectiveness (m directions × n outputs) of full row rank,
//! Kn = Aᵀ(AAᵀ)⁻¹ is A's Moore–Penrose pseudo-inverse, the minimum-norm normalized command
//! that achieves a demand exactly (eq. 6.5: A·Kn = I), and Kmix = D_max·Kn. Both are formed
//! from the thin SVD A = U·Σ·Vᵀ as Kn = V·Σ⁻¹·Uᵀ, which is exact where the normal equations
//! would square the condition number; rank is decided from the singular values, never from
//! whether a factorization of AAᵀ happens to succeed.

use super::dof::{Dof, DofSet};
use super::effectiveness::{Effectiveness, OutputKind};
use super::tolerances::{DIRECTION_COMPONENT_SHOWN, default_rank_tolerance};
use faer::Mat;

/// Numerical settings of one computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixingOptions {
    /// Relative rank tolerance: a singular value σ counts when σ > this · σmax.
    /// `None`: [`default_rank_tolerance`], max(m, n)·ε.
    pub rank_tolerance: Option<f64>,
    /// Condition number σmax/σmin above which the result carries a warning.
    pub condition_warning: f64,
}

impl Default for MixingOptions {
    fn default() -> Self {
        Self {
            rank_tolerance: None,
            condition_warning: super::tolerances::DEFAULT_CONDITION_WARNING,
        }
    }
}

/// What the singular values say about A.
#[derive(Debug, Clone, PartialEq)]
pub struct RankReport {
    /// Numerical rank: how many singular values exceed `rank_threshold`.
    pub rank: usize,
    /// The singular values of A, largest first; min(m, n) of them.
    pub singular_values: Vec<f64>,
    /// The absolute threshold used: relative tolerance · σmax.
    pub rank_threshold: f64,
    /// σmax/σmin over the min(m, n) singular values; `None` when σmin is 0 or there are fewer
    /// outputs than directions (infinite).
    pub condition_number: Option<f64>,
}

/// A direction in demand space, a unit vector over the selected DOFs (canonical order).
#[derive(Debug, Clone, PartialEq)]
pub struct Direction {
    pub components: Vec<(Dof, f64)>,
}

impl Direction {
    /// The direction in DOF terms: `roll` when it is one axis, else a combination such as
    /// `0.71 roll - 0.71 yaw`, leaving out components below [`DIRECTION_COMPONENT_SHOWN`].
    /// The sign is chosen so that the largest component is positive.
    pub fn describe(&self) -> String {
        let largest = self
            .components
            .iter()
            .map(|(_, c)| *c)
            .fold(
                0.0_f64,
                |best, c| if c.abs() > best.abs() { c } else { best },
            );
        let sign = if largest < 0.0 { -1.0 } else { 1.0 };
        let shown: Vec<(Dof, f64)> = self
            .components
            .iter()
            .map(|(dof, c)| (*dof, c * sign))
            .filter(|(_, c)| c.abs() >= DIRECTION_COMPONENT_SHOWN)
            .collect();
        if let [(dof, c)] = shown.as_slice()
            && *c > 1.0 - DIRECTION_COMPONENT_SHOWN
        {
            return dof.name().to_string();
        }
        let mut text = String::new();
        for (position, (dof, c)) in shown.iter().enumerate() {
            let magnitude = format!("{:.2}", c.abs());
            match (position, *c < 0.0) {
                (0, false) => text.push_str(&format!("{magnitude} {}", dof.name())),
                (0, true) => text.push_str(&format!("-{magnitude} {}", dof.name())),
                (_, false) => text.push_str(&format!(" + {magnitude} {}", dof.name())),
                (_, true) => text.push_str(&format!(" - {magnitude} {}", dof.name())),
            }
        }
        text
    }
}

/// Why no mixing matrix exists for a request.
#[derive(Debug, Clone, PartialEq)]
pub enum MixingError {
    /// A does not have full row rank: some demanded direction is reached by no combination of
    /// effectors (fewer effectors than directions, or an axis nothing acts on).
    RankDeficient {
        report: RankReport,
        /// An orthonormal basis of the directions no effector reaches (the left null space
        /// of A).
        unreachable: Vec<Direction>,
    },
    /// The singular value decomposition did not converge.
    NoConvergence,
}

/// Diagnostics of a full-rank mixing matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    pub rank: RankReport,
    /// σmax/σmin.
    pub condition_number: f64,
    /// The open-loop check of eq. 6.5: max |A·Kn − I| over all entries.
    pub identity_residual: f64,
    /// Per DOF (canonical order), the largest demand along that axis alone that Kmix serves
    /// before the first effector reaches its limit: 1 / max_i |Kn[i, j]|, in the DOF's
    /// acceleration unit.
    pub max_demand: Vec<f64>,
    /// Per DOF, the output (row index) that reaches its limit first.
    pub limiting_output: Vec<usize>,
}

/// A mixing-logic matrix with everything known about it.
#[derive(Debug, Clone)]
pub struct Mixing {
    pub effectiveness: Effectiveness,
    /// Kn = Aᵀ(AAᵀ)⁻¹, n outputs × m directions: normalized commands per unit demand.
    pub normalized: Mat<f64>,
    /// Kmix = D_max·Kn (eq. 6.4): commands in rad or fraction per unit demand.
    pub matrix: Mat<f64>,
    pub diagnostics: Diagnostics,
}

/// Singular value decomposition of A with U complete (m × m) so that the left null space is
/// available: the thin SVD when n ≥ m, the full one otherwise.
struct Decomposition {
    u: Mat<f64>,
    singular_values: Vec<f64>,
    v: Mat<f64>,
}

fn decompose(a: &Mat<f64>) -> Result<Decomposition, MixingError> {
    let (m, n) = a.shape();
    if n == 0 {
        return Ok(Decomposition {
            u: Mat::identity(m, m),
            singular_values: Vec::new(),
            v: Mat::zeros(0, 0),
        });
    }
    let svd =
        if n >= m { a.thin_svd() } else { a.svd() }.map_err(|_| MixingError::NoConvergence)?;
    let count = m.min(n);
    let diagonal = svd.S().column_vector();
    Ok(Decomposition {
        u: svd.U().to_owned(),
        singular_values: (0..count).map(|k| diagonal[k]).collect(),
        v: svd.V().subcols(0, count).to_owned(),
    })
}

/// Computes Kmix and its diagnostics for the effectiveness `effectiveness`.
pub fn mix(effectiveness: Effectiveness, options: &MixingOptions) -> Result<Mixing, MixingError> {
    let a = &effectiveness.matrix;
    let (m, n) = a.shape();
    let decomposition = decompose(a)?;
    let singular_values = &decomposition.singular_values;
    let sigma_max = singular_values.first().copied().unwrap_or(0.0);
    let relative = options
        .rank_tolerance
        .unwrap_or_else(|| default_rank_tolerance(m, n));
    let rank_threshold = relative * sigma_max;
    let rank = singular_values
        .iter()
        .filter(|s| **s > rank_threshold && **s > 0.0)
        .count();
    let sigma_min = singular_values.last().copied().unwrap_or(0.0);
    let condition_number =
        (singular_values.len() == m && sigma_min > 0.0).then(|| sigma_max / sigma_min);
    let report = RankReport {
        rank,
        singular_values: singular_values.clone(),
        rank_threshold,
        condition_number,
    };
    if rank < m {
        let unreachable = (rank..m)
            .map(|k| Direction {
                components: effectiveness
                    .dofs
                    .iter()
                    .enumerate()
                    .map(|(row, dof)| (dof, decomposition.u[(row, k)]))
                    .collect(),
            })
            .collect();
        return Err(MixingError::RankDeficient {
            report,
            unreachable,
        });
    }
    let condition_number = sigma_max / sigma_min;

    // Kn = V·Σ⁻¹·Uᵀ.
    let u = &decomposition.u;
    let v = &decomposition.v;
    let normalized = Mat::from_fn(n, m, |i, j| {
        (0..m)
            .map(|k| v[(i, k)] * u[(j, k)] / singular_values[k])
            .sum::<f64>()
    });
    let matrix = Mat::from_fn(n, m, |i, j| {
        effectiveness.outputs[i].max * normalized[(i, j)]
    });

    let product = a * &normalized;
    let identity_residual = (0..m)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .map(|(i, j)| (product[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs())
        .fold(0.0, f64::max);

    let mut max_demand = Vec::with_capacity(m);
    let mut limiting_output = Vec::with_capacity(m);
    for j in 0..m {
        let (row, largest) =
            (0..n)
                .map(|i| (i, normalized[(i, j)].abs()))
                .fold((0, 0.0), |best, candidate| {
                    if candidate.1 > best.1 {
                        candidate
                    } else {
                        best
                    }
                });
        max_demand.push(1.0 / largest);
        limiting_output.push(row);
    }

    Ok(Mixing {
        diagnostics: Diagnostics {
            rank: report,
            condition_number,
            identity_residual,
            max_demand,
            limiting_output,
        },
        effectiveness,
        normalized,
        matrix,
    })
}

impl Mixing {
    /// The directions of this mixing, canonical order.
    pub fn dofs(&self) -> DofSet {
        self.effectiveness.dofs
    }

    /// Sentences worth an engineer's attention: ill-conditioning, outputs with no authority.
    pub fn warnings(&self, options: &MixingOptions) -> Vec<String> {
        warnings_for(
            &self.effectiveness,
            self.diagnostics.condition_number,
            options,
        )
    }
}

fn warnings_for(
    effectiveness: &Effectiveness,
    condition_number: f64,
    options: &MixingOptions,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if condition_number > options.condition_warning {
        warnings.push(format!(
            "condition number {condition_number:.3e} exceeds {:.1e}: A is ill-conditioned, so Kmix has large gains \
             and small changes in the vehicle data change it a lot",
            options.condition_warning
        ));
    }
    let a = &effectiveness.matrix;
    for (column, output) in effectiveness.outputs.iter().enumerate() {
        if (0..a.nrows()).all(|row| a[(row, column)] == 0.0) {
            let reason = if output.kind == OutputKind::Surface {
                " (dynamic pressure or its derivatives are zero)"
            } else {
                ""
            };
            warnings.push(format!(
                "output `{}` has no effect on the selected directions{reason}; it is commanded 0",
                output.label
            ));
        }
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_axis_direction_is_named_plainly() {
        let direction = Direction {
            components: vec![(Dof::Roll, -1.0), (Dof::Pitch, 1e-17)],
        };
        assert_eq!(direction.describe(), "roll");
    }

    #[test]
    fn combined_direction_lists_signed_components() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let direction = Direction {
            components: vec![(Dof::Roll, h), (Dof::Pitch, 0.0), (Dof::Yaw, -h)],
        };
        assert_eq!(direction.describe(), "0.71 roll - 0.71 yaw");
    }
}
