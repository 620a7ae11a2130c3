//! Fuzzing the HTTP service's request parsing and computation: the real server on an
//! ephemeral port gets arbitrary JSON, mutated fixtures and arbitrary bytes on
//! `POST /v1/mixing` and `POST /v1/saturation`. Never a 5xx; every refusal is an RFC 9457
//! problem document, and every input fault names its fields by JSON pointer. The fuzzing
//! starts from the fixtures.

use mixlogic::config::Config;
use proptest::prelude::*;
use proptest::test_runner::Config as ProptestConfig;
use serde_json::{Value, json};
use std::sync::OnceLock;
use tokio::runtime::Runtime;

use crate::common::Server;

/// The server every case talks to, on a runtime of its own (proptest cases are not async),
/// started once.
struct Fuzzed {
    runtime: Runtime,
    server: Server,
}

fn fuzzed() -> &'static Fuzzed {
    static FUZZED: OnceLock<Fuzzed> = OnceLock::new();
    FUZZED.get_or_init(|| {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        let server = runtime.block_on(Server::start(Config {
            body_limit_bytes: 64 * 1024,
            ..Config::default()
        }));
        Fuzzed { runtime, server }
    })
}

fn fixtures() -> &'static [Value] {
    static FIXTURES: OnceLock<Vec<Value>> = OnceLock::new();
    FIXTURES.get_or_init(|| {
        crate::common::fixture_names()
            .iter()
            .map(|name| crate::common::fixture(name))
            .collect()
    })
}

/// A saturation request made of a fixture: its vehicle and directions, two demands.
fn saturation_of(fixture: &Value) -> Value {
    let dofs = fixture["dofs"].as_array().map_or(0, Vec::len);
    json!({
        "vehicle": fixture["vehicle"],
        "dofs": fixture["dofs"],
        "demands": [vec![0.1; dofs], vec![-0.05; dofs]],
    })
}

/// What a case may be answered with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    /// A result or a problem document.
    ResultOrProblem,
    /// A problem document: the body is refused.
    Refusal,
}

/// Posts `body` to `path` and checks the answer; the error says what broke.
fn check(path: &str, content_type: &str, body: Vec<u8>) -> Result<(), String> {
    check_as(path, content_type, body, Expect::ResultOrProblem)
}

/// Posts `body` to `path` and checks the answer against `expect`.
fn check_as(path: &str, content_type: &str, body: Vec<u8>, expect: Expect) -> Result<(), String> {
    let Fuzzed { runtime, server } = fuzzed();
    let url = server.url(path);
    let (status, content_type_back, bytes) = runtime.block_on(async {
        let response = server
            .client
            .post(url)
            .header("content-type", content_type)
            .body(body.clone())
            .send()
            .await
            .map_err(|error| format!("request failed: {error}"))?;
        let status = response.status();
        let content_type = response
            .headers()
            .get("content-type")
            .and_then(|value| value.to_str().ok())
            .unwrap_or("")
            .to_string();
        let bytes = response
            .bytes()
            .await
            .map_err(|error| format!("body failed: {error}"))?;
        Ok::<_, String>((status, content_type, bytes))
    })?;
    let shown = || {
        format!(
            "{path} {status}\nrequest: {}\nanswer: {}",
            String::from_utf8_lossy(&body[..body.len().min(600)]),
            String::from_utf8_lossy(&bytes[..bytes.len().min(600)])
        )
    };
    if status.is_server_error() {
        return Err(format!("a server error: {}", shown()));
    }
    if expect == Expect::Refusal && !status.is_client_error() {
        return Err(format!("not refused: {}", shown()));
    }
    let document: Value = serde_json::from_slice(&bytes)
        .map_err(|error| format!("the answer is not JSON ({error}): {}", shown()))?;
    if status.is_success() {
        let ok = if path == "/v1/mixing" {
            document["matrix"].is_array() && document["cache_key"].is_string()
        } else {
            document.is_object()
        };
        return if ok {
            Ok(())
        } else {
            Err(format!("a 2xx without a result: {}", shown()))
        };
    }
    if content_type_back != "application/problem+json" {
        return Err(format!("content type {content_type_back}: {}", shown()));
    }
    let members = document["type"].is_string()
        && document["title"].is_string()
        && document["detail"].is_string()
        && document["status"] == status.as_u16()
        && document["errors"].is_array();
    if !members {
        return Err(format!("not a problem document: {}", shown()));
    }
    if document["type"] == "urn:mixlogic:problem:invalid-request" {
        let errors = document["errors"].as_array().map_or(&[][..], Vec::as_slice);
        let located = !errors.is_empty()
            && errors.iter().all(|error| {
                error["message"].is_string()
                    && error["pointer"]
                        .as_str()
                        .is_some_and(|p| p.is_empty() || p.starts_with('/'))
            });
        if !located {
            return Err(format!("an input fault without pointers: {}", shown()));
        }
    }
    Ok(())
}

/// Both endpoints get `body`, to be answered as `expect` says.
fn check_both(body: &[u8], expect: Expect) -> Result<(), TestCaseError> {
    for path in ["/v1/mixing", "/v1/saturation"] {
        check_as(path, "application/json", body.to_vec(), expect).map_err(TestCaseError::fail)?;
    }
    Ok(())
}

fn arbitrary_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        prop_oneof![
            any::<f64>(),
            -1e6..1e6f64,
            Just(0.0),
            Just(-0.0),
            Just(1e308),
            Just(5e-324)
        ]
        .prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
        "[a-z_]{0,12}".prop_map(Value::from),
        prop_oneof![
            Just("roll"),
            Just("pitch"),
            Just("yaw"),
            Just("ax"),
            Just("ay"),
            Just("az"),
            Just("double"),
            Just("single")
        ]
        .prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 48, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::btree_map(
                prop_oneof![
                    "[a-z_]{1,10}".boxed(),
                    prop::sample::select(vec![
                        "name", "title", "dofs", "vehicle", "options", "demands", "mass", "cg",
                        "inertia", "engines", "surfaces", "aero", "thrust", "position", "gimbal",
                        "throttle", "kind",
                    ])
                    .prop_map(str::to_string)
                    .boxed(),
                ],
                inner,
                0..6
            )
            .prop_map(|map| Value::Object(map.into_iter().collect())),
        ]
    })
}

/// Every JSON pointer into `value`, the root included.
fn pointers(value: &Value, at: String, into: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (key, item) in map {
                pointers(
                    item,
                    format!("{at}/{}", key.replace('~', "~0").replace('/', "~1")),
                    into,
                );
            }
        }
        Value::Array(items) => {
            for (index, item) in items.iter().enumerate() {
                pointers(item, format!("{at}/{index}"), into);
            }
        }
        _ => {}
    }
    into.push(at);
}

/// One change to a JSON document.
#[derive(Debug, Clone)]
enum Mutation {
    /// The value at the pointer becomes another.
    Replace(prop::sample::Index, Value),
    /// The member or item at the pointer goes.
    Remove(prop::sample::Index),
    /// An object gets an unknown member, or an array another item.
    Add(prop::sample::Index, Value),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<prop::sample::Index>(), arbitrary_json()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        any::<prop::sample::Index>().prop_map(Mutation::Remove),
        (any::<prop::sample::Index>(), arbitrary_json()).prop_map(|(i, v)| Mutation::Add(i, v)),
    ]
}

fn mutate(document: &mut Value, mutation: &Mutation) {
    let mut all = Vec::new();
    pointers(document, String::new(), &mut all);
    let pick = |index: &prop::sample::Index| all[index.index(all.len())].clone();
    match mutation {
        Mutation::Replace(index, value) => {
            if let Some(slot) = document.pointer_mut(&pick(index)) {
                *slot = value.clone();
            }
        }
        Mutation::Remove(index) => {
            let pointer = pick(index);
            if let Some((parent, last)) = pointer.rsplit_once('/') {
                match document.pointer_mut(parent) {
                    Some(Value::Object(map)) => {
                        map.remove(&last.replace("~1", "/").replace("~0", "~"));
                    }
                    Some(Value::Array(items)) => {
                        if let Ok(i) = last.parse::<usize>()
                            && i < items.len()
                        {
                            items.remove(i);
                        }
                    }
                    _ => {}
                }
            }
        }
        Mutation::Add(index, value) => match document.pointer_mut(&pick(index)) {
            Some(Value::Object(map)) => {
                map.insert("fuzz_unknown".to_string(), value.clone());
            }
            Some(Value::Array(items)) => items.push(value.clone()),
            _ => {}
        },
    }
}

/// A fixture (as a mixing request, or made into a saturation request) with 1 to 4 changes.
fn mutated_fixture() -> impl Strategy<Value = (bool, Value)> {
    (
        0..fixtures().len(),
        any::<bool>(),
        prop::collection::vec(mutation(), 1..4),
    )
        .prop_map(|(index, saturation, mutations)| {
            let mut document = if saturation {
                saturation_of(&fixtures()[index])
            } else {
                fixtures()[index].clone()
            };
            for mutation in &mutations {
                mutate(&mut document, mutation);
            }
            (saturation, document)
        })
}

/// The bytes of a fixture with bytes changed, inserted or cut.
fn mutated_bytes() -> impl Strategy<Value = Vec<u8>> {
    (
        0..fixtures().len(),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0..3u8), 1..6),
        prop::option::of(any::<prop::sample::Index>()),
    )
        .prop_map(|(index, edits, cut)| {
            let mut bytes = serde_json::to_vec(&fixtures()[index]).expect("JSON");
            for (at, byte, kind) in edits {
                let i = at.index(bytes.len());
                match kind {
                    0 => bytes[i] = byte,
                    1 => bytes.insert(i, byte),
                    _ => {
                        bytes.remove(i);
                    }
                }
            }
            if let Some(cut) = cut {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            bytes
        })
}

#[test]
fn the_fixtures_are_answered_with_results() {
    for fixture in fixtures() {
        let body = serde_json::to_vec(fixture).expect("JSON");
        check("/v1/mixing", "application/json", body).expect("a fixture computes");
        let saturation = serde_json::to_vec(&saturation_of(fixture)).expect("JSON");
        check("/v1/saturation", "application/json", saturation).expect("a fixture's check");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_fixtures_get_results_or_problems((saturation, document) in mutated_fixture()) {
        let body = serde_json::to_vec(&document).expect("JSON");
        let path = if saturation { "/v1/saturation" } else { "/v1/mixing" };
        check(path, "application/json", body).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_json_gets_problems(document in arbitrary_json()) {
        check_both(&serde_json::to_vec(&document).expect("JSON"), Expect::Refusal)?;
    }

    /// Bytes that are no request are refused with a 4xx problem document, never answered
    /// with a result or a 5xx.
    #[test]
    fn arbitrary_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check_both(&bytes, Expect::Refusal)?;
    }

    #[test]
    fn mutated_fixture_bytes_get_results_or_problems(bytes in mutated_bytes()) {
        check_both(&bytes, Expect::ResultOrProblem)?;
    }

    #[test]
    fn any_content_type_gets_a_result_or_a_problem(
        content_type in prop_oneof![
            Just("application/json; charset=utf-8".to_string()),
            Just("application/problem+json".to_string()),
            Just("text/plain".to_string()),
            Just(String::new()),
            "[ -~]{0,40}",
        ],
        index in 0..9usize,
    ) {
        let fixture = &fixtures()[index % fixtures().len()];
        let body = serde_json::to_vec(fixture).expect("JSON");
        check("/v1/mixing", &content_type, body).map_err(TestCaseError::fail)?;
    }
}

/// Found by schemathesis: serde's derived structs also took an array of their fields in
/// order, so `"options": [null, null]` was served as if it were `{}`.
#[test]
fn an_array_is_no_object() {
    let base = &fixtures()[0];
    let cases = [
        ("/options", json!([null, null])),
        ("/vehicle/inertia", json!([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])),
    ];
    for (pointer, value) in cases {
        let mut document = base.clone();
        *document
            .pointer_mut(pointer.rsplit_once('/').expect("parent").0)
            .and_then(Value::as_object_mut)
            .expect("object")
            .entry(pointer.rsplit('/').next().expect("name"))
            .or_insert(Value::Null) = value;
        let Fuzzed { runtime, server } = fuzzed();
        let (status, body) = runtime.block_on(async {
            let response = server
                .client
                .post(server.url("/v1/mixing"))
                .header("content-type", "application/json")
                .body(serde_json::to_vec(&document).expect("JSON"))
                .send()
                .await
                .expect("sent");
            (response.status(), response.text().await.expect("body"))
        });
        assert_eq!(status.as_u16(), 422, "{pointer}: {body}");
        let body: Value = serde_json::from_str(&body).expect("JSON");
        assert_eq!(body["errors"][0]["pointer"], pointer, "{body}");
    }
    let whole = serde_json::to_vec(&json!([null, null, ["roll"]])).expect("JSON");
    check("/v1/mixing", "application/json", whole).expect("a problem document");
}
