//! Trajectory batches: one base request and many points, each a full problem of its own.

use super::merge_patch::merge_patch;
use super::parse::{RequestError, data_fault};
use super::request::{
    DofName, FailureDocument, MixingRequest, Object, OptionsDocument, VehicleDocument, objects,
    optional_object,
};
use crate::domain::dof::{Dof, DofSet};
use crate::domain::input_error::{FieldPath, InputError, InputErrors, PathSegment};
use crate::domain::trajectory::ContinuityOptions;
use crate::domain::{MixingProblem, ProblemSpec};
use serde::Deserialize;
use serde_json::Value;
use utoipa::ToSchema;

/// Most points in one batch.
pub const MAX_BATCH_POINTS: usize = 100_000;

/// `POST /v1/mixing/batch`: a base request and its trajectory, either as merge patches of the
/// base vehicle (`points`) or as full vehicles (`vehicles`).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// Short name of every point's matrix (default `Kmix`).
    pub name: Option<String>,
    /// Title of every point's matrix.
    pub title: Option<String>,
    /// The controlled directions, as in a single request.
    pub dofs: Vec<DofName>,
    /// The base vehicle that `points` patch (a v1 vehicle); required with `points`.
    #[schema(value_type = Option<super::request::VehicleDocument>)]
    pub vehicle: Option<Value>,
    /// Numerical settings and weights for every point.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<OptionsDocument>,
    /// Failed effectors at every point (default none), as in a single request.
    #[serde(default)]
    pub failures: Vec<FailureDocument>,
    /// Thresholds of the continuity checks between consecutive points.
    #[serde(default, deserialize_with = "optional_object")]
    pub continuity: Option<ContinuityDocument>,
    /// The trajectory as patches of `vehicle`, in time order.
    #[serde(default, deserialize_with = "optional_objects")]
    pub points: Option<Vec<BatchPoint>>,
    /// The trajectory as full vehicles, in time order; point k has `t` = k unless `times`
    /// gives the times.
    #[schema(value_type = Option<Vec<super::request::VehicleDocument>>)]
    pub vehicles: Option<Vec<Value>>,
    /// Times of the `vehicles`, one each.
    pub times: Option<Vec<f64>>,
}

/// One time point: an RFC 7386 merge patch of the base vehicle (objects merge, arrays are
/// replaced whole, `null` removes a member).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchPoint {
    /// Time of the point, s.
    pub t: f64,
    /// The merge patch of the base vehicle, e.g. `{"mass": 95000, "aero":
    /// {"dynamic_pressure": 610}}`; `{}` (the default) is the base vehicle itself.
    #[serde(default = "empty_patch")]
    #[schema(value_type = Object)]
    pub patch: Value,
}

fn optional_objects<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<Vec<BatchPoint>>, D::Error> {
    #[derive(Deserialize)]
    struct Points(#[serde(deserialize_with = "objects")] Vec<BatchPoint>);
    Option::<Points>::deserialize(deserializer).map(|points| points.map(|Points(list)| list))
}

fn empty_patch() -> Value {
    Value::Object(serde_json::Map::new())
}

/// Continuity thresholds; every field optional.
#[derive(Debug, Clone, Copy, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ContinuityDocument {
    /// Relative Frobenius change of Kmix between consecutive points above which the step is
    /// flagged as a jump (> 0, default 0.25).
    pub jump_relative_change: Option<f64>,
    /// Share of its column's largest gain above which an entry counts as dominant for the
    /// sign-change check (in (0, 1], default 0.5).
    pub dominant_gain_fraction: Option<f64>,
}

/// Where a point's vehicle came from, to place its faults inside the request.
#[derive(Debug, Clone)]
enum Source<'a> {
    /// `points[index]`, patching the base vehicle.
    Patch { index: usize, patch: &'a Value },
    /// `vehicles[index]`.
    Full { index: usize },
}

/// A checked batch: the parts shared by every point, and the points themselves.
#[derive(Debug, Clone)]
pub struct Batch {
    request: BatchRequest,
    dofs: DofSet,
    /// Continuity thresholds, defaults applied.
    pub continuity: ContinuityOptions,
}

impl Batch {
    /// Checks the batch-level rules (one of `points` and `vehicles`, a base vehicle for
    /// patches, at most [`MAX_BATCH_POINTS`], finite times, valid thresholds). Faults in a
    /// point's vehicle are not batch faults: they are reported by [`Batch::problem`] for that
    /// point alone.
    pub fn new(request: BatchRequest) -> Result<Self, RequestError> {
        let mut faults: InputErrors = Vec::new();
        let root = FieldPath::root();
        let count = match (&request.points, &request.vehicles) {
            (Some(points), None) => {
                if request.vehicle.is_none() {
                    faults.push(InputError::new(
                        root.clone().key("vehicle"),
                        "is required with `points` (they patch it)",
                    ));
                }
                for (index, point) in points.iter().enumerate() {
                    if !point.t.is_finite() {
                        faults.push(InputError::new(
                            root.clone().key("points").index(index).key("t"),
                            "must be finite",
                        ));
                    }
                }
                points.len()
            }
            (None, Some(vehicles)) => {
                if let Some(times) = &request.times
                    && times.len() != vehicles.len()
                {
                    faults.push(InputError::new(
                        root.clone().key("times"),
                        format!(
                            "has {} entries for {} vehicles",
                            times.len(),
                            vehicles.len()
                        ),
                    ));
                }
                vehicles.len()
            }
            _ => {
                faults.push(InputError::new(
                    root.clone(),
                    "needs exactly one of `points` and `vehicles`",
                ));
                0
            }
        };
        if count > MAX_BATCH_POINTS {
            faults.push(InputError::new(
                root.clone(),
                format!("has {count} points; at most {MAX_BATCH_POINTS} are accepted"),
            ));
        }
        let mut continuity = ContinuityOptions::default();
        if let Some(document) = request.continuity {
            let at = root.clone().key("continuity");
            if let Some(value) = document.jump_relative_change {
                if value.is_finite() && value > 0.0 {
                    continuity.jump_relative_change = value;
                } else {
                    faults.push(InputError::new(
                        at.clone().key("jump_relative_change"),
                        format!("must be > 0, got {value}"),
                    ));
                }
            }
            if let Some(value) = document.dominant_gain_fraction {
                if value > 0.0 && value <= 1.0 {
                    continuity.dominant_gain_fraction = value;
                } else {
                    faults.push(InputError::new(
                        at.key("dominant_gain_fraction"),
                        format!("must be in (0, 1], got {value}"),
                    ));
                }
            }
        }
        if let Some(level) = request
            .options
            .as_ref()
            .and_then(|options| options.condition_warning)
        {
            continuity.condition_warning = level;
        }
        let listed: Vec<Dof> = request.dofs.iter().copied().map(Dof::from).collect();
        let dofs = DofSet::new(&listed).map_err(|errors| {
            errors
                .into_iter()
                .map(|e| InputError::new(e.path.under(&root.clone().key("dofs")), e.message))
                .collect::<InputErrors>()
        });
        match dofs {
            Ok(dofs) if faults.is_empty() => Ok(Self {
                request,
                dofs,
                continuity,
            }),
            Ok(_) => Err(RequestError::Invalid(faults)),
            Err(dof_faults) => Err(RequestError::Invalid([dof_faults, faults].concat())),
        }
    }

    /// The directions every point controls.
    pub fn dofs(&self) -> DofSet {
        self.dofs
    }

    /// How many points.
    pub fn len(&self) -> usize {
        self.request
            .points
            .as_ref()
            .map(Vec::len)
            .or(self.request.vehicles.as_ref().map(Vec::len))
            .unwrap_or(0)
    }

    /// Whether the batch has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The time of point `index`.
    pub fn time(&self, index: usize) -> f64 {
        match (&self.request.points, &self.request.times) {
            (Some(points), _) => points[index].t,
            (None, Some(times)) => times[index],
            (None, None) => index as f64,
        }
    }

    /// The checked problem of point `index`, or its faults with pointers into the batch
    /// request (`/points/3/patch/mass` when the patch supplied the faulty value,
    /// `/vehicle/mass` when the base did, `/vehicles/3/mass` for a full vehicle).
    pub fn problem(&self, index: usize) -> Result<MixingProblem, InputErrors> {
        let (vehicle, source) = match (&self.request.points, &self.request.vehicles) {
            (Some(points), _) => {
                let mut vehicle = self.request.vehicle.clone().unwrap_or(Value::Null);
                merge_patch(&mut vehicle, &points[index].patch);
                (
                    vehicle,
                    Source::Patch {
                        index,
                        patch: &points[index].patch,
                    },
                )
            }
            (None, Some(vehicles)) => (vehicles[index].clone(), Source::Full { index }),
            (None, None) => {
                return Err(vec![InputError::new(
                    FieldPath::root(),
                    "the batch has no points",
                )]);
            }
        };
        let vehicle: Result<VehicleDocument, InputErrors> =
            serde_path_to_error::deserialize(vehicle)
                .map(|Object(vehicle)| vehicle)
                .map_err(|error| {
                    let fault = data_fault(&error);
                    vec![InputError::new(
                        fault.path.under(&FieldPath::root().key("vehicle")),
                        fault.message,
                    )]
                });
        let request = MixingRequest {
            name: self.request.name.clone(),
            title: self.request.title.clone(),
            dofs: self.request.dofs.clone(),
            vehicle: vehicle.map_err(|errors| relocate(errors, &source))?,
            options: self.request.options.clone(),
            demands: Vec::new(),
            failures: self.request.failures.clone(),
        };
        MixingProblem::new(ProblemSpec::from(request)).map_err(|errors| relocate(errors, &source))
    }
}

/// Moves faults found under `/vehicle` of a point's own request to where the value came from
/// in the batch request.
fn relocate(errors: InputErrors, source: &Source<'_>) -> InputErrors {
    errors
        .into_iter()
        .map(|error| {
            let segments = error.path.segments();
            let under_vehicle =
                matches!(segments.first(), Some(PathSegment::Key(key)) if key == "vehicle");
            if !under_vehicle {
                return error;
            }
            let inner = &segments[1..];
            let prefix = match source {
                Source::Patch { index, patch } if supplied_by(patch, inner) => {
                    FieldPath::root().key("points").index(*index).key("patch")
                }
                Source::Patch { .. } => FieldPath::root().key("vehicle"),
                Source::Full { index } => FieldPath::root().key("vehicles").index(*index),
            };
            let path = inner.iter().fold(prefix, |path, segment| match segment {
                PathSegment::Key(key) => path.key(key.clone()),
                PathSegment::Index(i) => path.index(*i),
            });
            InputError::new(path, error.message)
        })
        .collect()
}

/// Whether the value at `path` of a patched vehicle came from `patch`: the patch holds the
/// path, or replaced a containing value whole (a non-object member, such as an `engines`
/// array).
fn supplied_by(patch: &Value, path: &[PathSegment]) -> bool {
    let mut node = patch;
    for segment in path {
        match (node, segment) {
            (Value::Object(members), PathSegment::Key(key)) => match members.get(key.as_ref()) {
                Some(child) => node = child,
                None => return false,
            },
            (Value::Object(_), PathSegment::Index(_)) => return false,
            _ => return true,
        }
    }
    true
}
