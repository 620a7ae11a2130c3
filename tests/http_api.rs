//! The HTTP service end to end: the real server on an ephemeral port, a real HTTP client
//! (and raw TCP where a client must misbehave on purpose).

use mixlogic::cache::CacheLimits;
use mixlogic::config::Config;
use mixlogic::http::app;
use mixlogic::startup::serve_with;
use mixlogic::wire::parse::parse_problem;
use mixlogic::wire::request::MixingRequest;
use mixlogic::wire::response::mixing::MixingDocument;
use mixlogic_core::compute;
use mixlogic_core::format::{Heading, TextFormat};
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::net::SocketAddr;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

use crate::common::{fixture_bytes as fixture, fixture_names, pointers};

use crate::common::Server;

fn multi_boost() -> Value {
    serde_json::from_slice(&fixture("multi_boost_6dof")).expect("JSON")
}

async fn json_of(response: reqwest::Response) -> Value {
    let bytes = response.bytes().await.expect("body");
    serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&bytes)))
}

fn header(response: &reqwest::Response, name: &str) -> String {
    response
        .headers()
        .get(name)
        .and_then(|value| value.to_str().ok())
        .unwrap_or_default()
        .to_string()
}

/// Asserts an RFC 9457 problem body of `status`, and returns it.
async fn problem(response: reqwest::Response, status: StatusCode) -> Value {
    assert_eq!(response.status(), status);
    assert_eq!(
        header(&response, "content-type"),
        "application/problem+json"
    );
    let body = json_of(response).await;
    assert_eq!(body["status"], status.as_u16(), "{body}");
    assert!(
        body["type"]
            .as_str()
            .is_some_and(|t| t.starts_with("urn:mixlogic:problem:"))
    );
    assert!(
        body["title"].is_string() && body["detail"].is_string(),
        "{body}"
    );
    assert!(body["errors"].is_array(), "{body}");
    body
}

/// The engine's own result document for `bytes`, its report and its heading.
fn engine_document(bytes: &[u8]) -> (Value, mixlogic_core::MixingReport, Heading) {
    let problem = parse_problem::<MixingRequest>(bytes).expect("valid");
    let report = compute(&problem).expect("computes");
    let heading = Heading::of(&problem);
    (
        serde_json::to_value(MixingDocument::new(&report, &heading)).expect("serializes"),
        report,
        heading,
    )
}

/// Reads from `stream` until `needle` arrives or the stream ends.
async fn read_until(stream: &mut TcpStream, needle: &str) -> String {
    let mut seen = Vec::new();
    let mut buffer = [0u8; 4096];
    while !String::from_utf8_lossy(&seen).contains(needle) {
        let read = stream.read(&mut buffer).await.expect("read");
        if read == 0 {
            break;
        }
        seen.extend_from_slice(&buffer[..read]);
    }
    String::from_utf8_lossy(&seen).into_owned()
}

/// Opens a connection and sends the head of a `POST /v1/mixing` of `length` body bytes that
/// waits for `100 Continue`, and returns once the server's handler is reading the body.
async fn in_flight_post(addr: SocketAddr, length: usize) -> TcpStream {
    let mut stream = TcpStream::connect(addr).await.expect("connect");
    let head = format!(
        "POST /v1/mixing HTTP/1.1\r\nhost: test\r\ncontent-type: application/json\r\n\
         content-length: {length}\r\nexpect: 100-continue\r\nconnection: close\r\n\r\n"
    );
    stream.write_all(head.as_bytes()).await.expect("write");
    let interim = read_until(&mut stream, "\r\n\r\n").await;
    assert!(interim.starts_with("HTTP/1.1 100 Continue"), "{interim}");
    stream
}

#[tokio::test]
async fn health_readiness_and_request_ids() {
    let server = Server::default().await;
    let health = server.get("/healthz").await;
    assert_eq!(health.status(), StatusCode::OK);
    assert!(!header(&health, "x-request-id").is_empty());
    assert_eq!(json_of(health).await, json!({"status": "ok"}));
    let ready = server
        .client
        .get(server.url("/readyz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .expect("sent");
    assert_eq!(ready.status(), StatusCode::OK);
    assert_eq!(header(&ready, "x-request-id"), "trace-me-42");
    assert_eq!(json_of(ready).await, json!({"status": "ready"}));
}

#[tokio::test]
async fn metrics_count_requests_by_route_and_status() {
    let server = Server::default().await;
    server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    server.post_json("/v1/mixing", "{").await;
    server.get("/nowhere").await;
    let response = server.get("/metrics").await;
    assert_eq!(response.status(), StatusCode::OK);
    assert!(header(&response, "content-type").starts_with("application/openmetrics-text"));
    let text = response.text().await.expect("text");
    for line in [
        r#"mixlogic_http_requests_total{route="/v1/mixing",status="200"} 2"#,
        r#"mixlogic_http_requests_total{route="/v1/mixing",status="400"} 1"#,
        r#"mixlogic_http_requests_total{route="unmatched",status="404"} 1"#,
        r#"mixlogic_http_request_duration_seconds_count{route="/v1/mixing",status="200"} 2"#,
        "# TYPE mixlogic_http_request_duration_seconds histogram",
        "mixlogic_cache_hits_total 1",
        "mixlogic_cache_misses_total 1",
        "mixlogic_cache_evictions_total 0",
        "mixlogic_computations_total 1",
        "mixlogic_cache_entries 1",
    ] {
        assert!(text.lines().any(|l| l == line), "missing {line}\n{text}");
    }
    assert!(server.metric("mixlogic_cache_bytes").await > 10_000);
}

#[tokio::test]
async fn the_spec_and_the_docs_are_served() {
    let server = Server::default().await;
    let spec = server.get("/openapi.json").await;
    assert_eq!(spec.status(), StatusCode::OK);
    let spec = json_of(spec).await;
    assert_eq!(
        spec,
        serde_json::to_value(mixlogic::http::openapi()).expect("spec")
    );
    let docs = server.get("/docs/").await;
    assert_eq!(docs.status(), StatusCode::OK);
    assert!(docs.text().await.expect("html").contains("swagger"));
    // The assets are built in: the page needs no other host.
    let script = server.get("/docs/swagger-ui-bundle.js").await;
    assert_eq!(script.status(), StatusCode::OK);
    assert!(script.bytes().await.expect("js").len() > 100_000);
    let initializer = server.get("/docs/swagger-initializer.js").await;
    assert!(
        initializer
            .text()
            .await
            .expect("js")
            .contains("/openapi.json")
    );
}

#[tokio::test]
async fn every_fixture_through_http_equals_the_engine() {
    let server = Server::default().await;
    for name in fixture_names() {
        let bytes = fixture(&name);
        let (expected, _, _) = engine_document(&bytes);
        let response = server.post_json("/v1/mixing", bytes).await;
        assert_eq!(response.status(), StatusCode::OK, "{name}");
        assert_eq!(header(&response, "content-type"), "application/json");
        let mut body = json_of(response).await;
        let object = body.as_object_mut().expect("object");
        assert_eq!(object.remove("cached"), Some(json!(false)), "{name}");
        assert!(
            object
                .remove("cache_key")
                .is_some_and(|k| k.as_str().map(str::len) == Some(64))
        );
        // Exactly the engine's numbers: floats survive the round trip bit for bit.
        assert_eq!(body, expected, "{name}");
    }
}

#[tokio::test]
async fn text_formats_by_accept_and_by_query() {
    let server = Server::default().await;
    let bytes = fixture("shuttle_ascent_3rot");
    let (_, report, heading) = engine_document(&bytes);
    let cases = [
        ("text/csv", "", TextFormat::Csv, "text/csv; charset=utf-8"),
        (
            "text/x-matlab",
            "",
            TextFormat::Matlab,
            "text/x-matlab; charset=utf-8",
        ),
        (
            "text/plain",
            "",
            TextFormat::Flixan,
            "text/plain; charset=utf-8",
        ),
        (
            "application/json",
            "?format=csv",
            TextFormat::Csv,
            "text/csv; charset=utf-8",
        ),
        (
            "*/*",
            "?format=matlab",
            TextFormat::Matlab,
            "text/x-matlab; charset=utf-8",
        ),
        (
            "",
            "?format=flixan",
            TextFormat::Flixan,
            "text/plain; charset=utf-8",
        ),
    ];
    for (accept, query, format, content_type) in cases {
        let mut request = server
            .client
            .post(server.url(&format!("/v1/mixing{query}")))
            .header("content-type", "application/json")
            .body(bytes.clone());
        if !accept.is_empty() {
            request = request.header("accept", accept);
        }
        let response = request.send().await.expect("sent");
        assert_eq!(response.status(), StatusCode::OK, "{accept} {query}");
        assert_eq!(header(&response, "content-type"), content_type);
        assert!(header(&response, "etag").ends_with(&format!(
            "-{}\"",
            match format {
                TextFormat::Csv => "csv",
                TextFormat::Matlab => "matlab",
                TextFormat::Flixan => "flixan",
            }
        )));
        assert_eq!(
            response.text().await.expect("text"),
            format.render(&report, &heading)
        );
    }
    let json = server
        .client
        .post(server.url("/v1/mixing?format=json"))
        .header("content-type", "application/json")
        .header("accept", "text/csv")
        .body(bytes)
        .send()
        .await
        .expect("sent");
    assert_eq!(header(&json, "content-type"), "application/json");
}

#[tokio::test]
async fn a_miss_then_a_hit_under_the_same_key() {
    let server = Server::default().await;
    let first = server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    assert_eq!(header(&first, "x-cache"), "miss");
    let etag = header(&first, "etag");
    let first = json_of(first).await;
    assert_eq!(first["cached"], false);
    let key = first["cache_key"].as_str().expect("key").to_string();
    // Weak, since the same result reads `"cached": true` when served again: the key and
    // eight hex digits of the heading.
    let heading_tag = etag
        .strip_prefix(&format!("W/\"{key}-"))
        .and_then(|rest| rest.strip_suffix('"'))
        .unwrap_or_else(|| panic!("{etag}"));
    assert!(
        heading_tag.len() == 8 && heading_tag.chars().all(|c| c.is_ascii_hexdigit()),
        "{etag}"
    );

    let second = server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    assert_eq!(header(&second, "x-cache"), "hit");
    assert_eq!(header(&second, "etag"), etag);
    let second = json_of(second).await;
    assert_eq!(second["cached"], true);
    assert_eq!(second["cache_key"], key.as_str());
    let mut unflagged = second.clone();
    unflagged["cached"] = json!(false);
    assert_eq!(unflagged, first);

    let fetched = server.get(&format!("/v1/mixing/{key}")).await;
    assert_eq!(fetched.status(), StatusCode::OK);
    assert_eq!(header(&fetched, "x-cache"), "hit");
    assert_eq!(json_of(fetched).await, second);
    let csv = server.get(&format!("/v1/mixing/{key}?format=csv")).await;
    assert_eq!(header(&csv, "content-type"), "text/csv; charset=utf-8");
    assert_eq!(server.metric("mixlogic_computations_total").await, 1);
}

#[tokio::test]
async fn the_key_follows_the_flight_condition_not_the_spelling() {
    let server = Server::default().await;
    let original = multi_boost();
    let key_of = |response: Value| response["cache_key"].as_str().expect("key").to_string();
    let base = key_of(
        json_of(
            server
                .post_json("/v1/mixing", fixture("multi_boost_6dof"))
                .await,
        )
        .await,
    );

    // Reordered members, no white space, numbers spelt differently, defaults stated, the
    // DOFs listed in another order.
    let mut restated = original.clone();
    restated["vehicle"]["mass"] = json!(1.01e5);
    restated["vehicle"]["inertia"]["ixx"] = json!(31_000_000);
    restated["vehicle"]["surfaces"] = json!([]);
    restated["options"] = json!({"condition_warning": 1e6});
    restated["dofs"] = json!(["az", "ay", "ax", "yaw", "pitch", "roll"]);
    let mut text = String::from("{");
    let object = restated.as_object().expect("object");
    let mut members: Vec<_> = object.iter().collect();
    members.reverse();
    for (index, (name, value)) in members.into_iter().enumerate() {
        if index > 0 {
            text.push(',');
        }
        text.push_str(&format!("{}:{}", json!(name), value));
    }
    text.push('}');
    let restated_key = key_of(json_of(server.post_json("/v1/mixing", text).await).await);
    assert_eq!(restated_key, base);

    let mut thrust = original;
    thrust["vehicle"]["engines"][0]["thrust"] = json!(470_001.0);
    let thrust_key = key_of(
        json_of(
            server
                .post_json("/v1/mixing", serde_json::to_vec(&thrust).expect("JSON"))
                .await,
        )
        .await,
    );
    assert_ne!(thrust_key, base);
}

/// RFC 9110 section 13.1.2: a matching `If-None-Match` is 304 on GET and 412 on POST; a
/// tag that does not match is answered as if there were none.
#[tokio::test]
async fn if_none_match_answers_304_on_get_and_412_on_post() {
    let server = Server::default().await;
    let first = server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    let etag = header(&first, "etag");
    let key = json_of(first).await["cache_key"]
        .as_str()
        .expect("key")
        .to_string();
    let csv_etag = header(
        &server
            .post_json("/v1/mixing/csv", fixture("multi_boost_6dof"))
            .await,
        "etag",
    );
    assert_eq!(
        csv_etag,
        format!(
            "{}-csv\"",
            etag.trim_start_matches("W/").trim_end_matches('"')
        ),
        "a text rendering's tag is the JSON document's and its format, strong: it has no \
         `cached` member"
    );
    let cases = [
        // (method, path, If-None-Match, status)
        (
            "POST",
            "/v1/mixing".to_string(),
            etag.clone(),
            StatusCode::PRECONDITION_FAILED,
        ),
        (
            "POST",
            "/v1/mixing".to_string(),
            "*".to_string(),
            StatusCode::PRECONDITION_FAILED,
        ),
        (
            "POST",
            "/v1/mixing".to_string(),
            "\"other\"".to_string(),
            StatusCode::OK,
        ),
        (
            "POST",
            "/v1/mixing/csv".to_string(),
            csv_etag.clone(),
            StatusCode::PRECONDITION_FAILED,
        ),
        (
            "POST",
            "/v1/mixing/csv".to_string(),
            etag.clone(),
            StatusCode::OK,
        ),
        (
            "GET",
            format!("/v1/mixing/{key}"),
            format!("\"other\", {etag}"),
            StatusCode::NOT_MODIFIED,
        ),
        // The tag spelled strong: If-None-Match compares weakly.
        (
            "GET",
            format!("/v1/mixing/{key}"),
            etag.trim_start_matches("W/").to_string(),
            StatusCode::NOT_MODIFIED,
        ),
        (
            "GET",
            format!("/v1/mixing/{key}"),
            "\"other\"".to_string(),
            StatusCode::OK,
        ),
        (
            "GET",
            format!("/v1/mixing/{key}/csv"),
            csv_etag.clone(),
            StatusCode::NOT_MODIFIED,
        ),
        (
            "GET",
            format!("/v1/mixing/{key}/csv"),
            etag.clone(),
            StatusCode::OK,
        ),
        (
            "GET",
            format!("/v1/mixing/{key}"),
            "not a tag".to_string(),
            StatusCode::OK,
        ),
    ];
    for (method, path, tags, status) in cases {
        let request = match method {
            "POST" => server
                .client
                .post(server.url(&path))
                .header("content-type", "application/json")
                .body(fixture("multi_boost_6dof")),
            _ => server.client.get(server.url(&path)),
        };
        let response = request
            .header("if-none-match", &tags)
            .send()
            .await
            .expect("sent");
        assert_eq!(
            response.status(),
            status,
            "{method} {path} If-None-Match: {tags}"
        );
        match status {
            StatusCode::NOT_MODIFIED => {
                assert!(!header(&response, "etag").is_empty());
                assert!(response.bytes().await.expect("body").is_empty());
            }
            StatusCode::PRECONDITION_FAILED => {
                let body = problem(response, status).await;
                assert_eq!(body["type"], "urn:mixlogic:problem:precondition-failed");
            }
            _ => {}
        }
    }
}

/// `If-None-Match: *` names any current result (RFC 9110 section 13.1.2): a POST of a flight
/// condition not computed yet goes ahead (and computes it), and once it is cached the same
/// POST is 412.
#[tokio::test]
async fn if_none_match_any_names_only_a_result_that_exists() {
    let server = Server::default().await;
    let send = || {
        server
            .client
            .post(server.url("/v1/mixing"))
            .header("content-type", "application/json")
            .header("if-none-match", "*")
            .body(fixture("shuttle_ascent_3rot"))
            .send()
    };
    let first = send().await.expect("sent");
    assert_eq!(first.status(), StatusCode::OK);
    assert_eq!(header(&first, "x-cache"), "miss");
    let again = send().await.expect("sent");
    assert_eq!(again.status(), StatusCode::PRECONDITION_FAILED);
}

#[tokio::test]
async fn saturation_checks_every_demand() {
    let server = Server::default().await;
    let vehicle = multi_boost();
    let demands = json!([
        [0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0, 0.0, 0.0, 2.0]
    ]);
    let request =
        json!({"vehicle": vehicle["vehicle"], "dofs": vehicle["dofs"], "demands": demands});
    let response = server
        .post_json(
            "/v1/saturation",
            serde_json::to_vec(&request).expect("JSON"),
        )
        .await;
    assert_eq!(response.status(), StatusCode::OK);
    let body = json_of(response).await;
    let mut mixing = vehicle.clone();
    mixing["demands"] = demands;
    mixing.as_object_mut().expect("object").remove("name");
    let (expected, _, _) = engine_document(&serde_json::to_vec(&mixing).expect("JSON"));
    assert_eq!(body["saturation"], expected["saturation"]);
    assert_eq!(body["outputs"], expected["outputs"]);
    assert_eq!(body["dofs"], expected["dofs"]);
    assert_eq!(body["saturation"].as_array().map(Vec::len), Some(2));

    let empty = json!({"vehicle": vehicle["vehicle"], "dofs": vehicle["dofs"], "demands": []});
    let refused = problem(
        server
            .post_json("/v1/saturation", serde_json::to_vec(&empty).expect("JSON"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(refused["errors"][0]["pointer"], "/demands");
}

/// The byte limit counts what a result holds: a batch point's entry, whose document is
/// never written, weighs its report alone, so that a cache of 30 kB holds three
/// `multi_boost_6dof` points (about 7 kB each; 22 kB had the document been counted) and
/// answers the same batch again from the cache; a request that has the document written
/// counts it from then on, and the least recently used entry makes room for it.
#[tokio::test]
async fn the_cache_counts_what_a_result_holds() {
    let server = Server::start(Config {
        cache: CacheLimits {
            max_entries: 100,
            max_bytes: 30_000,
            time_to_live: None,
        },
        ..Config::default()
    })
    .await;
    let base: Value = serde_json::from_slice(&fixture("multi_boost_6dof")).expect("JSON");
    let points: Vec<Value> = (0..3)
        .map(|k| json!({"t": k as f64, "patch": {"mass": 100_000.0 + k as f64}}))
        .collect();
    let batch =
        json!({"dofs": base["dofs"], "vehicle": base["vehicle"], "points": points}).to_string();
    let hits = |text: String| {
        let answer: Value = serde_json::from_str(&text).expect("JSON");
        answer["summary"]["cache_hits"].as_u64().expect("a count")
    };
    let first = server.post_json("/v1/mixing/batch", batch.clone()).await;
    assert_eq!(hits(first.text().await.expect("text")), 0);
    let held = server.metric("mixlogic_cache_bytes").await;
    assert_eq!(server.metric("mixlogic_cache_entries").await, 3);
    assert!(held < 3 * 10_000, "{held} bytes for three points");
    let again = server.post_json("/v1/mixing/batch", batch).await;
    assert_eq!(hits(again.text().await.expect("text")), 3);
    // The whole document of the last point: written, counted, and the oldest entry evicted.
    let mut single = base.clone();
    single["vehicle"]["mass"] = json!(100_002.0);
    let answer = server.post_json("/v1/mixing", single.to_string()).await;
    assert_eq!(header(&answer, "x-cache"), "hit");
    let document = answer.bytes().await.expect("body").len() as u64;
    let now = server.metric("mixlogic_cache_bytes").await;
    assert!(now <= 30_000, "{now}");
    assert_eq!(server.metric("mixlogic_cache_entries").await, 2);
    // The two points left, one with its document; the answer's heading and cache fields
    // (under 300 bytes) are not stored.
    let point = held / 3;
    assert!(
        now >= 2 * point + document - 300,
        "{now} bytes held after a {document}-byte document"
    );
}

#[tokio::test]
async fn faulty_requests_get_problem_documents() {
    let server = Server::start(Config {
        body_limit_bytes: 64 * 1024,
        ..Config::default()
    })
    .await;

    let not_json = problem(
        server.post_json("/v1/mixing", "{\"dofs\": [").await,
        StatusCode::BAD_REQUEST,
    )
    .await;
    assert_eq!(not_json["type"], "urn:mixlogic:problem:not-json");
    assert!(
        not_json["detail"]
            .as_str()
            .is_some_and(|d| d.contains("line 1"))
    );

    let bad_query = problem(
        server
            .post_json("/v1/mixing?format=xml", fixture("multi_boost_6dof"))
            .await,
        StatusCode::BAD_REQUEST,
    )
    .await;
    assert!(
        bad_query["detail"]
            .as_str()
            .is_some_and(|d| d.contains("xml"))
    );

    let wrong_type = server
        .client
        .post(server.url("/v1/mixing"))
        .header("content-type", "text/plain")
        .body(fixture("multi_boost_6dof"))
        .send()
        .await
        .expect("sent");
    problem(wrong_type, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    let no_type = server
        .client
        .post(server.url("/v1/mixing"))
        .body(fixture("multi_boost_6dof"))
        .send()
        .await
        .expect("sent");
    problem(no_type, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;

    // Declared too large, and too large without a declared length (chunked).
    let declared = server.post_json("/v1/mixing", vec![b' '; 100 * 1024]).await;
    problem(declared, StatusCode::PAYLOAD_TOO_LARGE).await;
    let chunked = chunked_post(server.addr, 128 * 1024).await;
    assert!(chunked.starts_with("HTTP/1.1 413"), "{chunked}");
    assert!(
        chunked.contains("urn:mixlogic:problem:payload-too-large"),
        "{chunked}"
    );

    let mut rules = multi_boost();
    rules["vehicle"]["mass"] = json!(-1.0);
    rules["vehicle"]["engines"][2]["gimbal"]["max_pitch_deg"] = json!(95.0);
    let invalid = problem(
        server
            .post_json("/v1/mixing", serde_json::to_vec(&rules).expect("JSON"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let pointers = pointers(&invalid);
    assert!(pointers.contains(&"/vehicle/mass"), "{invalid}");
    assert!(
        pointers.contains(&"/vehicle/engines/2/gimbal/max_pitch_deg"),
        "{invalid}"
    );
    assert!(invalid["errors"][0]["message"].is_string());

    let mut unknown = multi_boost();
    unknown["vehicle"]["engines"][0]["thrsut"] = json!(1.0);
    let unknown = problem(
        server
            .post_json("/v1/mixing", serde_json::to_vec(&unknown).expect("JSON"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(unknown["errors"][0]["pointer"], "/vehicle/engines/0/thrsut");

    let mut wrong = multi_boost();
    wrong["vehicle"]["mass"] = json!("heavy");
    let wrong = problem(
        server
            .post_json("/v1/mixing", serde_json::to_vec(&wrong).expect("JSON"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(wrong["errors"][0]["pointer"], "/vehicle/mass");

    // One gimballed engine cannot roll the vehicle.
    let mut deficient = multi_boost();
    deficient["vehicle"]["engines"] = json!([deficient["vehicle"]["engines"][0]]);
    deficient["dofs"] = json!(["roll", "pitch", "yaw"]);
    let deficient = problem(
        server
            .post_json("/v1/mixing", serde_json::to_vec(&deficient).expect("JSON"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(deficient["type"], "urn:mixlogic:problem:rank-deficient");
    assert_eq!(deficient["required_rank"], 3);
    assert!(deficient["rank"].as_u64().is_some_and(|rank| rank < 3));
    assert!(
        deficient["unreachable"]
            .as_array()
            .is_some_and(|u| !u.is_empty()),
        "{deficient}"
    );
    assert!(deficient["singular_values"].is_array());
    assert!(deficient["unreachable_directions"].is_array());

    // Requests that differ only in method and path.
    let cases = [
        (
            reqwest::Method::GET,
            "/v2/anything".to_string(),
            StatusCode::NOT_FOUND,
            "",
        ),
        (
            reqwest::Method::GET,
            format!("/v1/mixing/{}", "0".repeat(64)),
            StatusCode::NOT_FOUND,
            "",
        ),
        (
            reqwest::Method::GET,
            "/v1/mixing/not-a-key".to_string(),
            StatusCode::NOT_FOUND,
            "",
        ),
        (
            reqwest::Method::DELETE,
            "/v1/mixing".to_string(),
            StatusCode::METHOD_NOT_ALLOWED,
            "POST",
        ),
        (
            reqwest::Method::PUT,
            "/healthz".to_string(),
            StatusCode::METHOD_NOT_ALLOWED,
            "GET,HEAD",
        ),
        (
            reqwest::Method::GET,
            "/v1/mixing/csv".to_string(),
            StatusCode::METHOD_NOT_ALLOWED,
            "POST",
        ),
    ];
    for (method, path, status, allow) in cases {
        let response = server
            .client
            .request(method.clone(), server.url(&path))
            .send()
            .await
            .expect("sent");
        assert_eq!(header(&response, "allow"), allow, "{method} {path}");
        let body = problem(response, status).await;
        let kind = if status == StatusCode::NOT_FOUND {
            "not-found"
        } else {
            "method-not-allowed"
        };
        assert_eq!(
            body["type"],
            format!("urn:mixlogic:problem:{kind}"),
            "{method} {path}"
        );
    }

    let not_acceptable = server
        .client
        .post(server.url("/v1/mixing"))
        .header("content-type", "application/json")
        .header("accept", "image/png")
        .body(fixture("multi_boost_6dof"))
        .send()
        .await
        .expect("sent");
    problem(not_acceptable, StatusCode::NOT_ACCEPTABLE).await;
}

/// Each operation of one representation honours `Accept` as the operations of several do:
/// a range that admits its media type (exactly, by wildcard, or among others) is answered,
/// and so is one that admits only the errors' `application/problem+json` (what generated
/// clients send) or none of whose ranges can be read; one that admits neither is a 406
/// naming the type it answers in, checked before the body is read (an empty body is then
/// no 400).
#[tokio::test]
async fn operations_of_one_representation_refuse_an_accept_that_excludes_it() {
    let server = Server::default().await;
    let mixing = String::from_utf8(fixture("multi_boost_6dof")).expect("UTF-8");
    let request = multi_boost();
    let dofs = request["dofs"].clone();
    let vehicle = request["vehicle"].clone();
    let demand = vec![0.0; dofs.as_array().expect("dofs").len()];
    let saturation = json!({"dofs": dofs, "vehicle": vehicle, "demands": [demand]}).to_string();
    let allocate = saturation.clone();
    let what_if = json!({"dofs": dofs, "vehicle": vehicle}).to_string();
    let batch = json!({"dofs": dofs, "vehicle": vehicle, "points": [{"t": 0.0}]}).to_string();
    let key = json_of(server.post_json("/v1/mixing", mixing.clone()).await).await["cache_key"]
        .as_str()
        .expect("key")
        .to_string();
    let cases = [
        ("POST", "/v1/mixing/csv".to_string(), &mixing, "text/csv"),
        (
            "POST",
            "/v1/mixing/matlab".to_string(),
            &mixing,
            "text/x-matlab",
        ),
        (
            "POST",
            "/v1/mixing/flixan".to_string(),
            &mixing,
            "text/plain",
        ),
        ("GET", format!("/v1/mixing/{key}/csv"), &mixing, "text/csv"),
        (
            "GET",
            format!("/v1/mixing/{key}/matlab"),
            &mixing,
            "text/x-matlab",
        ),
        (
            "GET",
            format!("/v1/mixing/{key}/flixan"),
            &mixing,
            "text/plain",
        ),
        (
            "POST",
            "/v1/saturation".to_string(),
            &saturation,
            "application/json",
        ),
        (
            "POST",
            "/v1/allocate".to_string(),
            &allocate,
            "application/json",
        ),
        (
            "POST",
            "/v1/mixing/failures".to_string(),
            &what_if,
            "application/json",
        ),
        (
            "POST",
            "/v1/mixing/batch/ndjson".to_string(),
            &batch,
            "application/x-ndjson",
        ),
        (
            "POST",
            "/v1/mixing/batch/csv".to_string(),
            &batch,
            "text/csv",
        ),
    ];
    let send = |method: &str, path: &str, body: &str, accept: Option<&str>| {
        let mut request = match method {
            "GET" => server.client.get(server.url(path)),
            _ => server
                .client
                .post(server.url(path))
                .header("content-type", "application/json")
                .body(body.to_string()),
        };
        if let Some(accept) = accept {
            request = request.header("accept", accept);
        }
        request.send()
    };
    for (method, path, body, media_type) in cases {
        let (kind, _) = media_type.split_once('/').expect("type/subtype");
        for accept in [
            None,
            Some("*/*".to_string()),
            Some(media_type.to_string()),
            Some(format!("{kind}/*")),
            Some(format!("image/png, {media_type}; q=0.1")),
            Some("application/problem+json".to_string()),
            // Java's default: its bare `*` cannot be read, the other ranges can.
            Some("text/html, image/gif, image/jpeg, *; q=.2, */*; q=.2".to_string()),
            Some("not a media range".to_string()),
        ] {
            let response = send(method, &path, body, accept.as_deref())
                .await
                .expect("sent");
            assert_eq!(
                response.status(),
                StatusCode::OK,
                "{method} {path} {accept:?}"
            );
            let content_type = header(&response, "content-type");
            assert!(
                content_type.starts_with(media_type),
                "{path}: {content_type}"
            );
        }
        let excluded = if media_type == "application/json" {
            "text/csv"
        } else {
            "application/json"
        };
        for accept in [excluded, "image/png", &format!("{media_type}; q=0")] {
            let response = send(method, &path, "", Some(accept)).await.expect("sent");
            let body = problem(response, StatusCode::NOT_ACCEPTABLE).await;
            assert!(
                body["detail"]
                    .as_str()
                    .is_some_and(|detail| detail.contains(media_type)),
                "{method} {path} {accept}: {body}"
            );
        }
    }
}

/// Sends a chunked `POST /v1/mixing` of `total` blank bytes without declaring its length,
/// and returns the response.
async fn chunked_post(addr: SocketAddr, total: usize) -> String {
    let mut stream = TcpStream::connect(addr).await.expect("connect");
    let head = "POST /v1/mixing HTTP/1.1\r\nhost: test\r\ncontent-type: application/json\r\n\
                transfer-encoding: chunked\r\nconnection: close\r\n\r\n";
    stream.write_all(head.as_bytes()).await.expect("write");
    let chunk = format!("{:x}\r\n{}\r\n", 16 * 1024, " ".repeat(16 * 1024));
    for _ in 0..total / (16 * 1024) {
        // The server may answer and close before the whole body is sent.
        if stream.write_all(chunk.as_bytes()).await.is_err() {
            break;
        }
    }
    let _ = stream.write_all(b"0\r\n\r\n").await;
    read_until(&mut stream, "}").await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_concurrent_identical_requests_compute_once() {
    let server = Server::default().await;
    let mut requests = Vec::new();
    for _ in 0..50 {
        let client = server.client.clone();
        let url = server.url("/v1/mixing");
        requests.push(tokio::spawn(async move {
            let response = client
                .post(url)
                .header("content-type", "application/json")
                .body(fixture("multi_boost_6dof"))
                .send()
                .await
                .expect("sent");
            assert_eq!(response.status(), StatusCode::OK);
            header(&response, "x-cache")
        }));
    }
    let mut misses = 0;
    for request in requests {
        if request.await.expect("task") == "miss" {
            misses += 1;
        }
    }
    assert_eq!(misses, 1);
    assert_eq!(server.metric("mixlogic_computations_total").await, 1);
    assert_eq!(server.metric("mixlogic_cache_misses_total").await, 1);
    assert_eq!(server.metric("mixlogic_cache_hits_total").await, 49);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cache_stays_within_its_entries() {
    let server = Server::start(Config {
        cache: CacheLimits {
            max_entries: 2,
            max_bytes: 1 << 30,
            time_to_live: None,
        },
        ..Config::default()
    })
    .await;
    let mut bodies = Vec::new();
    for step in 0..6 {
        let mut request = multi_boost();
        request["vehicle"]["mass"] = json!(100_000.0 + f64::from(step));
        let bytes = serde_json::to_vec(&request).expect("JSON");
        let response = server.post_json("/v1/mixing", bytes.clone()).await;
        assert_eq!(response.status(), StatusCode::OK);
        let key = json_of(response).await["cache_key"]
            .as_str()
            .expect("key")
            .to_string();
        bodies.push((key, bytes));
    }
    assert!(server.metric("mixlogic_cache_entries").await <= 2);
    assert!(server.metric("mixlogic_cache_evictions_total").await >= 4);
    assert_eq!(server.metric("mixlogic_computations_total").await, 6);
    let mut evicted = Vec::new();
    for (key, bytes) in &bodies {
        let fetched = server.get(&format!("/v1/mixing/{key}")).await;
        if fetched.status() == StatusCode::NOT_FOUND {
            evicted.push(bytes.clone());
        }
    }
    assert!(evicted.len() >= 4, "{} of 6 evicted", evicted.len());
    // An evicted body again: it is computed anew, and right.
    let again = server.post_json("/v1/mixing", evicted[0].clone()).await;
    assert_eq!(header(&again, "x-cache"), "miss");
    let (expected, _, _) = engine_document(&evicted[0]);
    let mut body = json_of(again).await;
    let object = body.as_object_mut().expect("object");
    object.remove("cache_key");
    object.remove("cached");
    assert_eq!(body, expected);
    assert_eq!(server.metric("mixlogic_computations_total").await, 7);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_and_oversize_clients_do_not_hold_up_others() {
    let server = Server::start(Config {
        body_limit_bytes: 64 * 1024,
        ..Config::default()
    })
    .await;
    let body = fixture("multi_boost_6dof");
    // A client that sends the head and a little of its body, then stalls.
    let mut slow = in_flight_post(server.addr, body.len()).await;
    slow.write_all(&body[..10]).await.expect("write");
    // A client that declares far too much and starts sending it. It writes no more than the
    // socket buffers hold, so that it reads the refusal rather than racing the server's close
    // of the connection (which resets a client still writing).
    let mut oversize = TcpStream::connect(server.addr).await.expect("connect");
    let head = format!(
        "POST /v1/mixing HTTP/1.1\r\nhost: test\r\ncontent-type: application/json\r\n\
         content-length: {}\r\n\r\n",
        1024 * 1024
    );
    oversize.write_all(head.as_bytes()).await.expect("write");
    oversize.write_all(&[b' '; 16 * 1024]).await.expect("write");
    let refusal = read_until(&mut oversize, "}").await;
    assert!(refusal.starts_with("HTTP/1.1 413"), "{refusal}");
    assert!(refusal.contains("application/problem+json"), "{refusal}");
    for _ in 0..20 {
        let response = server.post_json("/v1/mixing", body.clone()).await;
        assert_eq!(response.status(), StatusCode::OK);
        assert_eq!(server.get("/healthz").await.status(), StatusCode::OK);
    }
    // The slow client is still served once it finishes.
    slow.write_all(&body[10..]).await.expect("write");
    let response = read_until(&mut slow, "\"cached\":true}").await;
    assert!(response.starts_with("HTTP/1.1 200 OK"), "{response}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_slower_than_the_timeout_gets_408() {
    let server = Server::start(Config {
        request_timeout: Duration::from_millis(300),
        ..Config::default()
    })
    .await;
    let mut stalled = in_flight_post(server.addr, 1000).await;
    let response = read_until(&mut stalled, "}").await;
    assert!(response.starts_with("HTTP/1.1 408"), "{response}");
    assert!(response.contains("application/problem+json"));
    assert!(response.contains("urn:mixlogic:problem:timeout"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overload_is_shed_with_503_and_retry_after() {
    let server = Server::start(Config {
        max_concurrent_requests: 1,
        ..Config::default()
    })
    .await;
    let body = fixture("multi_boost_6dof");
    // This request holds the only slot while its body is pending.
    let mut holder = in_flight_post(server.addr, body.len()).await;
    let shed = server.post_json("/v1/mixing", body.clone()).await;
    assert_eq!(header(&shed, "retry-after"), "1");
    let shed = problem(shed, StatusCode::SERVICE_UNAVAILABLE).await;
    assert_eq!(shed["type"], "urn:mixlogic:problem:overloaded");
    // The probes and the metrics are never shed: a busy replica is not a dead one.
    for path in ["/healthz", "/readyz", "/metrics"] {
        assert_eq!(server.get(path).await.status(), StatusCode::OK, "{path}");
    }
    holder.write_all(&body).await.expect("write");
    let response = read_until(&mut holder, "\"cached\":false}").await;
    assert!(response.starts_with("HTTP/1.1 200 OK"), "{response}");
    assert_eq!(server.get("/healthz").await.status(), StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_finishes_the_requests_in_flight() {
    let server = Server::default().await;
    let addr = server.addr;
    let body = fixture("multi_boost_6dof");
    let mut in_flight = in_flight_post(addr, body.len()).await;
    let stopped = tokio::spawn(server.shut_down());
    // Wait until the server no longer accepts connections: shutdown has begun.
    let mut refused = false;
    for _ in 0..500 {
        if TcpStream::connect(addr).await.is_err() {
            refused = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert!(
        refused,
        "the listener kept accepting after the shutdown signal"
    );
    assert!(
        !stopped.is_finished(),
        "the server stopped with a request in flight"
    );
    in_flight.write_all(&body).await.expect("write");
    let response = read_until(&mut in_flight, "\"cached\":false}").await;
    assert!(response.starts_with("HTTP/1.1 200 OK"), "{response}");
    stopped
        .await
        .expect("task")
        .expect("the server ended cleanly");
}

#[tokio::test]
async fn gzip_and_cors_when_asked() {
    let server = Server::start(Config {
        cors_allow_origins: vec!["https://tools.test".to_string()],
        ..Config::default()
    })
    .await;
    let response = server
        .client
        .post(server.url("/v1/mixing"))
        .header("content-type", "application/json")
        .header("accept-encoding", "gzip")
        .header("origin", "https://tools.test")
        .body(fixture("multi_boost_6dof"))
        .send()
        .await
        .expect("sent");
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(header(&response, "content-encoding"), "gzip");
    assert_eq!(
        header(&response, "access-control-allow-origin"),
        "https://tools.test"
    );
    let exposed = header(&response, "access-control-expose-headers");
    for name in ["etag", "x-cache", "x-request-id", "retry-after"] {
        assert!(exposed.contains(name), "{name} not in {exposed}");
    }
    let body = response.bytes().await.expect("body");
    assert_eq!(&body[..2], &[0x1f, 0x8b]);
    let preflight = server
        .client
        .request(reqwest::Method::OPTIONS, server.url("/v1/mixing"))
        .header("origin", "https://tools.test")
        .header("access-control-request-method", "POST")
        .send()
        .await
        .expect("sent");
    assert!(preflight.status().is_success());
    assert!(header(&preflight, "access-control-allow-methods").contains("POST"));
    let stranger = server
        .client
        .get(server.url("/healthz"))
        .header("origin", "https://elsewhere.test")
        .send()
        .await
        .expect("sent");
    assert_eq!(header(&stranger, "access-control-allow-origin"), "");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_dribbling_its_head_is_cut_off_and_others_are_served() {
    let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let addr = listener.local_addr().expect("address");
    let (stop, stopped) = oneshot::channel::<()>();
    let task = tokio::spawn(serve_with(
        listener,
        app(&Config::default()),
        async move {
            let _ = stopped.await;
        },
        Duration::from_millis(400),
    ));
    // Slowloris: the head of a request, one byte every 50 ms, never finished in time.
    let mut slow = TcpStream::connect(addr).await.expect("connect");
    let dribbler = tokio::spawn(async move {
        let started = std::time::Instant::now();
        for byte in b"POST /v1/mixing HTTP/1.1\r\nhost: test\r\ncontent-type: application/json\r\n"
        {
            if slow.write_all(&[*byte]).await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let mut rest = Vec::new();
        let _ = slow.read_to_end(&mut rest).await;
        started.elapsed()
    });
    let client = reqwest::Client::new();
    for _ in 0..5 {
        let response = client
            .get(format!("http://{addr}/healthz"))
            .send()
            .await
            .expect("sent");
        assert_eq!(response.status(), StatusCode::OK);
    }
    let cut_off_after = dribbler.await.expect("dribbler");
    assert!(
        cut_off_after < Duration::from_millis(2500),
        "the dribbling client held its connection for {cut_off_after:?}"
    );
    let _ = stop.send(());
    task.await
        .expect("server task")
        .expect("the server ended cleanly");
}

/// A request head within the limit is served, one byte over it is refused with 431; a body
/// many times the limit is served.
#[tokio::test]
async fn request_heads_are_bounded_and_bodies_are_not_held_to_it() {
    use mixlogic::config::MAX_REQUEST_HEAD_BYTES;
    let server = Server::default().await;
    let header_of = |length: usize| "x".repeat(length);
    let response = server
        .client
        .get(server.url("/healthz"))
        .header("x-long", header_of(MAX_REQUEST_HEAD_BYTES - 1024))
        .send()
        .await
        .expect("sent");
    assert_eq!(response.status(), StatusCode::OK);
    let response = server
        .client
        .get(server.url("/healthz"))
        .header("x-long", header_of(MAX_REQUEST_HEAD_BYTES + 1))
        .send()
        .await
        .expect("sent");
    assert_eq!(
        response.status(),
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE
    );
    let mut request = multi_boost();
    request["title"] = json!(header_of(4 * MAX_REQUEST_HEAD_BYTES));
    let response = server.post_json("/v1/mixing", request.to_string()).await;
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(json_of(response).await["title"], request["title"]);
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    encoder.write_all(bytes).expect("gzip");
    encoder.finish().expect("gzip")
}

/// A request body may be gzip (the coding's name in any case); the body limit holds for it
/// decompressed, so a small body that inflates past the limit is a 413; any other coding is
/// a 415.
#[tokio::test]
async fn gzip_request_bodies_are_read_within_the_limit() {
    let server = Server::start(Config {
        body_limit_bytes: 64 * 1024,
        ..Config::default()
    })
    .await;
    let plain = fixture("multi_boost_6dof");
    let mut bomb = b"{\"dofs\": [\"roll\"], \"name\": \"".to_vec();
    bomb.extend(std::iter::repeat_n(b'x', 8 * 1024 * 1024));
    bomb.extend(b"\"}");
    let mut corrupt = gzip(&plain);
    corrupt.truncate(corrupt.len() / 2);
    let cases: [(&str, Vec<u8>, StatusCode, &str); 7] = [
        ("gzip", gzip(&plain), StatusCode::OK, ""),
        ("identity", plain.clone(), StatusCode::OK, ""),
        // Content codings are case-insensitive (RFC 9110 section 8.4.1).
        ("GZIP", gzip(&plain), StatusCode::OK, ""),
        ("Identity", plain.clone(), StatusCode::OK, ""),
        (
            "gzip",
            gzip(&bomb),
            StatusCode::PAYLOAD_TOO_LARGE,
            "payload-too-large",
        ),
        ("gzip", corrupt, StatusCode::BAD_REQUEST, "body-unreadable"),
        (
            "br",
            plain.clone(),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported-media-type",
        ),
    ];
    let (expected, _, _) = engine_document(&plain);
    for (coding, body, status, kind) in cases {
        let response = server
            .client
            .post(server.url("/v1/mixing"))
            .header("content-type", "application/json")
            .header("content-encoding", coding)
            .body(body)
            .send()
            .await
            .expect("sent");
        assert_eq!(response.status(), status, "{coding} {kind}");
        if status == StatusCode::OK {
            let mut document = json_of(response).await;
            let object = document.as_object_mut().expect("object");
            object.remove("cache_key");
            object.remove("cached");
            assert_eq!(document, expected, "{coding}");
        } else {
            if status == StatusCode::UNSUPPORTED_MEDIA_TYPE {
                assert!(header(&response, "accept-encoding").contains("gzip"));
            }
            let body = problem(response, status).await;
            assert_eq!(
                body["type"],
                format!("urn:mixlogic:problem:{kind}"),
                "{body}"
            );
        }
    }
}

/// A gzip answer and an identity answer are different representations with different
/// entity tags, and a precondition compares against the representation the request would
/// get.
#[tokio::test]
async fn gzip_and_identity_answers_have_their_own_entity_tags() {
    let server = Server::default().await;
    let first = server
        .post_json("/v1/mixing", fixture("multi_boost_6dof"))
        .await;
    let identity = header(&first, "etag");
    let key = json_of(first).await["cache_key"]
        .as_str()
        .expect("key")
        .to_string();
    let get = |accept_encoding: &'static str, if_none_match: Option<String>| {
        let mut request = server.client.get(server.url(&format!("/v1/mixing/{key}")));
        if !accept_encoding.is_empty() {
            request = request.header("accept-encoding", accept_encoding);
        }
        if let Some(tags) = if_none_match {
            request = request.header("if-none-match", tags);
        }
        request.send()
    };
    let gzipped = get("gzip", None).await.expect("sent");
    assert_eq!(header(&gzipped, "content-encoding"), "gzip");
    let gzip_tag = header(&gzipped, "etag");
    assert_eq!(
        gzip_tag,
        format!("{}-gzip\"", identity.trim_end_matches('"'))
    );
    assert!(gzip_tag.starts_with(&format!("W/\"{key}-")), "{gzip_tag}");
    assert_ne!(gzip_tag, identity);
    let cases = [
        // (Accept-Encoding, If-None-Match, status, ETag)
        (
            "gzip",
            gzip_tag.clone(),
            StatusCode::NOT_MODIFIED,
            gzip_tag.clone(),
        ),
        ("gzip", identity.clone(), StatusCode::OK, gzip_tag.clone()),
        (
            "",
            identity.clone(),
            StatusCode::NOT_MODIFIED,
            identity.clone(),
        ),
        ("", gzip_tag.clone(), StatusCode::OK, identity.clone()),
    ];
    for (accept_encoding, tags, status, etag) in cases {
        let response = get(accept_encoding, Some(tags.clone()))
            .await
            .expect("sent");
        assert_eq!(response.status(), status, "{accept_encoding:?} {tags}");
        assert_eq!(
            header(&response, "etag"),
            etag,
            "{accept_encoding:?} {tags}"
        );
    }
}

/// Faults below the routes: what hyper's parser refuses it answers itself, with a bare 400 or
/// 431 and no content (hyper has no hook to shape them); a fault it lets through, in the body,
/// is a problem document.
#[tokio::test]
async fn protocol_faults_are_answered_as_far_as_the_stack_lets_the_service() {
    let server = Server::default().await;
    let head = "POST /v1/mixing HTTP/1.1\r\nhost: test\r\ncontent-type: application/json\r\n";
    let cases: [(&str, String, &str, Option<&str>); 4] = [
        (
            "a chunk size that is no number",
            format!(
                "{head}transfer-encoding: chunked\r\nconnection: close\r\n\r\nzz\r\n{{}}\r\n0\r\n\r\n"
            ),
            "HTTP/1.1 400",
            Some("urn:mixlogic:problem:body-unreadable"),
        ),
        (
            "a Content-Length that is no number",
            format!("{head}content-length: abc\r\nconnection: close\r\n\r\n{{}}"),
            "HTTP/1.1 400",
            None,
        ),
        (
            "a header line without a colon",
            format!("{head}bogus\r\nconnection: close\r\n\r\n"),
            "HTTP/1.1 400",
            None,
        ),
        (
            "a header larger than hyper reads",
            format!(
                "{head}x-big: {}\r\nconnection: close\r\n\r\n",
                "a".repeat(512 * 1024)
            ),
            "HTTP/1.1 431",
            None,
        ),
    ];
    for (what, request, status_line, problem) in cases {
        let mut stream = TcpStream::connect(server.addr).await.expect("connect");
        // hyper may answer and close before it has read all of a large head.
        let _ = stream.write_all(request.as_bytes()).await;
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer).await;
        let answer = String::from_utf8_lossy(&answer);
        assert!(answer.starts_with(status_line), "{what}: {answer}");
        match problem {
            Some(kind) => {
                assert!(
                    answer.contains("application/problem+json"),
                    "{what}: {answer}"
                );
                assert!(answer.contains(kind), "{what}: {answer}");
            }
            None => assert!(
                answer.ends_with("\r\n\r\n") && !answer.contains("content-type"),
                "{what}: hyper's own answer has no content: {answer}"
            ),
        }
    }
}
