//! An effectiveness matrix stated directly instead of a vehicle, on every endpoint that
//! takes a vehicle: the quadrotor of Paparazzi's `wls_alloc` test (four rotors, commands
//! 0 to 9600, rows roll, pitch, yaw and thrust).

use crate::common::{Server, fixture, ok, pointers, post};

use reqwest::StatusCode;
use serde_json::{Value, json};

/// B of the test, accelerations per unit of rotor command; rows roll, pitch, yaw, thrust
/// (downward z acceleration, so the thrust row is negative).
const B: [[f64; 4]; 4] = [
    [0.0200, -0.0200, -0.0200, 0.0200],
    [0.0140, 0.0140, -0.0140, -0.0140],
    [0.0610, -0.0610, 0.0610, -0.0610],
    [-0.0004, -0.0004, -0.0004, -0.0004],
];

fn quadrotor() -> Value {
    let outputs: Vec<Value> = (1..=4)
        .map(|i| json!({"name": format!("M{i}"), "min": 0.0, "max": 9600.0, "unit": "pprz"}))
        .collect();
    json!({"matrix": B, "outputs": outputs})
}

fn request(extra: Value) -> Value {
    let mut request = json!({"dofs": ["roll", "pitch", "yaw", "az"], "effectiveness": quadrotor()});
    for (key, value) in extra.as_object().expect("object") {
        request[key] = value.clone();
    }
    request
}

/// The text answer to `body` posted to `path`.
async fn text(server: &Server, path: &str, body: &Value) -> String {
    server
        .post_json(path, body.to_string())
        .await
        .text()
        .await
        .expect("text")
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("numbers")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn rows(value: &Value) -> Vec<Vec<f64>> {
    value
        .as_array()
        .expect("rows")
        .iter()
        .map(numbers)
        .collect()
}

#[tokio::test]
async fn kmix_of_a_stated_matrix_is_its_pseudo_inverse() {
    let server = Server::default().await;
    let result = ok(&server, "/v1/mixing", &request(json!({}))).await;
    // Outputs from 0 to 9600 are normalized by 9600: A = 9600·B, Kn = pinv(A), and
    // Kmix = 9600·Kn, the pseudo-inverse of B itself: B·Kmix = I.
    let kmix = rows(&result["matrix"]);
    for (i, row) in B.iter().enumerate() {
        for j in 0..4 {
            let product: f64 = (0..4).map(|k| row[k] * kmix[k][j]).sum();
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!(
                (product - expected).abs() < 1e-9,
                "B·Kmix[{i}][{j}] = {product}"
            );
        }
    }
    let a = rows(&result["effectiveness"]);
    assert!((a[0][0] - 0.02 * 9600.0).abs() < 1e-12, "{a:?}");
    let outputs = result["outputs"].as_array().expect("outputs");
    assert_eq!(outputs[0]["label"], "M1");
    assert_eq!(outputs[0]["kind"], "given");
    assert_eq!(outputs[0]["unit"], "pprz");
    assert_eq!(outputs[0]["max"], 9600.0);
    assert_eq!(outputs[0]["min"], 0.0);
    // Kmix asks the rotors for negative commands on some demands: said so, per rotor.
    let warnings = result["warnings"].as_array().expect("warnings");
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().expect("text").contains("`M1`")),
        "{warnings:?}"
    );
    // The matrix is part of the key.
    let mut other = request(json!({}));
    other["effectiveness"]["matrix"][0][0] = json!(0.021);
    let changed = ok(&server, "/v1/mixing", &other).await;
    assert_ne!(changed["cache_key"], result["cache_key"]);
    let again = ok(&server, "/v1/mixing", &request(json!({}))).await;
    assert_eq!(again["cache_key"], result["cache_key"]);
}

#[tokio::test]
async fn the_test_demand_allocates_inside_the_rotor_limits() {
    let server = Server::default().await;
    // The test's demand, DOF weights and γ (QCAT's form, as given: its γ of 1e4 on rotor
    // commands 0..9600 with Wu = I is γ/9600² on normalized commands, with weights 1).
    let body = request(json!({
        "method": "wls",
        "demands": [[-0.001818, -2.349125, -0.110446, -0.0]],
        "options": {
            "dof_weights": {"roll": 1000.0, "pitch": 1000.0, "yaw": 1.0, "az": 100.0},
            "wls_gamma": 1e4 / (9600.0 * 9600.0),
            "wls_gamma_scaling": "as_given",
        },
    }));
    let answer = ok(&server, "/v1/allocate", &body).await;
    let result = &answer["results"][0];
    assert_eq!(result["converged"], true, "{result}");
    for command in numbers(&result["commands"]) {
        assert!((0.0..=9600.0).contains(&command), "{command}");
    }
    assert_eq!(
        answer["reconfiguration"]["dof_weights"],
        json!({"roll": 1000.0, "pitch": 1000.0, "yaw": 1.0, "az": 100.0})
    );
    // Rotors only push: the set reaches each axis further one way than the other only
    // through the thrust row's sign.
    let set = &answer["attainable_set"];
    assert!(
        set["maximum_negative"]["az"].as_f64().expect("az") > 0.0,
        "{set}"
    );
    assert!(
        set["maximum_positive"]["az"].as_f64().expect("az") == 0.0,
        "{set}"
    );
    // The other methods, which read no `wls_*` setting; of them, `redistributed` alone
    // reads the DOF weights.
    for method in ["pseudo_inverse", "redistributed", "direct"] {
        let mut body = body.clone();
        body["method"] = json!(method);
        let options = body["options"].as_object_mut().expect("options");
        options.retain(|name, _| {
            !name.starts_with("wls_") && (method == "redistributed" || name != "dof_weights")
        });
        let answer = ok(&server, "/v1/allocate", &body).await;
        for command in numbers(&answer["results"][0]["commands"]) {
            assert!((0.0..=9600.0).contains(&command), "{method}: {command}");
        }
    }
}

#[tokio::test]
async fn failures_saturation_and_what_if_name_the_stated_outputs() {
    let server = Server::default().await;
    // Roll, pitch and thrust: three rotors left span them.
    let three = json!({"matrix": [B[0], B[1], B[3]], "outputs": quadrotor()["outputs"]});
    let stuck = json!({
        "dofs": ["roll", "pitch", "az"],
        "effectiveness": three,
        "demands": [[0.0, 0.0, -2.0]],
        "failures": [{"effector": "M2", "mode": "stuck", "command": 4800.0}],
        "options": {"effector_weights": {"M3": 2.0}},
    });
    let saturation = ok(&server, "/v1/saturation", &stuck).await;
    let commands = numbers(&saturation["saturation"][0]["commands"]);
    assert!((commands[1] - 4800.0).abs() < 1e-9, "{commands:?}");
    let mixing = ok(&server, "/v1/mixing", &stuck).await;
    assert_eq!(mixing["reconfiguration"]["failed_effectors"], json!(["M2"]));
    let weights = &mixing["reconfiguration"]["effector_weights"];
    assert_eq!(weights["M3"], 2.0, "{weights}");
    let what_if = ok(
        &server,
        "/v1/mixing/failures",
        &json!({"dofs": ["roll", "pitch", "az"], "effectiveness": three}),
    )
    .await;
    let cases = what_if["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 4);
    assert!(cases.iter().all(|case| case["rank"] == 3), "{what_if}");
}

#[tokio::test]
async fn a_faulty_matrix_is_located() {
    let server = Server::default().await;
    let cases = [
        (
            json!({"vehicle": {"mass": 1.0, "cg": [0, 0, 0], "inertia": {"ixx": 1, "iyy": 1, "izz": 1}}}),
            "/effectiveness",
        ),
        (json!({"effectiveness": null}), "/vehicle"),
        (json!({"effectiveness": [1, 2]}), "/effectiveness"),
    ];
    for (change, pointer) in cases {
        let (status, body) = post(&server, "/v1/mixing", &request(change.clone())).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        let pointers = pointers(&body);
        assert!(pointers.contains(&pointer), "{change}: {pointers:?}");
    }
    let mut bad = request(json!({}));
    bad["effectiveness"]["matrix"][1] = json!([0.1, 0.2]);
    bad["effectiveness"]["outputs"][0]["min"] = json!(10.0);
    bad["effectiveness"]["outputs"][2]["name"] = json!("M2");
    bad["effectiveness"]["outputs"][3]["unit"] = json!("N\n% not a comment");
    let (status, body) = post(&server, "/v1/allocate", &{
        let mut b = bad.clone();
        b["demands"] = json!([[0.0, 0.0, 0.0, 0.0]]);
        b
    })
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    let mut pointers = pointers(&body);
    pointers.sort();
    assert_eq!(
        pointers,
        [
            "/effectiveness/matrix/1",
            "/effectiveness/outputs/0/min",
            "/effectiveness/outputs/2/name",
            "/effectiveness/outputs/3/unit"
        ],
        "{body}"
    );
}

/// A batch patches a stated effectiveness matrix as it patches a vehicle: each point's
/// matrix is that of the single request with the patched matrix, a fault in a patch is
/// located in that point, and `effectiveness` goes with `points` only.
#[tokio::test]
async fn a_batch_patches_a_stated_matrix() {
    let server = Server::default().await;
    let doubled: Vec<Vec<f64>> = B
        .iter()
        .map(|row| row.iter().map(|x| 2.0 * x).collect())
        .collect();
    let batch = json!({
        "dofs": ["roll", "pitch", "yaw", "az"],
        "effectiveness": quadrotor(),
        "points": [
            {"t": 0.0},
            {"t": 1.0, "patch": {"matrix": doubled}},
            {"t": 2.0, "patch": {"matrix": [[1.0]]}},
        ],
    });
    let answer = ok(&server, "/v1/mixing/batch", &batch).await;
    let results = answer["results"].as_array().expect("results");
    let single = ok(&server, "/v1/mixing", &request(json!({}))).await;
    let mut patched = request(json!({}));
    patched["effectiveness"]["matrix"] = json!(doubled);
    let single_patched = ok(&server, "/v1/mixing", &patched).await;
    assert_eq!(results[0]["matrix"], single["matrix"]);
    assert_eq!(results[1]["matrix"], single_patched["matrix"]);
    assert_eq!(results[1]["cache_key"], single_patched["cache_key"]);
    let pointers: Vec<&Value> = results[2]["error"]["errors"]
        .as_array()
        .expect("the third point is refused")
        .iter()
        .map(|fault| &fault["pointer"])
        .collect();
    assert!(
        pointers.iter().any(|pointer| pointer
            .as_str()
            .unwrap_or("")
            .starts_with("/points/2/patch/matrix")),
        "{pointers:?}"
    );
    for (body, pointer) in [
        (
            json!({"dofs": ["roll"], "effectiveness": quadrotor(),
                   "vehicle": {"mass": 1.0}, "points": [{"t": 0.0}]}),
            "/effectiveness",
        ),
        (
            json!({"dofs": ["roll"], "effectiveness": quadrotor(), "vehicles": []}),
            "/effectiveness",
        ),
        (
            json!({"dofs": ["roll"], "points": [{"t": 0.0}]}),
            "/vehicle",
        ),
    ] {
        let (status, problem) = post(&server, "/v1/mixing/batch", &body).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
        assert!(
            problem["errors"]
                .as_array()
                .expect("errors")
                .iter()
                .any(|fault| fault["pointer"] == pointer),
            "{pointer}: {problem}"
        );
    }
}

/// The text formats say what the JSON `outputs` says: a stated output's own unit and both of
/// its limits, and which rows are 0 because their effector failed.
#[tokio::test]
async fn text_formats_give_units_limits_and_failed_rows() {
    let server = Server::default().await;
    let mut body = request(json!({
        "failures": [{"effector": "M2", "mode": "stuck", "command": 4800.0}],
    }));
    body["dofs"] = json!(["roll", "pitch", "az"]);
    body["effectiveness"]["matrix"] = json!([B[0], B[1], B[3]]);
    let csv = text(&server, "/v1/mixing?format=csv", &body).await;
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0], "output,effector,kind,min,max,unit,status,roll,pitch,az",
        "{csv}"
    );
    for (line, status) in lines[1..]
        .iter()
        .zip(["active", "failed", "active", "active"])
    {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[3..7], ["0.0", "9600.0", "pprz", status], "{line}");
        if status == "failed" {
            assert_eq!(cells[7..], ["0.0", "0.0", "0.0"], "{line}");
        }
    }
    let matlab = text(&server, "/v1/mixing?format=matlab", &body).await;
    let marked: Vec<&str> = matlab
        .lines()
        .filter(|line| line.contains(", failed)"))
        .collect();
    assert_eq!(marked.len(), 1, "{matlab}");
    assert!(marked[0].ends_with("% M2 (M2, failed)"), "{matlab}");
}

/// Limits are given back as stated, in JSON and CSV alike: not as the normalized bound times
/// δscale, which for −0.24 with a δmax of 1.61 is −0.23999999999999996. A surface's limits
/// in degrees come back as their conversion to rad.
#[tokio::test]
async fn limits_are_given_back_as_stated() {
    let server = Server::default().await;
    let mut body = request(json!({}));
    for output in body["effectiveness"]["outputs"]
        .as_array_mut()
        .expect("outputs")
    {
        output["min"] = json!(-0.24);
        output["max"] = json!(1.61);
    }
    let result = ok(&server, "/v1/mixing", &body).await;
    for output in result["outputs"].as_array().expect("outputs") {
        assert_eq!(output["min"], json!(-0.24), "{output}");
        assert_eq!(output["max"], json!(1.61), "{output}");
    }
    let csv = text(&server, "/v1/mixing?format=csv", &body).await;
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[3..5], ["-0.24", "1.61"], "{line}");
    }

    let mut plane = fixture("rocket_plane_surfaces");
    let surface = &mut plane["vehicle"]["surfaces"][0];
    surface["min_deflection_deg"] = json!(-12.0);
    surface["max_deflection_deg"] = json!(17.0);
    let result = ok(&server, "/v1/mixing", &plane).await;
    let elevon = result["outputs"]
        .as_array()
        .expect("outputs")
        .iter()
        .find(|output| output["effector"] == "Elevon")
        .expect("the elevon's output");
    assert_eq!(elevon["min"], json!(-12f64.to_radians()), "{elevon}");
    assert_eq!(elevon["max"], json!(17f64.to_radians()), "{elevon}");
}
