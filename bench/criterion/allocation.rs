//! Benchmarks of constrained allocation on `fixtures/multi_boost_6dof.request.json` (six
//! DOFs, nine engines, 24 outputs), per call on one core:
//!
//! - `symmetric`: the fixture as shipped, position limits only;
//! - `asymmetric + rate`: the six booster throttles limited to −10 %..+37.5 % of nominal
//!   thrust (asymmetric), and every output rate-limited to previous ± 30 % of its range per
//!   step, from the previous command of a gentle demand: the saturating demand runs into
//!   rate bounds as well as position limits.
//!
//! Targets, with asymmetric and rate limits active: `wls` and `redistributed` ≤ 50 µs,
//! `direct` ≤ 20 µs, attainable maxima of the six DOFs ≤ 100 µs.

use criterion::{Criterion, criterion_group, criterion_main};
use mixlogic::wire::parse::parse_checked;
use mixlogic::wire::request::AllocateRequest;
use mixlogic_core::allocation::failures::Failures;
use mixlogic_core::allocation::problem::AllocationProblem;
use mixlogic_core::allocation::weights::Weights;
use mixlogic_core::allocation::what_if::failure_what_if;
use mixlogic_core::allocation::{AllocationOptions, Allocator, Method, Setting};
use serde_json::{Value, json};
use std::hint::black_box;

/// The fixture as an allocate request, the booster throttles made asymmetric when asked.
fn problem(asymmetric: bool) -> AllocationProblem {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/multi_boost_6dof.request.json"
    );
    let fixture: Value =
        serde_json::from_slice(&std::fs::read(path).expect("fixture is readable")).expect("json");
    let mut vehicle = fixture["vehicle"].clone();
    if asymmetric {
        for engine in vehicle["engines"].as_array_mut().expect("engines") {
            if engine.get("throttle").is_some() {
                engine["throttle"]["min_fraction"] = json!(-0.1);
            }
        }
    }
    let request = json!({"dofs": fixture["dofs"], "vehicle": vehicle, "demands": [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]});
    parse_checked::<AllocateRequest>(request.to_string().as_bytes()).expect("valid request")
}

fn allocator(problem: &AllocationProblem, options: &AllocationOptions) -> Allocator {
    let effectiveness = problem.problem.plant.effectiveness(problem.problem.dofs);
    let failures = Failures::none(&effectiveness);
    let weights = Weights::uniform(&effectiveness);
    Allocator::new(effectiveness, &failures, &weights, options).expect("full rank")
}

/// The rate-limited setting: previous = the `wls` answer to `gentle`, steps of 0.3.
fn rate_limited(allocator: &Allocator, gentle: &[f64]) -> Setting {
    let previous = allocator
        .allocate(Method::Wls, gentle)
        .expect("gentle demand allocates")
        .normalized;
    let position = allocator.position_setting();
    let step = vec![0.3; previous.len()];
    Setting {
        limits: position.limits.rate_limited(&previous, &step),
        preferred: position.preferred.clone(),
        reference: previous,
    }
}

fn multi_boost(criterion: &mut Criterion) {
    let options = AllocationOptions::default();
    for (label, asymmetric) in [("symmetric", false), ("asymmetric + rate", true)] {
        let allocator = allocator(&problem(asymmetric), &options);
        let limits = allocator.reconfiguration().diagnostics.max_demand.clone();
        // Every axis at 0.9 of its linear limit at once: several outputs saturate.
        let saturating: Vec<f64> = limits.iter().map(|limit| 0.9 * limit).collect();
        // Every axis at 0.1 of its linear limit: nothing saturates.
        let gentle: Vec<f64> = limits.iter().map(|limit| 0.1 * limit).collect();
        let setting = if asymmetric {
            rate_limited(&allocator, &gentle)
        } else {
            allocator.position_setting().clone()
        };
        for method in Method::ALL {
            criterion.bench_function(&format!("{label}: {} saturating", method.name()), |b| {
                b.iter(|| allocator.allocate_in(method, black_box(&saturating), &setting))
            });
        }
        for method in [Method::Redistributed, Method::Wls] {
            criterion.bench_function(&format!("{label}: {} unsaturated", method.name()), |b| {
                b.iter(|| allocator.allocate_in(method, black_box(&gentle), &setting))
            });
        }
        // Without the attainability linear program every answer otherwise runs.
        let unchecked = self::allocator(
            &problem(asymmetric),
            &AllocationOptions {
                check_attainability: false,
                ..options
            },
        );
        for method in [Method::PseudoInverse, Method::Redistributed, Method::Wls] {
            criterion.bench_function(
                &format!("{label}: {} saturating, no verdict", method.name()),
                |b| b.iter(|| unchecked.allocate_in(method, black_box(&saturating), &setting)),
            );
        }
        let cold = allocator
            .wls(&saturating, &setting, None)
            .expect("the demand allocates");
        criterion.bench_function(&format!("{label}: wls saturating warm-started"), |b| {
            b.iter(|| allocator.wls(black_box(&saturating), &setting, cold.warm_start.as_ref()))
        });
        criterion.bench_function(&format!("{label}: attainable maxima 6 DOFs"), |b| {
            b.iter(|| black_box(&allocator).attainable_maxima())
        });
    }
    let problem = problem(false);
    let effectiveness = problem.problem.plant.effectiveness(problem.problem.dofs);
    let failures = Failures::none(&effectiveness);
    let weights = Weights::uniform(&effectiveness);
    criterion.bench_function("what-if single failures (9 engines)", |bencher| {
        bencher.iter(|| {
            failure_what_if(
                black_box(&effectiveness),
                &Failures::none(&effectiveness),
                &weights,
                &options.mixing,
                false,
            )
        })
    });
    criterion.bench_function("prepare allocator", |bencher| {
        bencher.iter(|| {
            Allocator::new(
                black_box(effectiveness.clone()),
                &failures,
                &weights,
                &options,
            )
        })
    });
}

criterion_group!(benches, multi_boost);
criterion_main!(benches);
