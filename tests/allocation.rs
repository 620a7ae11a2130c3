//! Constrained allocation, attainable accelerations, failures and weights on the shipped
//! fixtures and on constructed vehicles.

use crate::common::{allocator_with, fixture_bytes, fixture_names};

use faer::Mat;
use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::MixingProblem;
use mixlogic_core::allocation::failures::{
    FailureModeSpec, FailureSpec, Failures, StuckPositionSpec,
};
use mixlogic_core::allocation::weights::{Weights, WeightsSpec};
use mixlogic_core::allocation::what_if::failure_what_if;
use mixlogic_core::allocation::{AllocationOptions, Allocator, GammaScaling, Method};
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::effectiveness::{
    Bounds, CommandLimits, Effectiveness, EffectorRef, Output, OutputKind, effectiveness,
};
use mixlogic_core::mixing::MixingError;
use mixlogic_core::vehicle::{EngineSpec, GimbalSpec, InertiaSpec, Vehicle, VehicleSpec};
use proptest::prelude::*;

/// Agreement required between methods on a demand the pseudo-inverse serves unsaturated:
/// max |u_method − u_pinv|. Weighted least squares carries a relative Tikhonov bias of at
/// most 1/γ = 1e-6; the linear program's feasibility tolerance is 1e-7.
const METHOD_AGREEMENT: f64 = 1e-5;
/// A demand counts as met when ‖A·u − d‖₂ ≤ this · ‖d‖₂.
const MET_RELATIVE: f64 = 1e-6;
/// Weighted least squares meets an attainable demand only up to its Tikhonov bias: at most
/// 1/γ = 1e-6 relative with every output free, more once saturated outputs leave a free set
/// of smaller σ_min.
const WLS_MET_RELATIVE: f64 = 1e-5;
/// Weighted least squares' objective at its answer may exceed that at another admissible
/// command by rounding alone: this share of it (both are sums of a few squares of order 1
/// computed to about 1e-15, and the other command's demand error, up to 1e-9 from the linear
/// program, weighs γ·1e-18).
const WLS_OBJECTIVE_SLACK: f64 = 1e-9;
/// Required accuracy of A·Kn = I after reconfiguration, absolute.
const IDENTITY_TOLERANCE: f64 = 1e-10;

fn problem(name: &str) -> MixingProblem {
    parse_problem::<MixingRequest>(&fixture_bytes(name)).unwrap_or_else(|e| panic!("{name}: {e:?}"))
}

fn fixture_effectiveness(name: &str) -> Effectiveness {
    let problem = problem(name);
    problem.plant.effectiveness(problem.dofs)
}

fn allocator(effectiveness: Effectiveness) -> Allocator {
    allocator_with(effectiveness, &AllocationOptions::default())
}

fn relative_miss(allocation: &mixlogic_core::allocation::Allocation) -> f64 {
    allocation.relative_error.unwrap_or(0.0)
}

fn axis(m: usize, j: usize, value: f64) -> Vec<f64> {
    (0..m)
        .map(|row| if row == j { value } else { 0.0 })
        .collect()
}

/// Demands of every kind for a vehicle: each axis at half, 1.2 times and 3 times its linear
/// limit, both signs, and a mixed demand at 0.3 and 4 times the limits.
fn demands(allocator: &Allocator) -> Vec<Vec<f64>> {
    let limits = &allocator.reconfiguration().diagnostics.max_demand;
    let m = limits.len();
    let mut demands = Vec::new();
    for (j, limit) in limits.iter().enumerate() {
        for factor in [0.5, -1.2, 3.0] {
            demands.push(axis(m, j, factor * limit));
        }
    }
    for factor in [0.3, 4.0] {
        demands.push(
            limits
                .iter()
                .enumerate()
                .map(|(j, limit)| factor * limit * if j % 2 == 0 { 1.0 } else { -0.7 })
                .collect(),
        );
    }
    demands
}

#[test]
fn every_method_keeps_every_command_within_its_limit() {
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        for demand in demands(&allocator) {
            for method in Method::ALL {
                let allocation = allocator.allocate(method, &demand).unwrap();
                for (i, output) in allocator.effectiveness().outputs.iter().enumerate() {
                    let u = allocation.normalized[i];
                    assert!(u.abs() <= 1.0, "{name} {method:?}: u[{i}] = {u}");
                    assert!(
                        (allocation.commands[i] - u * output.max).abs() <= 1e-15 * output.max,
                        "{name} {method:?}: physical command"
                    );
                }
                assert!(allocation.converged, "{name} {method:?} did not converge");
            }
        }
    }
}

#[test]
fn every_method_agrees_with_the_pseudo_inverse_while_it_is_unsaturated() {
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        let limits = &allocator.reconfiguration().diagnostics.max_demand;
        let m = limits.len();
        // Each axis at 0.8/m of its limit: at most 0.8 of any command's range in total.
        let demand: Vec<f64> = limits
            .iter()
            .enumerate()
            .map(|(j, limit)| 0.8 / m as f64 * limit * if j % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let baseline = allocator.allocate(Method::PseudoInverse, &demand).unwrap();
        assert!(baseline.saturated.is_empty(), "{name}: not unsaturated");
        assert!(relative_miss(&baseline) <= MET_RELATIVE, "{name}");
        assert_eq!(baseline.attainable, Some(true), "{name}");
        for method in [Method::Redistributed, Method::Wls, Method::Direct] {
            let allocation = allocator.allocate(method, &demand).unwrap();
            let difference = allocation
                .normalized
                .iter()
                .zip(&baseline.normalized)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                difference <= METHOD_AGREEMENT,
                "{name} {method:?}: differs from the pseudo-inverse by {difference:e}"
            );
            assert_eq!(allocation.attainable, Some(true), "{name} {method:?}");
        }
    }
}

#[test]
fn constrained_methods_reach_demands_beyond_the_linear_limit() {
    let mut reached = 0;
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        let m = allocator.effectiveness().dofs.len();
        for authority in allocator.attainable_maxima().unwrap() {
            // Only axes where Kmix leaves at least 20 % of the authority unused.
            if authority.ratio_positive() < 1.2 {
                continue;
            }
            let j = allocator
                .effectiveness()
                .dofs
                .position(authority.dof)
                .unwrap();
            let demand = axis(m, j, 1.1 * authority.linear_limit_positive);
            let baseline = allocator.allocate(Method::PseudoInverse, &demand).unwrap();
            assert!(
                relative_miss(&baseline) > 1e-3,
                "{name} {:?}: the pseudo-inverse should miss",
                authority.dof
            );
            assert_eq!(
                baseline.attainable,
                Some(true),
                "{name}: the demand is attainable"
            );
            for (method, met) in [
                (Method::Wls, WLS_MET_RELATIVE),
                (Method::Direct, MET_RELATIVE),
            ] {
                let allocation = allocator.allocate(method, &demand).unwrap();
                assert!(
                    relative_miss(&allocation) <= met,
                    "{name} {method:?} {:?}: misses by {:e}",
                    authority.dof,
                    relative_miss(&allocation)
                );
            }
            let redistributed = allocator.allocate(Method::Redistributed, &demand).unwrap();
            assert!(
                relative_miss(&redistributed) < relative_miss(&baseline),
                "{name} {:?}: redistribution does not improve on clipping",
                authority.dof
            );
            if relative_miss(&redistributed) <= MET_RELATIVE {
                reached += 1;
            }
        }
    }
    assert!(
        reached > 0,
        "redistribution met no demand beyond the linear limit"
    );
}

#[test]
fn direct_allocation_keeps_the_direction_of_an_unattainable_demand() {
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        let limits = allocator.reconfiguration().diagnostics.max_demand.clone();
        let demand: Vec<f64> = limits
            .iter()
            .enumerate()
            .map(|(j, limit)| 50.0 * limit * if j % 2 == 0 { 1.0 } else { -0.5 })
            .collect();
        let allocation = allocator.allocate(Method::Direct, &demand).unwrap();
        let scale = allocation.demand_scale.unwrap();
        assert!(scale < 1.0 && scale > 0.0, "{name}: λ = {scale}");
        assert_eq!(allocation.attainable, Some(false), "{name}");
        let demand_norm = demand.iter().map(|d| d * d).sum::<f64>().sqrt();
        for (achieved, wanted) in allocation.achieved.iter().zip(&demand) {
            assert!(
                (achieved - scale * wanted).abs() <= 1e-7 * demand_norm * scale,
                "{name}: achieved {:?} is not λ·d",
                allocation.achieved
            );
        }
        // The pseudo-inverse, clipped, bends the direction; direct does not.
        let clipped = allocator.allocate(Method::PseudoInverse, &demand).unwrap();
        let cosine = |a: &[f64]| {
            let dot: f64 = a.iter().zip(&demand).map(|(x, y)| x * y).sum();
            dot / (a.iter().map(|x| x * x).sum::<f64>().sqrt() * demand_norm)
        };
        assert!(cosine(&allocation.achieved) >= 1.0 - 1e-12, "{name}");
        assert!(
            cosine(&allocation.achieved) >= cosine(&clipped.achieved),
            "{name}"
        );
    }
}

#[test]
fn attainable_maximum_is_at_least_the_linear_limit() {
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        for authority in allocator.attainable_maxima().unwrap() {
            assert!(
                authority.attainable_positive >= authority.linear_limit_positive * (1.0 - 1e-9),
                "{name} {:?}: {} < {}",
                authority.dof,
                authority.attainable_positive,
                authority.linear_limit_positive
            );
            assert!(authority.ratio_positive() >= 1.0 - 1e-9);
        }
    }
}

/// A small effectiveness matrix with made-up outputs (surfaces of 10°).
fn constructed(dofs: &[Dof], columns: &[&[f64]]) -> Effectiveness {
    constructed_within(dofs, columns, &vec![Bounds::SYMMETRIC; columns.len()])
}

/// The same with each output's normalized bounds.
fn constructed_within(dofs: &[Dof], columns: &[&[f64]], bounds: &[Bounds]) -> Effectiveness {
    let set = DofSet::new(dofs).unwrap();
    let outputs = (0..columns.len())
        .map(|i| {
            let max = 10f64.to_radians();
            Output {
                kind: OutputKind::Surface,
                effector: EffectorRef::Surface(i),
                effector_name: format!("S{i}").into(),
                max,
                bounds: bounds[i],
                limits: CommandLimits {
                    min: bounds[i].lower * max,
                    max: bounds[i].upper * max,
                },
                unit: None,
            }
        })
        .collect();
    Effectiveness {
        dofs: set,
        outputs,
        matrix: Mat::from_fn(dofs.len(), columns.len(), |r, c| columns[c][r]),
    }
}

/// max a s.t. A·u = a·sign·e_j, lower ≤ u ≤ upper, by enumerating the vertices of the
/// feasible polytope in (u, a): n − m + 1 of the u_i sit at a bound and the m equations fix
/// the other m − 1 and a.
fn brute_force_axis_maximum(a: &Mat<f64>, j: usize, sign: f64, bounds: &[Bounds]) -> f64 {
    let (m, n) = a.shape();
    let mut best = 0.0_f64;
    let fixed_count = n + 1 - m;
    for mask in 0u32..(1 << n) {
        if mask.count_ones() as usize != fixed_count {
            continue;
        }
        let fixed: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let loose: Vec<usize> = (0..n).filter(|i| mask & (1 << i) == 0).collect();
        for signs in 0u32..(1 << fixed_count) {
            let values: Vec<f64> = fixed
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    if signs & (1 << k) != 0 {
                        bounds[i].upper
                    } else {
                        bounds[i].lower
                    }
                })
                .collect();
            // Unknowns: u_loose (m − 1 of them) and a. M·x = −A_fixed·values with
            // M = [A_loose, −e_j].
            let matrix = Mat::from_fn(m, m, |r, c| {
                if c < loose.len() {
                    a[(r, loose[c])]
                } else if r == j {
                    -sign
                } else {
                    0.0
                }
            });
            let rhs = Mat::from_fn(m, 1, |r, _| {
                -fixed
                    .iter()
                    .zip(&values)
                    .map(|(&i, v)| a[(r, i)] * v)
                    .sum::<f64>()
            });
            let lu = matrix.partial_piv_lu();
            use faer::linalg::solvers::Solve;
            let x = lu.solve(&rhs);
            if (0..m).any(|k| !x[(k, 0)].is_finite()) {
                continue;
            }
            let residual = &matrix * &x - &rhs;
            if (0..m).any(|k| residual[(k, 0)].abs() > 1e-9) {
                continue;
            }
            let admissible = (0..loose.len()).all(|k| {
                let b = bounds[loose[k]];
                x[(k, 0)] <= b.upper + 1e-9 && x[(k, 0)] >= b.lower - 1e-9
            });
            if admissible {
                best = best.max(x[(m - 1, 0)]);
            }
        }
    }
    best
}

const ONE_SIDED: Bounds = Bounds {
    lower: 0.0,
    upper: 1.0,
};
const MOSTLY_DOWN: Bounds = Bounds {
    lower: -1.0,
    upper: 0.25,
};

#[test]
fn attainable_maxima_equal_brute_force_vertex_enumeration_both_ways() {
    let columns: [&[f64]; 5] = [
        &[1.0, 0.2, -0.3],
        &[-0.8, 0.5, 0.1],
        &[0.3, -1.1, 0.4],
        &[0.05, 0.3, 0.9],
        &[0.6, 0.6, -0.6],
    ];
    let cases: [(&str, [Bounds; 5]); 3] = [
        ("symmetric", [Bounds::SYMMETRIC; 5]),
        (
            "two jets",
            [
                ONE_SIDED,
                Bounds::SYMMETRIC,
                Bounds::SYMMETRIC,
                ONE_SIDED,
                Bounds::SYMMETRIC,
            ],
        ),
        (
            "asymmetric throttles",
            [
                MOSTLY_DOWN,
                Bounds::SYMMETRIC,
                MOSTLY_DOWN,
                Bounds::SYMMETRIC,
                ONE_SIDED,
            ],
        ),
    ];
    for (name, bounds) in cases {
        let effectiveness =
            constructed_within(&[Dof::Roll, Dof::Pitch, Dof::Yaw], &columns, &bounds);
        let a = effectiveness.matrix.clone();
        let allocator = allocator(effectiveness);
        for (j, authority) in allocator.attainable_maxima().unwrap().iter().enumerate() {
            for (sign, reached, linear) in [
                (
                    1.0,
                    authority.attainable_positive,
                    authority.linear_limit_positive,
                ),
                (
                    -1.0,
                    authority.attainable_negative,
                    authority.linear_limit_negative,
                ),
            ] {
                let expected = brute_force_axis_maximum(&a, j, sign, &bounds);
                assert!(
                    (reached - expected).abs() <= 1e-7 * expected.max(1e-12),
                    "{name} axis {j} sign {sign}: LP {reached} vs vertices {expected}"
                );
                assert!(
                    reached >= linear * (1.0 - 1e-9),
                    "{name} axis {j} sign {sign}"
                );
            }
        }
    }
}

/// The convex hull of points (Andrew's monotone chain) and its area.
fn hull_area(mut points: Vec<(f64, f64)>) -> f64 {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Vec<(f64, f64)> = if pass == 0 {
            points.clone()
        } else {
            points.iter().rev().copied().collect()
        };
        for p in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let mut twice = 0.0;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        twice += a.0 * b.1 - b.0 * a.1;
    }
    twice.abs() / 2.0
}

#[test]
fn attainable_area_matches_the_hull_of_every_vertex_command() {
    let columns: [&[f64]; 4] = [&[1.0, 0.2], &[-0.4, 0.9], &[0.7, 0.7], &[0.1, -0.5]];
    let cases: [(&str, [Bounds; 4]); 3] = [
        ("symmetric", [Bounds::SYMMETRIC; 4]),
        (
            "one jet",
            [
                Bounds::SYMMETRIC,
                ONE_SIDED,
                Bounds::SYMMETRIC,
                Bounds::SYMMETRIC,
            ],
        ),
        (
            "asymmetric",
            [MOSTLY_DOWN, Bounds::SYMMETRIC, ONE_SIDED, MOSTLY_DOWN],
        ),
    ];
    for (name, bounds) in cases {
        let effectiveness = constructed_within(&[Dof::Roll, Dof::Pitch], &columns, &bounds);
        let allocator = allocator(effectiveness);
        let volume = allocator.attainable_volume().unwrap();
        let vertices: Vec<(f64, f64)> = (0u32..16)
            .map(|mask| {
                (0..4).fold((0.0, 0.0), |sum, i| {
                    let u = if mask & (1 << i) != 0 {
                        bounds[i].upper
                    } else {
                        bounds[i].lower
                    };
                    (sum.0 + u * columns[i][0], sum.1 + u * columns[i][1])
                })
            })
            .collect();
        let expected = hull_area(vertices);
        assert!(
            (volume.attainable_set - expected).abs() <= 1e-12 * expected,
            "{name}: {volume:?} vs {expected}"
        );

        // Π = {d : lower ≤ Kn·d ≤ upper} by counting the points of a fine grid inside it.
        let kn = &allocator.reconfiguration().normalized;
        let extent = 3.0;
        let steps = 1200;
        let cell = 2.0 * extent / steps as f64;
        let mut inside = 0usize;
        for ix in 0..steps {
            for iy in 0..steps {
                let x = -extent + (ix as f64 + 0.5) * cell;
                let y = -extent + (iy as f64 + 0.5) * cell;
                if (0..4).all(|i| {
                    let u = kn[(i, 0)] * x + kn[(i, 1)] * y;
                    u <= bounds[i].upper && u >= bounds[i].lower
                }) {
                    inside += 1;
                }
            }
        }
        let counted = inside as f64 * cell * cell;
        assert!(
            (volume.pseudo_inverse - counted).abs() <= 0.01 * counted.max(cell * cell * 100.0),
            "{name}: {} vs grid {counted}",
            volume.pseudo_inverse
        );
        assert!(
            volume.share >= 0.0 && volume.share <= 1.0,
            "{name}: {volume:?}"
        );
    }
}

#[test]
fn three_dof_fixtures_report_a_volume_share_within_one() {
    let mut checked = 0;
    for name in fixture_names() {
        let allocator = allocator(fixture_effectiveness(&name));
        let m = allocator.effectiveness().dofs.len();
        match allocator.attainable_volume() {
            Some(volume) => {
                assert!((2..=3).contains(&m));
                assert!(volume.attainable_set > 0.0, "{name}");
                assert!(
                    volume.share > 0.0 && volume.share <= 1.0 + 1e-9,
                    "{name}: {volume:?}"
                );
                checked += 1;
            }
            None => assert!(!(2..=3).contains(&m), "{name}"),
        }
    }
    assert!(checked >= 2, "too few fixtures with 2 or 3 DOFs");
}

fn multi_boost() -> Effectiveness {
    fixture_effectiveness("multi_boost_6dof")
}

fn failure(name: &str, mode: FailureModeSpec) -> FailureSpec {
    FailureSpec {
        effector: name.to_string(),
        mode,
    }
}

#[test]
fn a_failed_engine_has_zero_rows_and_the_rest_still_decouples() {
    let effectiveness = multi_boost();
    let failures =
        Failures::new(&effectiveness, &[failure("SSME-2", FailureModeSpec::Off)]).unwrap();
    let weights = Weights::uniform(&effectiveness);
    let allocator = Allocator::new(
        effectiveness.clone(),
        &failures,
        &weights,
        &AllocationOptions::default(),
    )
    .unwrap();
    let reconfiguration = allocator.reconfiguration();
    let (n, m) = reconfiguration.normalized.shape();
    assert_eq!(n, effectiveness.outputs.len(), "row positions are kept");
    let mut failed_rows = 0;
    for (i, output) in effectiveness.outputs.iter().enumerate() {
        if &*output.effector_name == "SSME-2" {
            failed_rows += 1;
            assert!(reconfiguration.states[i].is_failed());
            for j in 0..m {
                assert!(
                    reconfiguration.normalized[(i, j)].to_bits() == 0,
                    "Kn row {i}"
                );
                assert!(
                    reconfiguration.matrix[(i, j)].to_bits() == 0,
                    "Kmix row {i}"
                );
            }
        }
    }
    assert_eq!(failed_rows, 2, "SSME-2 has a pitch and a yaw gimbal");
    let product = &effectiveness.matrix * &reconfiguration.normalized;
    for i in 0..m {
        for j in 0..m {
            let identity = if i == j { 1.0 } else { 0.0 };
            assert!((product[(i, j)] - identity).abs() <= IDENTITY_TOLERANCE);
        }
    }
    assert!(reconfiguration.diagnostics.identity_residual <= IDENTITY_TOLERANCE);
    for method in Method::ALL {
        let allocation = allocator.allocate(method, &vec![0.01; m]).unwrap();
        for (i, output) in effectiveness.outputs.iter().enumerate() {
            if &*output.effector_name == "SSME-2" {
                assert!(
                    allocation.normalized[i].to_bits() == 0,
                    "{method:?} commands SSME-2"
                );
            }
        }
    }
}

#[test]
fn losing_every_engine_that_rolls_is_rank_deficient() {
    let effectiveness = multi_boost();
    let everything: Vec<FailureSpec> = effectiveness
        .outputs
        .iter()
        .map(|output| output.effector_name.to_string())
        .fold(Vec::<String>::new(), |mut names, name| {
            if !names.contains(&name) {
                names.push(name);
            }
            names
        })
        .iter()
        .map(|name| failure(name, FailureModeSpec::Off))
        .collect();
    let failures = Failures::new(&effectiveness, &everything).unwrap();
    let weights = Weights::uniform(&effectiveness);
    let result = Allocator::new(
        effectiveness,
        &failures,
        &weights,
        &AllocationOptions::default(),
    );
    assert!(matches!(result, Err(MixingError::RankDeficient { .. })));
}

#[test]
fn a_stuck_gimbal_disturbance_is_cancelled() {
    let effectiveness = multi_boost();
    let stuck = FailureModeSpec::Stuck(StuckPositionSpec {
        pitch_deg: Some(3.0),
        yaw_deg: Some(-2.0),
        ..StuckPositionSpec::default()
    });
    let failures = Failures::new(&effectiveness, &[failure("SSME-1", stuck)]).unwrap();
    let weights = Weights::uniform(&effectiveness);
    let allocator = Allocator::new(
        effectiveness.clone(),
        &failures,
        &weights,
        &AllocationOptions::default(),
    )
    .unwrap();
    let reconfiguration = allocator.reconfiguration();
    let disturbance = &reconfiguration.disturbance;
    let size = disturbance.iter().map(|d| d * d).sum::<f64>().sqrt();
    assert!(size > 0.0, "a stuck gimbal disturbs");
    assert!(reconfiguration.offset_within_limits);
    // The offset cancels the disturbance: A·(held + offset) = 0.
    let mut u = reconfiguration.offset_normalized.clone();
    for (i, state) in reconfiguration.states.iter().enumerate() {
        if let Some(held) = state.held() {
            u[i] = held;
        }
    }
    let (m, n) = effectiveness.matrix.shape();
    for row in 0..m {
        let total: f64 = (0..n).map(|i| effectiveness.matrix[(row, i)] * u[i]).sum();
        assert!(total.abs() <= 1e-10 * size, "row {row}: {total}");
    }
    let pitch_row = effectiveness
        .outputs
        .iter()
        .position(|o| &*o.effector_name == "SSME-1" && o.kind == OutputKind::PitchGimbal)
        .unwrap();
    assert!((u[pitch_row] - 3.0 / 10.5).abs() <= 1e-12);
    // Every method holding zero acceleration cancels the disturbance too.
    for method in Method::ALL {
        let allocation = allocator.allocate(method, &vec![0.0; m]).unwrap();
        let achieved = allocation
            .achieved
            .iter()
            .map(|a| a * a)
            .sum::<f64>()
            .sqrt();
        assert!(
            achieved <= 1e-6 * size,
            "{method:?}: {achieved:e} left of {size:e}"
        );
        assert!((allocation.normalized[pitch_row] - 3.0 / 10.5).abs() <= 1e-12);
    }
}

#[test]
fn failure_faults_are_located() {
    let effectiveness = multi_boost();
    let errors = Failures::new(
        &effectiveness,
        &[
            failure(
                "SSME-1",
                FailureModeSpec::Stuck(StuckPositionSpec {
                    pitch_deg: Some(11.0),
                    deflection_deg: Some(1.0),
                    ..StuckPositionSpec::default()
                }),
            ),
            failure("Nope", FailureModeSpec::Off),
            failure("SSME-1", FailureModeSpec::Off),
            failure(
                "Booster-4",
                FailureModeSpec::Stuck(StuckPositionSpec {
                    fraction: Some(f64::NAN),
                    ..StuckPositionSpec::default()
                }),
            ),
        ],
    )
    .unwrap_err();
    let paths: Vec<String> = errors.iter().map(|e| e.path.to_string()).collect();
    assert_eq!(
        paths,
        vec![
            "/failures/0/deflection_deg",
            "/failures/0/pitch_deg",
            "/failures/1/effector",
            "/failures/2/effector",
            "/failures/3/fraction",
        ],
        "{errors:?}"
    );
}

/// Three engines over roll, pitch and yaw: two on the centreline gimbal in pitch and yaw
/// (no roll moment), and `Roller`, off the centreline, gimbals in pitch only; its loss
/// leaves roll unreachable.
fn roll_vehicle() -> Effectiveness {
    let engine = |name: &str, position: [f64; 3], gimbal| EngineSpec {
        name: name.into(),
        thrust: 10_000.0,
        position,
        elevation_deg: 0.0,
        azimuth_deg: 0.0,
        gimbal: Some(gimbal),
        throttle_max_fraction: None,
        throttle_min_fraction: None,
    };
    let double = GimbalSpec::Double {
        max_pitch_deg: 5.0,
        max_yaw_deg: 5.0,
    };
    let vehicle = Vehicle::new(VehicleSpec {
        title: "roll test".to_string(),
        mass: 1000.0,
        cg: [0.0, 0.0, 0.0],
        inertia: InertiaSpec {
            ixx: 1e4,
            iyy: 5e4,
            izz: 5e4,
            ixy: 0.0,
            ixz: 0.0,
            iyz: 0.0,
        },
        aero: None,
        engines: vec![
            engine("Centre-A", [-10.0, 0.0, 0.0], double),
            engine("Centre-B", [-12.0, 0.0, 0.0], double),
            engine(
                "Roller",
                [-10.0, 5.0, 0.0],
                GimbalSpec::Single {
                    max_pitch_deg: 5.0,
                    max_yaw_deg: 0.0,
                },
            ),
        ],
        surfaces: Vec::new(),
    })
    .unwrap();
    effectiveness(
        &vehicle,
        DofSet::new(&[Dof::Roll, Dof::Pitch, Dof::Yaw]).unwrap(),
    )
}

#[test]
fn what_if_flags_the_engine_whose_loss_makes_roll_unreachable() {
    let effectiveness = roll_vehicle();
    let weights = Weights::uniform(&effectiveness);
    let what_if = failure_what_if(
        &effectiveness,
        &Failures::none(&effectiveness),
        &weights,
        &Default::default(),
        false,
    )
    .unwrap();
    assert_eq!(what_if.cases.len(), 3);
    let worst = &what_if.cases[0];
    assert_eq!(worst.effectors, vec!["Roller".to_string()]);
    assert_eq!(worst.rank, 2);
    assert_eq!(worst.unreachable_described, vec!["roll".to_string()]);
    for case in &what_if.cases[1..] {
        assert_eq!(case.rank, 3, "{case:?}");
        assert!(case.unreachable.is_empty());
        assert!(case.worst_ratio > 0.0 && case.worst_ratio <= 1.0 + 1e-12);
    }
    let with_pairs = failure_what_if(
        &effectiveness,
        &Failures::none(&effectiveness),
        &weights,
        &Default::default(),
        true,
    )
    .unwrap();
    assert_eq!(with_pairs.cases.len(), 3 + 3);
    assert!(with_pairs.cases[0].rank <= 2);
}

#[test]
fn what_if_on_the_multi_boost_covers_every_effector_worst_first() {
    let effectiveness = multi_boost();
    let weights = Weights::uniform(&effectiveness);
    let what_if = failure_what_if(
        &effectiveness,
        &Failures::none(&effectiveness),
        &weights,
        &Default::default(),
        false,
    )
    .unwrap();
    assert_eq!(what_if.cases.len(), 9, "nine engines");
    for pair in what_if.cases.windows(2) {
        assert!(
            (pair[0].rank, pair[0].worst_ratio) <= (pair[1].rank, pair[1].worst_ratio),
            "{pair:?}"
        );
    }
}

#[test]
fn a_heavy_weight_moves_effort_off_an_effector() {
    let effectiveness = multi_boost();
    let failures = Failures::none(&effectiveness);
    let plain = allocator(effectiveness.clone());
    let heavy = Weights::new(
        &effectiveness,
        &WeightsSpec {
            effector_weights: vec![("Booster-4".to_string(), 100.0)],
            dof_weights: Vec::new(),
        },
    )
    .unwrap();
    let weighted = Allocator::new(
        effectiveness.clone(),
        &failures,
        &heavy,
        &AllocationOptions::default(),
    )
    .unwrap();
    let rows: Vec<usize> = effectiveness
        .outputs
        .iter()
        .enumerate()
        .filter(|(_, o)| &*o.effector_name == "Booster-4")
        .map(|(i, _)| i)
        .collect();
    let m = effectiveness.dofs.len();
    let effort = |allocator: &Allocator, j: usize| -> f64 {
        rows.iter()
            .map(|&i| allocator.reconfiguration().normalized[(i, j)].powi(2))
            .sum()
    };
    for j in 0..m {
        assert!(
            effort(&weighted, j) < 0.5 * effort(&plain, j) || effort(&plain, j) < 1e-20,
            "DOF {j}: {} vs {}",
            effort(&weighted, j),
            effort(&plain, j)
        );
    }
    let product = &effectiveness.matrix * &weighted.reconfiguration().normalized;
    for i in 0..m {
        for j in 0..m {
            let identity = if i == j { 1.0 } else { 0.0 };
            assert!((product[(i, j)] - identity).abs() <= IDENTITY_TOLERANCE);
        }
    }
    // WLS with the same weights agrees with the weighted pseudo-inverse when unsaturated.
    let demand: Vec<f64> = weighted
        .reconfiguration()
        .diagnostics
        .max_demand
        .iter()
        .map(|limit| 0.1 * limit)
        .collect();
    let linear = weighted.allocate(Method::PseudoInverse, &demand).unwrap();
    let wls = weighted
        .wls(&demand, weighted.position_setting(), None)
        .unwrap();
    for (a, b) in linear.normalized.iter().zip(&wls.normalized) {
        assert!((a - b).abs() <= METHOD_AGREEMENT);
    }
}

#[test]
fn weight_faults_are_located() {
    let effectiveness = fixture_effectiveness("rocket_plane_tvc");
    let errors = Weights::new(
        &effectiveness,
        &WeightsSpec {
            effector_weights: vec![("Engine-1".to_string(), 0.0), ("Ghost".to_string(), 1.0)],
            dof_weights: vec![(Dof::Az, 2.0), (Dof::Roll, 1e9)],
        },
    )
    .unwrap_err();
    let paths: Vec<String> = errors.iter().map(|e| e.path.to_string()).collect();
    assert_eq!(
        paths,
        vec![
            "/options/effector_weights/Engine-1",
            "/options/effector_weights/Ghost",
            "/options/dof_weights/az",
            "/options/dof_weights/roll",
        ]
    );
}

#[test]
fn warm_started_wls_repeats_its_answer_in_one_iteration() {
    let allocator = allocator(multi_boost());
    let limits = allocator.reconfiguration().diagnostics.max_demand.clone();
    let demand: Vec<f64> = limits.iter().map(|limit| 0.9 * limit).collect();
    let cold = allocator
        .wls(&demand, allocator.position_setting(), None)
        .unwrap();
    assert!(cold.iterations > 1, "the demand saturates something");
    let warm = allocator
        .wls(
            &demand,
            allocator.position_setting(),
            cold.warm_start.as_ref(),
        )
        .unwrap();
    assert_eq!(warm.iterations, 1);
    for (a, b) in cold.normalized.iter().zip(&warm.normalized) {
        assert!((a - b).abs() <= 1e-9);
    }
}

/// On an attainable demand, weighted least squares' objective ‖u‖² + γ·‖A·u − d‖² (γ as
/// given, uniform weights) at its answer and at direct's admissible exact command, and
/// whether the answer converged. Weighted least squares trades demand error for effort (γ
/// is finite), so it need not meet an attainable demand exactly: near the edge of the
/// attainable set, where saturated outputs leave a free set of small σ_min, it misses by
/// more than 1/γ. What it guarantees is its optimum: the first is at most the second.
fn wls_and_exact_objectives(effectiveness: &Effectiveness, demand: &[f64]) -> (f64, f64, bool) {
    let options = AllocationOptions {
        wls_gamma_scaling: GammaScaling::AsGiven,
        ..AllocationOptions::default()
    };
    let allocator = allocator_with(effectiveness.clone(), &options);
    let wls = allocator
        .wls(demand, allocator.position_setting(), None)
        .unwrap();
    let exact = allocator.allocate(Method::Direct, demand).unwrap();
    assert_eq!(exact.attainable, Some(true));
    let objective = |allocation: &mixlogic_core::allocation::Allocation| {
        let effort: f64 = allocation.normalized.iter().map(|u| u * u).sum();
        let miss: f64 = allocation.error.iter().map(|e| e * e).sum();
        effort + options.wls_gamma * miss
    };
    (objective(&wls), objective(&exact), wls.converged)
}

/// A random vehicle and demand (found by the property test below) where the demand lies
/// just inside the attainable set and weighted least squares misses it by 1.5e-5 relative,
/// more than 1/γ: its answer is still its optimum.
#[test]
fn wls_near_the_edge_of_the_attainable_set_is_its_optimum() {
    let entries = [
        -0.26748636236238676,
        0.43388041271822175,
        -0.6010350261448141,
        -0.03345174733667652,
        -0.8616292328717841,
        0.772978124145191,
        -0.09436520800052464,
        0.6628486927045258,
        0.7514815324989385,
        0.9014926310894135,
        0.37199315895764,
        0.47962834977076985,
        0.3521279172722698,
        0.5983055528224053,
        -0.6686311763402372,
    ];
    let demand = [-0.522127210368555, 0.08180586228777956, 1.3682570039437605];
    let columns: Vec<&[f64]> = entries.chunks(3).collect();
    let effectiveness = constructed(&[Dof::Roll, Dof::Pitch, Dof::Yaw], &columns);
    let default = allocator(effectiveness.clone());
    let miss = relative_miss(
        &default
            .wls(&demand, default.position_setting(), None)
            .unwrap(),
    );
    assert!(miss > 1e-6, "the case misses by more than 1/γ: {miss}");
    let (wls, exact, converged) = wls_and_exact_objectives(&effectiveness, &demand);
    assert!(converged);
    assert!(
        wls <= exact * (1.0 + WLS_OBJECTIVE_SLACK),
        "wls {wls} above the exact command's {exact}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On random 3-DOF vehicles of five outputs and random demands: every method stays in
    /// the box, direct keeps the demand's direction, and a demand that direct shows
    /// attainable is met by weighted least squares too.
    #[test]
    fn methods_respect_limits_on_random_vehicles(
        entries in proptest::collection::vec(-1.0f64..1.0, 15),
        demand in proptest::collection::vec(-3.0f64..3.0, 3),
    ) {
        let columns: Vec<&[f64]> = entries.chunks(3).collect();
        let effectiveness = constructed(&[Dof::Roll, Dof::Pitch, Dof::Yaw], &columns);
        let failures = Failures::none(&effectiveness);
        let weights = Weights::uniform(&effectiveness);
        let Ok(allocator) = Allocator::new(effectiveness, &failures, &weights, &AllocationOptions::default()) else {
            return Ok(());
        };
        prop_assume!(allocator.reconfiguration().diagnostics.condition_number < 1e3);
        let direct = allocator.allocate(Method::Direct, &demand).unwrap();
        for method in Method::ALL {
            let allocation = allocator.allocate(method, &demand).unwrap();
            prop_assert!(allocation.normalized.iter().all(|u| u.abs() <= 1.0));
            prop_assert_eq!(allocation.attainable, direct.attainable);
        }
        let scale = direct.demand_scale.unwrap().min(1.0);
        let size = demand.iter().map(|d| d * d).sum::<f64>().sqrt();
        for (achieved, wanted) in direct.achieved.iter().zip(&demand) {
            prop_assert!((achieved - scale * wanted).abs() <= 1e-6 * size);
        }
        if direct.attainable == Some(true) {
            let (wls, exact, converged) = wls_and_exact_objectives(allocator.effectiveness(), &demand);
            prop_assert!(converged);
            prop_assert!(
                wls <= exact * (1.0 + WLS_OBJECTIVE_SLACK),
                "wls {wls} above the exact command's {exact}"
            );
        }
    }
}
