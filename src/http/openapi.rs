//! The OpenAPI spec: what utoipa derives from the router's handlers and documents, refined
//! in one pass where utoipa cannot say it (`const`, discriminators, links, the bounds of
//! the rules) or where a statement holds for every operation (problem documents per status,
//! `X-Request-Id`, `Retry-After`, 405).

use crate::wire::response::fields::{Fields, PointMember, ResultMember};
use crate::wire::response::problem::{ProblemBody, ProblemKind, problem_schema};
use serde_json::{Map, Value, json};

/// The `$ref` of the component schema `name`.
fn reference(name: &str) -> Value {
    json!({"$ref": format!("#/components/schemas/{name}")})
}

/// The refined spec of `derived`.
pub fn refine(derived: utoipa::openapi::OpenApi) -> Value {
    let mut spec = serde_json::to_value(derived).unwrap_or_default();
    problems(&mut spec);
    batch_lines(&mut spec);
    selectable_members(&mut spec["components"]["schemas"]);
    for (path, method, operation) in operations(&mut spec) {
        plain_header_parameters(operation);
        fields_pattern(&path, operation);
        limit_responses(&path, operation);
        common_responses(method, operation);
        links(operation);
    }
    crate::wire::rules::state_rules(&mut spec["components"]["schemas"]);
    spec
}

/// A result answered with `?fields=` carries only the members it names and `cache_key`, so
/// in the schema of a result only `cache_key` is required, as only `t` is in a batch point's
/// (`PointDocument`). Without `fields` every member is there.
fn selectable_members(schemas: &mut Value) {
    if let Some(document) = schemas["MixingDocument"].as_object_mut() {
        document.remove("required");
    }
    if let Some(parts) = schemas["MixingResponse"]["allOf"].as_array_mut() {
        for part in parts {
            if part.get("required").is_some() {
                part["required"] = json!(["cache_key"]);
            }
        }
    }
}

/// Every operation of `spec` with its path and method.
fn operations(spec: &mut Value) -> Vec<(String, String, &mut Value)> {
    let mut found = Vec::new();
    if let Some(paths) = spec["paths"].as_object_mut() {
        for (path, item) in paths.iter_mut() {
            if let Some(item) = item.as_object_mut() {
                for (method, operation) in item.iter_mut() {
                    found.push((path.clone(), method.clone(), operation));
                }
            }
        }
    }
    found
}

/// One schema per problem kind (`type`, `title` and `status` constant), and every problem
/// response's schema the kinds of its status, told apart by the `type` discriminator.
fn problems(spec: &mut Value) {
    let schemas = spec["components"]["schemas"].take();
    let mut schemas = match schemas {
        Value::Object(schemas) => schemas,
        _ => Map::new(),
    };
    for kind in ProblemKind::ALL {
        schemas.insert(kind.schema_name().to_string(), kind.schema(&schemas));
    }
    let mut point_problem = problem_schema(&ProblemBody::POINT_PROBLEMS);
    point_problem["description"] = json!(
        "The problem of a batch point: `invalid-request` (the faults in `errors`), \
         `rank-deficient` (the rank diagnostics) or `internal` (a bug, logged), told apart \
         by `type`."
    );
    schemas.insert("ProblemBody".to_string(), point_problem);
    // Their members are in every kind's schema; no operation refers to them.
    schemas.remove("ProblemDocument");
    schemas.remove("RankDeficiencyDocument");
    spec["components"]["schemas"] = Value::Object(schemas);
    for (_, _, operation) in operations(spec) {
        let Some(responses) = operation["responses"].as_object_mut() else {
            continue;
        };
        for (status, response) in responses.iter_mut() {
            let kinds: Vec<ProblemKind> = status
                .parse()
                .map(|status| ProblemKind::of_status(status).collect())
                .unwrap_or_default();
            if let Some(content) = response
                .get_mut("content")
                .and_then(|content| content.get_mut("application/problem+json"))
                && !kinds.is_empty()
            {
                content["schema"] = problem_schema(&kinds);
            }
        }
    }
}

/// The schema of the last line of `POST /v1/mixing/batch/ndjson`.
fn batch_lines(spec: &mut Value) {
    spec["components"]["schemas"]["BatchSummaryLine"] = json!({
        "type": "object",
        "description": "The last line of a batch streamed as NDJSON (every line before it is a \
                        `PointDocument`).",
        "properties": {"summary": {
            "allOf": [reference("BatchSummaryDocument")],
            "description": "Figures over the whole batch.",
        }},
        "required": ["summary"],
    });
}

/// A header parameter's schema is its type alone: an absent header is no `null`, and
/// clients that send `null` for an absent optional header fail.
fn plain_header_parameters(operation: &mut Value) {
    let Some(parameters) = operation
        .get_mut("parameters")
        .and_then(Value::as_array_mut)
    else {
        return;
    };
    for parameter in parameters {
        if let Some(types) = parameter["schema"]["type"].as_array() {
            let kept: Vec<Value> = types.iter().filter(|t| *t != "null").cloned().collect();
            if let [single] = kept.as_slice() {
                parameter["schema"]["type"] = single.clone();
            }
        }
    }
}

/// The `fields` parameter's pattern lists the members its operation knows, so that every
/// list the spec admits is one the service accepts.
fn fields_pattern(path: &str, operation: &mut Value) {
    let pattern = if path.starts_with("/v1/mixing/batch") {
        Fields::<PointMember>::pattern()
    } else {
        Fields::<ResultMember>::pattern()
    };
    let parameters = operation
        .get_mut("parameters")
        .and_then(Value::as_array_mut);
    for parameter in parameters.into_iter().flatten() {
        if parameter["name"] == "fields" && parameter["in"] == "query" {
            parameter["schema"]["pattern"] = json!(pattern);
        }
    }
}

/// The refusals of the limits layered on every `/v1/` route: the request timeout (408) and
/// the load shedding (503); and, for an operation with a body, its size limit (413) and its
/// media type and content coding (415). The probes and metrics are outside these limits.
fn limit_responses(path: &str, operation: &mut Value) {
    if !path.starts_with("/v1/") {
        return;
    }
    let limit = if path.starts_with("/v1/mixing/batch") {
        "batch body limit"
    } else {
        "body limit"
    };
    let mut refusals = vec![
        (408, "The request timed out.".to_string()),
        (
            503,
            "Overloaded; retry after `Retry-After` seconds.".to_string(),
        ),
    ];
    if operation.get("requestBody").is_some() {
        refusals.push((
            413,
            format!("The body, as sent or decompressed, exceeds the {limit}."),
        ));
        refusals.push((
            415,
            "The body is not declared `application/json`, or its content coding is neither \
             gzip nor identity."
                .to_string(),
        ));
    }
    let Some(responses) = operation["responses"].as_object_mut() else {
        return;
    };
    for (status, description) in refusals {
        let kinds: Vec<ProblemKind> = ProblemKind::of_status(status).collect();
        responses.insert(
            status.to_string(),
            json!({
                "description": description,
                "content": {"application/problem+json": {"schema": problem_schema(&kinds)}},
            }),
        );
    }
}

/// What every answer carries (`X-Request-Id`), what every 503 carries (`Retry-After`), and
/// the 405 every path answers for the methods it has no operation for.
fn common_responses(method: String, operation: &mut Value) {
    let Some(responses) = operation["responses"].as_object_mut() else {
        return;
    };
    responses.insert(
        "405".to_string(),
        json!({
            "description": format!(
                "Not `{}`: the path does not answer that method; `Allow` lists those it does.",
                method.to_uppercase()
            ),
            "headers": {"Allow": {
                "description": "The methods the path answers.",
                "schema": {"type": "string"},
            }},
            "content": {"application/problem+json": {
                "schema": problem_schema(&[ProblemKind::MethodNotAllowed]),
            }},
        }),
    );
    for (status, response) in responses.iter_mut() {
        let headers = &mut response["headers"];
        if !headers.is_object() {
            *headers = json!({});
        }
        headers["X-Request-Id"] = json!({
            "description": "The request's id (the client's own `X-Request-Id`, or a new \
                            UUID), also in the service's logs.",
            "schema": {"type": "string"},
        });
        let tagged = headers.get("ETag").is_some();
        let mut header = |name: &str, description: &str, schema: Value| {
            headers[name] = json!({"description": description, "schema": schema});
        };
        match status.as_str() {
            "503" => header(
                "Retry-After",
                "Seconds to wait before trying again.",
                json!({"type": "integer", "minimum": 0}),
            ),
            "413" => header(
                "Connection",
                "`close`: the rest of the body is not read, so the connection ends.",
                json!({"type": "string", "const": "close"}),
            ),
            "415" => header(
                "Accept-Encoding",
                "The content codings a request body may have.",
                json!({"type": "string"}),
            ),
            _ => {}
        }
        if tagged {
            header(
                "Vary",
                "`accept, accept-encoding`: the representation follows both.",
                json!({"type": "string"}),
            );
        }
    }
}

/// A link from every JSON answer with a `cache_key` to `GET /v1/mixing/{cache_key}`.
fn links(operation: &mut Value) {
    let Some(response) = operation["responses"].get_mut("200") else {
        return;
    };
    let schema = response
        .pointer("/content/application~1json/schema/$ref")
        .cloned()
        .unwrap_or_default();
    let pointer = if schema == "#/components/schemas/MixingResponse" {
        "/cache_key"
    } else if schema == "#/components/schemas/BatchResponse" {
        "/results/0/cache_key"
    } else {
        return;
    };
    let mut links = Map::new();
    for (name, operation_id, what) in [
        ("GetMixing", "get_mixing", "the result document"),
        ("GetMixingCsv", "get_mixing_csv", "the CSV table"),
        (
            "GetMixingMatlab",
            "get_mixing_matlab",
            "the MATLAB assignment",
        ),
        ("GetMixingFlixan", "get_mixing_flixan", "the Flixan listing"),
    ] {
        links.insert(
            name.to_string(),
            json!({
                "operationId": operation_id,
                "parameters": {"cache_key": format!("$response.body#{pointer}")},
                "description": format!(
                    "Fetches {what} of {} again by its `cache_key`.",
                    if pointer == "/cache_key" { "this result" } else { "the first point" }
                ),
            }),
        );
    }
    response["links"] = Value::Object(links);
}
