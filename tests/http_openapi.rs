//! The committed OpenAPI spec, `openapi/openapi.json`, is what the code generates.
//!
//! After changing a route or a documented type, regenerate it with
//! `cargo run -- openapi > openapi/openapi.json` or
//! `MIXLOGIC_UPDATE_OPENAPI=1 cargo test --test integration http_openapi`.

use crate::common::{Server, fixture};
use serde_json::{Value, json};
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
         (or MIXLOGIC_UPDATE_OPENAPI=1 cargo test --test integration http_openapi) and review the diff"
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
                        || ["oneOf", "anyOf", "allOf"].iter().any(|combinator| {
                            property[*combinator].as_array().is_some_and(|choices| {
                                choices
                                    .iter()
                                    .any(|choice| choice["description"].is_string())
                            })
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

/// The shape of a property's schema, `null` alternatives left out: `object`, `array`,
/// `number`, ... or the name of the schema it refers to.
fn shape(property: &Value) -> String {
    if let Some(reference) = property["$ref"].as_str() {
        return reference.rsplit('/').next().unwrap_or("").to_string();
    }
    for combinator in ["oneOf", "anyOf", "allOf"] {
        if let Some(choices) = property[combinator].as_array() {
            let shapes: Vec<String> = choices
                .iter()
                .filter(|choice| choice["type"] != "null")
                .map(shape)
                .collect();
            return shapes.join("|");
        }
    }
    match &property["type"] {
        Value::Array(types) => types
            .iter()
            .filter(|kind| *kind != "null")
            .map(|kind| kind.as_str().unwrap_or("").to_string())
            .collect::<Vec<_>>()
            .join("|"),
        kind => kind.as_str().unwrap_or("").to_string(),
    }
}

/// The conventions of `docs/api.md`, walked over the spec: per-DOF scalars are objects keyed
/// by DOF name, weights are maps in requests and answers, a member name has one shape
/// everywhere, and every request schema refuses unknown members.
#[test]
fn the_spec_follows_the_conventions() {
    let faults = convention_faults();
    assert!(faults.is_empty(), "{faults:#?}");
}

/// What breaks the conventions.
fn convention_faults() -> Vec<String> {
    let spec = mixlogic::http::openapi();
    let schemas = spec["components"]["schemas"].as_object().expect("schemas");
    let dofs = ["roll", "pitch", "yaw", "ax", "ay", "az"];
    let mut faults = Vec::new();
    let mut shapes: std::collections::BTreeMap<&str, Vec<(String, String)>> = Default::default();
    for (name, schema) in schemas {
        let Some(properties) = schema["properties"].as_object() else {
            continue;
        };
        for (member, property) in properties {
            let at = format!("{name}.{member}");
            let described = property["description"].as_str().unwrap_or("");
            let per_dof = described.starts_with("Per DOF")
                || [
                    "max_demand",
                    "dof_weights",
                    "least_authority",
                    "limiting_effector",
                ]
                .contains(&member.as_str());
            // An object, or an object or null.
            let object = property["type"] == "object"
                || property["type"]
                    .as_array()
                    .is_some_and(|types| types.contains(&json!("object")));
            let keyed_by_dof = object
                && property["properties"]
                    .as_object()
                    .is_some_and(|keys| keys.keys().all(|key| dofs.contains(&key.as_str())))
                || property["propertyNames"]["enum"]
                    .as_array()
                    .is_some_and(|keys| {
                        keys.iter()
                            .all(|key| dofs.contains(&key.as_str().unwrap_or("")))
                    });
            let scalar = shape(property) == "number" || shape(property) == "integer";
            if per_dof && !scalar && !keyed_by_dof && !described.contains("in the order of `dofs`")
            {
                faults.push(format!(
                    "{at}: a per-DOF value is an object keyed by DOF name"
                ));
            }
            if member == "effector_weights" && property["type"] != "object" {
                faults.push(format!("{at}: effector weights are a map by effector name"));
            }
            shapes
                .entry(member.as_str())
                .or_default()
                .push((at.clone(), shape(property)));
        }
    }
    // The concepts the API names in several documents: each name one shape.
    let concepts = [
        "attainable",
        "max_demand",
        "max_demand_ratio",
        "effector_weights",
        "dof_weights",
        "least_authority",
        "limiting_effector",
        "limiting_output",
        "unreachable",
        "cache_key",
        "dofs",
    ];
    for (member, seen) in shapes
        .iter()
        .filter(|(member, _)| concepts.contains(member))
    {
        let mut kinds: Vec<&str> = seen.iter().map(|(_, shape)| shape.as_str()).collect();
        kinds.sort_unstable();
        kinds.dedup();
        // A per-DOF object of a scalar and that scalar inside one DOF's document are one
        // concept at two levels (`max_demand` of the diagnostics and of a least authority).
        let levels = kinds.len() == 2 && kinds.iter().any(|k| k.is_empty() || *k == "object");
        if kinds.len() > 1 && !levels {
            faults.push(format!("`{member}` has several shapes: {seen:?}"));
        }
    }
    let mut requests: Vec<String> = Vec::new();
    for item in spec["paths"].as_object().expect("paths").values() {
        for operation in item.as_object().expect("path item").values() {
            if let Some(reference) =
                operation["requestBody"]["content"]["application/json"]["schema"]["$ref"].as_str()
            {
                requests.push(reference.rsplit('/').next().unwrap_or("").to_string());
            }
        }
    }
    // Every object schema reachable from a request body refuses unknown members.
    let mut seen = std::collections::BTreeSet::new();
    while let Some(name) = requests.pop() {
        if !seen.insert(name.clone()) {
            continue;
        }
        let schema = &schemas[&name];
        let text = schema.to_string();
        for reference in text.split("#/components/schemas/").skip(1) {
            requests.push(reference.split('"').next().unwrap_or("").to_string());
        }
        let variants = schema["oneOf"]
            .as_array()
            .cloned()
            .unwrap_or_else(|| vec![schema.clone()]);
        for variant in variants {
            if variant["type"] == "object" && variant["additionalProperties"] != false {
                faults.push(format!("{name}: a request object refuses unknown members"));
            }
        }
    }
    faults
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
        ("/v1/mixing/batch/ndjson", "post"),
    ] {
        let parameters = spec["paths"][path][method]["parameters"]
            .as_array()
            .expect("parameters");
        assert!(
            parameters
                .iter()
                .any(|p| p["name"] == "fields" && p["in"] == "query"),
            "{method} {path}: fields"
        );
    }
}

/// The properties `name`'s schema requires, through its `allOf` parts and their `$ref`s.
fn required_properties(schemas: &Value, name: &str) -> Vec<String> {
    let schema = &schemas[name];
    let mut required: Vec<String> = schema["required"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| p.as_str().map(str::to_string))
        .collect();
    for part in schema["allOf"].as_array().into_iter().flatten() {
        match part["$ref"].as_str() {
            Some(reference) => required.extend(required_properties(
                schemas,
                reference.trim_start_matches("#/components/schemas/"),
            )),
            None => required.extend(
                part["required"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(|p| p.as_str().map(str::to_string)),
            ),
        }
    }
    required
}

/// A `?fields=` answer has every member the spec requires of its schema, so that a client
/// generated from the spec reads a selection as the type the operation declares.
#[tokio::test]
async fn a_selection_has_every_member_the_spec_requires() {
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let schemas = &spec["components"]["schemas"];
    let result = required_properties(schemas, "MixingResponse");
    let point = required_properties(schemas, "PointDocument");
    assert!(result.contains(&"cache_key".to_string()), "{result:?}");
    let server = Server::default().await;
    let request = fixture("multi_boost_6dof");
    for fields in ["matrix", "cached", "diagnostics,warnings"] {
        let answer = server
            .post_json(&format!("/v1/mixing?fields={fields}"), request.to_string())
            .await;
        assert_eq!(answer.status(), 200, "{fields}");
        let answer: Value =
            serde_json::from_slice(&answer.bytes().await.expect("body")).expect("JSON");
        for name in &result {
            assert!(answer.get(name).is_some(), "?fields={fields} lacks {name}");
        }
        let batch = json!({
            "dofs": request["dofs"],
            "vehicle": request["vehicle"],
            "points": [{"t": 0.0}, {"t": 1.0, "patch": {"mass": 1.0e9}}],
        });
        let answer = server
            .post_json(
                &format!("/v1/mixing/batch?fields={fields}"),
                batch.to_string(),
            )
            .await;
        assert_eq!(answer.status(), 200, "{fields}");
        let answer: Value =
            serde_json::from_slice(&answer.bytes().await.expect("body")).expect("JSON");
        for one in answer["results"].as_array().expect("results") {
            for name in &point {
                assert!(
                    one.get(name).is_some(),
                    "batch ?fields={fields} lacks {name}"
                );
            }
        }
    }
}

/// The members the `fields` parameter's pattern admits, read from it: `^(a|b)(,(a|b))*$`.
fn admitted_members(spec: &Value, path: &str) -> Vec<String> {
    let parameters = spec["paths"][path]["post"]["parameters"]
        .as_array()
        .expect("parameters");
    let pattern = parameters
        .iter()
        .find(|p| p["name"] == "fields")
        .and_then(|p| p["schema"]["pattern"].as_str())
        .expect("a pattern");
    let alternatives = pattern
        .strip_prefix("^(")
        .and_then(|rest| rest.split_once(")(,("))
        .map(|(names, _)| names)
        .unwrap_or_else(|| panic!("{pattern} lists no members"));
    alternatives.split('|').map(str::to_string).collect()
}

/// Every member name the spec's `fields` pattern admits is one the service accepts: a
/// schema-valid selection is never refused.
#[tokio::test]
async fn every_member_the_spec_admits_is_accepted() {
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let server = Server::default().await;
    let request = fixture("multi_boost_6dof");
    let batch = json!({
        "dofs": request["dofs"],
        "vehicle": request["vehicle"],
        "points": [{"t": 0.0}],
    });
    for (path, body) in [("/v1/mixing", &request), ("/v1/mixing/batch", &batch)] {
        let members = admitted_members(&spec, path);
        assert!(members.len() >= 8, "{path}: {members:?}");
        for member in members {
            let answer = server
                .post_json(&format!("{path}?fields={member}"), body.to_string())
                .await;
            assert_eq!(answer.status(), 200, "{path}?fields={member}");
        }
    }
}

/// No member of the spec is `null`: OpenAPI gives none of its members a null value, and a
/// refinement that indexes a missing member would leave one behind.
#[test]
fn the_spec_has_no_null_member() {
    fn nulls(value: &Value, at: String, found: &mut Vec<String>) {
        match value {
            Value::Null => found.push(at),
            Value::Object(members) => {
                for (name, member) in members {
                    nulls(member, format!("{at}/{name}"), found);
                }
            }
            Value::Array(items) => {
                for (index, item) in items.iter().enumerate() {
                    nulls(item, format!("{at}/{index}"), found);
                }
            }
            _ => {}
        }
    }
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let mut found = Vec::new();
    nulls(&spec, String::new(), &mut found);
    assert!(found.is_empty(), "null members: {found:?}");
}

/// A batch point's patch is a patch of what the batch states: of its matrix (members of
/// `EffectivenessDocument`, none required) when it states `effectiveness`, of its vehicle
/// otherwise; the point's own schema admits either.
#[test]
fn a_batch_point_patches_what_the_batch_states() {
    let spec: Value =
        serde_json::from_str(&mixlogic::http::openapi_json().expect("the spec serializes"))
            .expect("JSON");
    let schemas = &spec["components"]["schemas"];
    let members = |name: &str| -> Vec<String> {
        let mut members: Vec<String> = schemas[name]["properties"]
            .as_object()
            .unwrap_or_else(|| panic!("{name} has properties"))
            .keys()
            .cloned()
            .collect();
        members.sort();
        members
    };
    assert_eq!(
        members("EffectivenessPatch"),
        members("EffectivenessDocument")
    );
    assert!(schemas["EffectivenessPatch"].get("required").is_none());
    let referenced = |schema: &Value| -> Vec<String> {
        schema["anyOf"]
            .as_array()
            .expect("anyOf")
            .iter()
            .map(|s| s["$ref"].as_str().expect("a $ref").to_string())
            .collect()
    };
    assert_eq!(
        referenced(&schemas["BatchPoint"]["properties"]["patch"]),
        [
            "#/components/schemas/VehiclePatch",
            "#/components/schemas/EffectivenessPatch"
        ]
    );
    let conditional = schemas["BatchRequest"]["then"]["allOf"]
        .as_array()
        .expect("the rules of a batch of points")
        .iter()
        .find(|rule| rule["if"]["required"] == json!(["effectiveness"]))
        .expect("a rule on what the points patch");
    let patch_of = |branch: &str| {
        conditional[branch]["properties"]["points"]["items"]["properties"]["patch"]["$ref"].clone()
    };
    assert_eq!(patch_of("then"), "#/components/schemas/EffectivenessPatch");
    assert_eq!(patch_of("else"), "#/components/schemas/VehiclePatch");
}
