//! Model build + Kmix + diagnostics for every fixture (`mixlogic_core::compute`), and the
//! whole pipeline from request bytes to result JSON as the service runs it on a cache miss.
//!
//! The benchmarks allocate through mimalloc, the allocator of the `mixlogic` binary, so that
//! they measure what the service does.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use mixlogic::cache::{CacheKey, CachedResult};
use mixlogic::wire::parse::{Checkable, parse_problem, parse_well_formed};
use mixlogic::wire::request::MixingRequest;
use mixlogic::wire::response::mixing::{MixingDocument, Rows};
use mixlogic::wire::response::writer::write_result_document;
use mixlogic_core::format::Heading;
use mixlogic_core::mixing::mix;
use mixlogic_core::{MixingProblem, ProblemSpec, compute};
use std::hint::black_box;
use std::path::Path;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn fixtures() -> Vec<(String, Vec<u8>)> {
    let directory = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut found: Vec<(String, Vec<u8>)> = std::fs::read_dir(&directory)
        .expect("fixtures/")
        .filter_map(|entry| {
            let path = entry.ok()?.path();
            let name = path
                .file_name()?
                .to_str()?
                .strip_suffix(".request.json")?
                .to_string();
            Some((name, std::fs::read(&path).ok()?))
        })
        .collect();
    found.sort();
    found
}

/// The fixture most of these benchmarks use, `multi_boost_6dof` (24 outputs, 6 DOFs): its
/// name and its request's bytes.
fn multi_boost() -> (&'static str, Vec<u8>) {
    let name = "multi_boost_6dof";
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(format!("{name}.request.json"));
    (name, std::fs::read(path).expect("the fixture's request"))
}

fn compute_every_fixture(c: &mut Criterion) {
    let mut group = c.benchmark_group("compute");
    for (name, bytes) in fixtures() {
        let problem = parse_problem::<MixingRequest>(&bytes).expect("fixture parses");
        group.bench_function(&name, |b| {
            b.iter(|| compute(black_box(&problem)).expect("full rank"))
        });
    }
    group.finish();
}

/// The two stages of `compute` for `multi_boost_6dof`: building A (eq. 6.3 in docs/method.md) and
/// the pseudo-inverse with its diagnostics (eq. 6.4 in docs/method.md).
fn compute_stages(c: &mut Criterion) {
    let mut group = c.benchmark_group("stages");
    let (name, bytes) = multi_boost();
    let problem = parse_problem::<MixingRequest>(&bytes).expect("fixture parses");
    group.bench_function(format!("{name}/effectiveness"), |b| {
        b.iter(|| black_box(&problem.plant).effectiveness(problem.dofs))
    });
    let built = problem.plant.effectiveness(problem.dofs);
    group.bench_function(format!("{name}/mix"), |b| {
        b.iter_batched(
            || built.clone(),
            |built| mix(built, &problem.options).expect("full rank"),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn bytes_to_json(c: &mut Criterion) {
    let mut group = c.benchmark_group("bytes_to_json");
    let (name, bytes) = multi_boost();
    group.bench_function(name, |b| {
        b.iter(|| {
            let document: MixingRequest = parse_well_formed(black_box(&bytes)).expect("parses");
            let problem = document.check().expect("valid");
            let report = compute(&problem).expect("full rank");
            let result = CachedResult::new(report, Heading::of(&problem));
            result
                .document(write_result_document)
                .expect("serializes")
                .bytes
                .len()
        })
    });
    group.finish();
}

/// Writing the JSON result document of a computed report, as the service does on a cache
/// miss: member by member with the span of each (`write_result_document`, serde_json per
/// member), and by serde_json as one document. The difference is the price of the spans that
/// let `?fields=` slice a stored document. (A hand-written writer measured here was within
/// 20 % of serde_json on most fixtures and gave way to it; the README has the figures.)
fn result_document(c: &mut Criterion) {
    let mut group = c.benchmark_group("document");
    for (name, bytes) in fixtures() {
        let problem = parse_problem::<MixingRequest>(&bytes).expect("fixture parses");
        let report = compute(&problem).expect("full rank");
        let heading = Heading::of(&problem);
        // serde_json writes the whole document (its name and title too, a few bytes the
        // writer leaves to each response).
        group.bench_function(format!("{name}/serde_json"), |b| {
            b.iter_batched(
                || CachedResult::new(report.clone(), heading.clone()),
                |result| {
                    result
                        .document(|report, out, _spans| {
                            serde_json::to_writer(out, &MixingDocument::new(report, &heading))
                        })
                        .expect("serializes")
                        .bytes
                        .len()
                },
                BatchSize::SmallInput,
            )
        });
        group.bench_function(format!("{name}/writer"), |b| {
            b.iter_batched(
                || CachedResult::new(report.clone(), Heading::of(&problem)),
                |result| {
                    result
                        .document(write_result_document)
                        .expect("serializes")
                        .bytes
                        .len()
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

/// The service's checking of a well-formed request: serde_json into the wire type, then the
/// domain's rules (`MixingProblem::new`).
fn parse_and_check(c: &mut Criterion) {
    let mut group = c.benchmark_group("parse_and_check");
    let (name, bytes) = multi_boost();
    let document: MixingRequest = serde_json::from_slice(&bytes).expect("parses");
    group.bench_function(format!("{name}/parse"), |b| {
        b.iter(|| parse_well_formed::<MixingRequest>(black_box(&bytes)).expect("parses"))
    });
    group.bench_function(format!("{name}/check"), |b| {
        b.iter(|| {
            MixingProblem::new(ProblemSpec::from(black_box(document.clone()))).expect("valid")
        })
    });
    group.finish();
}

/// Finding a request body seen before, on each fixture's body: its fingerprint, which every
/// `POST /v1/mixing` computes (foldhash, seeded), and the comparison with the body
/// remembered under it, made only to confirm a remembered fingerprint; beside them, the
/// SHA-256 and BLAKE3 digests a confirmation could take instead (the service once took
/// SHA-256's).
fn body_lookup(c: &mut Criterion) {
    use sha2::Digest as _;
    use std::hash::BuildHasher as _;
    let mut group = c.benchmark_group("body_lookup");
    let fingerprints = foldhash::quality::RandomState::default();
    for (name, bytes) in fixtures() {
        let remembered: std::sync::Arc<[u8]> = std::sync::Arc::from(bytes.as_slice());
        group.bench_function(format!("{name}/fingerprint"), |b| {
            b.iter(|| fingerprints.hash_one(black_box(bytes.as_slice())))
        });
        group.bench_function(format!("{name}/compare"), |b| {
            b.iter(|| black_box(&remembered)[..] == *black_box(bytes.as_slice()))
        });
        group.bench_function(format!("{name}/sha256"), |b| {
            b.iter(|| sha2::Sha256::digest(black_box(&bytes)))
        });
        group.bench_function(format!("{name}/blake3"), |b| {
            b.iter(|| blake3::hash(black_box(&bytes)))
        });
    }
    group.finish();
}

/// Two of the three steps a batch point cannot skip, for `multi_boost_6dof` (24 outputs,
/// 6 DOFs): writing its Kmix (144 numbers in their shortest round-trip form, as
/// `?fields=matrix` answers it) and hashing its cache key. The third, computing its result,
/// is `compute/multi_boost_6dof`. Their sum times the points, over the cores, is the least
/// CPU time a cold batch can take, whatever else it does.
fn batch_point_floor(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch_point_floor");
    let (name, bytes) = multi_boost();
    let problem = parse_problem::<MixingRequest>(&bytes).expect("fixture parses");
    let report = compute(&problem).expect("full rank");
    let mut out = Vec::with_capacity(4096);
    group.bench_function(format!("{name}/kmix_json"), |b| {
        b.iter(|| {
            out.clear();
            serde_json::to_writer(&mut out, &Rows(black_box(&report.mixing.matrix)))
                .expect("serializes");
            out.len()
        })
    });
    group.bench_function(format!("{name}/cache_key"), |b| {
        b.iter(|| CacheKey::of(black_box(&problem)))
    });
    group.finish();
}

criterion_group!(
    benches,
    batch_point_floor,
    body_lookup,
    compute_every_fixture,
    compute_stages,
    bytes_to_json,
    result_document,
    parse_and_check
);
criterion_main!(benches);
