//! Properties of the mixing logic that hold for every vehicle, checked on random ones, and
//! robustness of the parser on arbitrary input.

use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::mixing::MixingError;
use mixlogic_core::{MixingReport, compute};
use proptest::prelude::*;
use serde_json::{Value, json};

/// Relative agreement for matrices computed two ways (different effector order, mirrored
/// geometry): round-off of an SVD on well-conditioned matrices.
const AGREEMENT: f64 = 1e-9;
/// Condition number beyond which a random vehicle is skipped: its Kmix is legitimately
/// sensitive to round-off, so exact comparisons say nothing.
const CONDITION_LIMIT: f64 = 1e6;

#[derive(Debug, Clone)]
struct RandomEngine {
    thrust: f64,
    position: [f64; 3],
    elevation_deg: f64,
    azimuth_deg: f64,
    gimbal: Option<(bool, f64, f64)>,
    throttle: Option<f64>,
}

fn engine_strategy() -> impl Strategy<Value = RandomEngine> {
    (
        1e3..1e6_f64,
        [-100.0..-10.0_f64, -20.0..20.0_f64, -20.0..20.0_f64],
        -30.0..30.0_f64,
        -30.0..30.0_f64,
        prop::option::of((any::<bool>(), 1.0..15.0_f64, 1.0..15.0_f64)),
        prop::option::of(0.05..1.0_f64),
    )
        .prop_map(
            |(thrust, position, elevation_deg, azimuth_deg, gimbal, throttle)| RandomEngine {
                thrust,
                position,
                elevation_deg,
                azimuth_deg,
                gimbal,
                throttle,
            },
        )
}

fn engine_json(index: usize, engine: &RandomEngine) -> Value {
    let mut value = json!({
        "name": format!("E{index}"),
        "thrust": engine.thrust,
        "position": engine.position,
        "elevation_deg": engine.elevation_deg,
        "azimuth_deg": engine.azimuth_deg,
    });
    if let Some((double, pitch, yaw)) = engine.gimbal {
        value["gimbal"] = json!({
            "kind": if double { "double" } else { "single" },
            "max_pitch_deg": pitch,
            "max_yaw_deg": if double { yaw } else { yaw - 8.0 },
        });
    }
    if let Some(fraction) = engine.throttle {
        value["throttle"] = json!({"max_fraction": fraction});
    }
    value
}

fn vehicle_strategy() -> impl Strategy<Value = Value> {
    (
        prop::collection::vec(engine_strategy(), 3..9),
        1e3..1e5_f64,
        [-5.0..5.0_f64, -1.0..1.0_f64, -1.0..1.0_f64],
        [1e5..1e7_f64, 1e6..1e8_f64, 1e6..1e8_f64],
        [-1e4..1e4_f64, -1e4..1e4_f64, -1e4..1e4_f64],
        prop::sample::select(vec![
            vec!["roll", "pitch", "yaw"],
            vec!["pitch", "yaw"],
            vec!["roll", "pitch", "yaw", "ax"],
            vec!["roll", "pitch", "yaw", "ax", "ay", "az"],
            vec!["pitch", "az"],
        ]),
    )
        .prop_map(|(engines, mass, cg, moments, products, dofs)| {
            json!({
                "dofs": dofs,
                "vehicle": {
                    "mass": mass,
                    "cg": cg,
                    "inertia": {
                        "ixx": moments[0], "iyy": moments[1], "izz": moments[2],
                        "ixy": products[0], "ixz": products[1], "iyz": products[2],
                    },
                    "engines": engines.iter().enumerate().map(|(i, e)| engine_json(i, e)).collect::<Vec<_>>(),
                }
            })
        })
}

/// The report of a request, or `None` when the random vehicle cannot reach every direction
/// or is too ill-conditioned for exact comparisons.
fn well_conditioned(request: &Value) -> Option<MixingReport> {
    let problem = parse_problem::<MixingRequest>(request.to_string().as_bytes())
        .expect("generated requests are valid");
    match compute(&problem) {
        Ok(report) if report.mixing.diagnostics.condition_number < CONDITION_LIMIT => Some(report),
        Ok(_) | Err(MixingError::RankDeficient { .. }) => None,
        Err(MixingError::NoConvergence) => panic!("SVD did not converge"),
    }
}

fn scale_of(report: &MixingReport) -> f64 {
    let k = &report.mixing.matrix;
    (0..k.nrows())
        .flat_map(|i| (0..k.ncols()).map(move |j| (i, j)))
        .fold(0.0_f64, |m, (i, j)| m.max(k[(i, j)].abs()))
}

/// Rows of Kmix keyed by (effector, kind), the identity of an output independent of order.
fn rows_by_output(report: &MixingReport) -> Vec<((String, &'static str), Vec<f64>)> {
    let k = &report.mixing.matrix;
    let mut rows: Vec<_> = report
        .mixing
        .effectiveness
        .outputs
        .iter()
        .enumerate()
        .map(|(i, output)| {
            (
                (output.effector_name.to_string(), output.kind.name()),
                (0..k.ncols()).map(|j| k[(i, j)]).collect(),
            )
        })
        .collect();
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    rows
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn full_rank_vehicles_decouple_the_axes(request in vehicle_strategy()) {
        if let Some(report) = well_conditioned(&request) {
            let a = &report.mixing.effectiveness.matrix;
            let kn = &report.mixing.normalized;
            let product = a * kn;
            for i in 0..product.nrows() {
                for j in 0..product.ncols() {
                    let identity = if i == j { 1.0 } else { 0.0 };
                    prop_assert!((product[(i, j)] - identity).abs() < 1e-9, "(A·Kn)[{i}][{j}] = {}", product[(i, j)]);
                }
            }
        }
    }

    #[test]
    fn reordering_engines_reorders_the_rows(request in vehicle_strategy(), seed in any::<u64>()) {
        if let Some(report) = well_conditioned(&request) {
            let mut shuffled = request.clone();
            let engines = shuffled["vehicle"]["engines"].as_array_mut().unwrap();
            let count = engines.len();
            engines.rotate_left((seed as usize) % count);
            engines.swap(0, count - 1);
            let reordered = well_conditioned(&shuffled).expect("same vehicle");
            let scale = scale_of(&report);
            for ((key_a, row_a), (key_b, row_b)) in rows_by_output(&report).iter().zip(rows_by_output(&reordered).iter()) {
                prop_assert_eq!(key_a, key_b);
                for (x, y) in row_a.iter().zip(row_b) {
                    prop_assert!((x - y).abs() <= AGREEMENT * scale, "{key_a:?}: {x} vs {y}");
                }
            }
        }
    }

    /// Mirroring about the x-z plane (y → −y, azimuths, products Ixy and Iyz and single-gimbal
    /// yaw maxima negated) maps A to S·A·C with S = diag(−1, 1, −1, 1, −1, 1) over the DOFs
    /// and C = −1 on yaw-gimbal columns; so Kmix becomes C·Kmix·S: yaw-gimbal rows and the
    /// roll, yaw and ay columns change sign.
    #[test]
    fn mirroring_the_vehicle_mirrors_the_matrix(request in vehicle_strategy()) {
        if let Some(report) = well_conditioned(&request) {
            let mut mirrored = request.clone();
            let vehicle = &mut mirrored["vehicle"];
            vehicle["cg"][1] = json!(-vehicle["cg"][1].as_f64().unwrap());
            for key in ["ixy", "iyz"] {
                vehicle["inertia"][key] = json!(-vehicle["inertia"][key].as_f64().unwrap());
            }
            for engine in vehicle["engines"].as_array_mut().unwrap() {
                engine["position"][1] = json!(-engine["position"][1].as_f64().unwrap());
                engine["azimuth_deg"] = json!(-engine["azimuth_deg"].as_f64().unwrap());
                if engine["gimbal"]["kind"] == "single" {
                    engine["gimbal"]["max_yaw_deg"] = json!(-engine["gimbal"]["max_yaw_deg"].as_f64().unwrap());
                }
            }
            let image = well_conditioned(&mirrored).expect("a mirrored vehicle is as well conditioned");
            let scale = scale_of(&report);
            let dofs: Vec<_> = report.mixing.dofs().iter().collect();
            let (k, k_image) = (&report.mixing.matrix, &image.mixing.matrix);
            for (i, output) in report.mixing.effectiveness.outputs.iter().enumerate() {
                let row_sign = if output.kind.name() == "yaw_gimbal" { -1.0 } else { 1.0 };
                for (j, dof) in dofs.iter().enumerate() {
                    let column_sign = if matches!(dof.name(), "roll" | "yaw" | "ay") { -1.0 } else { 1.0 };
                    let expected = row_sign * column_sign * k[(i, j)];
                    prop_assert!((k_image[(i, j)] - expected).abs() <= AGREEMENT * scale,
                        "{} {}: {} vs {}", output.label(), dof.name(), k_image[(i, j)], expected);
                }
            }
        }
    }

    #[test]
    fn doubling_every_thrust_halves_every_row(request in vehicle_strategy()) {
        if let Some(report) = well_conditioned(&request) {
            let mut doubled = request.clone();
            for engine in doubled["vehicle"]["engines"].as_array_mut().unwrap() {
                engine["thrust"] = json!(2.0 * engine["thrust"].as_f64().unwrap());
            }
            let stronger = well_conditioned(&doubled).expect("scaling keeps the conditioning");
            let scale = scale_of(&report);
            let (k, k2) = (&report.mixing.matrix, &stronger.mixing.matrix);
            for i in 0..k.nrows() {
                for j in 0..k.ncols() {
                    prop_assert!((k2[(i, j)] - 0.5 * k[(i, j)]).abs() <= AGREEMENT * scale);
                }
            }
        }
    }

    /// Arbitrary JSON never panics the parser or the engine.
    #[test]
    fn arbitrary_json_is_refused_or_computed(value in arbitrary_json()) {
        if let Ok(problem) = parse_problem::<MixingRequest>(value.to_string().as_bytes()) {
            let _ = compute(&problem);
        }
    }

    /// Arbitrary numbers in a valid request never panic; a result is finite throughout.
    #[test]
    fn arbitrary_numbers_are_refused_or_give_finite_results(
        leaf in 0usize..400,
        number in prop_oneof![any::<f64>().prop_filter("JSON numbers are finite", |x| x.is_finite()), Just(0.0), Just(-1.0), Just(1e308), Just(1e-308)],
        fixture in prop::sample::select(vec!["shuttle_ascent_3rot", "reentry_6dof", "lb_rocket_single_gimbal"]),
    ) {
        let mut request: Value = serde_json::from_slice(&std::fs::read(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(format!("{fixture}.request.json"))).unwrap()).unwrap();
        replace_nth_number(&mut request, leaf, number);
        if let Ok(problem) = parse_problem::<MixingRequest>(request.to_string().as_bytes())
            && let Ok(report) = compute(&problem)
        {
            let k = &report.mixing.matrix;
            for i in 0..k.nrows() {
                for j in 0..k.ncols() {
                    prop_assert!(k[(i, j)].is_finite());
                }
            }
        }
    }

    /// Arbitrary bytes are refused, and so is a valid request cut short; none panics.
    #[test]
    fn arbitrary_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..200), cut in 0usize..3200) {
        prop_assert!(parse_problem::<MixingRequest>(&bytes).is_err());
        let text = std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/reentry_6dof.request.json")).unwrap();
        // A fixture cut short is not JSON; cut at or after its last brace it is a request.
        let cut = cut.min(text.len());
        let complete = cut >= text.trim_ascii_end().len();
        prop_assert_eq!(parse_problem::<MixingRequest>(&text[..cut]).is_ok(), complete);
    }
}

fn arbitrary_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        prop::sample::select(vec!["roll", "pitch", "double", "single", "x", ""])
            .prop_map(Value::from),
    ];
    let keys = prop::sample::select(vec![
        "dofs",
        "vehicle",
        "mass",
        "cg",
        "inertia",
        "ixx",
        "iyy",
        "izz",
        "engines",
        "name",
        "thrust",
        "position",
        "gimbal",
        "kind",
        "max_pitch_deg",
        "max_yaw_deg",
        "throttle",
        "max_fraction",
        "surfaces",
        "aero",
        "demands",
        "options",
    ]);
    leaf.prop_recursive(5, 64, 8, move |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((keys.clone(), inner), 0..8).prop_map(|pairs| Value::Object(
                pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
            )),
        ]
    })
}

/// Replaces the `n`-th number leaf (depth first, modulo the count) with `number`.
fn replace_nth_number(value: &mut Value, n: usize, number: f64) {
    fn count(value: &Value) -> usize {
        match value {
            Value::Number(_) => 1,
            Value::Array(items) => items.iter().map(count).sum(),
            Value::Object(map) => map.values().map(count).sum(),
            _ => 0,
        }
    }
    fn visit(value: &mut Value, target: usize, seen: &mut usize, number: f64) {
        match value {
            Value::Number(_) => {
                if *seen == target {
                    *value = json!(number);
                }
                *seen += 1;
            }
            Value::Array(items) => items
                .iter_mut()
                .for_each(|v| visit(v, target, seen, number)),
            Value::Object(map) => map
                .values_mut()
                .for_each(|v| visit(v, target, seen, number)),
            _ => {}
        }
    }
    let total = count(value);
    if total > 0 {
        visit(value, n % total, &mut 0, number);
    }
}

/// The properties above skip vehicles that are rank deficient or ill-conditioned; this keeps
/// them meaningful by checking that most generated vehicles are used.
#[test]
fn most_generated_vehicles_are_usable() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = vehicle_strategy();
    let samples = 300;
    let usable = (0..samples)
        .filter(|_| {
            let request = strategy.new_tree(&mut runner).unwrap().current();
            well_conditioned(&request).is_some()
        })
        .count();
    assert!(
        usable * 10 >= samples * 6,
        "only {usable} of {samples} generated vehicles are usable"
    );
}
