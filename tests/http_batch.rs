//! `POST /v1/mixing/batch` end to end: the real server on an ephemeral port, a real client.

use crate::common::{fixture, pointers};

use crate::common::Server;
use mixlogic::cache::CacheLimits;
use mixlogic::config::Config;
use mixlogic::http::batch::{CHUNK_POINTS, chunks_ahead};
use reqwest::StatusCode;
use serde_json::{Value, json};

fn batch_of(name: &str, points: Vec<Value>) -> Value {
    let base = fixture(name);
    json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points})
}

async fn post(server: &Server, body: &Value, accept: &str) -> reqwest::Response {
    server
        .client
        .post(server.url("/v1/mixing/batch"))
        .header("content-type", "application/json")
        .header("accept", accept)
        .body(body.to_string())
        .send()
        .await
        .expect("request sent")
}

async fn json_of(response: reqwest::Response) -> Value {
    let bytes = response.bytes().await.expect("body");
    serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&bytes)))
}

fn mass_points(count: usize) -> Vec<Value> {
    (0..count)
        .map(|k| json!({"t": k as f64 * 0.1, "patch": {"mass": 101_000.0 - 3.0 * k as f64}}))
        .collect()
}

#[tokio::test]
async fn batch_points_equal_single_requests() {
    let server = Server::default().await;
    let base = fixture("reentry_6dof");
    let points: Vec<Value> = (0..5)
        .map(|k| json!({"t": k as f64, "patch": {"aero": {"dynamic_pressure": 45.0 + 10.0 * k as f64}, "mass": 6000.0 - 50.0 * k as f64}}))
        .collect();
    let response = post(
        &server,
        &batch_of("reentry_6dof", points.clone()),
        "application/json",
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(response.headers()["content-type"], "application/json");
    let answer = json_of(response).await;
    let results = answer["results"].as_array().expect("results");
    assert_eq!(results.len(), 5);
    for (k, point) in results.iter().enumerate() {
        let mut single = base.clone();
        single["vehicle"]["aero"]["dynamic_pressure"] =
            points[k]["patch"]["aero"]["dynamic_pressure"].clone();
        single["vehicle"]["mass"] = points[k]["patch"]["mass"].clone();
        let alone = json_of(server.post_json("/v1/mixing", single.to_string()).await).await;
        assert_eq!(point["t"], json!(k as f64));
        for key in ["cache_key", "dofs", "matrix", "diagnostics", "warnings"] {
            assert_eq!(point[key], alone[key], "point {k}: {key}");
        }
        if k == 0 {
            assert_eq!(point["outputs"], alone["outputs"]);
        } else {
            assert!(
                point.get("outputs").is_none(),
                "unchanged outputs are given once"
            );
        }
        assert_eq!(
            point["cached"],
            json!(false),
            "the batch computed point {k}"
        );
        assert_eq!(
            alone["cached"],
            json!(true),
            "the single request found point {k} cached"
        );
    }
    assert_eq!(answer["summary"]["points"], json!(5));
    assert_eq!(answer["summary"]["mixed"], json!(5));
}

#[tokio::test]
async fn a_bad_point_is_answered_in_place() {
    let server = Server::default().await;
    let points = vec![
        json!({"t": 0.0}),
        json!({"t": 1.0, "patch": {"mass": -1.0}}),
        json!({"t": 2.0}),
        json!({"t": 3.0, "patch": {"engines": null}}),
    ];
    let answer = json_of(
        post(
            &server,
            &batch_of("shuttle_ascent_3rot", points),
            "application/json",
        )
        .await,
    )
    .await;
    let results = answer["results"].as_array().unwrap();
    assert!(results[0]["matrix"].is_array());
    let error = &results[1]["error"];
    assert_eq!(error["status"], json!(422));
    assert_eq!(error["errors"][0]["pointer"], json!("/points/1/patch/mass"));
    assert!(results[2]["matrix"].is_array());
    assert_eq!(
        results[3]["error"]["unreachable"],
        json!(["roll", "pitch", "yaw"]),
        "{}",
        results[3]
    );
    let summary = &answer["summary"];
    assert_eq!(
        (
            summary["mixed"].as_u64(),
            summary["invalid"].as_u64(),
            summary["rank_deficient"].as_u64()
        ),
        (Some(2), Some(1), Some(1))
    );
    let flags = results[3]["continuity"]["flags"].as_array().unwrap();
    assert!(flags.iter().any(|f| f["kind"] == "rank_drop"), "{flags:?}");
}

#[tokio::test]
async fn a_faulty_batch_is_refused_whole() {
    let server = Server::default().await;
    let base = fixture("shuttle_ascent_3rot");
    let both =
        json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": [], "vehicles": []});
    let response = post(&server, &both, "application/json").await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(
        response.headers()["content-type"],
        "application/problem+json"
    );
    let response = post(
        &server,
        &batch_of("shuttle_ascent_3rot", vec![]),
        "text/x-matlab",
    )
    .await;
    assert_eq!(response.status(), StatusCode::NOT_ACCEPTABLE);
    let detail = json_of(response).await["detail"].to_string();
    for own in ["application/json", "application/x-ndjson", "text/csv"] {
        assert!(detail.contains(own), "{detail}");
    }
    assert!(!detail.contains("matlab"), "{detail}");
}

/// The heading a batch states once for every point is checked once: a control character in
/// its `name` or `title` refuses the batch (422 at `/name`, `/title`), not each point.
#[tokio::test]
async fn a_faulty_batch_heading_is_refused_once() {
    let server = Server::default().await;
    let mut batch = batch_of("multi_boost_6dof", mass_points(3));
    batch["name"] = json!("K\u{1}mix");
    batch["title"] = json!("line\nbreak");
    let response = post(&server, &batch, "application/json").await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let body = json_of(response).await;
    let pointers = pointers(&body);
    assert_eq!(pointers, ["/name", "/title"], "{body}");
    batch["name"] = json!("Kmix_ascent");
    batch["title"] = json!("Ascent, tab\u{9}free no more");
    let response = post(&server, &batch, "application/json").await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    batch["title"] = json!("Ascent");
    let response = post(&server, &batch, "application/json").await;
    assert_eq!(response.status(), StatusCode::OK);
    let body = json_of(response).await;
    assert_eq!(body["summary"]["refused"], 0, "{body}");
}

#[tokio::test]
async fn a_repeated_batch_is_served_from_the_cache() {
    let server = Server::default().await;
    let batch = batch_of("multi_boost_6dof", mass_points(300));
    let first = json_of(post(&server, &batch, "application/json").await).await;
    // Chunks work in parallel and each also looks up the point before it, so a point can be
    // computed by a neighbouring chunk and found in the cache by its own.
    let (misses, hits) = (
        first["summary"]["cache_misses"].as_u64(),
        first["summary"]["cache_hits"].as_u64(),
    );
    assert_eq!(misses.unwrap() + hits.unwrap(), 300);
    assert!(misses.unwrap() >= 290, "{misses:?} misses");
    let second = json_of(post(&server, &batch, "application/json").await).await;
    assert_eq!(second["summary"]["cache_hits"], json!(300));
    assert_eq!(second["summary"]["cache_misses"], json!(0));
    let results = second["results"].as_array().unwrap();
    assert!(results.iter().all(|point| point["cached"] == json!(true)));
    for (a, b) in first["results"].as_array().unwrap().iter().zip(results) {
        assert_eq!(a["matrix"], b["matrix"]);
    }
}

#[tokio::test]
async fn an_engine_cut_off_is_flagged_and_a_smooth_schedule_is_not() {
    let server = Server::default().await;
    let engines = fixture("multi_boost_6dof")["vehicle"]["engines"].clone();
    let mut cut = engines.clone();
    cut[3]["thrust"] = json!(1.0);
    let points: Vec<Value> = (0..8)
        .map(|k| json!({"t": k as f64, "patch": {"engines": if k == 4 { cut.clone() } else { engines.clone() }}}))
        .collect();
    let answer = json_of(
        post(
            &server,
            &batch_of("multi_boost_6dof", points),
            "application/json",
        )
        .await,
    )
    .await;
    let flagged: Vec<f64> = answer["results"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|point| {
            point["continuity"]["flags"]
                .as_array()
                .is_some_and(|flags| !flags.is_empty())
        })
        .map(|point| point["t"].as_f64().unwrap())
        .collect();
    assert_eq!(flagged, [4.0, 5.0]);
    let smooth: Vec<Value> = (0..30)
        .map(|k| json!({"t": k as f64, "patch": {"aero": {"dynamic_pressure": 45.0 + 2.0 * k as f64}}}))
        .collect();
    let answer = json_of(
        post(
            &server,
            &batch_of("reentry_6dof", smooth),
            "application/json",
        )
        .await,
    )
    .await;
    assert_eq!(answer["summary"]["flagged_points"], json!(0));
}

/// Streams `points` points as NDJSON and checks every line; returns the bytes streamed.
async fn stream_points(server: &Server, points: usize) -> usize {
    let batch = batch_of("multi_boost_6dof", mass_points(points));
    let mut response = post(server, &batch, "application/x-ndjson").await;
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(response.headers()["content-type"], "application/x-ndjson");
    let (mut streamed, mut lines) = (0usize, 0usize);
    let mut pending = Vec::new();
    let mut last_t = -1.0;
    while let Some(chunk) = response.chunk().await.expect("chunk") {
        streamed += chunk.len();
        pending.extend_from_slice(&chunk);
        while let Some(end) = pending.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = pending.drain(..=end).collect();
            let value: Value = serde_json::from_slice(&line).expect("a JSON line");
            if let Some(t) = value["t"].as_f64() {
                assert!(t > last_t, "points come in order");
                assert!(value["matrix"].is_array());
                last_t = t;
                lines += 1;
            } else {
                assert_eq!(value["summary"]["points"], json!(points));
            }
        }
    }
    assert_eq!(lines, points);
    streamed
}

/// NDJSON streams one line per point, in order, arriving in several chunks, then the
/// summary; the batch has more chunks than it keeps started at once, so later chunks start
/// as earlier ones are written. (That memory stays bounded for 20,000 points is measured on
/// the release server by `bench/batch_bench.sh`: a debug build takes a minute for that
/// many.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ndjson_streams_one_line_per_point_in_order() {
    let config = Config {
        cache: CacheLimits {
            max_entries: 100,
            max_bytes: 1024 * 1024,
            time_to_live: None,
        },
        ..Config::default()
    };
    let server = Server::start(config).await;
    let points = (chunks_ahead() + 2) * CHUNK_POINTS + CHUNK_POINTS / 2;
    let streamed = stream_points(&server, points).await;
    assert!(streamed > points * 1_000, "{streamed} bytes");
}
