//! Every way a request can be wrong gets an error naming the field by JSON pointer and what
//! is wrong with it.

mod common;

use common::fixture;

use mixlogic::wire::parse::{RequestError, parse_problem};
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::compute;
use mixlogic_core::mixing::MixingError;
use serde_json::{Value, json};

fn parse_text(text: &str) -> Result<(), RequestError> {
    parse_problem::<MixingRequest>(text.as_bytes()).map(|_| ())
}

fn parse(request: &Value) -> Result<(), RequestError> {
    parse_text(&request.to_string())
}

/// The (pointer, message) pairs of a refused request.
fn faults(request: &Value) -> Vec<(String, String)> {
    faults_of(parse(request))
}

fn faults_of(result: Result<(), RequestError>) -> Vec<(String, String)> {
    match result {
        Err(RequestError::Invalid(errors)) => errors
            .into_iter()
            .map(|e| (e.path.to_string(), e.message))
            .collect(),
        other => panic!("expected field faults, got {other:?}"),
    }
}

/// Asserts that the request is refused with a fault at `pointer` whose message contains
/// `needle`.
fn assert_fault(request: &Value, pointer: &str, needle: &str) {
    let found = faults(request);
    assert!(
        found
            .iter()
            .any(|(p, m)| p == pointer && m.contains(needle)),
        "expected `{needle}` at {pointer}, got {found:?}"
    );
}

#[test]
fn the_base_requests_are_valid() {
    for name in [
        "shuttle_ascent_3rot",
        "reentry_6dof",
        "lb_rocket_single_gimbal",
        "multi_boost_6dof",
    ] {
        parse(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e:?}"));
    }
}

#[test]
fn malformed_json_is_a_syntax_error_with_a_position() {
    for text in [
        "{\"dofs\": [\"roll\",",
        "not json",
        "",
        "{} {}",
        "{\"a\":1,}",
    ] {
        match parse_text(text) {
            Err(RequestError::Syntax { message, .. }) => assert!(!message.is_empty()),
            other => panic!("{text:?}: expected a syntax error, got {other:?}"),
        }
    }
}

#[test]
fn a_wrong_type_names_the_field() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["mass"] = json!("heavy");
    assert_fault(
        &request,
        "/vehicle/mass",
        "invalid type: string \"heavy\", expected f64",
    );
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][1]["position"] = json!([1.0, 2.0]);
    assert_fault(&request, "/vehicle/engines/1/position", "invalid length 2");
}

#[test]
fn an_unknown_field_is_refused_not_ignored() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][0]["thrust_lbf"] = json!(1.0);
    assert_fault(
        &request,
        "/vehicle/engines/0/thrust_lbf",
        "unknown field `thrust_lbf`",
    );
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][0]["gimbal"]["max_roll_deg"] = json!(1.0);
    assert_fault(
        &request,
        "/vehicle/engines/0/gimbal/max_roll_deg",
        "unknown field",
    );
    let mut request = fixture("shuttle_ascent_3rot");
    request["option"] = json!({});
    assert_fault(&request, "/option", "unknown field `option`");
}

#[test]
fn a_missing_required_field_is_named() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"].as_object_mut().unwrap().remove("mass");
    assert_fault(&request, "/vehicle/mass", "missing field `mass`");
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][2]
        .as_object_mut()
        .unwrap()
        .remove("thrust");
    assert_fault(
        &request,
        "/vehicle/engines/2/thrust",
        "missing field `thrust`",
    );
}

#[test]
fn a_number_out_of_range_is_named_by_its_pointer() {
    let text = fixture("shuttle_ascent_3rot")
        .to_string()
        .replacen("375000.0", "1e400", 3);
    let found = faults_of(parse_text(&text));
    assert_eq!(found[0].0, "/vehicle/engines/0/thrust", "{found:?}");
    assert!(found[0].1.contains("out of range"), "{found:?}");
}

#[test]
fn absurd_magnitudes_are_refused() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["inertia"]["ixy"] = json!(1e300);
    assert_fault(&request, "/vehicle/inertia/ixy", "beyond the accepted");
}

#[test]
fn mass_must_be_positive() {
    for mass in [0.0, -5.0] {
        let mut request = fixture("shuttle_ascent_3rot");
        request["vehicle"]["mass"] = json!(mass);
        assert_fault(&request, "/vehicle/mass", "must be > 0");
    }
}

/// A thrust of 0 is an engine that is off; a negative one is refused on any engine.
#[test]
fn thrust_must_not_be_negative() {
    for engine in [2, 0] {
        let mut request = fixture("shuttle_ascent_3rot");
        request["vehicle"]["engines"][engine]["thrust"] = json!(-1.0);
        assert_fault(
            &request,
            &format!("/vehicle/engines/{engine}/thrust"),
            "must be >= 0, got -1",
        );
    }
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][2]["thrust"] = json!(0.0);
    assert!(parse(&request).is_ok(), "an engine at zero thrust is off");
}

#[test]
fn a_moment_reference_must_be_finite_and_three_long() {
    let mut request = fixture("rocket_plane_surfaces");
    request["vehicle"]["aero"]["moment_reference"] = json!([1.0, 2.0]);
    assert_fault(&request, "/vehicle/aero/moment_reference", "");
    request["vehicle"]["aero"]["moment_reference"] = json!([1.0, 2.0, 1e300]);
    assert_fault(&request, "/vehicle/aero/moment_reference/2", "beyond");
}

#[test]
fn inertia_must_be_positive_definite() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["inertia"]["ixz"] = json!(2.0e8);
    assert_fault(&request, "/vehicle/inertia", "not positive definite");
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["inertia"]["iyy"] = json!(-1.0);
    assert_fault(&request, "/vehicle/inertia/iyy", "must be > 0");
}

#[test]
fn double_gimbal_maxima_must_be_in_range() {
    for (field, value) in [
        ("max_pitch_deg", 0.0),
        ("max_yaw_deg", 90.0),
        ("max_pitch_deg", -3.0),
    ] {
        let mut request = fixture("shuttle_ascent_3rot");
        request["vehicle"]["engines"][0]["gimbal"][field] = json!(value);
        assert_fault(
            &request,
            &format!("/vehicle/engines/0/gimbal/{field}"),
            "must be in (0, 90)",
        );
    }
}

#[test]
fn single_gimbal_deflection_must_be_in_range() {
    let mut request = fixture("lb_rocket_single_gimbal");
    request["vehicle"]["engines"][3]["gimbal"]["max_pitch_deg"] = json!(-70.0);
    request["vehicle"]["engines"][3]["gimbal"]["max_yaw_deg"] = json!(70.0);
    assert_fault(
        &request,
        "/vehicle/engines/3/gimbal",
        "hypot(max_pitch_deg, max_yaw_deg)",
    );
    let mut request = fixture("lb_rocket_single_gimbal");
    request["vehicle"]["engines"][4]["gimbal"]["max_pitch_deg"] = json!(0.0);
    request["vehicle"]["engines"][4]["gimbal"]["max_yaw_deg"] = json!(0.0);
    assert_fault(
        &request,
        "/vehicle/engines/4/gimbal",
        "must be in (0, 90) degrees, got 0",
    );
}

#[test]
fn surface_deflection_must_be_in_range() {
    let mut request = fixture("reentry_6dof");
    request["vehicle"]["surfaces"][4]["max_deflection_deg"] = json!(120.0);
    assert_fault(
        &request,
        "/vehicle/surfaces/4/max_deflection_deg",
        "must be in (0, 90)",
    );
}

#[test]
fn throttle_fraction_must_be_in_range() {
    for fraction in [0.0, 1.5, -0.2] {
        let mut request = fixture("multi_boost_6dof");
        request["vehicle"]["engines"][3]["throttle"]["max_fraction"] = json!(fraction);
        assert_fault(
            &request,
            "/vehicle/engines/3/throttle/max_fraction",
            "must be in (0, 1]",
        );
    }
}

#[test]
fn surfaces_need_aero_data() {
    let mut request = fixture("reentry_6dof");
    request["vehicle"].as_object_mut().unwrap().remove("aero");
    assert_fault(
        &request,
        "/vehicle/aero",
        "is required when the vehicle has surfaces",
    );
}

#[test]
fn effector_names_must_be_unique() {
    let mut request = fixture("reentry_6dof");
    request["vehicle"]["surfaces"][1]["name"] = json!("Main-1");
    assert_fault(
        &request,
        "/vehicle/surfaces/1/name",
        "duplicate effector name `Main-1`",
    );
    let mut request = fixture("reentry_6dof");
    request["vehicle"]["engines"][1]["name"] = json!("  ");
    assert_fault(&request, "/vehicle/engines/1/name", "must not be empty");
}

#[test]
fn dofs_must_be_known_present_and_distinct() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["dofs"] = json!([]);
    assert_fault(&request, "/dofs", "at least one");
    let mut request = fixture("shuttle_ascent_3rot");
    request["dofs"] = json!(["roll", "rol"]);
    assert_fault(&request, "/dofs/1", "unknown variant `rol`");
    let mut request = fixture("shuttle_ascent_3rot");
    request["dofs"] = json!(["roll", "pitch", "roll"]);
    assert_fault(&request, "/dofs/2", "`roll` is listed twice");
}

#[test]
fn absurd_sizes_are_refused() {
    let mut request = fixture("shuttle_ascent_3rot");
    let engine = request["vehicle"]["engines"][0].clone();
    let engines: Vec<Value> = (0..257)
        .map(|i| {
            let mut e = engine.clone();
            e["name"] = json!(format!("E{i}"));
            e
        })
        .collect();
    request["vehicle"]["engines"] = Value::Array(engines);
    assert_fault(&request, "/vehicle", "at most 256");
}

#[test]
fn demands_and_options_are_checked() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["demands"] = json!([[1.0, 0.0]]);
    assert_fault(&request, "/demands/0", "one per listed DOF (3)");
    let mut request = fixture("shuttle_ascent_3rot");
    request["options"] = json!({"rank_tolerance": 2.0});
    assert_fault(&request, "/options/rank_tolerance", "must be in (0, 1)");
    let mut request = fixture("shuttle_ascent_3rot");
    request["options"] = json!({"condition_warning": 0.5});
    assert_fault(&request, "/options/condition_warning", "must be > 1");
}

#[test]
fn every_fault_of_a_request_is_reported_at_once() {
    let mut request = fixture("reentry_6dof");
    request["vehicle"]["mass"] = json!(-1.0);
    request["vehicle"]["engines"][0]["throttle"]["max_fraction"] = json!(2.0);
    request["vehicle"]["surfaces"][0]["max_deflection_deg"] = json!(0.0);
    let pointers: Vec<String> = faults(&request).into_iter().map(|(p, _)| p).collect();
    assert_eq!(
        pointers,
        [
            "/vehicle/mass",
            "/vehicle/engines/0/throttle/max_fraction",
            "/vehicle/surfaces/0/max_deflection_deg"
        ]
    );
}

/// One engine on the centreline, gimbaling in pitch and yaw: nothing makes a roll moment.
fn centreline_engine_vehicle(dofs: Value) -> Value {
    json!({
        "dofs": dofs,
        "vehicle": {
            "mass": 1000.0,
            "cg": [0.0, 0.0, 0.0],
            "inertia": {"ixx": 100.0, "iyy": 500.0, "izz": 500.0},
            "engines": [{
                "name": "Centre", "thrust": 20000.0, "position": [-10.0, 0.0, 0.0],
                "gimbal": {"kind": "double", "max_pitch_deg": 5.0, "max_yaw_deg": 5.0}
            }]
        }
    })
}

#[test]
fn a_rank_deficient_request_is_refused_and_names_the_direction() {
    let request = centreline_engine_vehicle(json!(["roll", "pitch", "yaw"]));
    let problem = parse_problem::<MixingRequest>(request.to_string().as_bytes()).unwrap();
    match compute(&problem) {
        Err(MixingError::RankDeficient {
            report,
            unreachable,
        }) => {
            assert_eq!(report.rank, 2);
            assert_eq!(unreachable.len(), 1);
            assert_eq!(unreachable[0].describe(), "roll");
        }
        other => panic!("expected rank deficiency, got {other:?}"),
    }
}

#[test]
fn fewer_effectors_than_directions_is_rank_deficient() {
    let request = centreline_engine_vehicle(json!(["pitch", "yaw", "ax"]));
    let problem = parse_problem::<MixingRequest>(request.to_string().as_bytes()).unwrap();
    match compute(&problem) {
        Err(MixingError::RankDeficient {
            report,
            unreachable,
        }) => {
            assert_eq!(report.rank, 2);
            assert_eq!(report.condition_number, None);
            assert_eq!(
                unreachable.iter().map(|d| d.describe()).collect::<Vec<_>>(),
                ["ax"]
            );
        }
        other => panic!("expected rank deficiency, got {other:?}"),
    }
}

#[test]
fn a_vehicle_with_no_effectors_reaches_nothing() {
    let mut request = centreline_engine_vehicle(json!(["roll", "pitch"]));
    request["vehicle"]["engines"] = json!([]);
    let problem = parse_problem::<MixingRequest>(request.to_string().as_bytes()).unwrap();
    match compute(&problem) {
        Err(MixingError::RankDeficient {
            report,
            unreachable,
        }) => {
            assert_eq!(report.rank, 0);
            let named: Vec<String> = unreachable.iter().map(|d| d.describe()).collect();
            assert_eq!(named, ["roll", "pitch"]);
        }
        other => panic!("expected rank deficiency, got {other:?}"),
    }
}
