//! What a trajectory tool needs, end to end on the real server: engines that go off, surface
//! moments about a reference point, the key as the flight condition, smaller answers,
//! the batch's own formats and query, time order, honest accounting, named flags and the
//! point limit.

use crate::common::{Server, fixture};

use reqwest::StatusCode;
use serde_json::{Value, json};

async fn json_of(response: reqwest::Response) -> Value {
    let bytes = response.bytes().await.expect("body");
    serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&bytes)))
}

async fn post(server: &Server, path: &str, body: &Value) -> reqwest::Response {
    server.post_json(path, body.to_string()).await
}

fn header(response: &reqwest::Response, name: &str) -> String {
    response.headers()[name].to_str().expect("text").to_string()
}

/// The rows of `document["matrix"]` whose outputs belong to `effector`.
fn rows_of<'a>(outputs: &'a [Value], matrix: &'a [Value], effector: &str) -> Vec<&'a Value> {
    outputs
        .iter()
        .zip(matrix)
        .filter(|(output, _)| output["effector"] == effector)
        .map(|(_, row)| row)
        .collect()
}

/// A flight that burns out one booster at t = 3: the matrix keeps its 24 rows, the off
/// engine's rows are exact zeros marked `off`, the transition names the engine, and each
/// point is the single request of its vehicle.
#[tokio::test]
async fn a_burnout_keeps_the_rows_and_zeroes_the_engine_that_is_off() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let engines = base["vehicle"]["engines"].clone();
    let mut burnt_out = engines.clone();
    burnt_out[8]["thrust"] = json!(0.0);
    let points: Vec<Value> = (0..6)
        .map(|k| {
            let engines = if k >= 3 { &burnt_out } else { &engines };
            json!({"t": 0.5 * k as f64, "patch": {"engines": engines, "mass": 101_000.0 - 100.0 * k as f64}})
        })
        .collect();
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let results = answer["results"].as_array().expect("results");
    let outputs = results[0]["outputs"].as_array().expect("outputs").clone();
    for (k, point) in results.iter().enumerate() {
        let matrix = point["matrix"].as_array().expect("a matrix");
        assert_eq!(matrix.len(), 24, "point {k} keeps every row");
        let booster = rows_of(&outputs, matrix, "Booster-9");
        assert_eq!(booster.len(), 3);
        let zero = booster.iter().all(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .all(|x| x.as_f64() == Some(0.0))
        });
        assert_eq!(zero, k >= 3, "point {k}: {booster:?}");
    }
    let transition = &results[3];
    let marked: Vec<&Value> = transition["outputs"]
        .as_array()
        .expect("outputs are given again where an engine goes off")
        .iter()
        .filter(|output| output["off"] == json!(true))
        .collect();
    assert_eq!(marked.len(), 3);
    assert!(
        marked
            .iter()
            .all(|output| output["effector"] == "Booster-9")
    );
    assert!(marked.iter().all(|output| output.get("failed").is_none()));
    let flags = transition["continuity"]["flags"].as_array().unwrap();
    let changed = flags
        .iter()
        .find(|flag| flag["kind"] == "outputs_changed")
        .unwrap_or_else(|| panic!("{flags:?}"));
    assert_eq!(changed["effectors"]["off"], json!(["Booster-9"]));
    assert!(
        changed["message"]
            .as_str()
            .unwrap()
            .contains("`Booster-9` went off"),
        "{changed}"
    );
    assert_eq!(answer["summary"]["flags"]["outputs_changed"], json!(1));
    let mut single = base.clone();
    single["vehicle"]["engines"] = burnt_out;
    single["vehicle"]["mass"] = json!(101_000.0 - 500.0);
    let alone = json_of(post(&server, "/v1/mixing", &single).await).await;
    assert_eq!(alone["matrix"], results[5]["matrix"]);
    assert_eq!(alone["cache_key"], results[5]["cache_key"]);
    let warnings = alone["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("`Booster-9` is off")),
        "{warnings:?}"
    );
    assert!(
        !warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("has no effect")),
        "an engine off is said once: {warnings:?}"
    );
    assert!(
        alone.get("reconfiguration").is_none(),
        "nothing was stated to fail"
    );
}

/// The batch CSV says what the JSON's outputs say of each row: `off` for the engine at
/// zero thrust (whose gains are 0), `failed` for the effector a point's failures name,
/// `active` for the rest.
#[tokio::test]
async fn the_batch_csv_marks_the_rows_off_and_failed() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let mut burnt_out = base["vehicle"]["engines"].clone();
    burnt_out[8]["thrust"] = json!(0.0);
    let batch = json!({
        "dofs": base["dofs"], "vehicle": base["vehicle"],
        "points": [
            {"t": 0.0},
            {"t": 1.0, "patch": {"engines": burnt_out}},
            {"t": 2.0, "failures": [{"effector": "SSME-1", "mode": "off"}]},
        ],
    });
    let response = post(&server, "/v1/mixing/batch/csv", &batch).await;
    assert_eq!(response.status(), StatusCode::OK);
    let text = response.text().await.expect("text");
    let json = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let outputs = json["results"][0]["outputs"].as_array().expect("outputs");
    let mut rows = text
        .lines()
        .skip(1)
        .map(|line| line.split(',').collect::<Vec<_>>());
    for (t, off, failed) in [
        ("0.0", "", ""),
        ("1.0", "Booster-9", ""),
        ("2.0", "", "SSME-1"),
    ] {
        for output in outputs {
            let row = rows.next().expect("a row per point and output");
            let effector = output["effector"].as_str().unwrap();
            let status = if effector == off {
                "off"
            } else if effector == failed {
                "failed"
            } else {
                "active"
            };
            assert_eq!((row[0], row[2]), (t, status), "{effector}: {row:?}");
            if status != "active" {
                assert!(row[3..9].iter().all(|gain| *gain == "0.0"), "{row:?}");
            }
        }
    }
    assert!(rows.next().is_none());
}

/// Every engine off leaves nothing to reach the rotations: the usual 422 naming the
/// directions; a negative thrust is still refused.
#[tokio::test]
async fn engines_off_that_lose_rank_are_refused_with_the_unreachable_direction() {
    let server = Server::default().await;
    let mut request = fixture("shuttle_ascent_3rot");
    for engine in request["vehicle"]["engines"].as_array_mut().unwrap() {
        engine["thrust"] = json!(0.0);
    }
    let response = post(&server, "/v1/mixing", &request).await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let problem = json_of(response).await;
    assert_eq!(problem["type"], "urn:mixlogic:problem:rank-deficient");
    assert_eq!(problem["unreachable"], json!(["roll", "pitch", "yaw"]));
    request["vehicle"]["engines"][0]["thrust"] = json!(-1.0);
    let problem = json_of(post(&server, "/v1/mixing", &request).await).await;
    assert_eq!(problem["errors"][0]["pointer"], "/vehicle/engines/0/thrust");
}

/// The coefficients of `surface` about the CG, from those about `reference`, by hand:
/// V_cg = V_ref + (r_ref − r_cg) × U, each component divided back by its length.
fn transferred(surface: &Value, lever: [f64; 3], chord: f64, span: f64) -> Value {
    let value = |name: &str| surface[name].as_f64().unwrap_or(0.0);
    let force = [-value("ca"), value("cy"), value("cz")];
    let arm = [
        lever[1] * force[2] - lever[2] * force[1],
        lever[2] * force[0] - lever[0] * force[2],
        lever[0] * force[1] - lever[1] * force[0],
    ];
    let mut about_cg = surface.clone();
    about_cg["cl"] = json!(value("cl") + arm[0] / span);
    about_cg["cm"] = json!(value("cm") + arm[1] / chord);
    about_cg["cn"] = json!(value("cn") + arm[2] / span);
    about_cg
}

fn largest_difference(a: &Value, b: &Value) -> (f64, f64) {
    let flat = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|row| row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    let (a, b) = (flat(a), flat(b));
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = a
        .iter()
        .zip(&b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    (worst, scale)
}

/// A vehicle whose surface coefficients are about a moment reference point is the same
/// vehicle with them transferred to the CG by hand, at its CG and at a patched one.
#[tokio::test]
async fn a_moment_reference_is_the_coefficients_transferred_by_hand() {
    let server = Server::default().await;
    let request = fixture("rocket_plane_surfaces_moment_ref");
    let aero = &request["vehicle"]["aero"];
    let reference: Vec<f64> = serde_json::from_value(aero["moment_reference"].clone()).unwrap();
    let (chord, span) = (
        aero["chord"].as_f64().unwrap(),
        aero["span"].as_f64().unwrap(),
    );
    let by_hand = |cg: [f64; 3]| {
        let lever = [
            reference[0] - cg[0],
            reference[1] - cg[1],
            reference[2] - cg[2],
        ];
        let mut about_cg = request.clone();
        about_cg["vehicle"]["cg"] = json!(cg);
        about_cg["vehicle"]["aero"]
            .as_object_mut()
            .unwrap()
            .remove("moment_reference");
        about_cg["vehicle"]["surfaces"] = request["vehicle"]["surfaces"]
            .as_array()
            .unwrap()
            .iter()
            .map(|surface| transferred(surface, lever, chord, span))
            .collect();
        about_cg
    };
    let cg: [f64; 3] = serde_json::from_value(request["vehicle"]["cg"].clone()).unwrap();
    let moved = [cg[0] - 4.0, cg[1] + 0.3, cg[2] - 0.7];
    let with_reference = json_of(post(&server, "/v1/mixing", &request).await).await;
    let transferred_here = json_of(post(&server, "/v1/mixing", &by_hand(cg)).await).await;
    let batch = json!({
        "dofs": request["dofs"], "vehicle": request["vehicle"],
        "points": [{"t": 0.0}, {"t": 1.0, "patch": {"cg": moved}}],
    });
    let points = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let transferred_there = json_of(post(&server, "/v1/mixing", &by_hand(moved)).await).await;
    for (what, actual, expected) in [
        ("at the CG", &with_reference, &transferred_here),
        ("batch point 0", &points["results"][0], &transferred_here),
        ("at a moved CG", &points["results"][1], &transferred_there),
    ] {
        let (worst, scale) = largest_difference(&actual["matrix"], &expected["matrix"]);
        assert!(worst <= 1e-12 * scale, "{what}: {worst:e} of {scale:e}");
    }
    let (worst, scale) =
        largest_difference(&points["results"][1]["matrix"], &transferred_here["matrix"]);
    assert!(
        worst > 1e-3 * scale,
        "moving the CG changes the surfaces' moments"
    );
}

/// The same flight condition under two titles is one key: the second is a hit, and each
/// answer carries its own name and title, in JSON and in the text formats, also when its
/// body is remembered.
#[tokio::test]
async fn two_titles_one_key() {
    let server = Server::default().await;
    let mut first = fixture("shuttle_ascent_3rot");
    first["name"] = json!("KA");
    first["title"] = json!("Title A");
    let mut second = first.clone();
    second["name"] = json!("KB");
    second["title"] = json!("Title B");
    second["vehicle"]["title"] = json!("Another vehicle title");
    let a = post(&server, "/v1/mixing", &first).await;
    assert_eq!(header(&a, "x-cache"), "miss");
    let a_tag = header(&a, "etag");
    let a = json_of(a).await;
    for round in 0..3 {
        let b = post(&server, "/v1/mixing", &second).await;
        assert_eq!(header(&b, "x-cache"), "hit", "round {round}");
        // The bodies differ in their heading, so their tags differ too.
        assert_ne!(header(&b, "etag"), a_tag, "round {round}");
        let b = json_of(b).await;
        assert_eq!(a["cache_key"], b["cache_key"]);
        assert_eq!((&b["name"], &b["title"]), (&json!("KB"), &json!("Title B")));
        assert_eq!(a["matrix"], b["matrix"]);
    }
    for format in ["flixan", "matlab"] {
        let text = server
            .post_json(&format!("/v1/mixing?format={format}"), second.to_string())
            .await
            .text()
            .await
            .expect("text");
        assert!(text.contains("KB") && text.contains("Title B"), "{text}");
        assert!(!text.contains("Title A"), "{text}");
    }
    let key = a["cache_key"].as_str().unwrap();
    let again = json_of(server.get(&format!("/v1/mixing/{key}")).await).await;
    assert_eq!(
        (&again["name"], &again["title"]),
        (&json!("KA"), &json!("Title A")),
        "a fetch by key carries the heading of the request that computed it"
    );
}

/// `?fields=` sends the selected members (and `cache_key`) of a result, posted or fetched;
/// an unknown member is a 400 naming it, and a text format takes none.
#[tokio::test]
async fn fields_select_the_members_of_a_result() {
    let server = Server::default().await;
    let request = fixture("multi_boost_6dof").to_string();
    let whole = server.post_json("/v1/mixing", request.clone()).await;
    let whole_tag = header(&whole, "etag");
    let whole = json_of(whole).await;
    let key = whole["cache_key"].as_str().unwrap().to_string();
    for path in [
        "/v1/mixing?fields=matrix,diagnostics".to_string(),
        format!("/v1/mixing/{key}?fields=matrix,diagnostics"),
    ] {
        let response = if path.contains(&key) {
            server.get(&path).await
        } else {
            server.post_json(&path, request.clone()).await
        };
        assert_eq!(response.status(), StatusCode::OK, "{path}");
        assert_ne!(header(&response, "etag"), whole_tag);
        assert!(
            !header(&response, "etag").starts_with("W/") && whole_tag.starts_with("W/"),
            "a selection without `cached` is the same bytes computed or served again: \
             strongly tagged, unlike the whole document"
        );
        let selected = json_of(response).await;
        let members: Vec<&String> = selected.as_object().unwrap().keys().collect();
        // serde_json's objects list their members sorted.
        assert_eq!(members, ["cache_key", "diagnostics", "matrix"], "{path}");
        assert_eq!(selected["matrix"], whole["matrix"]);
        assert_eq!(selected["diagnostics"], whole["diagnostics"]);
    }
    let fresh = fixture("reentry_6dof").to_string();
    let small = json_of(server.post_json("/v1/mixing?fields=matrix", fresh).await).await;
    assert_eq!(small.as_object().unwrap().len(), 2, "{small}");
    for (query, needle) in [
        ("fields=matrix,matrx", "`matrx`"),
        ("fields=matrix&format=csv", "fields"),
        ("format=nonsense", "nonsense"),
        ("bogus=1", "bogus"),
    ] {
        let response = server
            .post_json(&format!("/v1/mixing?{query}"), request.clone())
            .await;
        assert_eq!(response.status(), StatusCode::BAD_REQUEST, "{query}");
        let detail = json_of(response).await["detail"].to_string();
        assert!(detail.contains(needle), "{query}: {detail}");
    }
}

fn mass_batch(points: usize) -> Value {
    let base = fixture("multi_boost_6dof");
    let points: Vec<Value> = (0..points)
        .map(|k| json!({"t": k as f64 * 0.1, "patch": {"mass": 101_000.0 - 3.0 * k as f64}}))
        .collect();
    json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points})
}

/// A cold batch of distinct points spanning many chunks reports no hit, every point once;
/// the same batch again is all hits.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cold_batch_of_distinct_points_has_no_hit() {
    let server = Server::default().await;
    let batch = mass_batch(2_000);
    let cold = json_of(post(&server, "/v1/mixing/batch?fields=cached", &batch).await).await;
    let summary = &cold["summary"];
    assert_eq!(
        (
            &summary["cache_hits"],
            &summary["cache_misses"],
            &summary["refused"]
        ),
        (&json!(0), &json!(2_000), &json!(0)),
        "{summary}"
    );
    let results = cold["results"].as_array().unwrap();
    assert!(results.iter().all(|point| point["cached"] == json!(false)));
    let warm = json_of(post(&server, "/v1/mixing/batch?fields=cached", &batch).await).await;
    assert_eq!(warm["summary"]["cache_hits"], json!(2_000));
    assert!(
        warm["results"]
            .as_array()
            .unwrap()
            .iter()
            .all(|point| point["cached"] == json!(true))
    );
}

/// Each point counts once: a repeated flight condition within a batch is a miss (it was
/// not cached before the batch asked), a rank-deficient point is refused, and
/// hits + misses + refused = points.
#[tokio::test]
async fn every_point_counts_once() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let cached = json!({"mass": 95_000.0});
    let mut single = base.clone();
    single["vehicle"]["mass"] = json!(95_000.0);
    post(&server, "/v1/mixing", &single).await;
    let points = json!([
        {"t": 0.0, "patch": cached},
        {"t": 1.0, "patch": {"mass": 96_000.0}},
        {"t": 2.0, "patch": {"mass": 96_000.0}},
        {"t": 3.0, "patch": {"engines": null}},
        {"t": 4.0, "patch": {"mass": -1.0}},
    ]);
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let cached: Vec<Value> = answer["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|point| point.get("cached").cloned().unwrap_or(Value::Null))
        .collect();
    assert_eq!(
        cached,
        [
            json!(true),
            json!(false),
            json!(false),
            Value::Null,
            Value::Null
        ]
    );
    assert!(answer["results"][3]["cache_key"].is_string());
    let summary = &answer["summary"];
    assert_eq!(
        (
            &summary["cache_hits"],
            &summary["cache_misses"],
            &summary["refused"]
        ),
        (&json!(1), &json!(2), &json!(2)),
        "{summary}"
    );
}

/// A point's own failures replace the batch's at that point only, and their faults point
/// into the point. Each point says which outputs failed (its `outputs` again wherever they
/// differ from the point before) and what its failures did (`reconfiguration`, as a single
/// result has it: a stuck engine's disturbance and the offset that cancels it).
#[tokio::test]
async fn a_point_carries_its_own_failures() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let off = |name: &str| json!([{"effector": name, "mode": "off"}]);
    let stuck = json!([{"effector": "SSME-2", "mode": "stuck", "pitch_deg": 2.0}]);
    let batch = json!({
        "dofs": base["dofs"], "vehicle": base["vehicle"], "failures": off("SSME-1"),
        "points": [
            {"t": 0.0},
            {"t": 1.0, "failures": []},
            {"t": 2.0, "failures": off("Booster-4")},
            {"t": 3.0, "failures": stuck},
            {"t": 4.0, "failures": stuck},
            {"t": 5.0, "failures": off("Nothing")},
        ],
    });
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let results = answer["results"].as_array().unwrap();
    let singles = [
        (0, off("SSME-1")),
        (1, json!([])),
        (2, off("Booster-4")),
        (3, stuck.clone()),
        (4, stuck.clone()),
    ];
    for (k, failures) in singles {
        let mut single = base.clone();
        single["failures"] = failures;
        let alone = json_of(post(&server, "/v1/mixing", &single).await).await;
        assert_eq!(results[k]["matrix"], alone["matrix"], "point {k}");
        assert_eq!(results[k]["cache_key"], alone["cache_key"], "point {k}");
        assert_eq!(
            results[k].get("reconfiguration"),
            alone.get("reconfiguration"),
            "point {k}"
        );
        // Each point fails other outputs than the one before it, but for the second stuck.
        let outputs = if k == 4 { None } else { alone.get("outputs") };
        assert_eq!(results[k].get("outputs"), outputs, "point {k}");
    }
    assert!(results[1].get("reconfiguration").is_none());
    let reconfiguration = &results[3]["reconfiguration"];
    assert_eq!(reconfiguration["failed_effectors"], json!(["SSME-2"]));
    assert!(
        reconfiguration["disturbance"]
            .as_array()
            .expect("a disturbance per DOF")
            .iter()
            .any(|acceleration| acceleration.as_f64() != Some(0.0)),
        "{reconfiguration}"
    );
    assert_eq!(
        results[5]["error"]["errors"][0]["pointer"],
        "/points/5/failures/0/effector"
    );
}

/// A change of outputs is seen across the cut between two chunks of the batch as within one:
/// at the first point of a chunk (checked against the last of the chunk before) and at the
/// point after it.
#[tokio::test]
async fn outputs_are_sent_again_across_a_chunk_boundary() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let first_of_second_chunk = mixlogic::http::batch::CHUNK_POINTS;
    let mut relimited = base["vehicle"]["engines"].clone();
    relimited[0]["gimbal"]["max_pitch_deg"] = json!(6.25);
    let points: Vec<Value> = (0..first_of_second_chunk + 40)
        .map(|k| {
            let mut point = json!({"t": k as f64, "patch": {"mass": 99_000.0 - k as f64}});
            if k == first_of_second_chunk {
                point["patch"]["engines"] = relimited.clone();
            }
            point
        })
        .collect();
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let sent: Vec<usize> = answer["results"]
        .as_array()
        .expect("results")
        .iter()
        .enumerate()
        .filter(|(_, point)| point.get("outputs").is_some())
        .map(|(k, _)| k)
        .collect();
    assert_eq!(
        sent,
        [0, first_of_second_chunk, first_of_second_chunk + 1],
        "the limit changes at the first point of the second chunk and back at the next"
    );
}

/// Rows correspond between points only when they are the same outputs of the same effectors
/// by name: swapping two engines in the list, or renaming one, sends `outputs` again, flags
/// the change by name and compares no rows; a new limit sends `outputs` again too, and is
/// named as `relimited`.
#[tokio::test]
async fn swapped_renamed_or_relimited_effectors_send_their_outputs_again() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let engines = base["vehicle"]["engines"]
        .as_array()
        .expect("engines")
        .clone();
    let mut swapped = engines.clone();
    swapped.swap(0, 1);
    let mut renamed = engines.clone();
    renamed[8]["name"] = json!("Booster-9B");
    let mut relimited = engines.clone();
    relimited[0]["gimbal"]["max_pitch_deg"] = json!(7.5);
    let points = json!([
        {"t": 0.0},
        {"t": 1.0, "patch": {"engines": swapped}},
        {"t": 2.0, "patch": {"engines": engines}},
        {"t": 3.0, "patch": {"engines": renamed}},
        {"t": 4.0, "patch": {"engines": engines}},
        {"t": 5.0, "patch": {"engines": relimited}},
        {"t": 6.0, "patch": {"engines": relimited}},
    ]);
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let results = answer["results"].as_array().expect("results");
    let sent: Vec<bool> = results
        .iter()
        .map(|point| point.get("outputs").is_some())
        .collect();
    assert_eq!(sent, [true, true, true, true, true, true, false]);
    let change = |k: usize| {
        results[k]["continuity"]["flags"]
            .as_array()
            .expect("flags")
            .iter()
            .find(|flag| flag["kind"] == "outputs_changed")
            .cloned()
    };
    let swap = change(1).expect("the swap is flagged");
    assert_eq!(
        swap["effectors"]["changed"],
        json!(["SSME-2", "SSME-1"]),
        "{swap}"
    );
    let rename = change(3).expect("the rename is flagged");
    assert_eq!(
        rename["effectors"]["appeared"],
        json!(["Booster-9B"]),
        "{rename}"
    );
    assert_eq!(
        rename["effectors"]["disappeared"],
        json!(["Booster-9"]),
        "{rename}"
    );
    for k in [1, 2, 3, 4] {
        assert!(
            results[k]["continuity"]["relative_change"].is_null(),
            "point {k}: rows of other effectors are not compared"
        );
    }
    let first = results[0]["outputs"][0]["max"].as_f64().expect("max");
    let relimited = results[5]["outputs"][0]["max"].as_f64().expect("max");
    assert!((relimited - 7.5f64.to_radians()).abs() < 1e-15);
    assert!((relimited - first).abs() > 1e-3, "{first} rad before");
    // A new limit is named too, and its rows are still compared.
    let relimit = change(5).expect("the new limit is flagged");
    assert_eq!(
        relimit["effectors"],
        json!({"relimited": ["SSME-1"]}),
        "{relimit}"
    );
    assert!(results[5]["continuity"]["relative_change"].is_number());
    assert!(change(6).is_none(), "{}", results[6]);
    assert_eq!(answer["summary"]["flags"]["outputs_changed"], json!(5));
}

/// Times must increase strictly: 422 at the first entry that does not.
#[tokio::test]
async fn times_that_go_backwards_are_refused_at_the_first() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let points = json!([{"t": 0.0}, {"t": 1.0}, {"t": 1.0}, {"t": 0.5}]);
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let response = post(&server, "/v1/mixing/batch", &batch).await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let errors = json_of(response).await["errors"].clone();
    assert_eq!(errors.as_array().unwrap().len(), 1, "{errors}");
    assert_eq!(errors[0]["pointer"], "/points/2/t");
    let vehicles = json!({
        "dofs": base["dofs"], "vehicles": [base["vehicle"], base["vehicle"]], "times": [2.0, 1.0],
    });
    let errors =
        json_of(post(&server, "/v1/mixing/batch", &vehicles).await).await["errors"].clone();
    assert_eq!(errors[0]["pointer"], "/times/1", "{errors}");
}

/// The batch honours `?format=` (percent-decoded) and `Accept` with its own formats, and
/// refuses unknown parameters and values as a single request does.
#[tokio::test]
async fn the_batch_has_its_own_formats_and_query_rules() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let points = json!([{"t": 0.0}, {"t": 0.5, "patch": {"mass": -1.0}}, {"t": 1.0, "patch": {"mass": 98_000.0}}]);
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    for query in ["?format=csv", "?format=%63sv", "?%66ormat=csv"] {
        let response = post(&server, &format!("/v1/mixing/batch{query}"), &batch).await;
        assert_eq!(response.status(), StatusCode::OK, "{query}");
        assert_eq!(header(&response, "content-type"), "text/csv; charset=utf-8");
        let text = response.text().await.expect("text");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "t,output,status,roll,pitch,yaw,error");
        assert_eq!(lines.len(), 1 + 10 + 1 + 10, "{text}");
        assert!(
            lines[1].starts_with("0.0,Dy(engine): 1 Pitch Deflection,active,"),
            "{text}"
        );
        assert!(lines[1].ends_with(','), "an empty error: {}", lines[1]);
        assert!(lines[11].starts_with("0.5,,,,,,"), "{}", lines[11]);
        assert!(lines[11].contains("/points/1/patch/mass"), "{}", lines[11]);
    }
    let ndjson = post(
        &server,
        "/v1/mixing/batch?format=ndjson&fields=matrix",
        &batch,
    )
    .await;
    assert_eq!(header(&ndjson, "content-type"), "application/x-ndjson");
    let text = ndjson.text().await.expect("text");
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    let members: Vec<&String> = lines[0].as_object().unwrap().keys().collect();
    assert_eq!(members, ["cache_key", "matrix", "t"]);
    assert!(
        lines[1]["error"].is_object(),
        "a refused point keeps its error"
    );
    assert!(lines[3]["summary"].is_object());
    for (query, needle) in [
        ("format=nonsense", "nonsense"),
        ("bogus=1", "bogus"),
        ("fields=matrix,nope", "`nope`"),
        ("format=csv&fields=matrix", "fields"),
    ] {
        let response = post(&server, &format!("/v1/mixing/batch?{query}"), &batch).await;
        assert_eq!(response.status(), StatusCode::BAD_REQUEST, "{query}");
        let detail = json_of(response).await["detail"].to_string();
        assert!(detail.contains(needle), "{query}: {detail}");
    }
    let csv = server
        .client
        .post(server.url("/v1/mixing/batch"))
        .header("content-type", "application/json")
        .header("accept", "text/csv;q=0.9, application/json;q=0.1")
        .body(batch.to_string())
        .send()
        .await
        .expect("sent");
    assert_eq!(header(&csv, "content-type"), "text/csv; charset=utf-8");
}

/// A replaced engine list names what appeared and disappeared, and the summary counts the
/// flagged points per kind.
#[tokio::test]
async fn changed_effectors_are_named_and_flags_counted() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let engines = base["vehicle"]["engines"].as_array().unwrap().clone();
    let fewer = json!(engines[..8]);
    let points = json!([
        {"t": 0.0},
        {"t": 1.0, "patch": {"engines": fewer}},
        {"t": 2.0, "patch": {"engines": engines}},
    ]);
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let flag = |k: usize| {
        answer["results"][k]["continuity"]["flags"]
            .as_array()
            .unwrap()
            .iter()
            .find(|flag| flag["kind"] == "outputs_changed")
            .cloned()
            .unwrap_or_else(|| panic!("point {k}: {}", answer["results"][k]))
    };
    assert_eq!(flag(1)["effectors"]["disappeared"], json!(["Booster-9"]));
    assert_eq!(flag(2)["effectors"]["appeared"], json!(["Booster-9"]));
    let counts = &answer["summary"]["flags"];
    assert_eq!(counts["outputs_changed"], json!(2), "{counts}");
    for kind in [
        "jump",
        "output_jump",
        "sign_change",
        "rank_drop",
        "rank_recovered",
        "condition_crossed",
    ] {
        assert!(counts[kind].is_u64(), "{kind}: {counts}");
    }
}

/// A point whose request is faulty takes no part in the continuity checks: the next point
/// is checked against the last one before it that was not faulty, so an engine that goes
/// off across faulty points is flagged and its outputs sent, within a chunk and when the
/// faulty points run over chunk boundaries (a whole chunk of them).
#[tokio::test]
async fn continuity_is_checked_across_refused_points() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let chunk = mixlogic::http::batch::CHUNK_POINTS;
    let mut burnout = base["vehicle"]["engines"].clone();
    let last = burnout.as_array().expect("engines").len() - 1;
    burnout[last]["thrust"] = json!(0.0);
    // Within the first chunk: 10 refused, 11 off, 20 refused. Over chunks: 2·chunk − 10 ..
    // 3·chunk + 4 refused (the end of the second chunk, all of the third, the start of the
    // fourth), then back on.
    let refused = |k: usize| k == 10 || k == 20 || (2 * chunk - 10..=3 * chunk + 4).contains(&k);
    let points: Vec<Value> = (0..3 * chunk + 20)
        .map(|k| {
            let mass = if refused(k) {
                -1.0
            } else {
                101_000.0 - k as f64
            };
            let mut point = json!({"t": k as f64, "patch": {"mass": mass}});
            if (11..2 * chunk - 10).contains(&k) {
                point["patch"]["engines"] = burnout.clone();
            }
            point
        })
        .collect();
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let answer = json_of(post(&server, "/v1/mixing/batch", &batch).await).await;
    let results = answer["results"].as_array().expect("results");
    let changed: Vec<usize> = results
        .iter()
        .enumerate()
        .filter(|(_, point)| {
            point["continuity"]["flags"]
                .as_array()
                .is_some_and(|flags| flags.iter().any(|flag| flag["kind"] == "outputs_changed"))
        })
        .map(|(k, _)| k)
        .collect();
    assert_eq!(changed, [11, 3 * chunk + 5], "{}", answer["summary"]);
    assert_eq!(answer["summary"]["flags"]["outputs_changed"], json!(2));
    for k in changed {
        assert!(
            results[k].get("outputs").is_some(),
            "point {k}: outputs sent again"
        );
    }
    // Outputs are sent where they change against the last point with a result, not after
    // every refused point.
    assert!(results[21].get("outputs").is_none(), "{}", results[21]);
}

/// A body of one point more than the limit is refused (422 at `/points`) without being
/// built whole.
#[tokio::test]
async fn a_batch_over_the_point_limit_is_refused() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let limit = mixlogic::wire::batch::MAX_BATCH_POINTS;
    let points: Vec<Value> = (0..=limit).map(|k| json!({"t": k})).collect();
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points});
    let response = post(&server, "/v1/mixing/batch", &batch).await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let problem = json_of(response).await;
    assert_eq!(problem["errors"][0]["pointer"], "/points", "{problem}");
    assert!(
        problem["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("more than 100000 points"),
        "{problem}"
    );
}
