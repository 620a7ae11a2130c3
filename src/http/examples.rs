//! The request examples shown in the OpenAPI spec: the shipped fixtures.

use serde_json::Value;

/// The shipped example requests, by name: the request examples of `POST /v1/mixing`.
pub const REQUEST_EXAMPLES: [(&str, &str); 11] = [
    (
        "multi_boost_6dof",
        include_str!("../../fixtures/multi_boost_6dof.request.json"),
    ),
    (
        "shuttle_ascent_3rot",
        include_str!("../../fixtures/shuttle_ascent_3rot.request.json"),
    ),
    (
        "shuttle_ascent_pitch_nz",
        include_str!("../../fixtures/shuttle_ascent_pitch_nz.request.json"),
    ),
    (
        "lb_rocket_single_gimbal",
        include_str!("../../fixtures/lb_rocket_single_gimbal.request.json"),
    ),
    (
        "lb_rocket_throttle_ax",
        include_str!("../../fixtures/lb_rocket_throttle_ax.request.json"),
    ),
    (
        "reentry_6dof",
        include_str!("../../fixtures/reentry_6dof.request.json"),
    ),
    (
        "multi_boost_6dof_engine_off",
        include_str!("../../fixtures/multi_boost_6dof_engine_off.request.json"),
    ),
    (
        "rocket_plane_surfaces",
        include_str!("../../fixtures/rocket_plane_surfaces.request.json"),
    ),
    (
        "rocket_plane_surfaces_moment_ref",
        include_str!("../../fixtures/rocket_plane_surfaces_moment_ref.request.json"),
    ),
    (
        "rocket_plane_throttle_ax_az",
        include_str!("../../fixtures/rocket_plane_throttle_ax_az.request.json"),
    ),
    (
        "rocket_plane_tvc",
        include_str!("../../fixtures/rocket_plane_tvc.request.json"),
    ),
];

/// The example of `POST /v1/saturation`: the first shipped example's vehicle and DOFs with
/// a unit demand on the first DOF and a half-unit one on every DOF.
pub fn saturation_example() -> Value {
    let mixing: Value = serde_json::from_str(REQUEST_EXAMPLES[0].1).unwrap_or_default();
    let count = mixing["dofs"].as_array().map_or(0, Vec::len);
    let mut unit = vec![0.0; count];
    if let Some(first) = unit.first_mut() {
        *first = 1.0;
    }
    serde_json::json!({
        "dofs": mixing["dofs"],
        "vehicle": mixing["vehicle"],
        "demands": [unit, vec![0.5; count]],
    })
}

/// The example of `POST /v1/allocate`: the first shipped example's vehicle and DOFs, by
/// weighted least squares, with a unit demand on the first DOF and a half-unit one on every
/// DOF.
pub fn allocate_example() -> Value {
    let mixing: Value = serde_json::from_str(REQUEST_EXAMPLES[0].1).unwrap_or_default();
    let count = mixing["dofs"].as_array().map_or(0, Vec::len);
    let mut unit = vec![0.0; count];
    if let Some(first) = unit.first_mut() {
        *first = 1.0;
    }
    serde_json::json!({
        "dofs": mixing["dofs"],
        "vehicle": mixing["vehicle"],
        "method": "wls",
        "demands": [unit, vec![0.5; count]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::parse::{parse_checked, parse_problem};
    use crate::wire::request::{AllocateRequest, SaturationRequest};

    #[test]
    fn the_allocate_example_is_a_valid_request() {
        let bytes = serde_json::to_vec(&allocate_example()).unwrap();
        let problem = parse_checked::<AllocateRequest>(&bytes).expect("valid");
        assert_eq!(problem.problem.demands.len(), 2);
        assert_eq!(problem.method, mixlogic_core::allocation::Method::Wls);
    }

    #[test]
    fn the_saturation_example_is_a_valid_request() {
        let bytes = serde_json::to_vec(&saturation_example()).unwrap();
        let problem = parse_problem::<SaturationRequest>(&bytes).expect("valid");
        assert_eq!(problem.demands.len(), 2);
    }
}
