//! Attainable accelerations: how much of the vehicle's real authority the linear Kmix uses.
//!
//! The attainable set is Φ = {A_F·u : lower ≤ u ≤ upper} over the free outputs F and their
//! position limits, a zonotope (a Minkowski sum of the segments [lower_i·a_i, upper_i·a_i]
//! of A's columns); it contains 0, since every position box does. Kmix serves exactly the
//! demands of Π = {d : lower ≤ Kn_w·d ≤ upper} ⊆ Φ, a polytope bounded by the planes
//! k_i·d = upper_i and k_i·d = lower_i of Kn_w's rows k_i. A stuck effector's disturbance
//! shifts what the vehicle can hold but not the free effectors' authority measured here;
//! it is reported by the reconfiguration.

use super::tolerances::{POLYTOPE_PLANE_SLACK, POLYTOPE_VERTEX_SLACK};
use super::{AllocationError, Allocator};
use crate::dof::Dof;
use crate::effectiveness::Bounds;
use crate::linalg::norm;
use faer::Mat;

/// The authority along one DOF axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisAuthority {
    pub dof: Dof,
    /// The largest a such that some admissible u gives A_F·u = a·e_j (a linear program),
    /// in the DOF's acceleration unit.
    pub attainable_positive: f64,
    /// The largest a such that some admissible u gives A_F·u = −a·e_j; equal to
    /// `attainable_positive` when every limit is symmetric.
    pub attainable_negative: f64,
    /// The pseudo-inverse's linear limit along +e_j: the largest demand along the axis
    /// that Kmix serves before its first command reaches a bound.
    pub linear_limit_positive: f64,
    /// The same along −e_j.
    pub linear_limit_negative: f64,
}

impl AxisAuthority {
    /// attainable / linear limit along +e_j, ≥ 1 (+∞ when the linear limit is 0): the share
    /// of the real authority left unused by Kmix is 1 − 1/ratio.
    pub fn ratio_positive(&self) -> f64 {
        self.attainable_positive / self.linear_limit_positive
    }

    /// The same along −e_j.
    pub fn ratio_negative(&self) -> f64 {
        self.attainable_negative / self.linear_limit_negative
    }
}

/// The size of the attainable set for two or three DOFs.
#[derive(Debug, Clone, PartialEq)]
pub struct AttainableVolume {
    /// Area (2 DOFs) or volume (3 DOFs) of Φ, in the product of the DOFs' units.
    pub attainable_set: f64,
    /// Area or volume of Π, the demands the pseudo-inverse serves unsaturated.
    pub pseudo_inverse: f64,
    /// pseudo_inverse / attainable_set, in [0, 1].
    pub share: f64,
}

impl Allocator {
    /// The attainable maxima both ways and the linear limits along every DOF axis
    /// (canonical order), within the position limits: two linear programs per DOF, one when
    /// every free output's limits are symmetric (the attainable set is then symmetric about
    /// 0, so both ways reach as far).
    pub fn attainable_maxima(&self) -> Result<Vec<AxisAuthority>, AllocationError> {
        let m = self.effectiveness.dofs.len();
        let diagnostics = &self.reconfiguration.diagnostics;
        let symmetric = self
            .free
            .iter()
            .all(|&i| self.effectiveness.outputs[i].bounds.is_symmetric());
        self.effectiveness
            .dofs
            .iter()
            .enumerate()
            .map(|(j, dof)| {
                let reach = |sign: f64| -> Result<f64, AllocationError> {
                    let axis: Vec<f64> = (0..m)
                        .map(|row| if row == j { sign } else { 0.0 })
                        .collect();
                    Ok(self.largest_multiple(&axis, &self.position)?.0)
                };
                let positive = reach(1.0)?;
                let negative = if symmetric { positive } else { reach(-1.0)? };
                Ok(AxisAuthority {
                    dof,
                    attainable_positive: positive,
                    attainable_negative: negative,
                    linear_limit_positive: diagnostics.max_demand[j],
                    linear_limit_negative: diagnostics.max_demand_negative[j],
                })
            })
            .collect()
    }

    /// The area (2 DOFs) or volume (3 DOFs) of Φ and of Π; `None` for other DOF counts.
    pub fn attainable_volume(&self) -> Option<AttainableVolume> {
        let m = self.effectiveness.dofs.len();
        if !(2..=3).contains(&m) {
            return None;
        }
        let a = &self.effectiveness.matrix;
        let bounds: Vec<Bounds> = self
            .effectiveness
            .outputs
            .iter()
            .map(|output| output.bounds)
            .collect();
        let attainable_set = zonotope_volume(a, &self.free, &bounds);
        let rows: Vec<(Vec<f64>, Bounds)> = self
            .free
            .iter()
            .map(|&i| {
                (
                    (0..m)
                        .map(|j| self.reconfiguration.normalized[(i, j)])
                        .collect(),
                    bounds[i],
                )
            })
            .collect();
        let pseudo_inverse = polytope_volume(&rows, m);
        Some(AttainableVolume {
            attainable_set,
            pseudo_inverse,
            share: pseudo_inverse / attainable_set,
        })
    }
}

fn determinant(columns: &[&[f64]]) -> f64 {
    match columns {
        [a, b] => a[0] * b[1] - a[1] * b[0],
        [a, b, c] => {
            a[0] * (b[1] * c[2] - b[2] * c[1]) - b[0] * (a[1] * c[2] - a[2] * c[1])
                + c[0] * (a[1] * b[2] - a[2] * b[1])
        }
        _ => 0.0,
    }
}

/// The m-volume (m = 2 or 3) of the zonotope Σ_i [lower_i, upper_i]·a_i over the columns
/// `columns` of `matrix` (`bounds` indexed by column). A zonotope with generators g_i has
/// volume Σ over m-subsets S of |det g_S| (Shephard 1974; McMullen 1971): it tiles into one
/// parallelepiped per subset. Here the generators are the full segments
/// g_i = (upper_i − lower_i)·a_i; for symmetric limits g_i = 2·a_i and
/// vol = 2^m·Σ_S |det a_S| (for m = 2, area = 4·Σ_(i<j) |det[a_i a_j]|).
pub(crate) fn zonotope_volume(matrix: &Mat<f64>, columns: &[usize], bounds: &[Bounds]) -> f64 {
    let m = matrix.nrows();
    let generators: Vec<Vec<f64>> = columns
        .iter()
        .map(|&column| {
            let length = bounds[column].upper - bounds[column].lower;
            (0..m).map(|row| length * matrix[(row, column)]).collect()
        })
        .collect();
    let count = generators.len();
    let mut sum = 0.0;
    match m {
        2 => {
            for i in 0..count {
                for j in i + 1..count {
                    sum += determinant(&[&generators[i], &generators[j]]).abs();
                }
            }
        }
        3 => {
            for i in 0..count {
                for j in i + 1..count {
                    for k in j + 1..count {
                        sum += determinant(&[&generators[i], &generators[j], &generators[k]]).abs();
                    }
                }
            }
        }
        _ => return 0.0,
    }
    sum
}

/// One bounding plane n·x = h of the polytope, n a unit vector, h > 0 its distance from 0.
struct Plane {
    normal: Vec<f64>,
    offset: f64,
}

/// The m-volume (m = 2 or 3) of {x : lower_i ≤ k_i·x ≤ upper_i for every row k_i}, a
/// polytope containing the origin (every lower_i ≤ 0 ≤ upper_i; bounded when the rows span
/// R^m), computed exactly by vertex enumeration: every vertex is the intersection of m
/// bounding planes that satisfies all constraints; each distinct plane's facet is the convex
/// hull of the vertices on it; and the volume is the sum of the pyramids from the origin
/// over the facets, (1/m)·Σ h·facet measure (a facet through the origin, h = 0, adds
/// nothing). Zero rows bound nothing and are skipped; coinciding planes (equal rows and
/// bounds, within [`POLYTOPE_PLANE_SLACK`]) count once.
pub(crate) fn polytope_volume(rows: &[(Vec<f64>, Bounds)], m: usize) -> f64 {
    let mut planes: Vec<Plane> = Vec::new();
    for (row, bounds) in rows {
        let length = norm(row);
        if length == 0.0 {
            continue;
        }
        for (sign, bound) in [(1.0, bounds.upper), (-1.0, -bounds.lower)] {
            let normal: Vec<f64> = row.iter().map(|x| sign * x / length).collect();
            let offset = bound / length;
            let duplicate = planes.iter().any(|plane| {
                let cosine: f64 = plane.normal.iter().zip(&normal).map(|(a, b)| a * b).sum();
                cosine >= 1.0 - POLYTOPE_PLANE_SLACK
                    && (plane.offset - offset).abs()
                        <= POLYTOPE_PLANE_SLACK * offset.max(1.0 / length)
            });
            if !duplicate {
                planes.push(Plane { normal, offset });
            }
        }
    }
    let inside = |x: &[f64]| {
        rows.iter().all(|(row, bounds)| {
            let value: f64 = row.iter().zip(x).map(|(k, v)| k * v).sum();
            value <= bounds.upper + POLYTOPE_VERTEX_SLACK
                && value >= bounds.lower - POLYTOPE_VERTEX_SLACK
        })
    };
    let mut vertices: Vec<Vec<f64>> = Vec::new();
    let count = planes.len();
    match m {
        2 => {
            for a in 0..count {
                for b in a + 1..count {
                    if let Some(x) = intersect(&[&planes[a], &planes[b]])
                        && inside(&x)
                    {
                        vertices.push(x);
                    }
                }
            }
        }
        3 => {
            for a in 0..count {
                for b in a + 1..count {
                    for c in b + 1..count {
                        if let Some(x) = intersect(&[&planes[a], &planes[b], &planes[c]])
                            && inside(&x)
                        {
                            vertices.push(x);
                        }
                    }
                }
            }
        }
        _ => return 0.0,
    }
    let mut volume = 0.0;
    for plane in &planes {
        let on: Vec<&Vec<f64>> = vertices
            .iter()
            .filter(|x| {
                let distance: f64 = plane.normal.iter().zip(x.iter()).map(|(n, v)| n * v).sum();
                (distance - plane.offset).abs()
                    <= POLYTOPE_VERTEX_SLACK * plane.offset.max(norm(x)).max(f64::MIN_POSITIVE)
            })
            .collect();
        let measure = if m == 2 {
            segment_length(&on)
        } else {
            polygon_area(&on, &plane.normal)
        };
        volume += plane.offset * measure;
    }
    volume / m as f64
}

/// The point where the planes meet, by Cramer's rule; `None` when they are (nearly)
/// parallel: |det| of the unit normals ≤ [`POLYTOPE_PLANE_SLACK`].
fn intersect(planes: &[&Plane]) -> Option<Vec<f64>> {
    let normals: Vec<&[f64]> = planes.iter().map(|plane| plane.normal.as_slice()).collect();
    // det of the matrix whose rows are the normals equals det of its transpose.
    let columns: Vec<Vec<f64>> = (0..planes.len())
        .map(|axis| normals.iter().map(|normal| normal[axis]).collect())
        .collect();
    let as_columns: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let det = determinant(&as_columns);
    if det.abs() <= POLYTOPE_PLANE_SLACK {
        return None;
    }
    let offsets: Vec<f64> = planes.iter().map(|plane| plane.offset).collect();
    Some(
        (0..planes.len())
            .map(|axis| {
                let mut replaced: Vec<&[f64]> = as_columns.clone();
                replaced[axis] = &offsets;
                determinant(&replaced) / det
            })
            .collect(),
    )
}

/// The largest distance between two of `points` (collinear points: the facet's length).
fn segment_length(points: &[&Vec<f64>]) -> f64 {
    let mut longest = 0.0_f64;
    for (index, a) in points.iter().enumerate() {
        for b in &points[index + 1..] {
            let difference: Vec<f64> = a.iter().zip(b.iter()).map(|(x, y)| x - y).collect();
            longest = longest.max(norm(&difference));
        }
    }
    longest
}

/// The area of the convex polygon of `points`, all on the plane of unit normal `normal`:
/// the points are ordered by angle about their centroid in an orthonormal basis of the
/// plane, then summed by the shoelace formula. Repeated points add nothing.
fn polygon_area(points: &[&Vec<f64>], normal: &[f64]) -> f64 {
    if points.len() < 3 {
        return 0.0;
    }
    let count = points.len() as f64;
    let centroid: Vec<f64> = (0..3)
        .map(|axis| points.iter().map(|p| p[axis]).sum::<f64>() / count)
        .collect();
    // A vector not parallel to the normal, then Gram–Schmidt.
    let seed = if normal[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let along: f64 = seed.iter().zip(normal).map(|(s, n)| s * n).sum();
    let first: Vec<f64> = seed
        .iter()
        .zip(normal)
        .map(|(s, n)| s - along * n)
        .collect();
    let length = norm(&first);
    let first: Vec<f64> = first.iter().map(|x| x / length).collect();
    let second = [
        normal[1] * first[2] - normal[2] * first[1],
        normal[2] * first[0] - normal[0] * first[2],
        normal[0] * first[1] - normal[1] * first[0],
    ];
    let mut planar: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let offset: Vec<f64> = p.iter().zip(&centroid).map(|(x, c)| x - c).collect();
            (
                offset.iter().zip(&first).map(|(o, e)| o * e).sum(),
                offset.iter().zip(&second).map(|(o, e)| o * e).sum(),
            )
        })
        .collect();
    planar.sort_by(|a, b| a.1.atan2(a.0).total_cmp(&b.1.atan2(b.0)));
    let mut twice_area = 0.0;
    for index in 0..planar.len() {
        let (x0, y0) = planar[index];
        let (x1, y1) = planar[(index + 1) % planar.len()];
        twice_area += x0 * y1 - x1 * y0;
    }
    twice_area.abs() / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: Bounds = Bounds::SYMMETRIC;

    fn symmetric(rows: Vec<Vec<f64>>) -> Vec<(Vec<f64>, Bounds)> {
        rows.into_iter().map(|row| (row, S)).collect()
    }

    #[test]
    fn unit_square_and_cube() {
        let square = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.0 });
        assert!((zonotope_volume(&square, &[0, 1], &[S; 2]) - 4.0).abs() < 1e-15);
        let cube = Mat::from_fn(3, 3, |i, j| if i == j { 1.0 } else { 0.0 });
        assert!((zonotope_volume(&cube, &[0, 1, 2], &[S; 3]) - 8.0).abs() < 1e-15);
        let rows = symmetric(vec![
            vec![1.0, 0.0, 0.0],
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
        ]);
        assert!((polytope_volume(&rows, 3) - 8.0).abs() < 1e-12);
    }

    #[test]
    fn one_sided_limits_halve_the_square() {
        // u₁ ∈ [0, 1] (a jet), u₂ ∈ [−1, 1]: the rectangle [0, 1] × [−1, 1] of area 2, both
        // as the zonotope of the identity and as the polytope of its rows.
        let jet = Bounds {
            lower: 0.0,
            upper: 1.0,
        };
        let square = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.0 });
        assert!((zonotope_volume(&square, &[0, 1], &[jet, S]) - 2.0).abs() < 1e-15);
        let rows = vec![(vec![1.0, 0.0], jet), (vec![0.0, 1.0], S)];
        assert!((polytope_volume(&rows, 2) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn hexagon_of_three_generators() {
        // Generators (1,0), (0,1), (1,1): the hexagon of area 4·(1 + 1 + 1) = 12, which is the
        // 2×2 square (4) plus the two parallelograms of (1,1) with each axis (4 each).
        let a = Mat::from_fn(2, 3, |i, j| match (i, j) {
            (0, 1) | (1, 0) => 0.0,
            _ => 1.0,
        });
        assert!((zonotope_volume(&a, &[0, 1, 2], &[S; 3]) - 12.0).abs() < 1e-14);
    }

    #[test]
    fn repeated_rows_bound_once() {
        // |x| ≤ 1 twice and |y| ≤ 1/2: the rectangle 2 × 1.
        let rows = symmetric(vec![vec![1.0, 0.0], vec![1.0, 0.0], vec![0.0, 2.0]]);
        assert!((polytope_volume(&rows, 2) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn octahedron_volume() {
        // |x ± y ± z| ≤ 1 over the four sign patterns: the octahedron |x|+|y|+|z| ≤ 1 of
        // volume 4/3.
        let rows = symmetric(vec![
            vec![1.0, 1.0, 1.0],
            vec![1.0, 1.0, -1.0],
            vec![1.0, -1.0, 1.0],
            vec![-1.0, 1.0, 1.0],
        ]);
        assert!((polytope_volume(&rows, 3) - 4.0 / 3.0).abs() < 1e-12);
    }
}
