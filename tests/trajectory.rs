//! Batches of points: merge-patch expansion, faults placed inside their point, and the
//! continuity checks on constructed trajectories.

use crate::common::fixture;

use mixlogic::wire::batch::{Batch, BatchRequest};
use mixlogic::wire::parse::{RequestError, parse_document, parse_problem};
use mixlogic::wire::request::MixingRequest;
use mixlogic_core::compute;
use mixlogic_core::mixing::MixingError;
use mixlogic_core::trajectory::{ContinuityFlag, PointState, SummaryBuilder, continuity};
use serde_json::{Value, json};

fn batch(request: &Value) -> Result<Batch, RequestError> {
    let document: BatchRequest = parse_document(request.to_string().as_bytes())?;
    Batch::new(document)
}

fn patched_batch(name: &str, points: Vec<Value>) -> Value {
    let base = fixture(name);
    json!({"name": base["name"], "dofs": base["dofs"], "vehicle": base["vehicle"], "points": points})
}

#[test]
#[expect(
    clippy::float_cmp,
    reason = "a point's time is copied from the request"
)]
fn each_point_is_the_single_request_with_its_vehicle_patched() {
    let base = fixture("reentry_6dof");
    let request = patched_batch(
        "reentry_6dof",
        vec![
            json!({"t": 0.0}),
            json!({"t": 1.0, "patch": {"mass": 6000.0, "aero": {"dynamic_pressure": 90.0}}}),
        ],
    );
    let batch = batch(&request).unwrap();
    assert_eq!(batch.len(), 2);
    let mut single = base.clone();
    single["vehicle"]["mass"] = json!(6000.0);
    single["vehicle"]["aero"]["dynamic_pressure"] = json!(90.0);
    let expected = parse_problem::<MixingRequest>(single.to_string().as_bytes()).unwrap();
    assert_eq!(
        batch.problem(1).unwrap(),
        expected,
        "nested objects merge member by member"
    );
    let unpatched = parse_problem::<MixingRequest>(base.to_string().as_bytes()).unwrap();
    assert_eq!(batch.problem(0).unwrap(), unpatched);
    assert_eq!(batch.time(1), 1.0);
}

#[test]
fn arrays_are_replaced_and_null_deletes() {
    let base = fixture("reentry_6dof");
    let only_main = json!([base["vehicle"]["engines"][0].clone()]);
    let request = patched_batch(
        "reentry_6dof",
        vec![
            json!({"t": 0.0, "patch": {"engines": only_main}}),
            json!({"t": 1.0, "patch": {"aero": null}}),
            json!({"t": 2.0, "patch": {"surfaces": null, "aero": null}}),
        ],
    );
    let batch = batch(&request).unwrap();
    assert_eq!(
        batch
            .problem(0)
            .unwrap()
            .plant
            .vehicle()
            .expect("a vehicle")
            .engines()
            .len(),
        1
    );
    let faults = batch.problem(1).unwrap_err();
    assert_eq!(
        faults[0].path.to_string(),
        "/points/1/patch/aero",
        "{faults:?}"
    );
    let without_surfaces = batch.problem(2).unwrap();
    assert!(
        without_surfaces
            .plant
            .vehicle()
            .expect("a vehicle")
            .surfaces()
            .is_empty()
    );
    assert!(
        without_surfaces
            .plant
            .vehicle()
            .expect("a vehicle")
            .spec()
            .aero
            .is_none()
    );
}

#[test]
fn a_bad_point_is_located_inside_its_patch_and_spares_the_others() {
    let request = patched_batch(
        "multi_boost_6dof",
        vec![
            json!({"t": 0.0}),
            json!({"t": 1.0, "patch": {"mass": -5.0}}),
            json!({"t": 2.0, "patch": {"cg": [1.0, "x", 0.0]}}),
            json!({"t": 3.0, "patch": {"inertia": {"ixx": 2.0}}}),
        ],
    );
    let batch = batch(&request).unwrap();
    assert!(batch.problem(0).is_ok());
    let mass = batch.problem(1).unwrap_err();
    assert_eq!(mass[0].path.to_string(), "/points/1/patch/mass");
    assert!(mass[0].message.contains("must be > 0"));
    let cg = batch.problem(2).unwrap_err();
    assert_eq!(cg[0].path.to_string(), "/points/2/patch/cg/1");
    // The patch made the inertia not positive definite: the fault is the base's inertia as
    // patched; the pointer names the patch because it supplied part of the object.
    let inertia = batch.problem(3).unwrap_err();
    assert_eq!(
        inertia[0].path.to_string(),
        "/points/3/patch/inertia",
        "{inertia:?}"
    );
}

#[test]
fn a_fault_of_the_base_vehicle_is_located_in_the_base() {
    let mut request = patched_batch(
        "multi_boost_6dof",
        vec![json!({"t": 0.0, "patch": {"mass": 1.0}})],
    );
    request["vehicle"]["engines"][0]["thrust"] = json!(-1.0);
    let faults = batch(&request).unwrap().problem(0).unwrap_err();
    assert_eq!(faults[0].path.to_string(), "/vehicle/engines/0/thrust");
}

#[test]
fn full_vehicles_are_accepted_with_their_times() {
    let base = fixture("shuttle_ascent_3rot");
    let request = json!({
        "dofs": base["dofs"], "vehicles": [base["vehicle"], base["vehicle"]], "times": [10.0, 20.0]
    });
    let batch = batch(&request).unwrap();
    assert_eq!((batch.len(), batch.time(1)), (2, 20.0));
    let mut bad = request.clone();
    bad["vehicles"][1]["mass"] = json!(0.0);
    let faults = self::batch(&bad).unwrap().problem(1).unwrap_err();
    assert_eq!(faults[0].path.to_string(), "/vehicles/1/mass");
}

#[test]
fn batch_level_rules_are_checked() {
    let base = fixture("shuttle_ascent_3rot");
    let neither = json!({"dofs": base["dofs"], "vehicle": base["vehicle"]});
    assert!(
        matches!(batch(&neither), Err(RequestError::Invalid(e)) if e[0].message.contains("exactly one"))
    );
    let no_base = json!({"dofs": base["dofs"], "points": [{"t": 0.0}]});
    assert!(
        matches!(batch(&no_base), Err(RequestError::Invalid(e)) if e[0].path.to_string() == "/vehicle")
    );
    let too_many = json!({"dofs": base["dofs"], "vehicle": base["vehicle"],
        "points": vec![json!({"t": 0.0}); 100_001]});
    assert!(
        matches!(batch(&too_many), Err(RequestError::Invalid(e)) if e[0].message.contains("at most 100000"))
    );
    let mismatched =
        json!({"dofs": base["dofs"], "vehicles": [base["vehicle"]], "times": [1.0, 2.0]});
    assert!(
        matches!(batch(&mismatched), Err(RequestError::Invalid(e)) if e[0].path.to_string() == "/times")
    );
    let unknown = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": [{"t": 0.0, "patsh": {}}]});
    assert!(
        matches!(batch(&unknown), Err(RequestError::Invalid(e)) if e[0].path.to_string() == "/points/0/patsh")
    );
}

/// Computes every point and runs the continuity checks along the way, as the batch endpoint
/// does; returns the flags per point.
fn flags_along(request: &Value) -> Vec<Vec<ContinuityFlag>> {
    let batch = batch(request).unwrap();
    let mut previous: Option<PointState> = None;
    let mut all = Vec::new();
    let mut summary = None;
    for index in 0..batch.len() {
        let problem = batch.problem(index).expect("valid point");
        let dofs = problem.dofs;
        let summary = summary.get_or_insert_with(|| SummaryBuilder::new(dofs));
        let state = match compute(&problem) {
            Ok(report) => PointState::of(&report),
            Err(MixingError::RankDeficient { report, .. }) => {
                PointState::RankDeficient { rank: report.rank }
            }
            Err(MixingError::NoConvergence) => PointState::Invalid,
        };
        let checks = previous
            .as_ref()
            .map(|before| continuity(before, &state, dofs, &batch.continuity))
            .unwrap_or_default();
        summary.add(batch.time(index), &state, &checks);
        all.push(checks.flags);
        previous = Some(state);
    }
    all
}

#[test]
fn an_engine_cutting_off_mid_way_is_flagged() {
    let base = fixture("multi_boost_6dof");
    let engines = base["vehicle"]["engines"].clone();
    let mut cut = engines.clone();
    cut[3]["thrust"] = json!(1.0);
    let points: Vec<Value> = (0..10)
        .map(|k| {
            let engines = if k == 5 { cut.clone() } else { engines.clone() };
            json!({"t": k as f64, "patch": {"engines": engines}})
        })
        .collect();
    let flags = flags_along(&patched_batch("multi_boost_6dof", points));
    for (k, point_flags) in flags.iter().enumerate() {
        if k == 5 || k == 6 {
            assert!(
                point_flags.iter().any(|f| matches!(
                    f,
                    ContinuityFlag::Jump { .. } | ContinuityFlag::OutputJump { .. }
                )),
                "point {k}: {point_flags:?}"
            );
        } else {
            assert!(point_flags.is_empty(), "point {k}: {point_flags:?}");
        }
    }
}

#[test]
fn a_smooth_rise_in_dynamic_pressure_raises_no_flag() {
    let points: Vec<Value> = (0..40)
        .map(|k| json!({"t": k as f64, "patch": {"aero": {"dynamic_pressure": 45.0 + 1.5 * k as f64}}}))
        .collect();
    let flags = flags_along(&patched_batch("reentry_6dof", points));
    assert!(flags.iter().all(Vec::is_empty), "{flags:?}");
}

#[test]
fn losing_the_only_roll_effector_is_a_rank_drop() {
    let base = fixture("shuttle_ascent_3rot");
    let mut centre = base["vehicle"]["engines"][0].clone();
    centre["position"] = json!([-150.0, 0.4, -4.8]);
    centre["elevation_deg"] = json!(0.0);
    let points = vec![
        json!({"t": 0.0}),
        json!({"t": 1.0, "patch": {"engines": [centre], "inertia": {"ixy": 0.0, "ixz": 0.0, "iyz": 0.0}}}),
    ];
    let flags = flags_along(&patched_batch("shuttle_ascent_3rot", points));
    assert!(
        flags[1].iter().any(|f| matches!(
            f,
            ContinuityFlag::RankDrop {
                before: 3,
                after: 2
            }
        )),
        "{flags:?}"
    );
}
