//! Every shipped example (`fixtures/NAME.request.json`) against the result of an independent
//! implementation of the same equations (`fixtures/NAME.expected.json`).

use crate::common::fixture_names;

use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic::wire::response::mixing::MixingDocument;
use mixlogic_core::compute;
use mixlogic_core::format::Heading;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Agreement required with the expected files: max |difference| / max |expected entry|.
const RELATIVE_TOLERANCE: f64 = 1e-9;
/// Required accuracy of the open-loop check A·Kn = I (eq. 6.5 in docs/method.md), absolute.
const IDENTITY_TOLERANCE: f64 = 1e-10;

fn fixture(name: &str, kind: &str) -> Value {
    let path: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(format!("{name}.{kind}.json"));
    serde_json::from_slice(&std::fs::read(&path).expect("fixture is readable"))
        .expect("fixture is JSON")
}

fn numbers(value: &Value) -> Vec<f64> {
    match value {
        Value::Number(n) => vec![n.as_f64().expect("finite")],
        Value::Array(items) => items.iter().flat_map(numbers).collect(),
        Value::Object(map) => map.values().flat_map(numbers).collect(),
        other => panic!("not numeric: {other}"),
    }
}

fn relative_difference(actual: &Value, expected: &Value) -> f64 {
    let actual = numbers(actual);
    let expected = numbers(expected);
    assert_eq!(actual.len(), expected.len(), "shapes differ");
    let scale = expected.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let worst = actual
        .iter()
        .zip(&expected)
        .fold(0.0_f64, |m, (a, e)| m.max((a - e).abs()));
    if scale == 0.0 { worst } else { worst / scale }
}

fn assert_close(what: &str, name: &str, actual: &Value, expected: &Value) {
    let difference = relative_difference(actual, expected);
    assert!(
        difference <= RELATIVE_TOLERANCE,
        "{name}: {what} differs by {difference:e} relative"
    );
}

/// Computes the fixture's request with the expected file's saturation demand added.
fn computed(name: &str) -> (Value, Value) {
    let expected = fixture(name, "expected");
    let mut request = fixture(name, "request");
    assert_eq!(
        request["dofs"], expected["dofs"],
        "{name}: demand order must match"
    );
    request["demands"] = Value::Array(vec![expected["saturation_example"]["demand"].clone()]);
    let bytes = serde_json::to_vec(&request).unwrap();
    let problem =
        parse_problem::<MixingRequest>(&bytes).unwrap_or_else(|e| panic!("{name}: {e:?}"));
    let report = compute(&problem).unwrap_or_else(|e| panic!("{name}: {e:?}"));
    let heading = Heading::of(&problem);
    let document = serde_json::to_value(MixingDocument::new(&report, &heading)).unwrap();
    (document, expected)
}

#[test]
fn there_are_fixtures() {
    assert!(fixture_names().len() >= 9, "fixtures/ lost its examples");
}

#[test]
fn every_fixture_matches_its_expected_result() {
    for name in fixture_names() {
        let (actual, expected) = computed(&name);
        assert_eq!(actual["dofs"], expected["dofs"], "{name}: dofs");
        let actual_outputs = actual["outputs"].as_array().unwrap();
        let expected_outputs = expected["outputs"].as_array().unwrap();
        assert_eq!(
            actual_outputs.len(),
            expected_outputs.len(),
            "{name}: output count"
        );
        for (a, e) in actual_outputs.iter().zip(expected_outputs) {
            for key in ["label", "effector", "kind"] {
                assert_eq!(a[key], e[key], "{name}: output {key}");
            }
            assert_close("output max", &name, &a["max"], &e["max"]);
        }
        for key in ["matrix", "normalized_matrix", "effectiveness"] {
            assert_close(key, &name, &actual[key], &expected[key]);
        }
        let (ad, ed) = (&actual["diagnostics"], &expected["diagnostics"]);
        assert_eq!(ad["rank"], ed["rank"], "{name}: rank");
        for key in ["singular_values", "condition_number"] {
            assert_close(key, &name, &ad[key], &ed[key]);
        }
        for (dof, value) in ed["max_demand"].as_object().unwrap() {
            assert_close(
                &format!("max_demand.{dof}"),
                &name,
                &ad["max_demand"][dof],
                value,
            );
        }
        let (asat, esat) = (&actual["saturation"][0], &expected["saturation_example"]);
        for key in [
            "demand",
            "commands",
            "utilization",
            "achieved",
            "scale_to_first_saturation",
        ] {
            assert_close(&format!("saturation {key}"), &name, &asat[key], &esat[key]);
        }
        assert_eq!(
            asat["saturated"], esat["saturated"],
            "{name}: saturated outputs"
        );
    }
}

#[test]
fn every_fixture_decouples_the_axes() {
    for name in fixture_names() {
        let (actual, _) = computed(&name);
        let a: Vec<Vec<f64>> = serde_json::from_value(actual["effectiveness"].clone()).unwrap();
        let kn: Vec<Vec<f64>> =
            serde_json::from_value(actual["normalized_matrix"].clone()).unwrap();
        let m = a.len();
        for i in 0..m {
            for j in 0..m {
                let product: f64 = (0..kn.len()).map(|k| a[i][k] * kn[k][j]).sum();
                let identity = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (product - identity).abs() <= IDENTITY_TOLERANCE,
                    "{name}: (A·Kn)[{i}][{j}] = {product}"
                );
            }
        }
        let residual = actual["diagnostics"]["identity_residual"].as_f64().unwrap();
        assert!(
            residual <= IDENTITY_TOLERANCE,
            "{name}: reported residual {residual}"
        );
    }
}
