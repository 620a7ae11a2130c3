//! Constrained allocation, failures, weights and the failure what-if over HTTP: the real
//! server on an ephemeral port, a real client, the shipped fixtures and a constructed vehicle.

use crate::common::{fixture, fixture_names};

use crate::common::{Server, ok, pointers, post};
use reqwest::StatusCode;
use serde_json::{Value, json};

const METHODS: [&str; 4] = ["pseudo_inverse", "redistributed", "wls", "direct"];

fn matrix(value: &Value) -> Vec<Vec<f64>> {
    value
        .as_array()
        .expect("rows")
        .iter()
        .map(numbers)
        .collect()
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("numbers")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// A·u for A (DOFs × outputs) and u (per output).
fn times(a: &[Vec<f64>], u: &[f64]) -> Vec<f64> {
    a.iter()
        .map(|row| row.iter().zip(u).map(|(a, u)| a * u).sum())
        .collect()
}

/// max |A·Kn − I| over the DOFs.
fn identity_residual(a: &[Vec<f64>], kn: &[Vec<f64>]) -> f64 {
    let m = a.len();
    let mut worst: f64 = 0.0;
    for i in 0..m {
        for j in 0..m {
            let product: f64 = (0..kn.len()).map(|k| a[i][k] * kn[k][j]).sum();
            let target = if i == j { 1.0 } else { 0.0 };
            worst = worst.max((product - target).abs());
        }
    }
    worst
}

/// The mixing result of `request` (a fixture's request with whatever changes).
async fn mixing(server: &Server, request: &Value) -> Value {
    ok(server, "/v1/mixing", request).await
}

/// The allocate request of fixture `name` with `demands` (in its listed DOF order).
fn allocate_request(name: &str, method: &str, demands: Value) -> Value {
    let base = fixture(name);
    json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "method": method, "demands": demands})
}

/// The demands of a fixture for its listed DOFs: per DOF, `scale` times the intact
/// pseudo-inverse's linear limit along that axis alone, and one along every axis at once.
fn axis_demands(intact: &Value, listed: &[Value], scale: f64) -> Vec<Vec<f64>> {
    let limits = &intact["diagnostics"]["max_demand"];
    let mut demands: Vec<Vec<f64>> = listed
        .iter()
        .enumerate()
        .map(|(k, dof)| {
            let mut demand = vec![0.0; listed.len()];
            demand[k] = scale * limits[dof.as_str().expect("dof")].as_f64().expect("limit");
            demand
        })
        .collect();
    demands.push(
        listed
            .iter()
            .map(|dof| 0.5 * scale * limits[dof.as_str().expect("dof")].as_f64().expect("limit"))
            .collect(),
    );
    demands
}

#[tokio::test]
async fn every_method_stays_within_limits_on_every_fixture() {
    let server = Server::default().await;
    for name in fixture_names() {
        let base = fixture(&name);
        let intact = mixing(&server, &base).await;
        let a = matrix(&intact["effectiveness"]);
        // Each output's limits [min, max]; min is given when it is not −max.
        let limits: Vec<(f64, f64)> = intact["outputs"]
            .as_array()
            .expect("outputs")
            .iter()
            .map(|output| {
                let max = output["max"].as_f64().expect("max");
                (output["min"].as_f64().unwrap_or(-max), max)
            })
            .collect();
        let listed = base["dofs"].as_array().expect("dofs").clone();
        for method in METHODS {
            // Just past the linear limit (often attainable) and far past it.
            let mut demands = axis_demands(&intact, &listed, 1.05);
            demands.extend(axis_demands(&intact, &listed, 3.0));
            let answer = ok(
                &server,
                "/v1/allocate",
                &allocate_request(&name, method, json!(demands)),
            )
            .await;
            assert_eq!(answer["method"], method);
            let results = answer["results"].as_array().expect("results");
            assert_eq!(results.len(), demands.len(), "{name} {method}");
            for result in results {
                let commands = numbers(&result["commands"]);
                let normalized = numbers(&result["normalized"]);
                assert_eq!(commands.len(), limits.len());
                // A method never clips its command into the box: a step outside it is a
                // 500, so `ok` above fails; these check the answer as sent.
                for ((command, u), (min, max)) in commands.iter().zip(&normalized).zip(&limits) {
                    assert!(u.abs() <= 1.0, "{name} {method}: {u}");
                    let slack = 1e-12 * max.abs().max(min.abs());
                    assert!(
                        *command <= max + slack && *command >= min - slack,
                        "{name} {method}: {command} outside [{min}, {max}]"
                    );
                }
                let achieved = numbers(&result["achieved"]);
                for (mine, theirs) in times(&a, &normalized).iter().zip(&achieved) {
                    assert!((mine - theirs).abs() <= 1e-9 * (1.0 + mine.abs()));
                }
                assert!(result["converged"].as_bool().expect("converged"));
                assert!(result["iterations"].as_u64().expect("iterations") >= 1);
                assert!(result["demand_attainable"].is_boolean(), "{result}");
                assert!(result["demand_scale"].is_number(), "{result}");
                assert_eq!(
                    result["kkt_residual"].is_number(),
                    method == "wls",
                    "{result}"
                );
            }
            let set = &answer["attainable_set"];
            for sign in ["positive", "negative"] {
                let maxima = set[format!("maximum_{sign}")].as_object().expect("maxima");
                assert_eq!(maxima.len(), listed.len(), "{name}");
                for (dof, maximum) in maxima {
                    let attainable = maximum.as_f64().expect("maximum");
                    let linear = set[format!("linear_limit_{sign}")][dof]
                        .as_f64()
                        .expect("linear limit");
                    assert!(attainable >= linear * (1.0 - 1e-9), "{name}: {set}");
                    let ratio = set[format!("ratio_{sign}")][dof].as_f64().expect("ratio");
                    assert!(ratio >= 1.0 - 1e-9, "{name}: {set}");
                }
            }
            let volume = &set["size"];
            if (2..=3).contains(&listed.len()) {
                let share = volume["share"].as_f64().expect("share");
                assert!(share > 0.0 && share <= 1.0 + 1e-9, "{name}: {volume}");
            } else {
                assert!(volume.is_null(), "{name}: {volume}");
            }
        }
    }
}

#[tokio::test]
async fn methods_agree_below_the_linear_limit_and_go_beyond_it() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let intact = mixing(&server, &base).await;
    let a = matrix(&intact["effectiveness"]);
    let listed = base["dofs"].as_array().expect("dofs").clone();
    let small = axis_demands(&intact, &listed, 0.5);
    let baseline = ok(
        &server,
        "/v1/allocate",
        &allocate_request("shuttle_ascent_3rot", "pseudo_inverse", json!(small)),
    )
    .await;
    for method in METHODS {
        let answer = ok(
            &server,
            "/v1/allocate",
            &allocate_request("shuttle_ascent_3rot", method, json!(small)),
        )
        .await;
        for (mine, theirs) in answer["results"]
            .as_array()
            .expect("results")
            .iter()
            .zip(baseline["results"].as_array().expect("results"))
        {
            for (x, y) in numbers(&mine["commands"])
                .iter()
                .zip(numbers(&theirs["commands"]))
            {
                assert!((x - y).abs() <= 1e-7, "{method}: {x} vs {y}");
            }
        }
    }
    // Past the linear limit along roll, but inside the attainable set: every method but the
    // pseudo-inverse reaches it exactly.
    let attainable = ok(
        &server,
        "/v1/allocate",
        &allocate_request("shuttle_ascent_3rot", "direct", json!([[1.0, 0.0, 0.0]])),
    )
    .await;
    let set = &attainable["attainable_set"];
    let linear = set["linear_limit_positive"]["roll"]
        .as_f64()
        .expect("linear");
    let reach = set["maximum_positive"]["roll"].as_f64().expect("maximum");
    assert!(reach > 1.05 * linear, "{set}");
    let demand = 0.5 * (linear + reach);
    for method in METHODS {
        let answer = ok(
            &server,
            "/v1/allocate",
            &allocate_request("shuttle_ascent_3rot", method, json!([[demand, 0.0, 0.0]])),
        )
        .await;
        let result = &answer["results"][0];
        let achieved = times(&a, &numbers(&result["normalized"]));
        assert_eq!(result["demand_attainable"], true, "{method}: {result}");
        let missed = (achieved[0] - demand).abs() / demand;
        if method == "pseudo_inverse" {
            assert!(missed > 1e-3, "{method}: {achieved:?}");
            assert!(
                !result["saturated"]
                    .as_array()
                    .expect("saturated")
                    .is_empty()
            );
        } else {
            assert!(missed < 1e-6, "{method}: {achieved:?}");
            assert!(achieved[1].abs() + achieved[2].abs() < 1e-6 * demand);
        }
    }
}

#[tokio::test]
async fn attainable_accelerations_can_be_left_out() {
    let server = Server::default().await;
    let mut request = allocate_request("shuttle_ascent_3rot", "wls", json!([[50.0, 0.0, 0.0]]));
    request["options"] =
        json!({"check_attainability": false, "wls_gamma": 1e8, "wls_max_iterations": 50});
    let answer = ok(&server, "/v1/allocate", &request).await;
    assert!(answer.get("attainable_set").is_none(), "{answer}");
    // Far beyond any authority: missed, and not checked for attainability.
    assert!(
        answer["results"][0]["demand_attainable"].is_null(),
        "{answer}"
    );
    assert!(answer["results"][0]["demand_scale"].is_null(), "{answer}");
    assert!(answer.get("reconfiguration").is_none());
}

#[tokio::test]
async fn a_failed_engine_is_zero_marked_and_the_rest_still_decouples() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let intact = mixing(&server, &base).await;
    let mut failed = base.clone();
    failed["failures"] = json!([{"effector": "SSME-2", "mode": "off"}]);
    let result = mixing(&server, &failed).await;
    assert_ne!(result["cache_key"], intact["cache_key"]);
    let outputs = result["outputs"].as_array().expect("outputs");
    let kmix = matrix(&result["matrix"]);
    let kn = matrix(&result["normalized_matrix"]);
    let mut failed_rows = 0;
    for (row, output) in outputs.iter().enumerate() {
        if output["effector"] == "SSME-2" {
            failed_rows += 1;
            assert_eq!(output["failed"], true);
            assert!(kmix[row].iter().chain(&kn[row]).all(|x| *x == 0.0), "{row}");
        } else {
            assert!(output.get("failed").is_none(), "{output}");
        }
    }
    assert_eq!(failed_rows, 2);
    let a = matrix(&result["effectiveness"]);
    assert!(identity_residual(&a, &kn) < 1e-9);
    assert!(
        result["diagnostics"]["identity_residual"]
            .as_f64()
            .expect("residual")
            < 1e-9
    );
    assert_eq!(
        result["reconfiguration"]["failed_effectors"],
        json!(["SSME-2"])
    );
    assert_eq!(result["reconfiguration"]["offset_within_limits"], true);
    // The intact vehicle has no `failed` marks and no reconfiguration.
    assert!(
        intact["outputs"]
            .as_array()
            .expect("outputs")
            .iter()
            .all(|o| o.get("failed").is_none())
    );
    assert!(intact.get("reconfiguration").is_none());
    // `/v1/allocate` holds the failed engine at 0 whatever the method.
    let mut request = allocate_request(
        "multi_boost_6dof",
        "wls",
        json!([[0.1, 0.2, 0.1, 0.5, 0.0, 0.1]]),
    );
    request["failures"] = failed["failures"].clone();
    let answer = ok(&server, "/v1/allocate", &request).await;
    let commands = numbers(&answer["results"][0]["commands"]);
    for (row, output) in answer["outputs"]
        .as_array()
        .expect("outputs")
        .iter()
        .enumerate()
    {
        if output["effector"] == "SSME-2" {
            assert_eq!(output["failed"], true);
            assert!(commands[row] == 0.0, "exactly zero: {}", commands[row]);
        }
    }
}

#[tokio::test]
async fn empty_failures_and_unit_weights_are_the_plain_request() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let plain = mixing(&server, &base).await;
    let mut same = base.clone();
    same["failures"] = json!([]);
    same["options"] = json!({"effector_weights": {"SSME-1": 1.0}, "dof_weights": {}});
    let again = mixing(&server, &same).await;
    assert_eq!(again["cache_key"], plain["cache_key"]);
    assert_eq!(again["matrix"], plain["matrix"]);
}

#[tokio::test]
async fn a_stuck_gimbal_is_cancelled_by_the_offset() {
    let server = Server::default().await;
    let mut request = fixture("shuttle_ascent_3rot");
    request["failures"] = json!([{"effector": "SSME-1", "mode": "stuck", "pitch_deg": 2.0}]);
    let result = mixing(&server, &request).await;
    let a = matrix(&result["effectiveness"]);
    let outputs = result["outputs"].as_array().expect("outputs");
    let limits: Vec<f64> = outputs
        .iter()
        .map(|o| o["max"].as_f64().expect("max"))
        .collect();
    let reconfiguration = &result["reconfiguration"];
    let held: Vec<Option<f64>> = reconfiguration["held_commands"]
        .as_array()
        .expect("held")
        .iter()
        .map(Value::as_f64)
        .collect();
    let pitch = outputs
        .iter()
        .position(|o| o["effector"] == "SSME-1" && o["kind"] == "pitch_gimbal")
        .expect("SSME-1 pitch");
    assert!((held[pitch].expect("held") - 2f64.to_radians()).abs() < 1e-15);
    let held_normalized: Vec<f64> = held
        .iter()
        .zip(&limits)
        .map(|(h, max)| h.unwrap_or(0.0) / max)
        .collect();
    let disturbance = numbers(&reconfiguration["disturbance"]);
    for (mine, theirs) in times(&a, &held_normalized).iter().zip(&disturbance) {
        assert!((mine - theirs).abs() < 1e-12, "{mine} vs {theirs}");
    }
    assert!(
        disturbance.iter().any(|d| d.abs() > 1e-3),
        "{disturbance:?}"
    );
    let offset: Vec<f64> = numbers(&reconfiguration["offset_commands"])
        .iter()
        .zip(&limits)
        .map(|(c, max)| c / max)
        .collect();
    for (cancelled, d) in times(&a, &offset).iter().zip(&disturbance) {
        assert!((cancelled + d).abs() < 1e-9, "{cancelled} + {d}");
    }
    assert_eq!(reconfiguration["offset_within_limits"], true);
    // A zero demand is held: the free effectors cancel the disturbance.
    let mut allocate = allocate_request(
        "shuttle_ascent_3rot",
        "redistributed",
        json!([[0.0, 0.0, 0.0]]),
    );
    allocate["failures"] = request["failures"].clone();
    let answer = ok(&server, "/v1/allocate", &allocate).await;
    let result = &answer["results"][0];
    assert!(
        numbers(&result["achieved"]).iter().all(|x| x.abs() < 1e-9),
        "{result}"
    );
    assert!((numbers(&result["commands"])[pitch] - 2f64.to_radians()).abs() < 1e-15);
    // The saturation check holds it too.
    let base = fixture("shuttle_ascent_3rot");
    let saturation = json!({
        "dofs": base["dofs"],
        "vehicle": base["vehicle"],
        "failures": request["failures"],
        "demands": [[0.0, 0.0, 0.0], [0.0, 0.05, 0.02]],
    });
    let answer = ok(&server, "/v1/saturation", &saturation).await;
    let check = &answer["saturation"][0];
    assert!(
        numbers(&check["achieved"]).iter().all(|x| x.abs() < 1e-9),
        "{check}"
    );
    assert!((numbers(&check["commands"])[pitch] - 2f64.to_radians()).abs() < 1e-15);
    assert!(check["scale_to_first_saturation"].is_null(), "{check}");
    // The scale to the first saturation is that of the law held + offset + Kmix·d.
    let shares = |check: &Value| -> Vec<f64> {
        numbers(&check["commands"])
            .iter()
            .zip(&limits)
            .map(|(c, max)| c / max)
            .collect()
    };
    let start = shares(check);
    let moved = &answer["saturation"][1];
    let scale = moved["scale_to_first_saturation"].as_f64().expect("scale");
    let peak = shares(moved)
        .iter()
        .zip(&start)
        .map(|(u, b)| (b + scale * (u - b)).abs())
        .fold(0.0, f64::max);
    assert!((peak - 1.0).abs() < 1e-9, "{peak}");
    for (got, want) in numbers(&moved["achieved"]).iter().zip([0.0, 0.05, 0.02]) {
        assert!((got - want).abs() < 1e-9, "{moved}");
    }
}

/// A stuck output's offset can put a one-sided output past its limit before any demand:
/// then no scale of any demand keeps the law within the limits, and the scale to the first
/// saturation is 0, not the distance to the far limit.
#[tokio::test]
async fn an_offset_past_a_one_sided_limit_leaves_no_scale() {
    let server = Server::default().await;
    let request = json!({
        "dofs": ["yaw", "roll"],
        "effectiveness": {
            "matrix": [[1.0, 2.0, 0.5, -1.0], [0.3, -1.0, 2.0, 1.0]],
            "outputs": [
                {"name": "M1", "min": -1.0, "max": 2.0},
                {"name": "M2", "min": 0.0, "max": 1.0},
                {"name": "M3", "min": -3.0, "max": 3.0},
                {"name": "M4", "min": -0.5, "max": 0.0},
            ],
        },
        "failures": [{"effector": "M1", "mode": "stuck", "command": 1.5}],
        "demands": [[0.1, 0.1], [0.0, 0.0]],
    });
    let mixing = mixing(&server, &request).await;
    assert_eq!(
        mixing["reconfiguration"]["offset_within_limits"], false,
        "{mixing}"
    );
    let answer = ok(&server, "/v1/saturation", &request).await;
    for check in answer["saturation"].as_array().expect("checks") {
        assert!(
            !check["saturated"].as_array().expect("saturated").is_empty(),
            "{check}"
        );
        assert_eq!(check["scale_to_first_saturation"], 0.0, "{check}");
    }
}

/// An engine of almost no thrust (1e-300 N) gives columns of A near the smallest floats: a
/// redistribution pass left with them alone must not divide by their singular values (1/σ
/// overflows, and 0 · ∞ is NaN), and every method answers within the limits.
#[tokio::test]
async fn a_negligible_engine_allocates_without_overflow() {
    let server = Server::default().await;
    let base = fixture("reentry_6dof");
    let mut request = json!({"dofs": base["dofs"], "vehicle": base["vehicle"]});
    request["vehicle"]["engines"][1]["thrust"] = json!(1e-300);
    request["demands"] = json!([[0.0, 0.0, 1e10, 0.0, 0.0, 0.0]]);
    for method in ["pseudo_inverse", "redistributed", "wls", "direct"] {
        request["method"] = json!(method);
        let answer = ok(&server, "/v1/allocate", &request).await;
        let result = &answer["results"][0];
        assert!(
            numbers(&result["commands"]).iter().all(|u| u.is_finite()),
            "{method}: {result}"
        );
    }
}

#[tokio::test]
async fn an_effector_weight_moves_effort_away() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let plain = mixing(&server, &base).await;
    let mut weighted = base.clone();
    weighted["options"] = json!({"effector_weights": {"SRB-L": 100.0}});
    let result = mixing(&server, &weighted).await;
    let effort = |document: &Value| -> (f64, f64) {
        let kn = matrix(&document["normalized_matrix"]);
        let outputs = document["outputs"].as_array().expect("outputs").clone();
        let mut shares = (0.0, 0.0);
        for (row, output) in outputs.iter().enumerate() {
            let size: f64 = kn[row].iter().map(|x| x * x).sum();
            if output["effector"] == "SRB-L" {
                shares.0 += size;
            } else {
                shares.1 += size;
            }
        }
        shares
    };
    let (srb_before, rest_before) = effort(&plain);
    let (srb_after, rest_after) = effort(&result);
    assert!(srb_after < 0.1 * srb_before, "{srb_before} -> {srb_after}");
    assert!(rest_after > rest_before);
    let a = matrix(&result["effectiveness"]);
    assert!(identity_residual(&a, &matrix(&result["normalized_matrix"])) < 1e-9);
    // Weights come back in the request's shape: by effector name and by DOF name.
    let weights = result["reconfiguration"]["effector_weights"]
        .as_object()
        .expect("weights by effector");
    assert!(weights.contains_key("SSME-1"), "{weights:?}");
    for (effector, weight) in weights {
        let expected = if effector == "SRB-L" { 100.0 } else { 1.0 };
        assert_eq!(weight.as_f64(), Some(expected), "{effector}");
    }
    assert_eq!(
        result["reconfiguration"]["dof_weights"],
        json!({"roll": 1.0, "pitch": 1.0, "yaw": 1.0})
    );
    assert_ne!(result["cache_key"], plain["cache_key"]);
}

/// Three engines over roll, pitch and yaw: two on the centreline gimbal in pitch and yaw
/// (no roll moment), and `Roller`, off the centreline, gimbals in pitch only; its loss
/// leaves roll unreachable.
fn roll_vehicle() -> Value {
    let engine = |name: &str, position: [f64; 3], gimbal: Value| json!({"name": name, "thrust": 10000.0, "position": position, "gimbal": gimbal});
    let double = json!({"kind": "double", "max_pitch_deg": 5.0, "max_yaw_deg": 5.0});
    json!({
        "dofs": ["roll", "pitch", "yaw"],
        "vehicle": {
            "title": "roll test",
            "mass": 1000.0,
            "cg": [0.0, 0.0, 0.0],
            "inertia": {"ixx": 1e4, "iyy": 5e4, "izz": 5e4},
            "engines": [
                engine("Centre-A", [-10.0, 0.0, 0.0], double.clone()),
                engine("Centre-B", [-12.0, 0.0, 0.0], double),
                engine("Roller", [-10.0, 5.0, 0.0],
                       json!({"kind": "single", "max_pitch_deg": 5.0, "max_yaw_deg": 0.0})),
            ]
        }
    })
}

#[tokio::test]
async fn the_what_if_flags_the_engine_whose_loss_makes_roll_unreachable() {
    let server = Server::default().await;
    let answer = ok(&server, "/v1/mixing/failures", &roll_vehicle()).await;
    assert_eq!(answer["dofs"], json!(["roll", "pitch", "yaw"]));
    let cases = answer["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 3);
    assert_eq!(cases[0]["effectors"], json!(["Roller"]));
    assert_eq!(cases[0]["rank"], 2);
    assert_eq!(cases[0]["unreachable"], json!(["roll"]));
    assert!(cases[0]["max_demand"].is_null());
    assert_eq!(cases[0]["worst_ratio"], 0.0);
    for case in &cases[1..] {
        assert_eq!(case["rank"], 3, "{case}");
        assert_eq!(case["unreachable"], json!([]));
        let worst = case["worst_ratio"].as_f64().expect("ratio");
        assert!(worst > 0.0 && worst <= 1.0 + 1e-12, "{case}");
        // Symmetric limits: the negative members are left out.
        assert!(case.get("max_demand_negative").is_none(), "{case}");
        for member in ["max_demand", "max_demand_ratio"] {
            let keys: Vec<&String> = case[member].as_object().expect("per DOF").keys().collect();
            assert_eq!(keys, ["pitch", "roll", "yaw"], "{case}");
        }
    }
    let mut pairs = roll_vehicle();
    pairs["pairs"] = json!(true);
    let answer = ok(&server, "/v1/mixing/failures", &pairs).await;
    assert_eq!(answer["cases"].as_array().expect("cases").len(), 6);
    // On a fixture: one case per effector with commands, worst first.
    let base = fixture("multi_boost_6dof");
    let request = json!({"dofs": base["dofs"], "vehicle": base["vehicle"]});
    let answer = ok(&server, "/v1/mixing/failures", &request).await;
    let cases = answer["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 9);
    let ratios: Vec<(u64, f64)> = cases
        .iter()
        .map(|case| {
            (
                case["rank"].as_u64().expect("rank"),
                case["worst_ratio"].as_f64().expect("ratio"),
            )
        })
        .collect();
    assert!(
        ratios.windows(2).all(|pair| pair[0] <= pair[1]),
        "{ratios:?}"
    );
}

async fn faults(server: &Server, path: &str, request: &Value) -> Vec<String> {
    let (status, body) = post(server, path, request).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(
        body["type"], "urn:mixlogic:problem:invalid-request",
        "{body}"
    );
    body["errors"]
        .as_array()
        .expect("errors")
        .iter()
        .map(|error| error["pointer"].as_str().expect("pointer").to_string())
        .collect()
}

#[tokio::test]
async fn faulty_failures_and_weights_are_located() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    for path in ["/v1/mixing", "/v1/allocate", "/v1/saturation"] {
        let mut request = if path == "/v1/allocate" {
            allocate_request("shuttle_ascent_3rot", "wls", json!([[0.1, 0.0, 0.0]]))
        } else {
            json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "demands": [[0.1, 0.0, 0.0]]})
        };
        request["failures"] = json!([
            {"effector": "SSME-1", "mode": "stuck", "pitch_deg": 50.0},
            {"effector": "Nobody", "mode": "off"},
        ]);
        request["options"] = json!({"effector_weights": {"SRB-R": -1.0, "Ghost": 2.0}});
        let mut pointers = faults(&server, path, &request).await;
        pointers.sort();
        assert_eq!(
            pointers,
            [
                "/failures/0/pitch_deg",
                "/failures/1/effector",
                "/options/effector_weights/Ghost",
                "/options/effector_weights/SRB-R",
            ],
            "{path}"
        );
        // A position for an effector switched off is a schema fault at the field.
        request["failures"] = json!([{"effector": "SSME-1", "mode": "off", "pitch_deg": 1.0}]);
        request["options"] = json!({});
        assert_eq!(
            faults(&server, path, &request).await,
            ["/failures/0/pitch_deg"],
            "{path}"
        );
    }
    let mut request = allocate_request("shuttle_ascent_3rot", "wls", json!([[0.1, 0.0, 0.0]]));
    request["options"] = json!({"wls_gamma": 0.5, "dof_weights": {"ax": 2.0}});
    let mut pointers = faults(&server, "/v1/allocate", &request).await;
    pointers.sort();
    assert_eq!(pointers, ["/options/dof_weights/ax", "/options/wls_gamma"]);
    request["method"] = json!("simplex");
    assert_eq!(faults(&server, "/v1/allocate", &request).await, ["/method"]);
}

/// A setting the chosen method does not read is refused at its pointer, not accepted and
/// ignored: the `wls_*` options belong to `wls`, and `u_preferred` to every method but
/// `pseudo_inverse`. The same request with a method that reads them is answered.
#[tokio::test]
async fn settings_the_method_does_not_read_are_refused() {
    let server = Server::default().await;
    let wls_options =
        json!({"wls_gamma": 1e8, "wls_gamma_scaling": "as_given", "wls_max_iterations": 50});
    for method in ["pseudo_inverse", "redistributed", "direct"] {
        let mut request = allocate_request("shuttle_ascent_3rot", method, json!([[0.1, 0.0, 0.0]]));
        request["options"] = wls_options.clone();
        let mut pointers = faults(&server, "/v1/allocate", &request).await;
        pointers.sort();
        assert_eq!(
            pointers,
            [
                "/options/wls_gamma",
                "/options/wls_gamma_scaling",
                "/options/wls_max_iterations"
            ],
            "{method}"
        );
    }
    let intact = ok(&server, "/v1/mixing", &fixture("shuttle_ascent_3rot")).await;
    let outputs = intact["outputs"].as_array().expect("outputs").len();
    let mut request = allocate_request(
        "shuttle_ascent_3rot",
        "pseudo_inverse",
        json!([[0.1, 0.0, 0.0]]),
    );
    request["u_preferred"] = json!(vec![0.0; outputs]);
    let (status, body) = post(&server, "/v1/allocate", &request).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(body["errors"][0]["pointer"], "/u_preferred", "{body}");
    assert!(
        body["errors"][0]["message"]
            .as_str()
            .is_some_and(|message| message.contains("pseudo_inverse")),
        "{body}"
    );
    for method in ["redistributed", "wls", "direct"] {
        request["method"] = json!(method);
        ok(&server, "/v1/allocate", &request).await;
    }
    request["method"] = json!("wls");
    request["options"] = wls_options;
    ok(&server, "/v1/allocate", &request).await;
    // Without `method` (`pseudo_inverse`), and with values that would be faults of their
    // own: one fault each, that the method does not read them.
    let mut request = allocate_request("shuttle_ascent_3rot", "wls", json!([[0.1, 0.0, 0.0]]));
    request.as_object_mut().expect("object").remove("method");
    request["options"] = json!({"wls_gamma": 0.5});
    request["u_preferred"] = json!([0.0]);
    let (status, body) = post(&server, "/v1/allocate", &request).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(
        pointers(&body),
        ["/options/wls_gamma", "/u_preferred"],
        "{body}"
    );
    for fault in body["errors"].as_array().expect("errors") {
        assert!(
            fault["message"]
                .as_str()
                .is_some_and(|message| message.contains("pseudo_inverse")),
            "{body}"
        );
    }
}

/// DOF weights weigh the demand error: `wls` and `redistributed` read them; `pseudo_inverse`,
/// `direct` and every endpoint that answers with Kmix (which meets every demand exactly)
/// refuse them at `/options/dof_weights`, once (a batch too, not at every point), a weight
/// out of range included.
#[tokio::test]
async fn dof_weights_are_refused_where_no_demand_error_is_weighed() {
    let server = Server::default().await;
    let weights = json!({"dof_weights": {"roll": 1000.0, "pitch": 0.001}});
    for method in ["wls", "redistributed"] {
        let mut request = allocate_request("shuttle_ascent_3rot", method, json!([[0.1, 0.0, 0.0]]));
        request["options"] = weights.clone();
        ok(&server, "/v1/allocate", &request).await;
    }
    for method in ["pseudo_inverse", "direct"] {
        let mut request = allocate_request("shuttle_ascent_3rot", method, json!([[0.1, 0.0, 0.0]]));
        request["options"] = json!({"dof_weights": {"roll": 1e9}});
        let (status, body) = post(&server, "/v1/allocate", &request).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(
            pointers(&body),
            ["/options/dof_weights"],
            "{method}: {body}"
        );
    }
    let base = fixture("shuttle_ascent_3rot");
    let mut single = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "options": weights});
    let batch = json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "options": weights,
                       "points": [{"t": 0.0}, {"t": 1.0, "patch": {"mass": 90000.0}}]});
    for (path, body) in [
        ("/v1/mixing", &single),
        (
            "/v1/saturation",
            &json!({"dofs": base["dofs"], "vehicle": base["vehicle"],
                                   "options": weights, "demands": [[0.1, 0.0, 0.0]]}),
        ),
        ("/v1/mixing/failures", &single),
        ("/v1/mixing/batch", &batch),
    ] {
        let (status, answer) = post(&server, path, body).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{path}: {answer}");
        assert_eq!(
            pointers(&answer),
            ["/options/dof_weights"],
            "{path}: {answer}"
        );
    }
    // An empty list gives none: the plain request.
    single["options"] = json!({"dof_weights": {}});
    ok(&server, "/v1/mixing", &single).await;
}

#[tokio::test]
async fn losing_every_roll_effector_is_rank_deficient() {
    let server = Server::default().await;
    let mut request = roll_vehicle();
    request["failures"] = json!([{"effector": "Roller", "mode": "off"}]);
    let (status, body) = post(&server, "/v1/mixing", &request).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(
        body["type"], "urn:mixlogic:problem:rank-deficient",
        "{body}"
    );
    assert_eq!(body["unreachable"], json!(["roll"]));
    let mut allocate = request.clone();
    allocate["demands"] = json!([[0.0, 0.1, 0.0]]);
    let (status, body) = post(&server, "/v1/allocate", &allocate).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(body["unreachable"], json!(["roll"]));
}

#[tokio::test]
async fn a_batch_applies_its_failures_at_every_point() {
    let server = Server::default().await;
    let base = fixture("multi_boost_6dof");
    let points: Vec<Value> = (0..4)
        .map(|k| json!({"t": k as f64, "patch": {"mass": 101_000.0 - 500.0 * k as f64}}))
        .collect();
    let batch = json!({
        "dofs": base["dofs"],
        "vehicle": base["vehicle"],
        "points": points,
        "failures": [{"effector": "Booster-5", "mode": "off"}],
        "options": {"effector_weights": {"SSME-1": 4.0}},
    });
    let answer = ok(&server, "/v1/mixing/batch", &batch).await;
    let results = answer["results"].as_array().expect("results");
    assert_eq!(results.len(), 4);
    // Outputs come on the first point and wherever they change; the last ones given hold.
    let mut outputs: Vec<Value> = Vec::new();
    for (k, point) in results.iter().enumerate() {
        let kmix = matrix(&point["matrix"]);
        if let Some(given) = point["outputs"].as_array() {
            outputs = given.clone();
        }
        assert_eq!(outputs.len(), kmix.len(), "outputs of point {k}");
        let mut marked = 0;
        for (row, output) in outputs.iter().enumerate() {
            if output["effector"] == "Booster-5" {
                marked += 1;
                assert_eq!(output["failed"], true);
                assert!(kmix[row].iter().all(|x| *x == 0.0));
            }
        }
        assert_eq!(marked, 3, "pitch, yaw and throttle");
        // The same as a single request with the same failures and weights.
        let mut single = json!({
            "dofs": base["dofs"],
            "vehicle": base["vehicle"],
            "failures": batch["failures"],
            "options": batch["options"],
        });
        single["vehicle"]["mass"] = json!(101_000.0 - 500.0 * k as f64);
        let alone = mixing(&server, &single).await;
        assert_eq!(point["cache_key"], alone["cache_key"]);
        assert_eq!(point["matrix"], alone["matrix"]);
    }
    // A faulty failure refuses every point, located at the batch's own field.
    let mut faulty = batch.clone();
    faulty["failures"] = json!([{"effector": "SSME-1", "mode": "stuck", "yaw_deg": 90.0}]);
    let answer = ok(&server, "/v1/mixing/batch", &faulty).await;
    for point in answer["results"].as_array().expect("results") {
        assert_eq!(
            point["error"]["errors"][0]["pointer"], "/failures/0/yaw_deg",
            "{point}"
        );
    }
}

#[tokio::test]
async fn members_that_are_objects_must_be_objects() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let allocate = allocate_request("shuttle_ascent_3rot", "wls", json!([[0.1, 0.0, 0.0]]));
    let what_if = json!({"dofs": base["dofs"], "vehicle": base["vehicle"]});
    // Each member as an array of its fields' values, which serde would otherwise take.
    let cases = [
        ("/v1/allocate", "vehicle", json!([1.0, [0, 0, 0]])),
        ("/v1/allocate", "options", json!([null, null])),
        ("/v1/allocate", "failures", json!([["SSME-1", "off"]])),
        ("/v1/allocate", "effectiveness", json!([[[1.0]], []])),
        ("/v1/mixing/failures", "vehicle", json!([1.0, [0, 0, 0]])),
        ("/v1/mixing/failures", "options", json!([null, null])),
    ];
    for (path, member, value) in cases {
        let mut request = if path == "/v1/allocate" {
            allocate.clone()
        } else {
            what_if.clone()
        };
        request[member] = value;
        let pointers = faults(&server, path, &request).await;
        assert!(
            pointers
                .iter()
                .any(|pointer| pointer.starts_with(&format!("/{member}"))),
            "{path} {member}: {pointers:?}"
        );
    }
}

/// An engine at zero thrust is off, not failed: `/v1/allocate` marks its outputs `off` and
/// commands them 0, and the failure what-if neither enumerates it nor counts it as intact
/// authority (its answer is the what-if of the vehicle without that engine).
#[tokio::test]
async fn an_engine_at_zero_thrust_is_off_in_allocation_and_what_if() {
    let server = Server::default().await;
    let mut vehicle_off = fixture("multi_boost_6dof");
    vehicle_off["vehicle"]["engines"][8]["thrust"] = json!(0.0);
    let off_name = vehicle_off["vehicle"]["engines"][8]["name"].clone();
    let dofs = vehicle_off["dofs"].clone();
    let count = dofs.as_array().expect("dofs").len();
    let allocation = ok(
        &server,
        "/v1/allocate",
        &json!({"dofs": dofs, "vehicle": vehicle_off["vehicle"], "method": "wls",
                "demands": [vec![0.01; count]]}),
    )
    .await;
    let outputs = allocation["outputs"].as_array().expect("outputs");
    let commands = allocation["results"][0]["commands"]
        .as_array()
        .expect("commands");
    let mut marked = 0;
    for (output, command) in outputs.iter().zip(commands) {
        if output["effector"] == off_name {
            marked += 1;
            assert_eq!(output["off"], json!(true), "{output}");
            assert!(output.get("failed").is_none(), "{output}");
            assert_eq!(command.as_f64(), Some(0.0), "{output}");
        } else {
            assert!(output.get("off").is_none(), "{output}");
        }
    }
    assert!(marked > 0, "the engine's outputs are listed");

    let what_if = ok(
        &server,
        "/v1/mixing/failures",
        &json!({"dofs": dofs, "vehicle": vehicle_off["vehicle"]}),
    )
    .await;
    let cases = what_if["cases"].as_array().expect("cases");
    assert!(
        cases.iter().all(|case| !case["effectors"]
            .as_array()
            .expect("effectors")
            .contains(&off_name)),
        "an engine that is off is not enumerated"
    );
    let mut without = fixture("multi_boost_6dof");
    without["vehicle"]["engines"]
        .as_array_mut()
        .expect("engines")
        .remove(8);
    let reference = ok(
        &server,
        "/v1/mixing/failures",
        &json!({"dofs": dofs, "vehicle": without["vehicle"]}),
    )
    .await;
    assert_eq!(
        cases.len(),
        reference["cases"].as_array().expect("cases").len()
    );
    let (ours, theirs) = (
        what_if["intact_max_demand"].as_object().expect("per DOF"),
        reference["intact_max_demand"].as_object().expect("per DOF"),
    );
    assert_eq!(ours.len(), theirs.len());
    for (dof, b) in theirs {
        let (a, b) = (ours[dof].as_f64().expect("a"), b.as_f64().expect("b"));
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{dof}: {a} vs {b}");
    }
}

/// An engine at zero thrust is off, not failed, in an allocation as in a mixing result: its
/// outputs say `off`, and without stated failures or weights there is no reconfiguration;
/// with a failure stated for another engine, only that one is listed as failed.
#[tokio::test]
async fn an_engine_off_is_not_a_failure_of_the_allocation() {
    let server = Server::default().await;
    let mut request = allocate_request(
        "multi_boost_6dof_engine_off",
        "wls",
        json!([[0.1, 0.2, 0.1, 0.5, 0.0, 0.1]]),
    );
    let answer = ok(&server, "/v1/allocate", &request).await;
    assert!(answer.get("reconfiguration").is_none(), "{answer}");
    let outputs = answer["outputs"].as_array().expect("outputs");
    let off: Vec<&Value> = outputs.iter().filter(|o| o["off"] == true).collect();
    assert!(!off.is_empty(), "{outputs:?}");
    assert!(
        outputs.iter().all(|o| o.get("failed").is_none()),
        "{outputs:?}"
    );
    request["failures"] = json!([{"effector": "SSME-2", "mode": "off"}]);
    let answer = ok(&server, "/v1/allocate", &request).await;
    assert_eq!(
        answer["reconfiguration"]["failed_effectors"],
        json!(["SSME-2"]),
        "{answer}"
    );
    // A failure stated for the engine that is off: off takes its place.
    request["failures"] = json!([{"effector": "Booster-9", "mode": "stuck", "pitch_deg": 1.0}]);
    let answer = ok(&server, "/v1/allocate", &request).await;
    assert!(answer.get("reconfiguration").is_none(), "{answer}");
}

/// A command toward a limit of exactly 0 (a jet asked to pull) saturates at once, whichever
/// sign the 0 is written with: the two spellings are one cache key, so they must be one
/// answer, and the scale to the first saturation is 0.
#[tokio::test]
async fn a_command_toward_a_limit_of_zero_saturates_at_once() {
    let server = Server::default().await;
    for zero in [json!(0.0), json!(-0.0)] {
        let request = json!({"dofs": ["roll", "pitch"],
            "effectiveness": {"matrix": [[1.0, 0.0, 1.0], [0.0, 1.0, -1.0]], "outputs": [
                {"name": "a", "min": -1.0, "max": 1.0}, {"name": "b", "min": -1.0, "max": 1.0},
                {"name": "c", "min": zero, "max": 1.0}]},
            "demands": [[-0.3, 0.3]]});
        let answer = ok(&server, "/v1/saturation", &request).await;
        let check = &answer["saturation"][0];
        assert_eq!(check["saturated"], json!(["c"]), "min {zero}: {check}");
        assert_eq!(
            check["saturated_limit"],
            json!(["min"]),
            "min {zero}: {check}"
        );
        assert_eq!(
            check["scale_to_first_saturation"],
            json!(0.0),
            "min {zero}: {check}"
        );
    }
}

/// WLS on a well-conditioned matrix of tiny entries: its dimensionless γ' = γ/σ_min²
/// overflows, and the solver, which works with √γ', gives what it gives for the same
/// matrix and demand at unit scale, as the dimensionless weight makes it.
#[tokio::test]
async fn wls_allocates_on_a_matrix_of_tiny_entries() {
    let server = Server::default().await;
    let at_scale = |scale: f64| {
        json!({"dofs": ["roll", "pitch"], "method": "wls",
            "effectiveness": {"matrix": [[scale, 0.0, scale], [0.0, scale, -scale]], "outputs": [
                {"name": "a", "min": -1.0, "max": 1.0}, {"name": "b", "min": -1.0, "max": 1.0},
                {"name": "c", "min": -1.0, "max": 1.0}]},
            "demands": [[0.0, 0.5 * scale]]})
    };
    let tiny = ok(&server, "/v1/allocate", &at_scale(1e-155)).await;
    let unit = ok(&server, "/v1/allocate", &at_scale(1.0)).await;
    let (tiny, unit) = (&tiny["results"][0], &unit["results"][0]);
    assert_eq!(tiny["converged"], true, "{tiny}");
    let (commands, expected) = (numbers(&tiny["commands"]), numbers(&unit["commands"]));
    assert_eq!(commands.len(), 3);
    for (command, expected) in commands.iter().zip(&expected) {
        assert!((command - expected).abs() <= 1e-9, "{tiny} against {unit}");
    }
}

/// A gain or command of round-off size (cos 90° of a jet that points up) takes no part in
/// the sign decisions: a vehicle whose jets have 1e-19 of yaw effectiveness has the linear
/// limits, warnings and saturation checks of the same vehicle with exact zeros there.
#[tokio::test]
async fn round_off_gains_decide_no_limit() {
    let server = Server::default().await;
    let with_yaw_of_jets = |yaw: f64| {
        json!({"dofs": ["roll", "pitch", "yaw"],
            "effectiveness": {"matrix": [[1.0, 0.0, 0.0, 0.5, -0.5], [0.0, 1.0, 0.0, 0.3, 0.3],
                                         [0.0, 0.0, 1.0, yaw, -yaw]],
                "outputs": [{"name": "r", "min": -1.0, "max": 1.0},
                            {"name": "p", "min": -1.0, "max": 1.0},
                            {"name": "y", "min": -1.0, "max": 1.0},
                            {"name": "jet-l", "min": 0.0, "max": 1.0},
                            {"name": "jet-r", "min": 0.0, "max": 1.0}]},
            "demands": [[0.0, 0.0, 0.4], [0.0, 0.0, -0.4]]})
    };
    let exact = ok(&server, "/v1/mixing", &with_yaw_of_jets(0.0)).await;
    let round_off = ok(&server, "/v1/mixing", &with_yaw_of_jets(4.9e-19)).await;
    for member in ["max_demand", "max_demand_negative"] {
        let (exact, round_off) = (
            &exact["diagnostics"][member]["yaw"],
            &round_off["diagnostics"][member]["yaw"],
        );
        let (a, b) = (
            exact.as_f64().expect("yaw"),
            round_off.as_f64().expect("yaw"),
        );
        assert!(
            a > 0.0 && (a - b).abs() <= 1e-12 * a,
            "{member}: {a} against {b}"
        );
    }
    assert_eq!(exact["warnings"], round_off["warnings"]);
    for k in 0..2 {
        let (exact, round_off) = (&exact["saturation"][k], &round_off["saturation"][k]);
        assert_eq!(exact["saturated"], round_off["saturated"], "demand {k}");
        let (a, b) = (
            exact["scale_to_first_saturation"].as_f64().expect("scale"),
            round_off["scale_to_first_saturation"]
                .as_f64()
                .expect("scale"),
        );
        assert!((a - b).abs() <= 1e-12 * a, "demand {k}: {a} against {b}");
    }
}

/// The JSON-only operations take no query string: `?fields=` or `?format=` there would be
/// silently ignored, so any parameter is a 400 naming it, as on `/v1/mixing`.
#[tokio::test]
async fn operations_without_a_query_refuse_one() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let saturation = json!({"dofs": base["dofs"], "vehicle": base["vehicle"],
                            "demands": [[0.01, 0.0, 0.0]]});
    let allocate = allocate_request("shuttle_ascent_3rot", "wls", json!([[0.01, 0.0, 0.0]]));
    let what_if = json!({"dofs": base["dofs"], "vehicle": base["vehicle"]});
    for (path, body) in [
        ("/v1/saturation", &saturation),
        ("/v1/allocate", &allocate),
        ("/v1/mixing/failures", &what_if),
    ] {
        ok(&server, path, body).await;
        for (query, needle) in [("fields=results", "fields"), ("format=csv", "format")] {
            let response = server
                .post_json(&format!("{path}?{query}"), body.to_string())
                .await;
            assert_eq!(response.status(), StatusCode::BAD_REQUEST, "{path}?{query}");
            let bytes = response.bytes().await.expect("body");
            let problem: Value = serde_json::from_slice(&bytes).expect("a problem");
            let detail = problem["detail"].as_str().expect("a detail");
            assert!(
                detail.contains(&format!("takes no query parameter, got `{needle}`")),
                "{path}?{query}: {problem}"
            );
        }
    }
}

/// A DOF sign the intact vehicle cannot serve at all (its linear limit 0: a jet that only
/// pushes is asked to pull) has no ratio in a failure case: null, not 1 ("unchanged"),
/// even where the failure frees it.
#[tokio::test]
async fn a_limit_the_intact_vehicle_lacks_has_no_ratio() {
    let server = Server::default().await;
    let request = json!({"dofs": ["roll", "pitch"],
        "effectiveness": {"matrix": [[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]], "outputs": [
            {"name": "a", "min": -1.0, "max": 1.0}, {"name": "b", "min": 0.0, "max": 1.0},
            {"name": "c", "min": -1.0, "max": 1.0}]}});
    let what_if = ok(&server, "/v1/mixing/failures", &request).await;
    assert_eq!(
        what_if["intact_max_demand_negative"]["roll"],
        json!(0.0),
        "{what_if}"
    );
    let cases = what_if["cases"].as_array().expect("cases");
    let without_c = cases
        .iter()
        .find(|case| case["effectors"] == json!(["c"]))
        .expect("the case of c");
    assert!(
        without_c["max_demand_negative"]["roll"]
            .as_f64()
            .expect("limit")
            > 0.5
    );
    assert!(
        without_c["max_demand_negative_ratio"]["roll"].is_null(),
        "{without_c}"
    );
    assert!(
        without_c["max_demand_ratio"]["roll"].is_number(),
        "{without_c}"
    );
    let worst = without_c["worst_ratio"].as_f64().expect("worst");
    assert!(worst > 0.0 && worst < 1.0, "{without_c}");
}
