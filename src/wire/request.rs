//! The v1 request document, exactly as clients send it.
//!
//! Every struct refuses unknown fields, so a misspelt optional field is an error rather than
//! a silent default. Conversion into the domain applies the documented defaults.

use super::unique_value::unique_keys;
use mixlogic_core::allocation::failures::{FailureModeSpec, FailureSpec, StuckPositionSpec};
use mixlogic_core::allocation::problem::{AllocationSpec, WhatIfSpec};
use mixlogic_core::allocation::weights::WeightsSpec;
use mixlogic_core::allocation::{GammaScaling, Method};
use mixlogic_core::dof::Dof;
use mixlogic_core::plant::{GivenEffectivenessSpec, GivenOutputSpec};
use mixlogic_core::vehicle::{
    AeroSpec, EngineSpec, GimbalSpec, InertiaSpec, SurfaceSpec, VehicleSpec,
};
use mixlogic_core::{OptionsSpec, ProblemSpec};
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::sync::Arc;
use utoipa::ToSchema;

/// A controlled direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum DofName {
    /// Roll acceleration about body x, rad/s².
    Roll,
    /// Pitch acceleration about body y, rad/s².
    Pitch,
    /// Yaw acceleration about body z, rad/s².
    Yaw,
    /// Acceleration along body x (forward), length/s².
    Ax,
    /// Acceleration along body y (right), length/s².
    Ay,
    /// Acceleration along body z (down), length/s².
    Az,
}

impl From<DofName> for Dof {
    fn from(name: DofName) -> Self {
        match name {
            DofName::Roll => Dof::Roll,
            DofName::Pitch => Dof::Pitch,
            DofName::Yaw => Dof::Yaw,
            DofName::Ax => Dof::Ax,
            DofName::Ay => Dof::Ay,
            DofName::Az => Dof::Az,
        }
    }
}

/// `POST /v1/mixing` and `mixlogic compute`: a vehicle and the directions to control.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MixingRequest {
    /// Short name of the matrix (default `Kmix`).
    pub name: Option<String>,
    /// Title of the matrix (default `Mixing Logic for <vehicle title>`).
    pub title: Option<String>,
    /// 1 to 6 of roll, pitch, yaw, ax, ay, az, no duplicates, any order.
    pub dofs: Vec<DofName>,
    /// The vehicle: mass properties, effectors and flight condition; or, instead of it,
    /// `effectiveness`.
    #[serde(default, deserialize_with = "optional_object")]
    pub vehicle: Option<VehicleDocument>,
    /// An effectiveness matrix stated directly, instead of `vehicle`.
    #[serde(default, deserialize_with = "optional_object")]
    pub effectiveness: Option<EffectivenessDocument>,
    /// Numerical settings.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<OptionsDocument>,
    /// Demand vectors for saturation checks, each in the order of `dofs` as listed, in each
    /// DOF's acceleration unit (rad/s² for rotations, length/s² for translations).
    #[serde(default)]
    pub demands: Vec<Vec<f64>>,
    /// Failed effectors (default none): the matrix is reconfigured on the effectors left,
    /// the failed ones' rows are exact zeros and marked `failed`.
    #[serde(default)]
    pub failures: Vec<FailureDocument>,
}

/// `POST /v1/saturation`: a vehicle, the directions to control and the demands to check.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SaturationRequest {
    /// 1 to 6 of roll, pitch, yaw, ax, ay, az, no duplicates, any order.
    pub dofs: Vec<DofName>,
    /// The vehicle: mass properties, effectors and flight condition; or, instead of it,
    /// `effectiveness`.
    #[serde(default, deserialize_with = "optional_object")]
    pub vehicle: Option<VehicleDocument>,
    /// An effectiveness matrix stated directly, instead of `vehicle`.
    #[serde(default, deserialize_with = "optional_object")]
    pub effectiveness: Option<EffectivenessDocument>,
    /// Numerical settings.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<OptionsDocument>,
    /// At least one demand vector, each in the order of `dofs` as listed, in each DOF's
    /// acceleration unit (rad/s² for rotations, length/s² for translations).
    #[serde(deserialize_with = "at_least_one")]
    #[schema(min_items = 1)]
    pub demands: Vec<Vec<f64>>,
    /// Failed effectors (default none): the demands are checked against the reconfigured
    /// matrix, stuck effectors held at their positions.
    #[serde(default)]
    pub failures: Vec<FailureDocument>,
}

/// `POST /v1/allocate`: a vehicle, the directions to control, the demands and the method
/// that turns each into commands inside every limit.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AllocateRequest {
    /// 1 to 6 of roll, pitch, yaw, ax, ay, az, no duplicates, any order.
    pub dofs: Vec<DofName>,
    /// The vehicle: mass properties, effectors and flight condition; or, instead of it,
    /// `effectiveness`.
    #[serde(default, deserialize_with = "optional_object")]
    pub vehicle: Option<VehicleDocument>,
    /// An effectiveness matrix stated directly, instead of `vehicle`.
    #[serde(default, deserialize_with = "optional_object")]
    pub effectiveness: Option<EffectivenessDocument>,
    /// How demands become commands (default `pseudo_inverse`).
    #[serde(default)]
    pub method: MethodName,
    /// At least one demand vector, each in the order of `dofs` as listed, in each DOF's
    /// acceleration unit (rad/s² for rotations, length/s² for translations). Under rate
    /// limits they are consecutive frames `dt` apart.
    #[serde(deserialize_with = "at_least_one")]
    #[schema(min_items = 1)]
    pub demands: Vec<Vec<f64>>,
    /// Numerical, weighting and allocation settings.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<AllocationOptionsDocument>,
    /// Failed effectors (default none): they leave the allocation, held at their positions.
    #[serde(default, deserialize_with = "objects")]
    pub failures: Vec<FailureDocument>,
    /// The preferred command per output (QCAT's `ud`), rad or fraction, in the order of the
    /// answer's `outputs`, each within its limits (default 0): the rest point of `wls`'s
    /// effort term, of `redistributed` and of `direct`'s exact answers. `pseudo_inverse` does
    /// not read it, and refuses it (422).
    pub u_preferred: Option<Vec<f64>>,
    /// The commands before the first demand per output, rad or fraction, in the order of
    /// `outputs`, each within its limits; with `rate_limits` and `dt`, every method keeps
    /// each command within previous ± rate·dt (and its limits). Each later demand starts from
    /// the answer to the one before.
    pub previous: Option<Vec<f64>>,
    /// The largest change per second of each output, rad/s or fraction/s, > 0, in the order
    /// of `outputs`; with `previous` and `dt`.
    pub rate_limits: Option<Vec<f64>>,
    /// The time between consecutive commands, s, > 0; with `previous` and `rate_limits`.
    pub dt: Option<f64>,
}

/// `POST /v1/mixing/failures`: a vehicle and its directions, whose every single-effector
/// failure (and, with `pairs`, every pair) is assessed.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FailureWhatIfRequest {
    /// 1 to 6 of roll, pitch, yaw, ax, ay, az, no duplicates, any order.
    pub dofs: Vec<DofName>,
    /// The vehicle: mass properties, effectors and flight condition; or, instead of it,
    /// `effectiveness`.
    #[serde(default, deserialize_with = "optional_object")]
    pub vehicle: Option<VehicleDocument>,
    /// An effectiveness matrix stated directly, instead of `vehicle`.
    #[serde(default, deserialize_with = "optional_object")]
    pub effectiveness: Option<EffectivenessDocument>,
    /// Numerical settings and weights.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<OptionsDocument>,
    /// Whether every pair of effectors failing together is assessed too (default false).
    #[serde(default)]
    pub pairs: bool,
}

/// An allocation method.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MethodName {
    /// Kmix·d, then every command clipped to its limit: the linear baseline.
    #[default]
    PseudoInverse,
    /// The redistributed pseudo-inverse: saturated effectors are fixed at their limit and
    /// the rest of the demand is re-solved with the others.
    Redistributed,
    /// Weighted least squares with box constraints by an active-set solver (Härkegård 2002).
    Wls,
    /// Direction-preserving direct allocation: the largest multiple of the demand inside
    /// the attainable set, the demand itself when it is attainable.
    Direct,
}

impl From<MethodName> for Method {
    fn from(name: MethodName) -> Self {
        match name {
            MethodName::PseudoInverse => Method::PseudoInverse,
            MethodName::Redistributed => Method::Redistributed,
            MethodName::Wls => Method::Wls,
            MethodName::Direct => Method::Direct,
        }
    }
}

/// An effector failure.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(tag = "mode", rename_all = "lowercase", deny_unknown_fields)]
pub enum FailureDocument {
    /// The effector leaves the allocation, held at 0 (gimbal at its mounting position,
    /// throttle at nominal thrust, surface undeflected).
    Off {
        /// The effector's name (engines and surfaces share one namespace).
        effector: String,
    },
    /// The effector leaves the allocation, held at the given position (each left out is
    /// held at 0), which must lie within its limit.
    Stuck {
        /// The effector's name (engines and surfaces share one namespace).
        effector: String,
        /// Pitch deflection of a double gimbal, degrees.
        pitch_deg: Option<f64>,
        /// Yaw deflection of a double gimbal, degrees.
        yaw_deg: Option<f64>,
        /// Deflection of a single gimbal along its axis, or of a surface, degrees.
        deflection_deg: Option<f64>,
        /// Throttle command: the thrust variation as a fraction of nominal thrust.
        fraction: Option<f64>,
        /// The command of an output of a stated `effectiveness`, in its unit.
        command: Option<f64>,
    },
}

impl From<FailureDocument> for FailureSpec {
    fn from(failure: FailureDocument) -> Self {
        match failure {
            FailureDocument::Off { effector } => FailureSpec {
                effector,
                mode: FailureModeSpec::Off,
            },
            FailureDocument::Stuck {
                effector,
                pitch_deg,
                yaw_deg,
                deflection_deg,
                fraction,
                command,
            } => FailureSpec {
                effector,
                mode: FailureModeSpec::Stuck(StuckPositionSpec {
                    pitch_deg,
                    yaw_deg,
                    deflection_deg,
                    fraction,
                    command,
                }),
            },
        }
    }
}

/// Refuses an empty list of demands: a saturation check of nothing is a mistake.
fn at_least_one<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<Vec<f64>>, D::Error> {
    let demands = Vec::<Vec<f64>>::deserialize(deserializer)?;
    if demands.is_empty() {
        Err(serde::de::Error::custom(
            "must list at least one demand vector",
        ))
    } else {
        Ok(demands)
    }
}

/// An optional integer as JSON Schema reads one: `5` and `5.0` alike (a number whose
/// fraction is zero), never `5.5`.
fn optional_integer<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<u64>, D::Error> {
    let Some(number) = Option::<serde_json::Number>::deserialize(deserializer)? else {
        return Ok(None);
    };
    if let Some(integer) = number.as_u64() {
        return Ok(Some(integer));
    }
    match number.as_f64() {
        Some(value) if value.fract() == 0.0 && (0.0..=u64::MAX as f64).contains(&value) => {
            Ok(Some(value as u64))
        }
        _ => Err(serde::de::Error::custom(format!(
            "must be a non-negative integer, got {number}"
        ))),
    }
}

/// A document that must be a JSON object. serde's derived structs also take an array of
/// their fields in order (`"options": [null, null]`); a request must name its fields.
#[derive(Debug, Clone, Copy)]
pub struct Object<T>(pub T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Object<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Fields<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Fields<T> {
            type Value = T;
            fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
                formatter.write_str("an object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
                T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
            }
        }
        deserializer
            .deserialize_map(Fields(std::marker::PhantomData))
            .map(Object)
    }
}

fn object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(deserializer: D) -> Result<T, D::Error> {
    Object::deserialize(deserializer).map(|Object(value)| value)
}

pub(crate) fn optional_object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Option<T>, D::Error> {
    Option::<Object<T>>::deserialize(deserializer).map(|value| value.map(|Object(value)| value))
}

pub(crate) fn objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Vec<T>, D::Error> {
    Vec::<Object<T>>::deserialize(deserializer)
        .map(|values| values.into_iter().map(|Object(value)| value).collect())
}

/// Numerical settings and weights; every field optional.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptionsDocument {
    /// Relative rank tolerance in (0, 1): σ counts when σ > rank_tolerance·σmax.
    /// Default max(m, n)·ε.
    pub rank_tolerance: Option<f64>,
    /// Condition number above which a warning is given (> 1, default 1e6).
    pub condition_warning: Option<f64>,
    /// Effort weight per effector name, each in [1e-6, 1e6] (default 1): the matrix becomes
    /// the weighted minimum-effort pseudo-inverse Dmax·W⁻¹Aᵀ(AW⁻¹Aᵀ)⁻¹, which uses a heavily
    /// weighted effector less without removing it.
    #[serde(default, deserialize_with = "unique_keys")]
    pub effector_weights: BTreeMap<String, f64>,
    /// Not read by a mixing matrix, which meets every demand exactly: given, it is refused
    /// (422), and only `{}` is accepted. DOF weights weigh the demand error of the `wls` and
    /// `redistributed` allocations of `/v1/allocate`.
    #[serde(default, deserialize_with = "unique_keys")]
    pub dof_weights: BTreeMap<DofName, f64>,
}

/// The settings of `POST /v1/allocate`: those of a mixing request and the allocation's own;
/// every field optional.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AllocationOptionsDocument {
    /// Relative rank tolerance in (0, 1): σ counts when σ > rank_tolerance·σmax.
    /// Default max(m, n)·ε.
    pub rank_tolerance: Option<f64>,
    /// Condition number above which a warning is given (> 1, default 1e6).
    pub condition_warning: Option<f64>,
    /// Effort weight per effector name, each in [1e-6, 1e6] (default 1).
    #[serde(default, deserialize_with = "unique_keys")]
    pub effector_weights: BTreeMap<String, f64>,
    /// Demand-error weight per DOF name, each in [1e-6, 1e6] (default 1). Read by `wls` and
    /// `redistributed`, which weigh the demand error; with another method it is refused
    /// (422).
    #[serde(default, deserialize_with = "unique_keys")]
    pub dof_weights: BTreeMap<DofName, f64>,
    /// γ of weighted least squares, in [1, 1e12] (in [1e-12, 1e12] with `wls_gamma_scaling:
    /// as_given`; default 1e6): how much the demand error outweighs the effort in
    /// min ‖Wu(u − u_p)‖² + γ'‖Wv(A·u − d)‖² (see `wls_gamma_scaling`). Read by `wls`
    /// alone, as are the other `wls_*` settings: with another method they are refused (422).
    pub wls_gamma: Option<f64>,
    /// How γ becomes the solver's γ': `dimensionless` (default), γ' = γ / (min Wv ·
    /// σmin(A·Wu⁻¹))², the same meaning on every vehicle; or `as_given`, γ' = γ, QCAT's
    /// `wls_alloc` objective with B = A, the normalized effectiveness.
    pub wls_gamma_scaling: Option<GammaScalingName>,
    /// Most active-set iterations of weighted least squares, in [1, 10000] (default 100).
    #[serde(default, deserialize_with = "optional_integer")]
    pub wls_max_iterations: Option<u64>,
    /// Whether the attainable set is described and every demand gets the attainability
    /// verdict and λ* by a linear program (default true; false for speed).
    pub check_attainability: Option<bool>,
}

/// How γ of weighted least squares is scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GammaScalingName {
    /// γ' = γ / (min Wv · σmin(A·Wu⁻¹))²: a pure number, the same meaning on every vehicle.
    Dimensionless,
    /// γ' = γ: QCAT's objective exactly.
    AsGiven,
}

impl From<GammaScalingName> for GammaScaling {
    fn from(name: GammaScalingName) -> Self {
        match name {
            GammaScalingName::Dimensionless => GammaScaling::Dimensionless,
            GammaScalingName::AsGiven => GammaScaling::AsGiven,
        }
    }
}

impl OptionsDocument {
    /// The numerical settings and the weights.
    fn into_specs(self) -> (OptionsSpec, WeightsSpec) {
        (
            OptionsSpec {
                rank_tolerance: self.rank_tolerance,
                condition_warning: self.condition_warning,
            },
            WeightsSpec {
                effector_weights: self.effector_weights.into_iter().collect(),
                dof_weights: self
                    .dof_weights
                    .into_iter()
                    .map(|(dof, weight)| (Dof::from(dof), weight))
                    .collect(),
            },
        )
    }
}

/// The vehicle: mass properties, effectors, flight condition. Units are the caller's but
/// consistent (the examples use ft, slug, lbf, slug·ft²); angles in degrees.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleDocument {
    /// Free text (default empty).
    #[serde(default)]
    pub title: String,
    /// Mass, > 0 (slug in the examples).
    pub mass: f64,
    /// Centre of gravity [x, y, z], length: body axes x forward, y right, z down, one common
    /// origin.
    #[schema(min_items = 3, max_items = 3)]
    pub cg: [f64; 3],
    /// Moments and products of inertia about the CG, mass·length².
    #[serde(deserialize_with = "object")]
    pub inertia: InertiaDocument,
    /// Aerodynamic reference data; required when there are surfaces.
    #[serde(default, deserialize_with = "optional_object")]
    pub aero: Option<AeroDocument>,
    /// Engines and RCS jets (default none); engines and surfaces together at most
    /// `MAX_EFFECTORS` (256).
    #[serde(default, deserialize_with = "objects")]
    #[schema(max_items = 256)]
    pub engines: Vec<EngineDocument>,
    /// Aerodynamic control surfaces (default none); engines and surfaces together at most
    /// `MAX_EFFECTORS` (256).
    #[serde(default, deserialize_with = "objects")]
    #[schema(max_items = 256)]
    pub surfaces: Vec<SurfaceDocument>,
}

/// An effectiveness matrix B stated directly (from an aircraft model, a multicopter mixer,
/// a published test case), instead of a vehicle. Outputs are normalized by
/// max(|min|, |max|): Kmix is a right inverse of B (B·Kmix = I), and the plain pseudo-inverse
/// of B when every output has the same max(|min|, |max|) (all from 0 to 1, say).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EffectivenessDocument {
    /// B: one row per DOF in the order of the request's `dofs`, one column per output;
    /// accelerations (rad/s² for rotations, length/s² for translations) per unit of output.
    pub matrix: Vec<Vec<f64>>,
    /// One per column of `matrix`, 1 to 256.
    #[serde(deserialize_with = "objects")]
    pub outputs: Vec<GivenOutputDocument>,
}

/// One output of a stated effectiveness matrix.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GivenOutputDocument {
    /// Unique among the outputs: the name failures and effector weights use.
    pub name: String,
    /// The lowest command, in `unit`, ≤ 0 (0 for a rotor or a jet that only pushes).
    pub min: f64,
    /// The highest command, in `unit`, ≥ 0 and > min.
    pub max: f64,
    /// The output's unit, free text (default `unit`).
    pub unit: Option<String>,
}

impl From<EffectivenessDocument> for GivenEffectivenessSpec {
    fn from(document: EffectivenessDocument) -> Self {
        GivenEffectivenessSpec {
            matrix: document.matrix,
            outputs: document
                .outputs
                .into_iter()
                .map(|output| GivenOutputSpec {
                    name: output.name,
                    min: output.min,
                    max: output.max,
                    unit: output.unit,
                })
                .collect(),
        }
    }
}

/// Moments (> 0) and products (default 0) of inertia about the CG, mass·length². The matrix
/// is [[Ixx,-Ixy,-Ixz],[-Ixy,Iyy,-Iyz],[-Ixz,-Iyz,Izz]] and must be positive definite.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct InertiaDocument {
    /// Roll moment of inertia Ixx, mass·length², > 0.
    pub ixx: f64,
    /// Pitch moment of inertia Iyy, mass·length², > 0.
    pub iyy: f64,
    /// Yaw moment of inertia Izz, mass·length², > 0.
    pub izz: f64,
    /// Product of inertia Ixy, mass·length² (default 0).
    #[serde(default)]
    pub ixy: f64,
    /// Product of inertia Ixz, mass·length² (default 0).
    #[serde(default)]
    pub ixz: f64,
    /// Product of inertia Iyz, mass·length² (default 0).
    #[serde(default)]
    pub iyz: f64,
}

/// Aerodynamic reference data and dynamic pressure.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AeroDocument {
    /// Q̄, force/area, >= 0.
    pub dynamic_pressure: f64,
    /// S_ref, area, > 0.
    pub reference_area: f64,
    /// Mean aerodynamic chord, length, > 0 (scales pitch moments).
    pub chord: f64,
    /// Span, length, > 0 (scales roll and yaw moments).
    pub span: f64,
    /// The point [x, y, z] the surfaces' `cl`, `cm` and `cn` are taken about, length, in the
    /// frame of `cg` and the engine positions (default: the CG). With it the service
    /// transfers each surface's moments to the current CG, V_cg = V_ref + (r_ref − r_cg) × U
    /// with U the surface's force (eq. 5.3 in docs/method.md), so that a trajectory patches
    /// only `cg`, mass, inertia, dynamic pressure and thrusts.
    #[serde(default)]
    #[schema(min_items = 3, max_items = 3)]
    pub moment_reference: Option<[f64; 3]>,
}

/// An engine or RCS jet (a jet: a throttle and no gimbal).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EngineDocument {
    /// Unique among all effectors.
    #[schema(value_type = String)]
    pub name: Arc<str>,
    /// Nominal thrust, force, >= 0. At 0 an engine that gimbals or throttles is off at this
    /// flight condition (burnout, shutdown): its rows stay in place as exact zeros, marked
    /// `off` in `outputs`, and the other effectors are solved without it.
    pub thrust: f64,
    /// Gimbal position [x, y, z], body axes.
    #[schema(min_items = 3, max_items = 3)]
    pub position: [f64; 3],
    /// Fixed mounting angle ΔE in pitch, degrees (default 0). Thrust direction
    /// [cosE cosZ, cosE sinZ, -sinE].
    #[serde(default)]
    pub elevation_deg: f64,
    /// Fixed mounting angle ΔZ in yaw, degrees (default 0).
    #[serde(default)]
    pub azimuth_deg: f64,
    /// Absent: fixed nozzle.
    #[serde(default, deserialize_with = "optional_object")]
    pub gimbal: Option<GimbalDocument>,
    /// Absent: fixed thrust.
    #[serde(default, deserialize_with = "optional_object")]
    pub throttle: Option<ThrottleDocument>,
}

/// How the nozzle gimbals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum GimbalKind {
    /// Pitch and yaw, each within its own maximum.
    Double,
    /// Along one skewed axis, the direction (max_pitch_deg, max_yaw_deg).
    Single,
}

/// Gimbal limits, degrees. `double`: each maximum in (0, 90). `single`: the axis is the
/// vector (max_pitch_deg, max_yaw_deg), γ = atan2(max_yaw, max_pitch), and
/// hypot(max_pitch, max_yaw) in (0, 90) is the deflection limit; signs matter.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GimbalDocument {
    /// `double` (pitch and yaw) or `single` (one skewed axis).
    pub kind: GimbalKind,
    /// `double`: pitch deflection limit, degrees, in (0, 90). `single`: the axis's pitch
    /// component, degrees.
    pub max_pitch_deg: f64,
    /// `double`: yaw deflection limit, degrees, in (0, 90). `single`: the axis's yaw
    /// component, degrees.
    pub max_yaw_deg: f64,
}

/// Throttle authority, as fractions of nominal thrust: the command runs from
/// `min_fraction` to `max_fraction` (a jet that only pushes: 0 to 1; a throttle from 65 % to
/// 109 % of nominal: −0.35 to 0.09).
#[derive(Debug, Clone, Copy, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ThrottleDocument {
    /// Largest thrust rise, a fraction of nominal, in (0, 1].
    pub max_fraction: f64,
    /// Lowest command, a fraction of nominal in [−1, 0] (default −max_fraction:
    /// symmetric; 0 for a jet that only pushes).
    pub min_fraction: Option<f64>,
}

/// An aerosurface with per-radian control derivatives (each default 0).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SurfaceDocument {
    /// Unique among all effectors.
    #[schema(value_type = String)]
    pub name: Arc<str>,
    /// Maximum deflection, degrees, in (0, 90).
    pub max_deflection_deg: f64,
    /// Minimum deflection, degrees, in (−90, 0] (default −max_deflection_deg: symmetric; 0
    /// for a spoiler that deflects one way).
    pub min_deflection_deg: Option<f64>,
    /// Roll moment derivative, per rad (moment Q̄·S·span·cl).
    #[serde(default)]
    pub cl: f64,
    /// Pitch moment derivative, per rad (moment Q̄·S·chord·cm).
    #[serde(default)]
    pub cm: f64,
    /// Yaw moment derivative, per rad (moment Q̄·S·span·cn).
    #[serde(default)]
    pub cn: f64,
    /// Axial force derivative, per rad (x force −Q̄·S·ca).
    #[serde(default)]
    pub ca: f64,
    /// Side force derivative, per rad (y force Q̄·S·cy).
    #[serde(default)]
    pub cy: f64,
    /// Normal force derivative, per rad (z force Q̄·S·cz).
    #[serde(default)]
    pub cz: f64,
}

impl From<VehicleDocument> for VehicleSpec {
    fn from(vehicle: VehicleDocument) -> Self {
        let InertiaDocument {
            ixx,
            iyy,
            izz,
            ixy,
            ixz,
            iyz,
        } = vehicle.inertia;
        VehicleSpec {
            title: vehicle.title,
            mass: vehicle.mass,
            cg: vehicle.cg,
            inertia: InertiaSpec {
                ixx,
                iyy,
                izz,
                ixy,
                ixz,
                iyz,
            },
            aero: vehicle.aero.map(|aero| AeroSpec {
                dynamic_pressure: aero.dynamic_pressure,
                reference_area: aero.reference_area,
                chord: aero.chord,
                span: aero.span,
                moment_reference: aero.moment_reference,
            }),
            engines: vehicle.engines.into_iter().map(EngineSpec::from).collect(),
            surfaces: vehicle
                .surfaces
                .into_iter()
                .map(SurfaceSpec::from)
                .collect(),
        }
    }
}

impl From<EngineDocument> for EngineSpec {
    fn from(engine: EngineDocument) -> Self {
        EngineSpec {
            name: engine.name,
            thrust: engine.thrust,
            position: engine.position,
            elevation_deg: engine.elevation_deg,
            azimuth_deg: engine.azimuth_deg,
            gimbal: engine.gimbal.map(|gimbal| match gimbal.kind {
                GimbalKind::Double => GimbalSpec::Double {
                    max_pitch_deg: gimbal.max_pitch_deg,
                    max_yaw_deg: gimbal.max_yaw_deg,
                },
                GimbalKind::Single => GimbalSpec::Single {
                    max_pitch_deg: gimbal.max_pitch_deg,
                    max_yaw_deg: gimbal.max_yaw_deg,
                },
            }),
            throttle_max_fraction: engine.throttle.map(|throttle| throttle.max_fraction),
            throttle_min_fraction: engine.throttle.and_then(|throttle| throttle.min_fraction),
        }
    }
}

impl From<SurfaceDocument> for SurfaceSpec {
    fn from(surface: SurfaceDocument) -> Self {
        SurfaceSpec {
            name: surface.name,
            max_deflection_deg: surface.max_deflection_deg,
            min_deflection_deg: surface.min_deflection_deg,
            cl: surface.cl,
            cm: surface.cm,
            cn: surface.cn,
            ca: surface.ca,
            cy: surface.cy,
            cz: surface.cz,
        }
    }
}

impl From<MixingRequest> for ProblemSpec {
    fn from(request: MixingRequest) -> Self {
        let (options, weights) = request.options.unwrap_or_default().into_specs();
        ProblemSpec {
            name: request.name,
            title: request.title,
            dofs: request.dofs.into_iter().map(Dof::from).collect(),
            vehicle: request.vehicle.map(VehicleSpec::from),
            effectiveness: request.effectiveness.map(GivenEffectivenessSpec::from),
            options,
            demands: request.demands,
            failures: request
                .failures
                .into_iter()
                .map(FailureSpec::from)
                .collect(),
            weights,
        }
    }
}

/// A saturation request is a mixing request with the default name and title.
impl From<SaturationRequest> for ProblemSpec {
    fn from(request: SaturationRequest) -> Self {
        let SaturationRequest {
            dofs,
            vehicle,
            effectiveness,
            options,
            demands,
            failures,
        } = request;
        MixingRequest {
            name: None,
            title: None,
            dofs,
            vehicle,
            effectiveness,
            options,
            demands,
            failures,
        }
        .into()
    }
}

/// A failure what-if request is a mixing request with the default name and title and
/// neither demands nor failures, and whether pairs are assessed.
impl From<FailureWhatIfRequest> for WhatIfSpec {
    fn from(request: FailureWhatIfRequest) -> Self {
        let FailureWhatIfRequest {
            dofs,
            vehicle,
            effectiveness,
            options,
            pairs,
        } = request;
        let problem = MixingRequest {
            name: None,
            title: None,
            dofs,
            vehicle,
            effectiveness,
            options,
            demands: Vec::new(),
            failures: Vec::new(),
        }
        .into();
        WhatIfSpec { problem, pairs }
    }
}

impl From<AllocateRequest> for AllocationSpec {
    fn from(request: AllocateRequest) -> Self {
        let AllocateRequest {
            dofs,
            vehicle,
            effectiveness,
            method,
            demands,
            options,
            failures,
            u_preferred,
            previous,
            rate_limits,
            dt,
        } = request;
        let AllocationOptionsDocument {
            rank_tolerance,
            condition_warning,
            effector_weights,
            dof_weights,
            wls_gamma,
            wls_gamma_scaling,
            wls_max_iterations,
            check_attainability,
        } = options.unwrap_or_default();
        let options = OptionsDocument {
            rank_tolerance,
            condition_warning,
            effector_weights,
            dof_weights,
        };
        let problem = MixingRequest {
            name: None,
            title: None,
            dofs,
            vehicle,
            effectiveness,
            options: Some(options),
            demands,
            failures,
        }
        .into();
        AllocationSpec {
            problem,
            method: method.into(),
            wls_gamma,
            wls_gamma_scaling: wls_gamma_scaling.map(GammaScaling::from),
            wls_max_iterations,
            check_attainability,
            preferred: u_preferred,
            previous,
            rate_limits,
            dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::AllocationOptionsDocument;

    #[test]
    fn an_integer_may_be_spelt_with_a_zero_fraction() {
        let cases = [
            ("5", Some(Some(5))),
            ("5.0", Some(Some(5))),
            ("1e2", Some(Some(100))),
            ("null", Some(None)),
            ("5.5", None),
            ("-1", None),
        ];
        for (text, expected) in cases {
            let parsed: Result<AllocationOptionsDocument, _> =
                serde_json::from_str(&format!("{{\"wls_max_iterations\": {text}}}"));
            assert_eq!(
                parsed.ok().map(|options| options.wls_max_iterations),
                expected,
                "{text}"
            );
        }
    }
}
