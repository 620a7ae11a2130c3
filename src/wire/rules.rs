//! The rules of the request documents as JSON Schema, stated in the spec from the same
//! constants the domain's checks use, so that the two cannot drift apart.
//!
//! utoipa derives the shapes of the documents; this adds what it cannot derive: ranges
//! (`minimum`, `exclusiveMinimum`, ...), list lengths, unique DOFs, non-blank names,
//! conditional requirements, the typed merge patch of a batch point, and a sentence naming
//! each rule that spans members and that JSON Schema cannot state.

use crate::wire::batch::MAX_BATCH_POINTS;
use mixlogic_core::allocation::tolerances::{
    MAX_WLS_ITERATIONS, WEIGHT_RANGE, WLS_GAMMA_AS_GIVEN_RANGE, WLS_GAMMA_RANGE,
};
use mixlogic_core::dof::Dof;
use mixlogic_core::tolerances::{
    MAX_ABS_INPUT, MAX_DEFLECTION_DEG, MAX_DOMINANT_GAIN_FRACTION, MAX_EFFECTORS,
    MAX_MOUNTING_ANGLE_DEG, MAX_RANK_TOLERANCE, MAX_THROTTLE_FRACTION, MIN_CONDITION_WARNING,
    MIN_POSITIVE_INPUT, MIN_THROTTLE_FRACTION,
};
use serde_json::{Value, json};

/// Any input number: finite and within [`MAX_ABS_INPUT`].
fn magnitude() -> Value {
    json!({"minimum": -MAX_ABS_INPUT, "maximum": MAX_ABS_INPUT})
}

/// A positive number: at least [`MIN_POSITIVE_INPUT`] and within [`MAX_ABS_INPUT`].
fn positive() -> Value {
    json!({"minimum": MIN_POSITIVE_INPUT, "maximum": MAX_ABS_INPUT})
}

/// A number >= 0 and within [`MAX_ABS_INPUT`].
fn non_negative() -> Value {
    json!({"minimum": 0.0, "maximum": MAX_ABS_INPUT})
}

/// A deflection limit in (0, [`MAX_DEFLECTION_DEG`]).
fn deflection_limit() -> Value {
    json!({"exclusiveMinimum": 0.0, "exclusiveMaximum": MAX_DEFLECTION_DEG})
}

/// An effector's name: at least one character that is not white space, and no control
/// character (names are written into the text formats).
fn name() -> Value {
    json!({"minLength": 1, "pattern": "^[^\\x00-\\x1F\\x7F-\\x9F]*[^\\s\\x00-\\x1F\\x7F-\\x9F][^\\x00-\\x1F\\x7F-\\x9F]*$"})
}

/// A title or unit: no control character, as [`name`].
fn plain_text() -> Value {
    json!({"pattern": "^[^\\x00-\\x1F\\x7F-\\x9F]*$"})
}

/// A weight in [`WEIGHT_RANGE`].
fn weights() -> Value {
    json!({"additionalProperties": {"minimum": WEIGHT_RANGE.0, "maximum": WEIGHT_RANGE.1}})
}

/// The member `name` is given, and is no `null` but of `kind`.
fn present(name: &str, kind: &str) -> Value {
    json!({"required": [name], "properties": {name: {"type": kind}}})
}

/// Every point's patch is a `schema` (a component).
fn points_patch(schema: &str) -> Value {
    json!({"properties": {"points": {"items": {"properties": {
        "patch": {"$ref": format!("#/components/schemas/{schema}")},
    }}}}})
}

/// A list of DOFs: 1 to 6, none twice.
fn dofs() -> Value {
    json!({"minItems": 1, "maxItems": Dof::ALL.len(), "uniqueItems": true})
}

/// A list of demand vectors: each one value per listed DOF, each value an input number.
fn demands() -> Value {
    json!({"items": {"minItems": 1, "maxItems": Dof::ALL.len(), "items": magnitude()}})
}

/// Exactly one of a `vehicle` and an `effectiveness` matrix (a `null` one is absent).
fn vehicle_or_effectiveness() -> Value {
    json!({
        "if": present("vehicle", "object"),
        "then": {"not": present("effectiveness", "object")},
        "else": present("effectiveness", "object"),
    })
}

/// The rules: the component schema, the JSON pointer inside it, and the keywords added
/// there.
fn rules() -> Vec<(&'static str, String, Value)> {
    let mut rules = Vec::new();
    for request in [
        "MixingRequest",
        "SaturationRequest",
        "AllocateRequest",
        "FailureWhatIfRequest",
        "BatchRequest",
    ] {
        rules.push((request, "/properties/dofs".to_string(), dofs()));
    }
    for request in ["MixingRequest", "SaturationRequest", "AllocateRequest"] {
        rules.push((request, "/properties/demands".to_string(), demands()));
    }
    for request in [
        "MixingRequest",
        "SaturationRequest",
        "AllocateRequest",
        "FailureWhatIfRequest",
    ] {
        rules.push((request, "".to_string(), vehicle_or_effectiveness()));
    }
    rules.extend([
        ("VehicleDocument", "/properties/mass".to_string(), positive()),
        ("VehicleDocument", "/properties/cg/items".to_string(), magnitude()),
        (
            "VehicleDocument",
            "/properties/engines".to_string(),
            json!({"maxItems": MAX_EFFECTORS}),
        ),
        (
            "VehicleDocument",
            "/properties/surfaces".to_string(),
            json!({"maxItems": MAX_EFFECTORS}),
        ),
        // Aero data is required as soon as there is a surface.
        (
            "VehicleDocument",
            "".to_string(),
            json!({
                "if": {"required": ["surfaces"], "properties": {"surfaces": {"minItems": 1}}},
                "then": present("aero", "object"),
            }),
        ),
        ("InertiaDocument", "/properties/ixx".to_string(), positive()),
        ("InertiaDocument", "/properties/iyy".to_string(), positive()),
        ("InertiaDocument", "/properties/izz".to_string(), positive()),
        ("InertiaDocument", "/properties/ixy".to_string(), magnitude()),
        ("InertiaDocument", "/properties/ixz".to_string(), magnitude()),
        ("InertiaDocument", "/properties/iyz".to_string(), magnitude()),
        ("AeroDocument", "/properties/dynamic_pressure".to_string(), non_negative()),
        ("AeroDocument", "/properties/reference_area".to_string(), positive()),
        ("AeroDocument", "/properties/chord".to_string(), positive()),
        ("AeroDocument", "/properties/span".to_string(), positive()),
        (
            "AeroDocument",
            "/properties/moment_reference/items".to_string(),
            magnitude(),
        ),
        ("MixingRequest", "/properties/name".to_string(), plain_text()),
        ("MixingRequest", "/properties/title".to_string(), plain_text()),
        ("BatchRequest", "/properties/name".to_string(), plain_text()),
        ("BatchRequest", "/properties/title".to_string(), plain_text()),
        ("VehicleDocument", "/properties/title".to_string(), plain_text()),
        ("GivenOutputDocument", "/properties/unit".to_string(), plain_text()),
        ("EngineDocument", "/properties/name".to_string(), name()),
        ("EngineDocument", "/properties/thrust".to_string(), non_negative()),
        ("EngineDocument", "/properties/position/items".to_string(), magnitude()),
        (
            "EngineDocument",
            "/properties/elevation_deg".to_string(),
            json!({"minimum": -MAX_MOUNTING_ANGLE_DEG, "maximum": MAX_MOUNTING_ANGLE_DEG}),
        ),
        (
            "EngineDocument",
            "/properties/azimuth_deg".to_string(),
            json!({"minimum": -MAX_MOUNTING_ANGLE_DEG, "maximum": MAX_MOUNTING_ANGLE_DEG}),
        ),
        // A single gimbal's components may be negative (signs give the axis); a double
        // gimbal's are its limits, each > 0.
        (
            "GimbalDocument",
            "/properties/max_pitch_deg".to_string(),
            json!({"exclusiveMinimum": -MAX_DEFLECTION_DEG, "exclusiveMaximum": MAX_DEFLECTION_DEG}),
        ),
        (
            "GimbalDocument",
            "/properties/max_yaw_deg".to_string(),
            json!({"exclusiveMinimum": -MAX_DEFLECTION_DEG, "exclusiveMaximum": MAX_DEFLECTION_DEG}),
        ),
        (
            "GimbalDocument",
            "".to_string(),
            json!({
                "if": {"properties": {"kind": {"const": "double"}}},
                "then": {"properties": {
                    "max_pitch_deg": {"exclusiveMinimum": 0.0},
                    "max_yaw_deg": {"exclusiveMinimum": 0.0},
                }},
            }),
        ),
        (
            "ThrottleDocument",
            "/properties/max_fraction".to_string(),
            json!({"exclusiveMinimum": 0.0, "maximum": MAX_THROTTLE_FRACTION}),
        ),
        (
            "ThrottleDocument",
            "/properties/min_fraction".to_string(),
            json!({"minimum": MIN_THROTTLE_FRACTION, "maximum": 0.0}),
        ),
        (
            "SurfaceDocument",
            "/properties/min_deflection_deg".to_string(),
            json!({"exclusiveMinimum": -MAX_DEFLECTION_DEG, "maximum": 0.0}),
        ),
        (
            "EffectivenessDocument",
            "/properties/matrix".to_string(),
            json!({
                "minItems": 1,
                "maxItems": Dof::ALL.len(),
                "items": {"minItems": 1, "maxItems": MAX_EFFECTORS, "items": magnitude()},
            }),
        ),
        (
            "EffectivenessDocument",
            "/properties/outputs".to_string(),
            json!({"minItems": 1, "maxItems": MAX_EFFECTORS}),
        ),
        ("GivenOutputDocument", "/properties/name".to_string(), name()),
        (
            "GivenOutputDocument",
            "/properties/min".to_string(),
            json!({"minimum": -MAX_ABS_INPUT, "maximum": 0.0}),
        ),
        (
            "GivenOutputDocument",
            "/properties/max".to_string(),
            json!({"minimum": 0.0, "maximum": MAX_ABS_INPUT}),
        ),
        ("SurfaceDocument", "/properties/name".to_string(), name()),
        (
            "SurfaceDocument",
            "/properties/max_deflection_deg".to_string(),
            deflection_limit(),
        ),
    ]);
    for coefficient in ["cl", "cm", "cn", "ca", "cy", "cz"] {
        rules.push((
            "SurfaceDocument",
            format!("/properties/{coefficient}"),
            magnitude(),
        ));
    }
    for options in ["OptionsDocument", "AllocationOptionsDocument"] {
        rules.extend([
            (
                options,
                "/properties/rank_tolerance".to_string(),
                json!({"exclusiveMinimum": 0.0, "exclusiveMaximum": MAX_RANK_TOLERANCE}),
            ),
            (
                options,
                "/properties/condition_warning".to_string(),
                json!({"exclusiveMinimum": MIN_CONDITION_WARNING, "maximum": MAX_ABS_INPUT}),
            ),
            (
                options,
                "/properties/effector_weights".to_string(),
                weights(),
            ),
            (options, "/properties/dof_weights".to_string(), weights()),
        ]);
    }
    rules.extend([
        (
            "AllocationOptionsDocument",
            "/properties/wls_gamma".to_string(),
            json!({
                "minimum": WLS_GAMMA_AS_GIVEN_RANGE.0.min(WLS_GAMMA_RANGE.0),
                "maximum": WLS_GAMMA_AS_GIVEN_RANGE.1.max(WLS_GAMMA_RANGE.1),
            }),
        ),
        // The range of γ depends on how it is scaled.
        (
            "AllocationOptionsDocument",
            "".to_string(),
            json!({
                "if": {"not": {
                    "required": ["wls_gamma_scaling"],
                    "properties": {"wls_gamma_scaling": {"const": "as_given"}},
                }},
                "then": {"properties": {"wls_gamma": {
                    "minimum": WLS_GAMMA_RANGE.0,
                    "maximum": WLS_GAMMA_RANGE.1,
                }}},
            }),
        ),
        (
            "AllocateRequest",
            "/properties/u_preferred".to_string(),
            json!({"maxItems": MAX_EFFECTORS, "items": magnitude()}),
        ),
        (
            "AllocateRequest",
            "/properties/previous".to_string(),
            json!({"maxItems": MAX_EFFECTORS, "items": magnitude()}),
        ),
        (
            "AllocateRequest",
            "/properties/rate_limits".to_string(),
            json!({"maxItems": MAX_EFFECTORS, "items": positive()}),
        ),
        ("AllocateRequest", "/properties/dt".to_string(), positive()),
        // `previous`, `rate_limits` and `dt` come together; a setting the method does not
        // read is not given: the `wls_*` options beside any method but `wls`, `u_preferred`
        // with `pseudo_inverse` (the default), DOF weights with it or `direct`.
        (
            "AllocateRequest",
            "".to_string(),
            json!({"allOf": [
                {"if": present("previous", "array"),
                 "then": {"allOf": [present("rate_limits", "array"), present("dt", "number")]}},
                {"if": present("rate_limits", "array"),
                 "then": {"allOf": [present("previous", "array"), present("dt", "number")]}},
                {"if": present("dt", "number"),
                 "then": {"allOf": [present("previous", "array"), present("rate_limits", "array")]}},
                {"if": {"not": {"required": ["method"], "properties": {"method": {"const": "wls"}}}},
                 "then": {"properties": {"options": {"anyOf": [
                     {"type": "null"},
                     {"not": {"anyOf": [
                         present("wls_gamma", "number"),
                         present("wls_gamma_scaling", "string"),
                         present("wls_max_iterations", "number"),
                     ]}},
                 ]}}}},
                {"if": {"anyOf": [
                     {"not": {"required": ["method"]}},
                     {"properties": {"method": {"const": "pseudo_inverse"}}},
                 ]},
                 "then": {"not": present("u_preferred", "array")}},
                {"if": {"anyOf": [
                     {"not": {"required": ["method"]}},
                     {"properties": {"method": {"enum": ["pseudo_inverse", "direct"]}}},
                 ]},
                 "then": {"properties": {"options": {"anyOf": [
                     {"type": "null"},
                     {"properties": {"dof_weights": {"maxProperties": 0}}},
                 ]}}}},
            ]}),
        ),
        // A mixing matrix weighs no demand error.
        (
            "OptionsDocument",
            "/properties/dof_weights".to_string(),
            json!({"maxProperties": 0}),
        ),
        (
            "AllocationOptionsDocument",
            "/properties/wls_max_iterations".to_string(),
            json!({"minimum": 1, "maximum": MAX_WLS_ITERATIONS}),
        ),
        (
            "ContinuityDocument",
            "/properties/jump_relative_change".to_string(),
            positive(),
        ),
        (
            "ContinuityDocument",
            "/properties/dominant_gain_fraction".to_string(),
            json!({"exclusiveMinimum": 0.0, "maximum": MAX_DOMINANT_GAIN_FRACTION}),
        ),
        (
            "BatchRequest",
            "/properties/points".to_string(),
            json!({"maxItems": MAX_BATCH_POINTS}),
        ),
        (
            "BatchRequest",
            "/properties/vehicles".to_string(),
            json!({"maxItems": MAX_BATCH_POINTS}),
        ),
        (
            "BatchRequest",
            "/properties/times".to_string(),
            json!({"maxItems": MAX_BATCH_POINTS}),
        ),
        // Exactly one of `points` and `vehicles` (a `null` one is absent); patches need the
        // vehicle or the effectiveness matrix they patch and state their own times, full
        // vehicles take neither base and may have `times`.
        (
            "BatchRequest",
            "".to_string(),
            json!({
                "if": present("points", "array"),
                "then": {"allOf": [
                    vehicle_or_effectiveness(),
                    {"not": present("vehicles", "array")},
                    {"not": present("times", "array")},
                    // The points patch what the batch states: its matrix or its vehicle.
                    {
                        "if": present("effectiveness", "object"),
                        "then": points_patch("EffectivenessPatch"),
                        "else": points_patch("VehiclePatch"),
                    },
                ]},
                "else": {"allOf": [
                    present("vehicles", "array"),
                    {"not": present("vehicle", "object")},
                    {"not": present("effectiveness", "object")},
                ]},
            }),
        ),
        (
            "BatchPoint",
            "/properties/patch".to_string(),
            json!({"anyOf": [
                {"$ref": "#/components/schemas/VehiclePatch"},
                {"$ref": "#/components/schemas/EffectivenessPatch"},
            ]}),
        ),
    ]);
    for variant in ["/oneOf/0", "/oneOf/1"] {
        rules.push((
            "FailureDocument",
            variant.to_string(),
            json!({"additionalProperties": false}),
        ));
    }
    for position in ["pitch_deg", "yaw_deg", "deflection_deg", "fraction"] {
        rules.push((
            "FailureDocument",
            format!("/oneOf/1/properties/{position}"),
            magnitude(),
        ));
    }
    rules
}

/// The rules that span members, which JSON Schema cannot state: named in the schema's
/// description.
fn unstated() -> Vec<(&'static str, String)> {
    let demands = "Each `demands` vector has one value per listed DOF.";
    let weights = "`effector_weights` names effectors with commands; `dof_weights` names \
                   requested DOFs.";
    vec![
        ("MixingRequest", demands.to_string()),
        ("SaturationRequest", demands.to_string()),
        (
            "AllocateRequest",
            format!(
                "{demands} The effectors left after `failures` reach every listed DOF. \
                 `u_preferred`, `previous` and `rate_limits` have one value per output, \
                 `u_preferred` and `previous` each within its output's limits."
            ),
        ),
        (
            "EffectivenessDocument",
            "`matrix` has one row per listed DOF and one column per output; output names \
             are unique; each output's `min` is below its `max`."
                .to_string(),
        ),
        (
            "VehicleDocument",
            format!(
                "Effector names are unique across `engines` and `surfaces`, which hold at most \
                 {MAX_EFFECTORS} effectors together; the effectors reach every requested DOF \
                 (else 422 rank-deficient)."
            ),
        ),
        (
            "InertiaDocument",
            "The inertia matrix [[Ixx,-Ixy,-Ixz],[-Ixy,Iyy,-Iyz],[-Ixz,-Iyz,Izz]] is positive \
             definite."
                .to_string(),
        ),
        (
            "GimbalDocument",
            format!("`single`: hypot(max_pitch_deg, max_yaw_deg) is in (0, {MAX_DEFLECTION_DEG})."),
        ),
        (
            "FailureDocument",
            "`effector` names an effector with commands (a gimbal, throttle or surface), each \
             at most once; a stuck position applies to that effector's kind and lies within \
             its limit."
                .to_string(),
        ),
        ("OptionsDocument", weights.to_string()),
        ("AllocationOptionsDocument", weights.to_string()),
        (
            "BatchRequest",
            "`times`, when given, has one entry per vehicle of `vehicles`.".to_string(),
        ),
    ]
}

/// Adds every rule to the component `schemas` of the spec; returns the rules whose place
/// is missing (none, as a test holds).
pub fn state_rules(schemas: &mut Value) -> Vec<String> {
    let mut missing = Vec::new();
    for (schema, pointer, keywords) in rules() {
        let Some(Value::Object(target)) = schemas
            .get_mut(schema)
            .and_then(|schema| schema.pointer_mut(&pointer))
        else {
            missing.push(format!("{schema}{pointer}"));
            continue;
        };
        merge(target, keywords);
    }
    for (schema, rule) in unstated() {
        let Some(description) = schemas.pointer_mut(&format!("/{schema}/description")) else {
            missing.push(format!("{schema}/description"));
            continue;
        };
        let text = description.as_str().unwrap_or_default();
        *description = json!(format!("{text}\n\nRules across members: {rule}"));
    }
    if let Some(vehicle) = schemas.get("VehicleDocument").cloned() {
        let patch = vehicle_patch(&vehicle, schemas);
        schemas["VehiclePatch"] = patch;
    }
    if let Some(effectiveness) = schemas.get("EffectivenessDocument") {
        schemas["EffectivenessPatch"] = effectiveness_patch(effectiveness);
    }
    missing
}

/// The schema of a batch point's merge patch of a stated `EffectivenessDocument`: its
/// members, each optional, replace the base's whole.
fn effectiveness_patch(effectiveness: &Value) -> Value {
    let mut patch = effectiveness.clone();
    if let Some(patch) = patch.as_object_mut() {
        patch.remove("required");
        patch.insert(
            "description".to_string(),
            json!(
                "An RFC 7386 merge patch of the base `EffectivenessDocument`: `matrix` and \
                 `outputs`, when given, replace the base's whole (the rules across members \
                 hold for the result); `{}` is the base matrix itself."
            ),
        );
    }
    patch
}

/// Adds `keywords` to `target`, merging objects member by member (so that `{"items": ...}`
/// adds to the items' schema rather than replacing it).
fn merge(target: &mut serde_json::Map<String, Value>, keywords: Value) {
    let Value::Object(keywords) = keywords else {
        return;
    };
    for (keyword, value) in keywords {
        match (target.get_mut(&keyword), value) {
            (Some(Value::Object(inner)), Value::Object(value)) => {
                merge(inner, Value::Object(value));
            }
            (_, value) => {
                target.insert(keyword, value);
            }
        }
    }
}

/// The schema of an RFC 7386 merge patch of `vehicle`: every member optional and nullable
/// (`null` removes it), `inertia` and `aero` patches of their own (objects merge), lists
/// replaced whole. Made from the vehicle's schema, so that it follows every field and rule.
fn vehicle_patch(vehicle: &Value, schemas: &Value) -> Value {
    let nullable = |schema: &Value| json!({"anyOf": [schema, {"type": "null"}]});
    let partial = |name: &str| {
        let mut schema = schemas.get(name).cloned().unwrap_or_default();
        if let Some(properties) = schema["properties"].as_object_mut() {
            for property in properties.values_mut() {
                *property = nullable(property);
            }
        }
        if let Some(schema) = schema.as_object_mut() {
            schema.remove("required");
            schema.insert(
                "description".to_string(),
                json!(format!(
                    "A merge patch of a `{name}`: objects merge, `null` removes."
                )),
            );
        }
        schema
    };
    let mut patch = vehicle.clone();
    if let Some(properties) = patch["properties"].as_object_mut() {
        for (member, property) in properties.iter_mut() {
            *property = match member.as_str() {
                "inertia" => nullable(&partial("InertiaDocument")),
                "aero" => nullable(&partial("AeroDocument")),
                _ => nullable(property),
            };
        }
    }
    if let Some(patch) = patch.as_object_mut() {
        // What a whole vehicle needs may come from the base.
        for keyword in ["required", "if", "then"] {
            patch.remove(keyword);
        }
        patch.insert(
            "description".to_string(),
            json!(
                "An RFC 7386 merge patch of the base `VehicleDocument`: each member given \
                 replaces the base's (`inertia` and `aero` merge member by member, lists are \
                 replaced whole), `null` removes it; `{}` is the base vehicle itself."
            ),
        );
    }
    patch
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_rule_has_its_place() {
        let mut spec = serde_json::to_value(crate::http::derived_openapi()).expect("JSON");
        let missing = super::state_rules(&mut spec["components"]["schemas"]);
        assert!(
            missing.is_empty(),
            "rules without their schema: {missing:?}"
        );
    }
}
