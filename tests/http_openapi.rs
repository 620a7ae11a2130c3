//! The committed OpenAPI spec, `openapi/openapi.json`, is what the code generates.
//!
//! After changing a route or a documented type, regenerate it with
//! `cargo run -- openapi > openapi/openapi.json` or
//! `MIXLOGIC_UPDATE_OPENAPI=1 cargo test --test http_openapi`.

use serde_json::Value;
use std::path::PathBuf;

fn committed_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("openapi")
        .join("openapi.json")
}

#[test]
fn the_committed_spec_matches_the_code() {
    let generated = mixlogic::http::openapi_json().expect("the spec serializes");
    let path = committed_path();
    if std::env::var_os("MIXLOGIC_UPDATE_OPENAPI").is_some() {
        std::fs::write(&path, &generated).expect("openapi/openapi.json is writable");
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "openapi/openapi.json differs from the code's spec; regenerate it with \
         `cargo run -- openapi > openapi/openapi.json` \
         (or MIXLOGIC_UPDATE_OPENAPI=1 cargo test --test http_openapi) and review the diff"
    );
}

/// Every property of every schema says what it means.
#[test]
fn every_schema_field_is_documented() {
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let schemas = spec["components"]["schemas"].as_object().expect("schemas");
    let mut undocumented = Vec::new();
    for (name, schema) in schemas {
        let mut parts = vec![schema];
        if let Some(all_of) = schema["allOf"].as_array() {
            parts.extend(all_of);
        }
        for part in parts {
            if let Some(properties) = part["properties"].as_object() {
                for (field, property) in properties {
                    // An optional reference carries its description on the reference.
                    let described = property["description"].is_string()
                        || property["oneOf"].as_array().is_some_and(|choices| {
                            choices
                                .iter()
                                .any(|choice| choice["description"].is_string())
                        });
                    if !described {
                        undocumented.push(format!("{name}.{field}"));
                    }
                }
            }
        }
    }
    assert!(undocumented.is_empty(), "undocumented: {undocumented:?}");
}

#[test]
fn the_mixing_request_carries_the_shipped_examples() {
    let spec = mixlogic::http::openapi();
    let spec = serde_json::to_value(spec).expect("JSON");
    let examples = spec["paths"]["/v1/mixing"]["post"]["requestBody"]["content"]["application/json"]
        ["examples"]
        .as_object()
        .expect("examples");
    assert!(examples.contains_key("multi_boost_6dof"));
    assert_eq!(
        examples.len(),
        mixlogic::http::examples::REQUEST_EXAMPLES.len()
    );
    let fixtures = std::fs::read_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures"))
        .expect("fixtures/")
        .filter(|entry| {
            entry
                .as_ref()
                .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".request.json"))
        })
        .count();
    assert_eq!(
        examples.len(),
        fixtures,
        "every shipped example is a request example"
    );
}

/// The limits the service enforces are the spec's `maxItems`, and `fields` is a documented
/// parameter wherever it is read.
#[test]
fn the_limits_and_fields_are_in_the_spec() {
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let schemas = &spec["components"]["schemas"];
    let points = mixlogic::wire::batch::MAX_BATCH_POINTS as u64;
    for list in ["points", "vehicles", "times"] {
        assert_eq!(
            schemas["BatchRequest"]["properties"][list]["maxItems"].as_u64(),
            Some(points),
            "{list}"
        );
    }
    let effectors = mixlogic_core::tolerances::MAX_EFFECTORS as u64;
    for list in ["engines", "surfaces"] {
        assert_eq!(
            schemas["VehicleDocument"]["properties"][list]["maxItems"].as_u64(),
            Some(effectors),
            "{list}"
        );
    }
    for (path, method) in [
        ("/v1/mixing", "post"),
        ("/v1/mixing/{cache_key}", "get"),
        ("/v1/mixing/batch", "post"),
    ] {
        let parameters = spec["paths"][path][method]["parameters"]
            .as_array()
            .expect("parameters");
        for name in ["format", "fields"] {
            assert!(
                parameters
                    .iter()
                    .any(|p| p["name"] == name && p["in"] == "query"),
                "{method} {path}: {name}"
            );
        }
    }
}
