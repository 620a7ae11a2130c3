//! Benchmarks of constrained allocation on `fixtures/multi_boost_6dof.request.json` (six
//! DOFs, nine engines, 24 outputs). Targets of issue 5, per call on one core: `wls` and
//! `redistributed` ≤ 50 µs, attainable maxima of the six DOFs ≤ 200 µs, the single-failure
//! what-if of every effector ≤ 1 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::allocation::failures::Failures;
use mixlogic_core::allocation::weights::Weights;
use mixlogic_core::allocation::what_if::failure_what_if;
use mixlogic_core::allocation::{AllocationOptions, Allocator, Method};
use mixlogic_core::effectiveness::effectiveness;
use std::hint::black_box;

fn multi_boost(criterion: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/multi_boost_6dof.request.json"
    );
    let bytes = std::fs::read(path).expect("fixture is readable");
    let problem = parse_problem::<MixingRequest>(&bytes).expect("fixture parses");
    let effectiveness = effectiveness(&problem.vehicle, problem.dofs);
    let failures = Failures::none(&effectiveness);
    let weights = Weights::uniform(&effectiveness);
    let options = AllocationOptions::default();
    let allocator = Allocator::new(effectiveness.clone(), &failures, &weights, &options)
        .expect("the fixture has full rank");
    let limits = allocator.reconfiguration().diagnostics.max_demand.clone();
    // Every axis at 0.9 of its linear limit at once: several outputs saturate.
    let saturating: Vec<f64> = limits.iter().map(|limit| 0.9 * limit).collect();
    // Every axis at 0.1 of its linear limit: nothing saturates.
    let gentle: Vec<f64> = limits.iter().map(|limit| 0.1 * limit).collect();

    for method in Method::ALL {
        criterion.bench_function(&format!("{} saturating", method.name()), |bencher| {
            bencher.iter(|| allocator.allocate(method, black_box(&saturating)))
        });
    }
    for method in [Method::Redistributed, Method::Wls] {
        criterion.bench_function(&format!("{} unsaturated", method.name()), |bencher| {
            bencher.iter(|| allocator.allocate(method, black_box(&gentle)))
        });
    }
    // Without the attainability linear program that a missed demand otherwise runs.
    let unchecked_options = AllocationOptions {
        check_attainability: false,
        ..options
    };
    let unchecked = Allocator::new(
        effectiveness.clone(),
        &failures,
        &weights,
        &unchecked_options,
    )
    .expect("the fixture has full rank");
    for method in Method::ALL {
        criterion.bench_function(
            &format!("{} saturating, no attainability check", method.name()),
            |bencher| bencher.iter(|| unchecked.allocate(method, black_box(&saturating))),
        );
    }
    let cold = allocator
        .wls(&saturating, None, None)
        .expect("the demand allocates");
    criterion.bench_function("wls saturating warm-started", |bencher| {
        bencher.iter(|| allocator.wls(black_box(&saturating), None, cold.warm_start.as_ref()))
    });
    criterion.bench_function("attainable maxima 6 DOFs", |bencher| {
        bencher.iter(|| black_box(&allocator).attainable_maxima())
    });
    criterion.bench_function("what-if single failures (9 engines)", |bencher| {
        bencher
            .iter(|| failure_what_if(black_box(&effectiveness), &weights, &options.mixing, false))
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
