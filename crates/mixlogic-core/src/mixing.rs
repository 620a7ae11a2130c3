//! The mixing-logic matrix by pseudo-inversion (eq. 6.4 in docs/method.md) and its diagnostics.
//!
//! With A the normalized effectiveness (m directions × n outputs) of full row rank, Kn = Aᵀ(AAᵀ)⁻¹
//! is A's Moore–Penrose pseudo-inverse, the minimum-norm normalized command that achieves a demand
//! exactly (eq. 6.5 in docs/method.md: A·Kn = I), and Kmix = D_max·Kn. Kn is formed from a QR
//! factorization of Aᵀ (see [`mix`]) rather than from AAᵀ, which would square the condition number;
//! rank is decided from the singular values, never from whether a factorization of AAᵀ happens to
//! succeed.

use super::dof::{Dof, DofSet};
use super::effectiveness::{Effectiveness, OutputKind};
use super::linalg::householder::TransposedQr;
use super::linalg::identity_residual;
use super::linalg::small_svd::{RightVectors, small_svd};
use super::tolerances::{
    DIRECTION_COMPONENT_SHOWN, MIN_INVERTIBLE_SINGULAR_VALUE, default_rank_tolerance, is_round_off,
    round_off_threshold,
};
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
    /// The absolute threshold used: relative tolerance · σmax, and at least
    /// [`MIN_INVERTIBLE_SINGULAR_VALUE`](crate::tolerances::MIN_INVERTIBLE_SINGULAR_VALUE).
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
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MixingError {
    /// A does not have full row rank: some demanded direction is reached by no combination of
    /// effectors (fewer effectors than directions, or an axis nothing acts on).
    #[error("{}", describe_rank_deficiency(report, unreachable))]
    RankDeficient {
        report: RankReport,
        /// An orthonormal basis of the directions no effector reaches (the left null space
        /// of A).
        unreachable: Vec<Direction>,
    },
    /// The singular value decomposition did not converge.
    #[error("the singular value decomposition did not converge")]
    NoConvergence,
}

/// The sentence that says how rank deficient A of `report` is and which directions (a basis
/// of A's left null space) no effector reaches: `rank 2 of 3 required; unreachable: roll`.
pub fn describe_rank_deficiency(report: &RankReport, unreachable: &[Direction]) -> String {
    let described: Vec<String> = unreachable.iter().map(Direction::describe).collect();
    format!(
        "rank {} of {} required; unreachable: {}",
        report.rank,
        report.rank + unreachable.len(),
        described.join(", ")
    )
}

/// Diagnostics of a full-rank mixing matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    pub rank: RankReport,
    /// σmax/σmin.
    pub condition_number: f64,
    /// The open-loop check of eq. 6.5 in docs/method.md: max |A·Kn − I| over all entries.
    pub identity_residual: f64,
    /// Per DOF (canonical order), the largest positive demand along that axis alone that
    /// Kmix serves before the first effector reaches a limit: min over i of upper_i/Kn[i, j]
    /// where Kn[i, j] > 0 and lower_i/Kn[i, j] where Kn[i, j] < 0, in the DOF's acceleration
    /// unit; 1 / max_i |Kn[i, j]| for symmetric limits.
    pub max_demand: Vec<f64>,
    /// Per DOF, the output (row index) that reaches its limit first on a positive demand.
    pub limiting_output: Vec<usize>,
    /// Per DOF, the largest magnitude of a negative demand along that axis alone that Kmix
    /// serves: `max_demand` of −e_j. Equal to `max_demand` when every output's limits are
    /// symmetric; 0 when a one-sided output (a jet that only pushes) would have to pull.
    pub max_demand_negative: Vec<f64>,
    /// Per DOF, the output that reaches its limit first on a negative demand.
    pub limiting_output_negative: Vec<usize>,
}

/// A mixing-logic matrix with everything known about it.
#[derive(Debug, Clone)]
pub struct Mixing {
    pub effectiveness: Effectiveness,
    /// Kn = Aᵀ(AAᵀ)⁻¹, n outputs × m directions: normalized commands per unit demand.
    pub normalized: Mat<f64>,
    /// Kmix = D_max·Kn (eq. 6.4 in docs/method.md): commands in rad or fraction per unit demand.
    pub matrix: Mat<f64>,
    pub diagnostics: Diagnostics,
}

/// Rank facts from the singular values (largest first) of an m-row A with n columns.
fn rank_report(
    singular_values: Vec<f64>,
    m: usize,
    n: usize,
    options: &MixingOptions,
) -> RankReport {
    let sigma_max = singular_values.first().copied().unwrap_or(0.0);
    let relative = options
        .rank_tolerance
        .unwrap_or_else(|| default_rank_tolerance(m, n));
    let rank_threshold = (relative * sigma_max).max(MIN_INVERTIBLE_SINGULAR_VALUE);
    let rank = singular_values
        .iter()
        .filter(|s| **s > rank_threshold && **s > 0.0)
        .count();
    let sigma_min = singular_values.last().copied().unwrap_or(0.0);
    let condition_number =
        (singular_values.len() == m && sigma_min > 0.0).then(|| sigma_max / sigma_min);
    RankReport {
        rank,
        singular_values,
        rank_threshold,
        condition_number,
    }
}

/// The directions (unit vectors over `dofs`) given by the columns `vectors` (each of length
/// m, canonical DOF order).
fn directions<'a>(dofs: DofSet, vectors: impl Iterator<Item = Vec<f64>> + 'a) -> Vec<Direction> {
    vectors
        .map(|vector| Direction {
            components: dofs.iter().zip(vector).collect(),
        })
        .collect()
}

/// The refusal for fewer outputs than directions (n < m), where A cannot have full row rank:
/// the full SVD gives the left null space. Rare and already an error, so faer's general SVD
/// is used as is.
fn too_few_outputs(a: &Mat<f64>, dofs: DofSet, options: &MixingOptions) -> MixingError {
    let (m, n) = a.shape();
    let (u, singular_values) = if n == 0 {
        (Mat::identity(m, m), Vec::new())
    } else {
        match a.svd() {
            Ok(svd) => {
                let diagonal = svd.S().column_vector();
                (svd.U().to_owned(), (0..n).map(|k| diagonal[k]).collect())
            }
            Err(_) => return MixingError::NoConvergence,
        }
    };
    let report = rank_report(singular_values, m, n, options);
    let unreachable = directions(
        dofs,
        (report.rank..m).map(|k| (0..m).map(|row| u[(row, k)]).collect()),
    );
    MixingError::RankDeficient {
        report,
        unreachable,
    }
}

/// Kn of an A of full row rank, with the rank facts of its singular values: what [`mix`]
/// and a reconfiguration on the effectors left (which forms the rest of its diagnostics on
/// the intact vehicle's rows) share.
pub(crate) struct PseudoInverse {
    /// Kn = Aᵀ(AAᵀ)⁻¹, n outputs × m directions.
    pub(crate) normalized: Mat<f64>,
    pub(crate) rank: RankReport,
    /// σmax/σmin.
    pub(crate) condition_number: f64,
}

/// Kn of `a` (rows: the directions `dofs`, canonical order) and its rank facts, or why it
/// has none.
///
/// Aᵀ = Q·R by Householder QR ([`TransposedQr`]), so A = Rᵀ·Qᵀ: the singular values of A are those
/// of the m × m factor R, the left singular vectors of A are R's right singular vectors (the basis
/// of unreachable directions), and at full rank Kn = Q·R⁻ᵀ, since A·Q·R⁻ᵀ = Rᵀ·R⁻ᵀ = I and Kn's
/// columns lie in the row space of A (the minimum-norm solution, eq. 6.4 in docs/method.md).
pub(crate) fn pseudo_inverse(
    a: &Mat<f64>,
    dofs: DofSet,
    options: &MixingOptions,
) -> Result<PseudoInverse, MixingError> {
    let (m, n) = a.shape();
    if n < m {
        return Err(too_few_outputs(a, dofs, options));
    }
    let factors = TransposedQr::new(a.as_ref());
    let r_columns = factors.r_columns();
    let r_columns = &r_columns[..m];
    let singular_values = small_svd(r_columns, RightVectors::NotWanted)
        .ok_or(MixingError::NoConvergence)?
        .singular_values;
    let report = rank_report(singular_values, m, n, options);
    if report.rank < m {
        // Rare: decompose again, now with the vectors that span the unreachable directions.
        let right_vectors = small_svd(r_columns, RightVectors::Wanted)
            .ok_or(MixingError::NoConvergence)?
            .right_vectors;
        let unreachable = directions(dofs, right_vectors.into_iter().skip(report.rank));
        return Err(MixingError::RankDeficient {
            report,
            unreachable,
        });
    }
    let condition_number = report.singular_values[0] / report.singular_values[m - 1];
    Ok(PseudoInverse {
        normalized: factors.pseudo_inverse(),
        rank: report,
        condition_number,
    })
}

/// Computes Kmix and its diagnostics for the effectiveness `effectiveness`: Kn by
/// [`pseudo_inverse`], Kmix = D_max·Kn (eq. 6.4 in docs/method.md), the identity residual of
/// eq. 6.5 and the per-DOF linear limits.
pub fn mix(effectiveness: Effectiveness, options: &MixingOptions) -> Result<Mixing, MixingError> {
    let PseudoInverse {
        normalized,
        rank,
        condition_number,
    } = pseudo_inverse(&effectiveness.matrix, effectiveness.dofs, options)?;
    let (m, n) = effectiveness.matrix.shape();
    // Kmix = D_max·Kn: each row scaled by its output's limit.
    let mut matrix = normalized.clone();
    for j in 0..m {
        let column = matrix.col_as_slice_mut(j);
        for (entry, output) in column.iter_mut().zip(effectiveness.outputs.iter()) {
            *entry *= output.max;
        }
    }

    let identity_residual = identity_residual(&effectiveness.matrix, &normalized);
    let limits = saturation_limits(&normalized, 0..n, &effectiveness.outputs);

    Ok(Mixing {
        diagnostics: Diagnostics {
            rank,
            condition_number,
            identity_residual,
            max_demand: limits.positive,
            limiting_output: limits.positive_output,
            max_demand_negative: limits.negative,
            limiting_output_negative: limits.negative_output,
        },
        effectiveness,
        normalized,
        matrix,
    })
}

/// The per-DOF linear limits of [`saturation_limits`].
pub(crate) struct LinearLimits {
    pub(crate) positive: Vec<f64>,
    pub(crate) positive_output: Vec<usize>,
    pub(crate) negative: Vec<f64>,
    pub(crate) negative_output: Vec<usize>,
}

/// Per DOF (column j of Kn), the largest demand a·e_j (a > 0) and −a·e_j that the outputs
/// `rows` serve before the first reaches a bound, and which output that is: the command
/// u_i = ±a·Kn[i, j] reaches upper_i or lower_i at a = bound / |Kn[i, j]|.
pub(crate) fn saturation_limits(
    normalized: &Mat<f64>,
    rows: impl Iterator<Item = usize> + Clone,
    outputs: &[crate::effectiveness::Output],
) -> LinearLimits {
    let m = normalized.ncols();
    let mut limits = LinearLimits {
        positive: Vec::with_capacity(m),
        positive_output: Vec::with_capacity(m),
        negative: Vec::with_capacity(m),
        negative_output: Vec::with_capacity(m),
    };
    let count = rows.clone().count();
    for j in 0..m {
        let first = rows.clone().next().unwrap_or(0);
        let column = normalized.col_as_slice(j);
        let peak = rows
            .clone()
            .fold(0.0_f64, |peak, i| peak.max(column[i].abs()));
        let round_off = round_off_threshold(peak, count);
        // Both signs in one pass, the rows in order: a gain g heads for upper_i on a
        // positive demand and lower_i on a negative one when g > 0, the other way round
        // when g < 0. Both quotients are taken ≥ 0 (abs() turns 0/−g into +0); the first
        // least one wins.
        let (mut positive, mut negative) = ((first, f64::INFINITY), (first, f64::INFINITY));
        for i in rows.clone() {
            let gain = column[i];
            if gain.abs() <= round_off || gain == 0.0 || gain.is_nan() {
                continue;
            }
            let bounds = outputs[i].bounds;
            let (towards_positive, towards_negative) = if gain > 0.0 {
                (bounds.upper, bounds.lower)
            } else {
                (bounds.lower, bounds.upper)
            };
            let demand = (towards_positive / gain).abs();
            if demand < positive.1 {
                positive = (i, demand);
            }
            let demand = (towards_negative / gain).abs();
            if demand < negative.1 {
                negative = (i, demand);
            }
        }
        limits.positive.push(positive.1);
        limits.positive_output.push(positive.0);
        limits.negative.push(negative.1);
        limits.negative_output.push(negative.0);
    }
    limits
}

impl Mixing {
    /// The directions of this mixing, canonical order.
    pub fn dofs(&self) -> DofSet {
        self.effectiveness.dofs
    }

    /// Sentences worth an engineer's attention: ill-conditioning, outputs with no authority.
    pub fn warnings(&self, options: &MixingOptions) -> Vec<String> {
        self.warnings_except(options, &[])
    }

    /// [`Mixing::warnings`] without those about the outputs marked in `quiet` (one flag per
    /// output, missing ones false): outputs whose silence is explained elsewhere, such as
    /// those of an engine that is off.
    pub fn warnings_except(&self, options: &MixingOptions, quiet: &[bool]) -> Vec<String> {
        let mut warnings = warnings_for(
            &self.effectiveness,
            self.diagnostics.condition_number,
            options,
            quiet,
        );
        warnings.extend(wrong_way_warnings(&self.effectiveness, &self.normalized));
        warnings
    }
}

/// One warning per output whose bounds are one-sided (lower or upper 0: a jet that only
/// pushes, a spoiler) where the linear law Kn asks for the forbidden sign along some DOF:
/// Kmix then commands it where it cannot go, and that DOF's demand of that sign saturates
/// at once (its `max_demand` is 0).
fn wrong_way_warnings(effectiveness: &Effectiveness, normalized: &Mat<f64>) -> Vec<String> {
    let mut warnings = Vec::new();
    let n = normalized.nrows();
    // Each column's largest gain, against which a gain is round-off.
    let peaks: Vec<f64> = (0..normalized.ncols())
        .map(|j| (0..n).fold(0.0_f64, |peak, k| peak.max(normalized[(k, j)].abs())))
        .collect();
    for (i, output) in effectiveness.outputs.iter().enumerate() {
        let bounds = output.bounds;
        if bounds.lower < 0.0 && bounds.upper > 0.0 {
            continue;
        }
        let forbidden_negative = bounds.lower >= 0.0;
        let mut asked: Vec<String> = Vec::new();
        for (j, dof) in effectiveness.dofs.iter().enumerate() {
            let gain = normalized[(i, j)];
            if gain == 0.0 || is_round_off(gain, peaks[j], n) {
                continue;
            }
            // The sign of demand along this DOF that makes the command forbidden.
            let positive_demand_forbidden = (gain < 0.0) == forbidden_negative;
            let sign = if positive_demand_forbidden { "+" } else { "-" };
            asked.push(format!("{sign}{}", dof.name()));
        }
        if !asked.is_empty() {
            let way = if forbidden_negative {
                "below its lower limit 0 (a jet asked to pull)"
            } else {
                "above its upper limit 0"
            };
            warnings.push(format!(
                "the linear Kmix commands output `{}` {way} for demands along {}; \
                 Kmix cannot serve those demands without saturating it: use a constrained \
                 allocation method",
                output.label(),
                asked.join(", ")
            ));
        }
    }
    warnings
}

fn warnings_for(
    effectiveness: &Effectiveness,
    condition_number: f64,
    options: &MixingOptions,
    quiet: &[bool],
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
        if quiet.get(column).copied().unwrap_or(false) {
            continue;
        }
        if (0..a.nrows()).all(|row| a[(row, column)] == 0.0) {
            let reason = if output.kind == OutputKind::Surface {
                " (dynamic pressure or its derivatives are zero)"
            } else {
                ""
            };
            warnings.push(format!(
                "output `{}` has no effect on the selected directions{reason}; it is commanded 0",
                output.label()
            ));
        }
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The limits by their definition, one sign at a time: per column the first row whose
    /// quotient bound / gain is least, round-off and zero gains left out.
    fn limits_by_definition(
        normalized: &Mat<f64>,
        rows: &[usize],
        outputs: &[crate::effectiveness::Output],
    ) -> [Vec<(usize, f64)>; 2] {
        [1.0, -1.0].map(|sign: f64| {
            (0..normalized.ncols())
                .map(|j| {
                    let peak = rows
                        .iter()
                        .fold(0.0_f64, |peak, &i| peak.max(normalized[(i, j)].abs()));
                    let mut best = (rows.first().copied().unwrap_or(0), f64::INFINITY);
                    for &i in rows {
                        let gain = sign * normalized[(i, j)];
                        if is_round_off(gain, peak, rows.len()) {
                            continue;
                        }
                        let bounds = outputs[i].bounds;
                        let demand = if gain > 0.0 {
                            bounds.upper / gain
                        } else if gain < 0.0 {
                            bounds.lower / gain
                        } else {
                            continue;
                        };
                        if demand.abs() < best.1 {
                            best = (i, demand.abs());
                        }
                    }
                    best
                })
                .collect()
        })
    }

    /// Both signs in one pass give the limits of their definition, bit for bit and output
    /// for output: one-sided and asymmetric bounds, exact zeros, round-off gains, ties
    /// between rows, a subset of the rows, and a column of NaN or infinite gains.
    #[test]
    fn saturation_limits_are_their_definition() {
        use crate::effectiveness::{Bounds, CommandLimits, EffectorRef, Output, OutputKind};
        let bounds = [
            Bounds::SYMMETRIC,
            Bounds {
                lower: 0.0,
                upper: 1.0,
            },
            Bounds {
                lower: -1.0,
                upper: 0.0,
            },
            Bounds {
                lower: -0.25,
                upper: 1.0,
            },
        ];
        let outputs: Vec<Output> = (0..12)
            .map(|index| Output {
                kind: OutputKind::Given,
                effector: EffectorRef::Given(index),
                effector_name: std::sync::Arc::from(format!("u{index}")),
                max: 1.0,
                bounds: bounds[index % bounds.len()],
                limits: CommandLimits::symmetric(1.0),
                unit: None,
            })
            .collect();
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for case in 0..200 {
            let columns = 1 + case % 6;
            let mut normalized = Mat::from_fn(outputs.len(), columns, |_, _| {
                let draw = next();
                match draw % 8 {
                    0 => 0.0,
                    1 => -0.0,
                    // Round-off beside the column's other gains.
                    2 => (draw >> 11) as f64 * 1e-35,
                    // Ties: the same gain in several rows.
                    3 => 0.5,
                    4 => -0.5,
                    _ => ((draw >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 4.0,
                }
            });
            if case % 50 == 7 {
                normalized[(3, 0)] = f64::NAN;
                normalized[(4, 0)] = f64::INFINITY;
            }
            let rows: Vec<usize> = if case % 3 == 0 {
                (0..outputs.len()).filter(|i| i % 4 != 1).collect()
            } else {
                (0..outputs.len()).collect()
            };
            let limits = saturation_limits(&normalized, rows.iter().copied(), &outputs);
            let [positive, negative] = limits_by_definition(&normalized, &rows, &outputs);
            let pairs = |demands: &[f64], rows: &[usize]| -> Vec<(usize, u64)> {
                rows.iter()
                    .zip(demands)
                    .map(|(row, demand)| (*row, demand.to_bits()))
                    .collect()
            };
            let bits = |expected: &[(usize, f64)]| -> Vec<(usize, u64)> {
                expected
                    .iter()
                    .map(|(row, d)| (*row, d.to_bits()))
                    .collect()
            };
            assert_eq!(
                pairs(&limits.positive, &limits.positive_output),
                bits(&positive),
                "case {case}, positive"
            );
            assert_eq!(
                pairs(&limits.negative, &limits.negative_output),
                bits(&negative),
                "case {case}, negative"
            );
        }
    }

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
