//! Trajectory batches: one base request and many points, each a full problem of its own.

use super::merge_patch::merge_patch;
use super::parse::{RequestError, data_fault, parse_document};
use super::request::{
    AeroDocument, DofName, EffectivenessDocument, EngineDocument, FailureDocument, InertiaDocument,
    MixingRequest, Object, OptionsDocument, SurfaceDocument, VehicleDocument, optional_object,
};
use super::unique_value::{UniqueValue, optional_unique};
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::input_error::{FieldPath, InputError, InputErrors, PathSegment};
use mixlogic_core::trajectory::{ContinuityOptions, ContinuitySpec};
use mixlogic_core::{MixingProblem, ProblemSpec};
use serde::{Deserialize, Deserializer};
use serde_json::Value;
use serde_json::value::RawValue;
use utoipa::ToSchema;

/// Most points in one batch. A body with more is refused as soon as its parser has read one
/// point more than this, before the rest of it is built.
pub const MAX_BATCH_POINTS: usize = 100_000;

/// `POST /v1/mixing/batch`: a base request and its trajectory, either as merge patches of the
/// base vehicle (`points`) or as full vehicles (`vehicles`).
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// Short name of every point's matrix (default `Kmix`). The points' documents carry no
    /// heading: this is the name that `GET /v1/mixing/{cache_key}` answers with for a point
    /// this batch computed (and its `/matlab` and `/flixan` forms write).
    pub name: Option<String>,
    /// Title of every point's matrix, in the same way as `name`.
    pub title: Option<String>,
    /// The controlled directions, as in a single request.
    pub dofs: Vec<DofName>,
    /// The base vehicle that `points` patch (a v1 vehicle); with `points`, this or
    /// `effectiveness` is required, with `vehicles` it is refused.
    #[serde(default, deserialize_with = "optional_unique")]
    #[schema(value_type = Option<super::request::VehicleDocument>)]
    pub vehicle: Option<Value>,
    /// Instead of `vehicle`, the base effectiveness matrix that `points` patch (as in
    /// `/v1/mixing`): each point's patch merges into it, its `matrix` and `outputs`
    /// replaced whole, e.g. `{"matrix": [[...], ...]}` for the matrix at that time.
    #[serde(default, deserialize_with = "optional_unique")]
    #[schema(value_type = Option<super::request::EffectivenessDocument>)]
    pub effectiveness: Option<Value>,
    /// Numerical settings and weights for every point.
    #[serde(default, deserialize_with = "optional_object")]
    pub options: Option<OptionsDocument>,
    /// Failed effectors at every point (default none), as in a single request; a point's
    /// own `failures` replace them at that point.
    #[serde(default)]
    pub failures: Vec<FailureDocument>,
    /// Thresholds of the continuity checks between consecutive points.
    #[serde(default, deserialize_with = "optional_object")]
    pub continuity: Option<ContinuityDocument>,
    /// The trajectory as patches of `vehicle`, `t` strictly increasing; at most
    /// `MAX_BATCH_POINTS` (100,000).
    #[serde(default, deserialize_with = "optional_objects")]
    #[schema(max_items = 100_000)]
    pub points: Option<Vec<BatchPoint>>,
    /// The trajectory as full vehicles, in time order; point k has `t` = k unless `times`
    /// gives the times. At most `MAX_BATCH_POINTS` (100,000).
    #[serde(default, deserialize_with = "at_most_unique_points")]
    #[schema(value_type = Option<Vec<super::request::VehicleDocument>>, max_items = 100_000)]
    pub vehicles: Option<Vec<Value>>,
    /// Times of the `vehicles`, s, one each, strictly increasing; refused with `points`,
    /// which state their own `t`.
    #[serde(default, deserialize_with = "at_most_points")]
    #[schema(max_items = 100_000)]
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
    // Kept as its text, checked to be JSON: the body is read on one thread, and each point's
    // patch is read into its typed members later by the thread that computes the point,
    // without a `Value` tree per point.
    #[serde(default = "empty_patch")]
    #[schema(value_type = Object)]
    pub patch: Box<RawValue>,
    /// Failed effectors at this point, as in a single request; they replace the batch's
    /// `failures` at this point only (`[]`: none fails here). Absent: the batch's hold.
    #[serde(default)]
    pub failures: Option<Vec<FailureDocument>>,
}

fn optional_objects<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<Vec<BatchPoint>>, D::Error> {
    Option::<AtMostPoints<Object<BatchPoint>>>::deserialize(deserializer).map(|points| {
        points.map(|AtMostPoints(list)| list.into_iter().map(|Object(point)| point).collect())
    })
}

fn at_most_points<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Option<Vec<T>>, D::Error> {
    Option::<AtMostPoints<T>>::deserialize(deserializer)
        .map(|points| points.map(|AtMostPoints(list)| list))
}

/// [`at_most_points`] of free-form values with no object member twice.
fn at_most_unique_points<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<Vec<Value>>, D::Error> {
    at_most_points::<D, UniqueValue>(deserializer)
        .map(|list| list.map(|list| list.into_iter().map(|UniqueValue(value)| value).collect()))
}

/// Parses and checks a batch request body. A body longer than
/// [`MAX_BATCH_POINTS`] × [`COUNTED_POINT_BYTES`] has its lists counted first, without
/// building anything, so that one over the limit is refused at once. A shorter one is
/// parsed straight away: its parser refuses the first item over the limit, after reading
/// less than that many bytes, and counting would read every valid trajectory of a few
/// megabytes twice (the count took 30 % of the instructions of parsing a 10,000-point
/// body).
pub fn parse_batch(bytes: &[u8]) -> Result<Batch, RequestError> {
    if bytes.len() > MAX_BATCH_POINTS * COUNTED_POINT_BYTES
        && let Some(fault) = count_points(bytes)
    {
        return Err(RequestError::Invalid(vec![fault]));
    }
    Batch::new(parse_document(bytes)?)
}

/// Bytes per point above which a body's lists are counted before it is parsed: a body of
/// up to 4 MB (about 36,000 points patching mass, CG and dynamic pressure) is parsed at
/// once, and one over the limit takes no longer to refuse than such a body to parse.
pub const COUNTED_POINT_BYTES: usize = 40;

/// The fault of a body whose `points`, `vehicles` or `times` has more than
/// [`MAX_BATCH_POINTS`] items, found by reading past every item without building it; `None`
/// when none has, or when the body is not a JSON object (the parser then says what it is).
/// The count stops at the first item over the limit: it ends the reading with an error, and
/// the list it was counting tells the fault from any other.
fn count_points(bytes: &[u8]) -> Option<InputError> {
    use serde::de::{DeserializeSeed, Error as _, IgnoredAny, MapAccess, SeqAccess, Visitor};
    use std::cell::Cell;

    type Over = Cell<Option<&'static str>>;
    struct Lists<'a>(&'a Over);
    impl<'de> Visitor<'de> for Lists<'_> {
        type Value = ();
        fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
            formatter.write_str("a batch request")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut members: A) -> Result<(), A::Error> {
            while let Some(name) = members.next_key::<std::borrow::Cow<'de, str>>()? {
                match ["points", "vehicles", "times"]
                    .into_iter()
                    .find(|list| *list == name)
                {
                    Some(list) => members.next_value_seed(Count(self.0, list))?,
                    None => members.next_value::<IgnoredAny>().map(|_| ())?,
                }
            }
            Ok(())
        }
    }
    /// Counts the items of `list` (anything but a list passes), marking it over the limit.
    struct Count<'a>(&'a Over, &'static str);
    impl<'de> DeserializeSeed<'de> for Count<'_> {
        type Value = ();
        fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
            deserializer.deserialize_any(self)
        }
    }
    impl<'de> Visitor<'de> for Count<'_> {
        type Value = ();
        fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
            formatter.write_str("any value")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut items: A) -> Result<(), A::Error> {
            let mut count = 0;
            while items.next_element::<IgnoredAny>()?.is_some() {
                count += 1;
                if count > MAX_BATCH_POINTS {
                    self.0.set(Some(self.1));
                    return Err(A::Error::custom("over the point limit"));
                }
            }
            Ok(())
        }
        fn visit_map<A: MapAccess<'de>>(self, mut members: A) -> Result<(), A::Error> {
            while members.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
            Ok(())
        }
        fn visit_unit<E>(self) -> Result<(), E> {
            Ok(())
        }
        fn visit_bool<E>(self, _: bool) -> Result<(), E> {
            Ok(())
        }
        fn visit_i64<E>(self, _: i64) -> Result<(), E> {
            Ok(())
        }
        fn visit_u64<E>(self, _: u64) -> Result<(), E> {
            Ok(())
        }
        fn visit_f64<E>(self, _: f64) -> Result<(), E> {
            Ok(())
        }
        fn visit_str<E>(self, _: &str) -> Result<(), E> {
            Ok(())
        }
    }
    let over = Over::new(None);
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    // The reading ends in an error when a list is over the limit; any other error is the
    // parser's to report.
    let _ = serde::Deserializer::deserialize_map(&mut deserializer, Lists(&over));
    over.get()
        .map(|list| InputError::new(FieldPath::root().key(list), too_many_points()))
}

/// The message of a list over the point limit.
fn too_many_points() -> String {
    format!(
        "has more than {MAX_BATCH_POINTS} points; at most {MAX_BATCH_POINTS} are accepted in one batch (split the trajectory)"
    )
}

/// A list of at most [`MAX_BATCH_POINTS`] items, refused as soon as one more is read: a body
/// of 600,000 points is not built whole to be refused.
struct AtMostPoints<T>(Vec<T>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for AtMostPoints<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Items<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for Items<T> {
            type Value = AtMostPoints<T>;
            fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(formatter, "an array of at most {MAX_BATCH_POINTS} points")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut items: A,
            ) -> Result<Self::Value, A::Error> {
                let expected = items.size_hint().unwrap_or(0).min(MAX_BATCH_POINTS);
                let mut list = Vec::with_capacity(expected);
                while let Some(item) = items.next_element()? {
                    if list.len() == MAX_BATCH_POINTS {
                        return Err(serde::de::Error::custom(too_many_points()));
                    }
                    list.push(item);
                }
                Ok(AtMostPoints(list))
            }
        }
        deserializer.deserialize_seq(Items(std::marker::PhantomData))
    }
}

fn empty_patch() -> Box<RawValue> {
    RawValue::from_string("{}".to_string())
        .unwrap_or_else(|_| unreachable!("an empty object is JSON"))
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

/// Where a point's vehicle or effectiveness matrix came from, to place its faults inside
/// the request.
#[derive(Debug, Clone)]
enum Source<'a> {
    /// `points[index]`, patching the base vehicle (or the base effectiveness matrix);
    /// `own_failures` when the point states its own failures.
    Patch {
        index: usize,
        patch: &'a RawValue,
        own_failures: bool,
    },
    /// `vehicles[index]`.
    Full { index: usize },
}

/// A checked batch: the parts shared by every point, and the points themselves.
#[derive(Debug, Clone)]
pub struct Batch {
    request: BatchRequest,
    /// The base vehicle read once, when it is a v1 vehicle document: the typed patches of
    /// [`VehiclePatch`] apply to it without its JSON.
    base: Option<VehicleDocument>,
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
                match (&request.vehicle, &request.effectiveness) {
                    (None, None) => faults.push(InputError::new(
                        root.clone().key("vehicle"),
                        "is required with `points` (they patch it), or `effectiveness` instead",
                    )),
                    (Some(_), Some(_)) => faults.push(InputError::new(
                        root.clone().key("effectiveness"),
                        "is given with `vehicle`: give one of them",
                    )),
                    _ => {}
                }
                if request.times.is_some() {
                    faults.push(InputError::new(
                        root.clone().key("times"),
                        "is the times of `vehicles`; each of `points` states its own `t`",
                    ));
                }
                let times: Vec<f64> = points.iter().map(|point| point.t).collect();
                check_times(&mut faults, &times, |index| {
                    root.clone().key("points").index(index).key("t")
                });
                points.len()
            }
            (None, Some(vehicles)) => {
                for base in [
                    request.vehicle.as_ref().map(|_| "vehicle"),
                    request.effectiveness.as_ref().map(|_| "effectiveness"),
                ]
                .into_iter()
                .flatten()
                {
                    faults.push(InputError::new(
                        root.clone().key(base),
                        "is the base that `points` patch; `vehicles` are full vehicles",
                    ));
                }
                if let Some(times) = &request.times {
                    if times.len() != vehicles.len() {
                        faults.push(InputError::new(
                            root.clone().key("times"),
                            format!(
                                "has {} entries for {} vehicles",
                                times.len(),
                                vehicles.len()
                            ),
                        ));
                    }
                    check_times(&mut faults, times, |index| {
                        root.clone().key("times").index(index)
                    });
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
        // The heading and the options every point shares are refused once, here, not at
        // every point.
        faults.extend(mixlogic_core::heading_faults(
            request.name.as_deref(),
            request.title.as_deref(),
        ));
        if let Some(options) = &request.options {
            let dof_weights: Vec<(Dof, f64)> = options
                .dof_weights
                .iter()
                .map(|(dof, weight)| (Dof::from(*dof), *weight))
                .collect();
            faults.extend(mixlogic_core::unread_dof_weights(&dof_weights));
        }
        if count > MAX_BATCH_POINTS {
            faults.push(InputError::new(
                root.clone(),
                format!("has {count} points; at most {MAX_BATCH_POINTS} are accepted"),
            ));
        }
        let ContinuityDocument {
            jump_relative_change,
            dominant_gain_fraction,
        } = request.continuity.unwrap_or_default();
        let continuity = ContinuityOptions::new(ContinuitySpec {
            jump_relative_change,
            dominant_gain_fraction,
            condition_warning: request
                .options
                .as_ref()
                .and_then(|options| options.condition_warning),
        })
        .map_err(|errors| faults.extend(errors))
        .unwrap_or_default();
        let listed: Vec<Dof> = request.dofs.iter().copied().map(Dof::from).collect();
        let dofs = DofSet::new(&listed).map_err(|errors| {
            errors
                .into_iter()
                .map(|e| InputError::new(e.path.under(&root.clone().key("dofs")), e.message))
                .collect::<InputErrors>()
        });
        match dofs {
            Ok(dofs) if faults.is_empty() => Ok(Self {
                base: request
                    .vehicle
                    .as_ref()
                    .filter(|_| request.points.is_some())
                    .and_then(|vehicle| Object::<VehicleDocument>::deserialize(vehicle).ok())
                    .map(|Object(vehicle)| vehicle),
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
    ///
    /// A patch that [`VehiclePatch`] reads is applied to the typed base; any other (and any
    /// whose result would not be a vehicle) is merged into the base's JSON, which is then
    /// read as a vehicle, the faults found on the way.
    pub fn problem(&self, index: usize) -> Result<MixingProblem, InputErrors> {
        if let (Some(points), Some(base)) = (&self.request.points, &self.request.effectiveness) {
            let point = &points[index];
            let source = Source::Patch {
                index,
                patch: &point.patch,
                own_failures: point.failures.is_some(),
            };
            let mut given = base.clone();
            merge_patch(&mut given, &patch_json(index, &point.patch)?);
            let given =
                effectiveness_document(given).map_err(|errors| relocate(errors, &source))?;
            let request = MixingRequest {
                vehicle: None,
                effectiveness: Some(given),
                ..self.point_request(index)
            };
            return MixingProblem::new(ProblemSpec::from(request))
                .map_err(|errors| relocate(errors, &source));
        }
        let (vehicle, source) = match (&self.request.points, &self.request.vehicles) {
            (Some(points), _) => {
                let patch = &points[index].patch;
                let source = Source::Patch {
                    index,
                    patch,
                    own_failures: points[index].failures.is_some(),
                };
                let typed = self.base.as_ref().and_then(|base| {
                    serde_json::from_str::<Object<VehiclePatch>>(patch.get())
                        .ok()
                        .and_then(|Object(typed)| typed.applied_to(base))
                });
                let vehicle = match typed {
                    Some(vehicle) => Ok(vehicle),
                    None => {
                        let mut vehicle = self.request.vehicle.clone().unwrap_or(Value::Null);
                        merge_patch(&mut vehicle, &patch_json(index, patch)?);
                        vehicle_document(vehicle)
                    }
                };
                (vehicle, source)
            }
            (None, Some(vehicles)) => (
                vehicle_document(vehicles[index].clone()),
                Source::Full { index },
            ),
            (None, None) => {
                return Err(vec![InputError::new(
                    FieldPath::root(),
                    "the batch has no points",
                )]);
            }
        };
        let request = MixingRequest {
            vehicle: Some(vehicle.map_err(|errors| relocate(errors, &source))?),
            ..self.point_request(index)
        };
        MixingProblem::new(ProblemSpec::from(request)).map_err(|errors| relocate(errors, &source))
    }

    /// The single request of point `index` without its vehicle or effectiveness matrix: the
    /// batch's heading, DOFs and options, and the point's failures (its own, or the batch's).
    fn point_request(&self, index: usize) -> MixingRequest {
        let failures = self
            .request
            .points
            .as_ref()
            .and_then(|points| points[index].failures.as_ref())
            .unwrap_or(&self.request.failures);
        MixingRequest {
            name: self.request.name.clone(),
            title: self.request.title.clone(),
            dofs: self.request.dofs.clone(),
            vehicle: None,
            effectiveness: None,
            options: self.request.options.clone(),
            demands: Vec::new(),
            failures: failures.clone(),
        }
    }
}

/// The JSON of the patch of point `index`. Its text was read as JSON with the body, but the
/// body's reading checks a number's spelling, not its range: a number that fits no 64-bit
/// float is this point's fault, at its pointer (`/points/3/patch/mass`).
fn patch_json(index: usize, patch: &RawValue) -> Result<Value, InputErrors> {
    let mut reader = serde_json::Deserializer::from_str(patch.get());
    read_under(&mut reader, || {
        FieldPath::root().key("points").index(index).key("patch")
    })
    .map(|UniqueValue(patch)| patch)
}

/// Reads `from` as a `T`, its fault located under the path `at` makes (made for a fault
/// only).
fn read_under<'de, T, D>(from: D, at: impl FnOnce() -> FieldPath) -> Result<T, InputErrors>
where
    T: Deserialize<'de>,
    D: Deserializer<'de, Error = serde_json::Error>,
{
    serde_path_to_error::deserialize(from).map_err(|error| {
        let fault = data_fault(&error);
        vec![InputError::new(fault.path.under(&at()), fault.message)]
    })
}

/// Checks that the times are finite and strictly increasing: continuity is computed from
/// each point to the next, so the points must be in time order. The first time that is not
/// finite, and the first that does not exceed the one before, are reported at `path(index)`.
fn check_times(faults: &mut InputErrors, times: &[f64], path: impl Fn(usize) -> FieldPath) {
    if let Some(index) = times.iter().position(|t| !t.is_finite()) {
        faults.push(InputError::new(path(index), "must be finite"));
        return;
    }
    if let Some(index) = times.windows(2).position(|pair| pair[1] <= pair[0]) {
        let (before, after) = (times[index], times[index + 1]);
        faults.push(InputError::new(
            path(index + 1),
            format!(
                "must be greater than the time before it ({before} at {}): times must increase strictly, got {after}",
                path(index)
            ),
        ));
    }
}

/// Reads `given` as an effectiveness matrix document; its fault is located under
/// `/effectiveness`.
fn effectiveness_document(given: Value) -> Result<EffectivenessDocument, InputErrors> {
    read_under(given, || FieldPath::root().key("effectiveness")).map(|Object(given)| given)
}

/// Reads `vehicle` as a v1 vehicle; its fault is located under `/vehicle`.
fn vehicle_document(vehicle: Value) -> Result<VehicleDocument, InputErrors> {
    read_under(vehicle, || FieldPath::root().key("vehicle")).map(|Object(vehicle)| vehicle)
}

/// A member of a typed merge patch: `None` when the patch leaves it out (the base's value
/// holds), `Some(None)` when it is `null` (the member is removed), `Some(Some(value))`
/// when it sets it.
type Member<T> = Option<Option<T>>;

/// Reads a member that is present in the patch (`#[serde(default)]` makes an absent one
/// `None`).
fn member<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Member<T>, D::Error> {
    Option::<T>::deserialize(deserializer).map(Some)
}

/// The value of a member after the patch, `None` when the patched vehicle has none.
fn merged<T>(patch: Member<T>, base: Option<T>) -> Option<T> {
    match patch {
        None => base,
        Some(value) => value,
    }
}

/// The value of a member that defaults when it is absent, after the patch.
fn merged_or_default<T: Default>(patch: Member<T>, base: T) -> T {
    match patch {
        None => base,
        Some(value) => value.unwrap_or_default(),
    }
}

/// An RFC 7386 merge patch of a v1 vehicle read as typed members, so that a point costs no
/// copy of the base's JSON. It reads exactly the patches whose every member is a field of
/// the vehicle, each either `null` or a value of the field's type (`inertia` and `aero` as
/// objects of their own typed members: objects merge); any other patch is refused here and
/// takes the JSON route, which reports its faults. Arrays (`cg`, `engines`, `surfaces`) and
/// scalars replace the base's value whole, as the JSON merge would, and a `null` removes
/// the member, so that the field takes its default or, when it has none,
/// [`VehiclePatch::applied_to`] gives up.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VehiclePatch {
    #[serde(default, deserialize_with = "member")]
    title: Member<String>,
    #[serde(default, deserialize_with = "member")]
    mass: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    cg: Member<[f64; 3]>,
    #[serde(default, deserialize_with = "member")]
    inertia: Member<Object<InertiaPatch>>,
    #[serde(default, deserialize_with = "member")]
    aero: Member<Object<AeroPatch>>,
    #[serde(default, deserialize_with = "member")]
    engines: Member<Vec<Object<EngineDocument>>>,
    #[serde(default, deserialize_with = "member")]
    surfaces: Member<Vec<Object<SurfaceDocument>>>,
}

/// The typed merge patch of `inertia`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InertiaPatch {
    #[serde(default, deserialize_with = "member")]
    ixx: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    iyy: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    izz: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    ixy: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    ixz: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    iyz: Member<f64>,
}

/// The typed merge patch of `aero`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AeroPatch {
    #[serde(default, deserialize_with = "member")]
    dynamic_pressure: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    reference_area: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    chord: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    span: Member<f64>,
    #[serde(default, deserialize_with = "member")]
    moment_reference: Member<[f64; 3]>,
}

impl VehiclePatch {
    /// The vehicle `base` patched, or `None` when the result lacks a required field (the
    /// JSON route then reports it).
    fn applied_to(self, base: &VehicleDocument) -> Option<VehicleDocument> {
        let Self {
            title,
            mass,
            cg,
            inertia,
            aero,
            engines,
            surfaces,
        } = self;
        Some(VehicleDocument {
            title: match title {
                None => base.title.clone(),
                Some(title) => title.unwrap_or_default(),
            },
            mass: merged(mass, Some(base.mass))?,
            cg: merged(cg, Some(base.cg))?,
            inertia: match inertia {
                None => base.inertia,
                Some(patch) => patch?.0.applied_to(base.inertia)?,
            },
            aero: match aero {
                None => base.aero,
                Some(None) => None,
                Some(Some(Object(patch))) => Some(patch.applied_to(base.aero)?),
            },
            engines: match engines {
                None => base.engines.clone(),
                Some(list) => unwrapped(list),
            },
            surfaces: match surfaces {
                None => base.surfaces.clone(),
                Some(list) => unwrapped(list),
            },
        })
    }
}

/// The items of a patch's replacing list; `null` (no list) is the default, empty.
fn unwrapped<T>(list: Option<Vec<Object<T>>>) -> Vec<T> {
    list.unwrap_or_default()
        .into_iter()
        .map(|Object(item)| item)
        .collect()
}

impl InertiaPatch {
    fn applied_to(self, base: InertiaDocument) -> Option<InertiaDocument> {
        Some(InertiaDocument {
            ixx: merged(self.ixx, Some(base.ixx))?,
            iyy: merged(self.iyy, Some(base.iyy))?,
            izz: merged(self.izz, Some(base.izz))?,
            ixy: merged_or_default(self.ixy, base.ixy),
            ixz: merged_or_default(self.ixz, base.ixz),
            iyz: merged_or_default(self.iyz, base.iyz),
        })
    }
}

impl AeroPatch {
    /// The patched reference data; a base without any starts from an empty object.
    fn applied_to(self, base: Option<AeroDocument>) -> Option<AeroDocument> {
        Some(AeroDocument {
            dynamic_pressure: merged(self.dynamic_pressure, base.map(|a| a.dynamic_pressure))?,
            reference_area: merged(self.reference_area, base.map(|a| a.reference_area))?,
            chord: merged(self.chord, base.map(|a| a.chord))?,
            span: merged(self.span, base.map(|a| a.span))?,
            moment_reference: merged(self.moment_reference, base.and_then(|a| a.moment_reference)),
        })
    }
}

/// Moves faults found under `/vehicle` of a point's own request to where the value came from
/// in the batch request, and those under `/failures` to the point's own failures when it
/// states them.
fn relocate(errors: InputErrors, source: &Source<'_>) -> InputErrors {
    // The patch's JSON, read only for a point with faults.
    let patch = match source {
        // A patch that is not JSON is refused before any fault is relocated.
        Source::Patch { index, patch, .. } => patch_json(*index, patch).unwrap_or(Value::Null),
        Source::Full { .. } => Value::Null,
    };
    errors
        .into_iter()
        .map(|error| {
            let segments = error.path.segments();
            let first = match segments.first() {
                Some(PathSegment::Key(key)) => key.as_ref(),
                _ => return error,
            };
            let inner = &segments[1..];
            let prefix = match (first, source) {
                (
                    "failures",
                    Source::Patch {
                        index,
                        own_failures: true,
                        ..
                    },
                ) => FieldPath::root()
                    .key("points")
                    .index(*index)
                    .key("failures"),
                ("vehicle" | "effectiveness", _) => match source {
                    Source::Patch { index, .. } if supplied_by(&patch, inner) => {
                        FieldPath::root().key("points").index(*index).key("patch")
                    }
                    Source::Patch { .. } => FieldPath::root().key(first.to_string()),
                    Source::Full { index } => FieldPath::root().key("vehicles").index(*index),
                },
                _ => return error,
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

#[cfg(test)]
mod tests {
    use super::{Batch, BatchRequest, Object, VehiclePatch};
    use proptest::prelude::*;
    use serde::Deserialize;
    use serde_json::{Value, json};

    fn fixture(name: &str) -> Value {
        let path = format!(
            "{}/fixtures/{name}.request.json",
            env!("CARGO_MANIFEST_DIR")
        );
        serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("JSON")
    }

    fn batch(vehicle: &Value, patch: &Value) -> Batch {
        let request: BatchRequest = serde_json::from_str(
            &json!({
                "dofs": ["roll", "pitch", "yaw"],
                "vehicle": vehicle,
                "points": [{"t": 0.0, "patch": patch}],
            })
            .to_string(),
        )
        .expect("a batch request");
        Batch::new(request).expect("a valid batch")
    }

    /// Choices for one member of a patch: left out (`None`) or one of `values`.
    fn member(values: Vec<Value>) -> impl Strategy<Value = Option<Value>> {
        proptest::option::of(proptest::sample::select(values))
    }

    fn patches(engine: Value, surface: Value) -> impl Strategy<Value = Value> {
        let mut broken_engine = engine.clone();
        broken_engine["gimbal"] = Value::Null;
        let mut unknown_engine = engine.clone();
        unknown_engine["thrusts"] = json!(1.0);
        let members = (
            member(vec![json!(null), json!("T"), json!(3)]),
            member(vec![
                json!(null),
                json!(5000.0),
                json!(-1.0),
                json!(0),
                json!("heavy"),
                json!({"a": null}),
                json!([1]),
            ]),
            member(vec![
                json!(null),
                json!([1.0, 2, 3]),
                json!([1, 2]),
                json!([1, "x", 3]),
                json!({}),
            ]),
            member(vec![
                json!(null),
                json!({}),
                json!({"ixx": null}),
                json!({"ixy": null, "iyz": null}),
                json!({"ixx": 2.5e4, "ixz": 100}),
                json!({"izz": -5}),
                json!({"bogus": 1}),
                json!([1, 2, 3, 4, 5, 6]),
                json!(7),
            ]),
            member(vec![
                json!(null),
                json!({}),
                json!({"dynamic_pressure": 500}),
                json!({"chord": null}),
                json!({"dynamic_pressure": 1, "reference_area": 2, "chord": 3, "span": 4}),
                json!({"dynamic_pressure": "x"}),
                json!({"moment_reference": [-17.5, 0.0, -1.0]}),
                json!({"moment_reference": null, "span": 40}),
                json!({"moment_reference": [1, 2]}),
                json!([1, 2, 3, 4]),
            ]),
            member(vec![
                json!(null),
                json!([]),
                json!([engine]),
                json!([broken_engine]),
                json!([unknown_engine]),
                json!([5]),
                json!({"a": null}),
            ]),
            member(vec![
                json!(null),
                json!([]),
                json!([surface]),
                json!([{"name": "X"}]),
            ]),
            member(vec![json!(1), json!(null)]),
        );
        let whole = proptest::sample::select(vec![json!(null), json!([]), json!(5)]);
        prop_oneof![
            20 => members.prop_map(|(title, mass, cg, inertia, aero, engines, surfaces, typo)| {
                let mut patch = serde_json::Map::new();
                for (key, value) in [
                    ("title", title),
                    ("mass", mass),
                    ("cg", cg),
                    ("inertia", inertia),
                    ("aero", aero),
                    ("engines", engines),
                    ("surfaces", surfaces),
                    ("mas", typo),
                ] {
                    if let Some(value) = value {
                        patch.insert(key.to_string(), value);
                    }
                }
                Value::Object(patch)
            }),
            1 => whole,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

        /// The typed patch gives what the JSON merge gives: the same problem, or the same
        /// faults at the same pointers.
        #[test]
        fn a_typed_patch_equals_the_json_merge(
            base in 0..3usize,
            patch in patches(
                fixture("reentry_6dof")["vehicle"]["engines"][0].clone(),
                fixture("reentry_6dof")["vehicle"]["surfaces"][0].clone(),
            ),
        ) {
            let mut vehicle = fixture(["reentry_6dof", "multi_boost_6dof", "shuttle_ascent_3rot"][base])["vehicle"].clone();
            if base == 2 {
                vehicle["aero"] = Value::Null;
            }
            let typed = batch(&vehicle, &patch);
            prop_assert!(typed.base.is_some());
            let mut merged = typed.clone();
            merged.base = None;
            prop_assert_eq!(typed.problem(0), merged.problem(0), "patch {}", patch);
        }
    }

    /// One point over the limit is refused at its list, by the count of a long body and by
    /// the parser's own bound alike.
    #[test]
    fn a_list_over_the_point_limit_is_refused_at_its_pointer() {
        let limit = super::MAX_BATCH_POINTS;
        for (list, item) in [("points", json!({"t": 0})), ("times", json!(0))] {
            let mut request =
                json!({"dofs": ["roll"], "vehicles": [], list: vec![item; limit + 1000]});
            if list == "points" {
                request.as_object_mut().unwrap().remove("vehicles");
            }
            let bytes = request.to_string().into_bytes();
            let counted = super::count_points(&bytes).expect("over the limit");
            assert_eq!(counted.path.to_string(), format!("/{list}"));
            let Err(super::RequestError::Invalid(parsed)) =
                crate::wire::parse::parse_document::<BatchRequest>(&bytes)
            else {
                panic!("refused by the parser");
            };
            assert_eq!(parsed[0].path.to_string(), format!("/{list}"), "{parsed:?}");
            assert_eq!(parsed[0].message, counted.message);
            // Shorter than the bodies that are counted first: the parser refuses it alone.
            assert!(bytes.len() <= limit * super::COUNTED_POINT_BYTES);
            let Err(super::RequestError::Invalid(refused)) = super::parse_batch(&bytes) else {
                panic!("refused");
            };
            assert_eq!(refused, parsed);
        }
        let under = json!({"dofs": ["roll"], "points": vec![json!({"t": 0}); limit]});
        assert!(super::count_points(under.to_string().as_bytes()).is_none());
    }

    /// A member that the batch's form does not read is refused at its pointer, not ignored:
    /// `times` beside `points`, which state their own, and a base beside `vehicles`.
    #[test]
    fn a_member_the_form_does_not_read_is_refused() {
        let vehicle = fixture("multi_boost_6dof")["vehicle"].clone();
        for (request, pointer) in [
            (
                json!({"dofs": ["roll"], "vehicle": vehicle, "points": [{"t": 0}], "times": [3]}),
                "/times",
            ),
            (
                json!({"dofs": ["roll"], "vehicle": {"mass": "heavy"}, "vehicles": [vehicle]}),
                "/vehicle",
            ),
            (
                json!({"dofs": ["roll"], "effectiveness": {}, "vehicles": [vehicle]}),
                "/effectiveness",
            ),
        ] {
            let Err(super::RequestError::Invalid(faults)) =
                super::parse_batch(request.to_string().as_bytes())
            else {
                panic!("refused: {request}");
            };
            let pointers: Vec<String> = faults.iter().map(|f| f.path.to_string()).collect();
            assert_eq!(pointers, [pointer], "{faults:?}");
        }
        let null_members = json!({"dofs": ["roll"], "vehicle": null, "effectiveness": null,
                                  "vehicles": [vehicle], "times": [0.5]});
        assert!(super::parse_batch(null_members.to_string().as_bytes()).is_ok());
    }

    /// A member given twice is refused at its pointer wherever it is, as in a typed
    /// document: in the base vehicle, a full vehicle, a typed patch or a patch merged as
    /// JSON into a base effectiveness matrix. Nothing is kept of the first.
    #[test]
    fn a_member_given_twice_is_refused_at_its_pointer() {
        let vehicle = fixture("multi_boost_6dof")["vehicle"].to_string();
        let twice = vehicle.replacen('{', r#"{"mass": 1.0,"#, 1);
        for (body, pointer) in [
            (
                format!(r#"{{"dofs": ["roll"], "vehicle": {twice}, "points": [{{"t": 0}}]}}"#),
                "/vehicle/mass",
            ),
            (
                format!(r#"{{"dofs": ["roll"], "vehicles": [{vehicle}, {twice}]}}"#),
                "/vehicles/1/mass",
            ),
        ] {
            let Err(super::RequestError::Invalid(faults)) = super::parse_batch(body.as_bytes())
            else {
                panic!("refused: {pointer}");
            };
            let pointers: Vec<String> = faults.iter().map(|f| f.path.to_string()).collect();
            assert_eq!(pointers, [pointer], "{faults:?}");
            assert!(
                faults[0].message.contains("duplicate field `mass`"),
                "{faults:?}"
            );
        }
        let typed = format!(
            r#"{{"dofs": ["roll"], "vehicle": {vehicle},
                "points": [{{"t": 0}}, {{"t": 1, "patch": {{"mass": 9e4, "mass": 8e4}}}}]}}"#
        );
        let stated = r#"{"dofs": ["roll"],
            "effectiveness": {"matrix": [[1.0]], "outputs": [{"name": "a", "min": -1.0, "max": 1.0}]},
            "points": [{"t": 0}, {"t": 1, "patch": {"matrix": [[2.0]], "matrix": [[3.0]]}}]}"#;
        for (body, pointer) in [
            (typed.as_str(), "/points/1/patch/mass"),
            (stated, "/points/1/patch/matrix"),
        ] {
            let batch = super::parse_batch(body.as_bytes()).expect("a batch");
            assert!(batch.problem(0).is_ok(), "{pointer}");
            let faults = batch.problem(1).expect_err("refused");
            let pointers: Vec<String> = faults.iter().map(|f| f.path.to_string()).collect();
            assert_eq!(pointers, [pointer], "{faults:?}");
        }
    }

    /// The body's reading checks a number's spelling only: one that fits no float is the
    /// fault of its point alone, at its pointer, and the other points are computed.
    #[test]
    fn a_number_out_of_range_is_its_points_fault() {
        let vehicle = fixture("multi_boost_6dof")["vehicle"].to_string();
        let body = format!(
            r#"{{"dofs": ["roll", "pitch", "yaw"], "vehicle": {vehicle},
                "points": [{{"t": 0, "patch": {{"mass": 95000}}}},
                           {{"t": 1, "patch": {{"inertia": {{"ixx": 1e400}}}}}}]}}"#
        );
        let batch = super::parse_batch(body.as_bytes()).expect("a batch");
        assert!(batch.problem(0).is_ok());
        let faults = batch.problem(1).expect_err("out of range");
        assert_eq!(faults.len(), 1, "{faults:?}");
        assert_eq!(faults[0].path.to_string(), "/points/1/patch/inertia/ixx");
        assert!(faults[0].message.contains("out of range"), "{faults:?}");
    }

    #[test]
    fn a_trajectory_patch_is_read_typed() {
        let patch =
            json!({"aero": {"dynamic_pressure": 400.5}, "mass": 101000, "cg": [-96.0, 0.3, -4.5]});
        let vehicle = fixture("reentry_6dof")["vehicle"].clone();
        let Object(typed) = Object::<VehiclePatch>::deserialize(&patch).expect("typed");
        let batch = batch(&vehicle, &patch);
        assert!(
            typed
                .applied_to(batch.base.as_ref().expect("a typed base"))
                .is_some()
        );
    }
}
