//! Every way a request can be wrong gets an error naming the field by JSON pointer and what
//! is wrong with it.

use crate::common::fixture;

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
    let lone_surrogate = fixture("shuttle_ascent_3rot").to_string().replacen(
        "\"name\":\"Kmix1\"",
        "\"name\":\"\\uDC00\"",
        1,
    );
    assert!(lone_surrogate.contains("uDC00"));
    for text in [
        "{\"dofs\": [\"roll\",",
        "not json",
        "",
        "{} {}",
        "{\"a\":1,}",
        // Not JSON either, though a reading that skips strings does not see it: a lone
        // surrogate escape, in a member of the right type.
        lone_surrogate.as_str(),
    ] {
        match parse_text(text) {
            Err(RequestError::Syntax { message, .. }) => assert!(!message.is_empty()),
            other => panic!("{text:?}: expected a syntax error, got {other:?}"),
        }
    }
}

/// A change to a fixture: the member at a JSON pointer set to a value (created when only
/// its parent exists), or removed.
enum Edit {
    Set(&'static str, Value),
    Remove(&'static str),
}

/// One faulty request: a fixture, the edits that break it, and the fault it must be refused
/// with: its pointer and a part of its message.
struct Case {
    fixture: &'static str,
    edits: Vec<Edit>,
    pointer: &'static str,
    message: &'static str,
}

fn case(
    fixture: &'static str,
    edits: Vec<Edit>,
    pointer: &'static str,
    message: &'static str,
) -> Case {
    Case {
        fixture,
        edits,
        pointer,
        message,
    }
}

/// `pointer` split into its parent's pointer and its last member.
fn parent_and_member(pointer: &str) -> (&str, &str) {
    pointer.rsplit_once('/').expect("a pointer below the root")
}

fn apply(request: &mut Value, edit: &Edit) {
    let (pointer, value) = match edit {
        Edit::Set(pointer, value) => (*pointer, Some(value.clone())),
        Edit::Remove(pointer) => (*pointer, None),
    };
    let (parent, member) = parent_and_member(pointer);
    let parent = request
        .pointer_mut(parent)
        .unwrap_or_else(|| panic!("{parent} exists"));
    match (parent, value) {
        (Value::Object(members), Some(value)) => {
            members.insert(member.to_string(), value);
        }
        (Value::Object(members), None) => {
            members
                .remove(member)
                .unwrap_or_else(|| panic!("{pointer} exists"));
        }
        (Value::Array(items), Some(value)) => {
            items[member.parse::<usize>().expect("an index")] = value;
        }
        (other, _) => panic!("cannot edit {pointer} in {other}"),
    }
}

/// The faults that differ only in data: each case's request must be refused with a fault at
/// its pointer whose message contains its text.
fn cases() -> Vec<Case> {
    use Edit::{Remove, Set};
    let gimbal = |field: &'static str, value: f64| {
        case(
            "shuttle_ascent_3rot",
            vec![Set(field, json!(value))],
            field,
            "must be in (0, 90)",
        )
    };
    let throttle = |value: f64| {
        case(
            "multi_boost_6dof",
            vec![Set(
                "/vehicle/engines/3/throttle/max_fraction",
                json!(value),
            )],
            "/vehicle/engines/3/throttle/max_fraction",
            "must be in (0, 1]",
        )
    };
    vec![
        // Types, unknown and missing members.
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/mass", json!("heavy"))],
            "/vehicle/mass",
            "invalid type: string \"heavy\", expected f64",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/engines/1/position", json!([1.0, 2.0]))],
            "/vehicle/engines/1/position",
            "invalid length 2",
        ),
        // JSON throughout, so a field fault: serde_json finds the fourth number after the
        // third, as trailing characters.
        case(
            "shuttle_ascent_3rot",
            vec![Set(
                "/vehicle/engines/1/position",
                json!([1.0, 2.0, 3.0, 4.0]),
            )],
            "/vehicle/engines/1/position",
            "has more elements than it takes",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/cg", json!([1.0, 2.0, 3.0, 4.0]))],
            "/vehicle/cg",
            "has more elements than it takes",
        ),
        case(
            "rocket_plane_surfaces_moment_ref",
            vec![Set(
                "/vehicle/aero/moment_reference",
                json!([1.0, 2.0, 3.0, 4.0, 5.0]),
            )],
            "/vehicle/aero/moment_reference",
            "has more elements than it takes",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/engines/0/thrust_lbf", json!(1.0))],
            "/vehicle/engines/0/thrust_lbf",
            "unknown field `thrust_lbf`",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/engines/0/gimbal/max_roll_deg", json!(1.0))],
            "/vehicle/engines/0/gimbal/max_roll_deg",
            "unknown field",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/option", json!({}))],
            "/option",
            "unknown field `option`",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Remove("/vehicle/mass")],
            "/vehicle/mass",
            "missing field `mass`",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Remove("/vehicle/engines/2/thrust")],
            "/vehicle/engines/2/thrust",
            "missing field `thrust`",
        ),
        // Magnitudes and ranges.
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/inertia/ixy", json!(1e300))],
            "/vehicle/inertia/ixy",
            "beyond the accepted",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/mass", json!(0.0))],
            "/vehicle/mass",
            "must be > 0",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/mass", json!(-5.0))],
            "/vehicle/mass",
            "must be > 0",
        ),
        // A subnormal mass made the accelerations infinite and the decomposition fail (a 500).
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/mass", json!(5e-324))],
            "/vehicle/mass",
            "below the smallest accepted positive value",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/inertia/ixx", json!(1e-20))],
            "/vehicle/inertia/ixx",
            "below the smallest accepted positive value",
        ),
        // A thrust of 0 is an engine that is off; a negative one is refused on any engine.
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/engines/2/thrust", json!(-1.0))],
            "/vehicle/engines/2/thrust",
            "must be >= 0, got -1",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/engines/0/thrust", json!(-1.0))],
            "/vehicle/engines/0/thrust",
            "must be >= 0, got -1",
        ),
        case(
            "rocket_plane_surfaces",
            vec![Set("/vehicle/aero/moment_reference", json!([1.0, 2.0]))],
            "/vehicle/aero/moment_reference",
            "invalid length 2",
        ),
        case(
            "rocket_plane_surfaces",
            vec![Set(
                "/vehicle/aero/moment_reference",
                json!([1.0, 2.0, 1e300]),
            )],
            "/vehicle/aero/moment_reference/2",
            "beyond",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/inertia/ixz", json!(2.0e8))],
            "/vehicle/inertia",
            "not positive definite",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/vehicle/inertia/iyy", json!(-1.0))],
            "/vehicle/inertia/iyy",
            "must be > 0",
        ),
        gimbal("/vehicle/engines/0/gimbal/max_pitch_deg", 0.0),
        gimbal("/vehicle/engines/0/gimbal/max_yaw_deg", 90.0),
        gimbal("/vehicle/engines/0/gimbal/max_pitch_deg", -3.0),
        case(
            "lb_rocket_single_gimbal",
            vec![
                Set("/vehicle/engines/3/gimbal/max_pitch_deg", json!(-70.0)),
                Set("/vehicle/engines/3/gimbal/max_yaw_deg", json!(70.0)),
            ],
            "/vehicle/engines/3/gimbal",
            "hypot(max_pitch_deg, max_yaw_deg)",
        ),
        case(
            "lb_rocket_single_gimbal",
            vec![
                Set("/vehicle/engines/4/gimbal/max_pitch_deg", json!(0.0)),
                Set("/vehicle/engines/4/gimbal/max_yaw_deg", json!(0.0)),
            ],
            "/vehicle/engines/4/gimbal",
            "must be in (0, 90) degrees, got 0",
        ),
        case(
            "reentry_6dof",
            vec![Set("/vehicle/surfaces/4/max_deflection_deg", json!(120.0))],
            "/vehicle/surfaces/4/max_deflection_deg",
            "must be in (0, 90)",
        ),
        throttle(0.0),
        throttle(1.5),
        throttle(-0.2),
        // Rules across members.
        case(
            "reentry_6dof",
            vec![Remove("/vehicle/aero")],
            "/vehicle/aero",
            "is required when the vehicle has surfaces",
        ),
        // Written into the text formats, where a line break ends a MATLAB comment.
        case(
            "reentry_6dof",
            vec![Set("/vehicle/engines/1/name", json!("Main-2\nsystem('x')"))],
            "/vehicle/engines/1/name",
            "must not contain control characters",
        ),
        case(
            "reentry_6dof",
            vec![Set("/vehicle/surfaces/0/name", json!("Flap\t1"))],
            "/vehicle/surfaces/0/name",
            "must not contain control characters",
        ),
        case(
            "reentry_6dof",
            vec![Set("/vehicle/title", json!("Re-entry\r\nSize = 1 X 1"))],
            "/vehicle/title",
            "must not contain control characters",
        ),
        case(
            "reentry_6dof",
            vec![Set("/name", json!("K\nevil = 1;"))],
            "/name",
            "must not contain control characters",
        ),
        case(
            "reentry_6dof",
            vec![Set("/title", json!("line1\u{7f}"))],
            "/title",
            "must not contain control characters",
        ),
        case(
            "reentry_6dof",
            vec![Set("/vehicle/surfaces/1/name", json!("Main-1"))],
            "/vehicle/surfaces/1/name",
            "duplicate effector name `Main-1` (first used by engine 1)",
        ),
        case(
            "reentry_6dof",
            vec![Set("/vehicle/engines/1/name", json!("  "))],
            "/vehicle/engines/1/name",
            "must not be empty",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/dofs", json!([]))],
            "/dofs",
            "at least one",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/dofs", json!(["roll", "rol"]))],
            "/dofs/1",
            "unknown variant `rol`",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/dofs", json!(["roll", "pitch", "roll"]))],
            "/dofs/2",
            "`roll` is listed twice",
        ),
        // Demands and options.
        case(
            "shuttle_ascent_3rot",
            vec![Set("/demands", json!([[1.0, 0.0]]))],
            "/demands/0",
            "one per listed DOF (3)",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/options", json!({"rank_tolerance": 2.0}))],
            "/options/rank_tolerance",
            "must be in (0, 1)",
        ),
        case(
            "shuttle_ascent_3rot",
            vec![Set("/options", json!({"condition_warning": 0.5}))],
            "/options/condition_warning",
            "must be > 1",
        ),
    ]
}

#[test]
fn every_faulty_request_names_its_field_and_its_fault() {
    let mut missed = Vec::new();
    for Case {
        fixture: name,
        edits,
        pointer,
        message,
    } in cases()
    {
        let mut request = fixture(name);
        for edit in &edits {
            apply(&mut request, edit);
        }
        let found: Vec<(String, String)> = match parse(&request) {
            Err(RequestError::Invalid(errors)) => errors
                .into_iter()
                .map(|error| (error.path.to_string(), error.message))
                .collect(),
            other => {
                missed.push(format!(
                    "{name}: expected `{message}` at {pointer}, got {other:?}"
                ));
                continue;
            }
        };
        if !found
            .iter()
            .any(|(at, text)| at == pointer && text.contains(message))
        {
            missed.push(format!(
                "{name}: expected `{message}` at {pointer}, got {found:?}"
            ));
        }
    }
    assert!(missed.is_empty(), "{}", missed.join("\n"));
}

/// Entries of subnormal size (below 2.2e-308, whose reciprocals overflow) are numbers like
/// any other: an effectiveness direction that small is rank deficient, a full-rank one with
/// such entries is mixed; neither fails to converge.
#[test]
fn subnormal_entries_are_computed_like_any_other() {
    let outputs = json!([{"name": "p", "min": -1, "max": 1}, {"name": "y", "min": -1, "max": 1}]);
    for tiny in [1e-309, 5e-324, -3e-320] {
        let stated = json!({"dofs": ["az", "ax"],
            "effectiveness": {"matrix": [[-0.873, 0.0], [0.0, tiny]], "outputs": outputs}});
        let problem = parse_problem::<MixingRequest>(stated.to_string().as_bytes()).expect("valid");
        assert!(
            matches!(compute(&problem), Err(MixingError::RankDeficient { .. })),
            "{tiny}"
        );
    }
    // Uniformly tiny, well conditioned: Kn would overflow (its entries are about 1/σ), so it
    // is as good as rank deficient.
    for tiny in [1e-300, 5e-324] {
        let stated = json!({"dofs": ["az", "ax"],
            "effectiveness": {"matrix": [[tiny, 0.0], [0.0, tiny]], "outputs": outputs}});
        let problem = parse_problem::<MixingRequest>(stated.to_string().as_bytes()).expect("valid");
        assert!(
            matches!(compute(&problem), Err(MixingError::RankDeficient { .. })),
            "{tiny}"
        );
    }
    let outputs = json!([{"name": "p", "min": -1, "max": 1}, {"name": "y", "min": -1, "max": 1},
                         {"name": "r", "min": -1, "max": 1}]);
    for tiny in [1e-309, 5e-324] {
        assert!(tiny < f64::MIN_POSITIVE);
        let stated = json!({"dofs": ["az", "ax"],
            "effectiveness": {"matrix": [[-0.873, tiny, 0.0], [tiny, 0.0, 0.4]], "outputs": outputs}});
        let problem = parse_problem::<MixingRequest>(stated.to_string().as_bytes()).expect("valid");
        let report = compute(&problem).expect("mixed");
        assert!(
            report.mixing.diagnostics.identity_residual < 1e-12,
            "{tiny}"
        );
    }
}

#[test]
fn a_repeated_member_is_named_by_its_own_pointer() {
    let request = fixture("shuttle_ascent_3rot").to_string();
    let vehicle = request.find("\"vehicle\":{").expect("a vehicle") + "\"vehicle\":{".len();
    let twice_the_mass = format!(
        "{}\"mass\":1.0,{}",
        &request[..vehicle],
        &request[vehicle..]
    );
    let found = faults_of(parse_text(&twice_the_mass));
    assert_eq!(
        found,
        vec![(
            "/vehicle/mass".to_string(),
            "duplicate field `mass`".to_string()
        )]
    );
    let twice_the_dofs = request.replacen('{', "{\"dofs\":[\"roll\"],", 1);
    let found = faults_of(parse_text(&twice_the_dofs));
    assert_eq!(found[0].0, "/dofs", "{found:?}");
    // In maps keyed by name too, which serde's maps would keep the last of.
    for (weights, pointer) in [
        (
            r#""effector_weights": {"SRB-L": 2.0, "SRB-L": 3.0}"#,
            "/options/effector_weights/SRB-L",
        ),
        (
            r#""dof_weights": {"roll": 2.0, "roll": 3.0}"#,
            "/options/dof_weights/roll",
        ),
    ] {
        let twice = request.replacen('{', &format!("{{\"options\": {{{weights}}},"), 1);
        let found = faults_of(parse_text(&twice));
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].0, pointer, "{found:?}");
        assert!(found[0].1.starts_with("duplicate field"), "{found:?}");
    }
}

#[test]
fn an_engine_at_zero_thrust_is_accepted_as_off() {
    let mut request = fixture("shuttle_ascent_3rot");
    request["vehicle"]["engines"][2]["thrust"] = json!(0.0);
    assert!(parse(&request).is_ok(), "an engine at zero thrust is off");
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
