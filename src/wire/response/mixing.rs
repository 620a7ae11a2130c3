//! The result document: what `POST /v1/mixing` and `mixlogic compute` return, and the body
//! of a rank-deficiency refusal.

use faer::Mat;
use mixlogic_core::MixingReport;
use mixlogic_core::allocation::Reconfiguration;
use mixlogic_core::allocation::failures::failed_output;
use mixlogic_core::allocation::weights::Weights;
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::effectiveness::{Effectiveness, OutputLabel};
use mixlogic_core::format::Heading;
use mixlogic_core::mixing::{Direction, Mixing, RankReport};
use mixlogic_core::saturation::SaturationCheck;
use serde::Serialize;
use serde::ser::{SerializeMap, SerializeSeq};
use std::sync::Arc;
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Schema, SchemaType, Type};
use utoipa::{PartialSchema, ToSchema};

/// One value per DOF, serialized as a JSON object in canonical DOF order.
#[derive(Debug, Clone, PartialEq)]
pub struct PerDof<T>(pub Vec<(Dof, T)>);

impl<T: Serialize> Serialize for PerDof<T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (dof, value) in &self.0 {
            map.serialize_entry(dof.name(), value)?;
        }
        map.end()
    }
}

/// The schema of a [`PerDof`] whose values have the schema `value`: an object with one
/// optional member per DOF.
fn per_dof_schema(value: RefOr<Schema>, meaning: &str) -> Schema {
    let mut object = ObjectBuilder::new().description(Some(format!(
        "{meaning}: one member per DOF of the result (roll, pitch, yaw, ax, ay, az), keyed by \
         the DOF's name."
    )));
    for dof in Dof::ALL {
        object = object.property(dof.name(), value.clone());
    }
    object
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
        .into()
}

/// The schema of a [`PerDof`] of `T` documents: an object with one optional `T` member per
/// DOF.
pub fn per_dof_documents<T: ToSchema>() -> Schema {
    per_dof_schema(T::schema(), "Documents")
}

/// The schema of a `PerDof<f64>`.
pub fn per_dof_numbers() -> Schema {
    per_dof_schema(f64::schema(), "Numbers")
}

/// The schema of a `PerDof<Option<f64>>`: per DOF a number, or null where it has none.
pub fn per_dof_numbers_or_nulls() -> Schema {
    per_dof_schema(
        <Option<f64>>::schema(),
        "Numbers, or null where there is none",
    )
}

/// The schema of an `Option<PerDof<f64>>`: a number per DOF, or null for none at all.
pub fn per_dof_numbers_or_null() -> Schema {
    or_null(per_dof_numbers())
}

/// The schema of an `Option<PerDof<Option<f64>>>`: per DOF a number or null, or null for
/// none at all.
pub fn per_dof_ratios_or_null() -> Schema {
    or_null(per_dof_numbers_or_nulls())
}

/// `object`'s schema, null allowed too.
fn or_null(object: Schema) -> Schema {
    match object {
        Schema::Object(mut object) => {
            object.schema_type = SchemaType::from_iter([Type::Object, Type::Null]);
            Schema::Object(object)
        }
        other => other,
    }
}

/// The schema of a list of `PerDof<f64>` unit vectors.
fn unit_directions() -> Schema {
    utoipa::openapi::schema::ArrayBuilder::new()
        .description(Some(
            "The same directions as unit vectors over the demanded DOFs, keyed by DOF name.",
        ))
        .items(RefOr::T(per_dof_schema(
            f64::schema(),
            "Unit-vector components",
        )))
        .into()
}

/// The schema of a `PerDof<String>`.
fn per_dof_names() -> Schema {
    per_dof_schema(String::schema(), "Names")
}

/// One row of Kmix.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct OutputDocument {
    /// Flixan's label, e.g. `Dy(engine): 1 Pitch Deflection`.
    #[schema(value_type = String)]
    pub label: Displayed<OutputLabel>,
    /// Name of the engine or surface.
    #[schema(value_type = String)]
    pub effector: Arc<str>,
    /// `pitch_gimbal`, `yaw_gimbal`, `single_gimbal`, `throttle` or `surface`.
    pub kind: &'static str,
    /// The command's upper limit δmax, in `unit`.
    pub max: f64,
    /// The command's lower limit δmin, in `unit`, when it is not −max (a jet that only
    /// pushes: 0). Absent: the limits are ±max. Rows of `matrix` are those of
    /// `normalized_matrix` times max(|min|, max).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// `rad` (gimbals, surfaces), `fraction` (throttles, of nominal thrust), or a stated
    /// output's own unit.
    #[schema(value_type = String)]
    pub unit: std::borrow::Cow<'static, str>,
    /// Present and true when the output's effector failed: it is out of the allocation and
    /// its row of every matrix is exactly 0.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub failed: bool,
    /// Present and true when the output's engine is off at this flight condition (thrust
    /// 0): its row of every matrix is exactly 0 and the others are solved without it; its
    /// `max` is unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub off: bool,
}

/// What failures and weights did to the mixing logic.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ReconfigurationDocument {
    /// Names of the failed effectors, in output order.
    pub failed_effectors: Vec<String>,
    /// Per output, the position a failed output is held at (rad or fraction; 0 when off),
    /// null for a free output.
    pub held_commands: Vec<Option<f64>>,
    /// The accelerations the stuck outputs cause, in the order of `dofs` (each DOF's
    /// acceleration unit); zero without stuck outputs.
    pub disturbance: Vec<f64>,
    /// Per output, the command (rad or fraction) of the free outputs that cancels the
    /// disturbance, −Kmix·disturbance; 0 on failed rows. The linear law is then
    /// held + offset + Kmix·demand.
    pub offset_commands: Vec<f64>,
    /// Whether the offset stays within every limit, so that the disturbance is cancelled
    /// with the free effectors' linear authority.
    pub offset_within_limits: bool,
    /// Effort weight per effector name (1 unless weighted), as the request's
    /// `options.effector_weights`.
    pub effector_weights: std::collections::BTreeMap<String, f64>,
    /// Demand-error weight per DOF name (1 unless weighted), as the request's
    /// `options.dof_weights`.
    #[schema(schema_with = per_dof_numbers)]
    pub dof_weights: PerDof<f64>,
}

impl ReconfigurationDocument {
    /// The document of `reconfiguration` of `mixing`'s outputs, under `weights`; the outputs
    /// marked in `off` (engines at zero thrust) are off, not failed.
    pub fn new(
        mixing: &Mixing,
        reconfiguration: &Reconfiguration,
        weights: &Weights,
        off: &[bool],
    ) -> Self {
        let outputs = &mixing.effectiveness.outputs;
        let mut failed_effectors: Vec<String> = Vec::new();
        for (index, (output, state)) in outputs.iter().zip(&reconfiguration.states).enumerate() {
            if failed_output(*state, off, index)
                && !failed_effectors
                    .iter()
                    .any(|name| **name == *output.effector_name)
            {
                failed_effectors.push(output.effector_name.to_string());
            }
        }
        Self {
            failed_effectors,
            held_commands: outputs
                .iter()
                .zip(&reconfiguration.states)
                .map(|(output, state)| state.held().map(|u| u * output.max))
                .collect(),
            disturbance: reconfiguration.disturbance.clone(),
            offset_commands: reconfiguration.offset_commands.clone(),
            offset_within_limits: reconfiguration.offset_within_limits,
            effector_weights: outputs
                .iter()
                .zip(weights.effector_weights())
                .map(|(output, weight)| (output.effector_name.to_string(), *weight))
                .collect(),
            dof_weights: per_dof(mixing.dofs(), weights.dof_weights().iter().copied()),
        }
    }
}

/// Diagnostics of a mixing matrix.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DiagnosticsDocument {
    /// Numerical rank of A.
    pub rank: usize,
    /// Singular values of A, largest first.
    pub singular_values: Vec<f64>,
    /// The absolute threshold a singular value had to exceed to count toward the rank.
    pub rank_threshold: f64,
    /// σmax/σmin, dimensionless.
    pub condition_number: f64,
    /// max |A·Kn − I| (eq. 6.5 in docs/method.md).
    pub identity_residual: f64,
    /// Per DOF, the largest positive demand Kmix serves on that axis alone before the first
    /// effector reaches its limit, in the DOF's acceleration unit.
    #[schema(schema_with = per_dof_numbers)]
    pub max_demand: PerDof<f64>,
    /// Per DOF, the largest negative demand (its magnitude) Kmix serves on that axis alone;
    /// present only when some output's limits are not symmetric (else it equals
    /// `max_demand`). 0 where a one-sided output would have to go the way it cannot.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = per_dof_numbers)]
    pub max_demand_negative: Option<PerDof<f64>>,
    /// Per DOF, the effector that reaches its limit first.
    #[schema(schema_with = per_dof_names)]
    pub limiting_effector: PerDof<Arc<str>>,
    /// Per DOF, the label of the output that reaches its limit first.
    #[schema(schema_with = per_dof_names)]
    pub limiting_output: PerDof<Displayed<OutputLabel>>,
}

/// The saturation check of one demand.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SaturationDocument {
    /// The demand, in the order of the result's `dofs`.
    pub demand: Vec<f64>,
    /// Kmix·demand per output, rad or fraction, unclipped.
    pub commands: Vec<f64>,
    /// Per output, the command as a share of the limit on its side (command / max when
    /// positive, command / min when negative; |command| / max for symmetric limits); null
    /// for a command toward a limit of 0 (a jet asked to pull); 0 for a command of
    /// round-off size beside the largest (it heads for neither limit).
    pub utilization: Vec<Option<f64>>,
    /// Labels of the outputs whose utilization exceeds 1.
    #[schema(value_type = Vec<String>)]
    pub saturated: Vec<Displayed<OutputLabel>>,
    /// Per saturated output (in the order of `saturated`), the limit it passed: `min` or
    /// `max`.
    pub saturated_limit: Vec<&'static str>,
    /// How far the demand scales before the first saturation: 1 / max utilization; null for
    /// a zero demand. With failures, the largest s ≥ 0 that keeps held + offset + s·Kmix·d
    /// within every limit, and 0 when the offset that cancels a stuck effector's
    /// disturbance is past a limit already.
    pub scale_to_first_saturation: Option<f64>,
    /// A·clip(Kn·demand): accelerations achieved with every command held within its limit,
    /// in the order of `dofs`.
    pub achieved: Vec<f64>,
}

/// The result of a mixing request: every member, unless `?fields=` names the ones to send.
// It borrows the report it is written from: nothing is copied to write it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MixingDocument<'a> {
    /// Short name of the matrix (`Kmix` unless the request named it): the request's own,
    /// also when the result came from the cache.
    pub name: &'a str,
    /// Title of the matrix (`Mixing Logic for <vehicle title>` unless the request gave one):
    /// the request's own, also when the result came from the cache.
    pub title: &'a str,
    /// The controlled directions in canonical order (roll, pitch, yaw, ax, ay, az): the
    /// columns of `matrix`.
    pub dofs: Vec<&'static str>,
    /// Flixan's input labels, one per DOF.
    pub inputs: Vec<&'static str>,
    /// One per row of `matrix`.
    pub outputs: Vec<OutputDocument>,
    /// Kmix = D_max·Aᵀ(AAᵀ)⁻¹ (eq. 6.4 in docs/method.md): rows = outputs, columns = dofs; rad or
    /// fraction per unit demand.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub matrix: Rows<'a>,
    /// Kn = Aᵀ(AAᵀ)⁻¹: normalized commands per unit demand, same shape as `matrix`.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub normalized_matrix: Rows<'a>,
    /// A (eq. 6.3 in docs/method.md): rows = dofs, columns = outputs; accelerations per full-scale
    /// input.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub effectiveness: Rows<'a>,
    /// Rank, conditioning, open-loop check and per-DOF authority of the matrix.
    pub diagnostics: DiagnosticsDocument,
    /// Sentences about the vehicle and the matrix worth a look (an effector that produces
    /// no output, an ill-conditioned matrix).
    pub warnings: &'a [String],
    /// One check per requested demand; absent when no demand was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation: Option<Vec<SaturationDocument>>,
    /// The failures' held positions, disturbance and cancelling offset, and the weights;
    /// absent when the request gave neither failures nor weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reconfiguration: Option<ReconfigurationDocument>,
}

/// A matrix, serialized as an array of its rows, straight from the matrix.
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a>(pub &'a Mat<f64>);

impl Serialize for Rows<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let matrix = self.0;
        let mut rows = serializer.serialize_seq(Some(matrix.nrows()))?;
        for i in 0..matrix.nrows() {
            rows.serialize_element(&Row { matrix, i })?;
        }
        rows.end()
    }
}

/// Row `i` of `matrix`, serialized as an array.
struct Row<'a> {
    matrix: &'a Mat<f64>,
    i: usize,
}

impl Serialize for Row<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let Self { matrix, i } = *self;
        let mut row = serializer.serialize_seq(Some(matrix.ncols()))?;
        for j in 0..matrix.ncols() {
            row.serialize_element(&matrix[(i, j)])?;
        }
        row.end()
    }
}

/// A value written as the JSON string of its `Display`, straight into the document (an
/// output's label, a cache key): no `String` is made for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Displayed<T>(pub T);

impl<T: std::fmt::Display> Serialize for Displayed<T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(&self.0)
    }
}

/// Row-major nested vectors of a matrix.
pub fn rows_of(matrix: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..matrix.nrows())
        .map(|i| (0..matrix.ncols()).map(|j| matrix[(i, j)]).collect())
        .collect()
}

pub(crate) fn per_dof<T>(dofs: DofSet, values: impl IntoIterator<Item = T>) -> PerDof<T> {
    PerDof(dofs.iter().zip(values).collect())
}

impl SaturationDocument {
    pub fn new(mixing: &Mixing, check: &SaturationCheck) -> Self {
        let outputs = &mixing.effectiveness.outputs;
        Self {
            demand: check.demand.clone(),
            commands: check.commands.clone(),
            utilization: check
                .utilization
                .iter()
                .map(|share| share.is_finite().then_some(*share))
                .collect(),
            saturated: check
                .saturated
                .iter()
                .map(|&i| Displayed(outputs[i].label()))
                .collect(),
            saturated_limit: check
                .saturated_low
                .iter()
                .map(|&low| if low { "min" } else { "max" })
                .collect(),
            scale_to_first_saturation: check.scale_to_first_saturation,
            achieved: check.achieved.clone(),
        }
    }
}

impl OutputDocument {
    /// One document per output (row) of `mixing`, marked failed by `reconfiguration` and
    /// off by `off` (one flag per output; empty when no engine is off).
    pub fn all(
        mixing: &Mixing,
        reconfiguration: Option<&Reconfiguration>,
        off: &[bool],
    ) -> Vec<Self> {
        mixing
            .effectiveness
            .outputs
            .iter()
            .enumerate()
            .map(|(index, output)| OutputDocument {
                label: Displayed(output.label()),
                effector: Arc::clone(&output.effector_name),
                kind: output.kind.name(),
                max: output.max_command(),
                min: (!output.bounds.is_symmetric()).then(|| output.min_command()),
                unit: match &output.unit {
                    Some(unit) => unit.to_string().into(),
                    None => output.kind.unit().into(),
                },
                failed: reconfiguration.is_some_and(|r| failed_output(r.states[index], off, index)),
                off: off.get(index).copied().unwrap_or(false),
            })
            .collect()
    }

    /// Whether the `outputs` of `a` and `b` are the same documents: the same outputs (each
    /// effector by name, kind, limits and unit, in the same rows), failed and off alike.
    /// Compared without writing either.
    pub fn same_for(a: &MixingReport, b: &MixingReport) -> bool {
        fn flags(report: &MixingReport) -> impl Iterator<Item = (bool, bool)> + '_ {
            let states = report
                .reconfiguration
                .as_ref()
                .map(|reconfigured| &reconfigured.reconfiguration.states);
            let off = &report.off;
            (0..report.mixing.effectiveness.outputs.len()).map(move |index| {
                (
                    states.is_some_and(|states| failed_output(states[index], off, index)),
                    off.get(index).copied().unwrap_or(false),
                )
            })
        }
        let (outputs_a, outputs_b) = (
            &a.mixing.effectiveness.outputs,
            &b.mixing.effectiveness.outputs,
        );
        (Arc::ptr_eq(outputs_a, outputs_b) || outputs_a == outputs_b) && flags(a).eq(flags(b))
    }
}

impl DiagnosticsDocument {
    /// The diagnostics of `mixing`.
    pub fn new(mixing: &Mixing) -> Self {
        let dofs = mixing.dofs();
        let outputs = &mixing.effectiveness.outputs;
        let diagnostics = &mixing.diagnostics;
        Self {
            rank: diagnostics.rank.rank,
            singular_values: diagnostics.rank.singular_values.clone(),
            rank_threshold: diagnostics.rank.rank_threshold,
            condition_number: diagnostics.condition_number,
            identity_residual: diagnostics.identity_residual,
            max_demand: per_dof(dofs, diagnostics.max_demand.iter().copied()),
            max_demand_negative: outputs
                .iter()
                .any(|output| !output.bounds.is_symmetric())
                .then(|| per_dof(dofs, diagnostics.max_demand_negative.iter().copied())),
            limiting_effector: per_dof(
                dofs,
                diagnostics
                    .limiting_output
                    .iter()
                    .map(|&i| Arc::clone(&outputs[i].effector_name)),
            ),
            limiting_output: per_dof(
                dofs,
                diagnostics
                    .limiting_output
                    .iter()
                    .map(|&i| Displayed(outputs[i].label())),
            ),
        }
    }
}

impl<'a> MixingDocument<'a> {
    /// The document of `report` answering a request headed `heading`.
    pub fn new(report: &'a MixingReport, heading: &'a Heading) -> Self {
        let mixing = &report.mixing;
        Self {
            name: &heading.name,
            title: &heading.title,
            dofs: Self::dofs_of(report),
            inputs: Self::inputs_of(report),
            outputs: Self::outputs_of(report),
            matrix: Rows(&mixing.matrix),
            normalized_matrix: Rows(&mixing.normalized),
            effectiveness: Rows(&mixing.effectiveness.matrix),
            diagnostics: DiagnosticsDocument::new(mixing),
            warnings: &report.warnings,
            saturation: Self::saturation_of(report),
            reconfiguration: Self::reconfiguration_of(report),
        }
    }

    /// The `dofs` member of `report`'s document.
    pub fn dofs_of(report: &MixingReport) -> Vec<&'static str> {
        report.mixing.dofs().iter().map(Dof::name).collect()
    }

    /// The `inputs` member of `report`'s document.
    pub fn inputs_of(report: &MixingReport) -> Vec<&'static str> {
        report.mixing.dofs().iter().map(Dof::input_label).collect()
    }

    /// The `outputs` member of `report`'s document.
    pub fn outputs_of(report: &MixingReport) -> Vec<OutputDocument> {
        OutputDocument::all(
            &report.mixing,
            report
                .reconfiguration
                .as_ref()
                .map(|reconfigured| &reconfigured.reconfiguration),
            &report.off,
        )
    }

    /// The `saturation` member of `report`'s document: `None` without demands.
    pub fn saturation_of(report: &MixingReport) -> Option<Vec<SaturationDocument>> {
        (!report.saturation.is_empty()).then(|| {
            report
                .saturation
                .iter()
                .map(|check| SaturationDocument::new(&report.mixing, check))
                .collect()
        })
    }

    /// The `reconfiguration` member of `report`'s document: `None` unless the request
    /// stated failures or weights.
    pub fn reconfiguration_of(report: &MixingReport) -> Option<ReconfigurationDocument> {
        report
            .reconfiguration
            .as_ref()
            .filter(|reconfigured| {
                stated(
                    &reconfigured.reconfiguration,
                    &reconfigured.weights,
                    &report.mixing.effectiveness,
                    &report.off,
                )
            })
            .map(|reconfigured| {
                ReconfigurationDocument::new(
                    &report.mixing,
                    &reconfigured.reconfiguration,
                    &reconfigured.weights,
                    &report.off,
                )
            })
    }
}

/// Whether the request stated failures or weights that `reconfiguration` and `weights`
/// apply to `effectiveness`, with `off` marking the outputs of engines that are off: an
/// engine off alone reconfigures the pseudo-inverse too, but is said by `outputs`. The one
/// rule of whether an answer has a `reconfiguration` member.
pub(crate) fn stated(
    reconfiguration: &Reconfiguration,
    weights: &Weights,
    effectiveness: &Effectiveness,
    off: &[bool],
) -> bool {
    reconfiguration
        .states
        .iter()
        .enumerate()
        .any(|(index, state)| failed_output(*state, off, index))
        || *weights != Weights::uniform(effectiveness)
}

/// The diagnostics carried by a rank-deficiency refusal.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RankDeficiencyDocument {
    /// Numerical rank of A: how many independent directions the effectors reach.
    pub rank: usize,
    /// How many directions were demanded.
    pub required_rank: usize,
    /// Singular values of A, largest first.
    pub singular_values: Vec<f64>,
    /// The absolute threshold a singular value had to exceed to count toward the rank.
    pub rank_threshold: f64,
    /// σmax/σmin; null when infinite.
    pub condition_number: Option<f64>,
    /// The directions no effector reaches, in DOF terms (`roll`, `0.71 roll - 0.71 yaw`).
    pub unreachable: Vec<String>,
    /// The same directions as unit vectors over the demanded DOFs.
    #[schema(schema_with = unit_directions)]
    pub unreachable_directions: Vec<PerDof<f64>>,
}

impl RankDeficiencyDocument {
    /// The diagnostics of a rank-deficient A of `report`, whose left null space `unreachable`
    /// spans: the DOFs required are the rank plus the directions no effector reaches.
    pub fn new(report: &RankReport, unreachable: &[Direction]) -> Self {
        Self {
            rank: report.rank,
            required_rank: report.rank + unreachable.len(),
            singular_values: report.singular_values.clone(),
            rank_threshold: report.rank_threshold,
            condition_number: report.condition_number,
            unreachable: unreachable.iter().map(Direction::describe).collect(),
            unreachable_directions: unreachable
                .iter()
                .map(|d| PerDof(d.components.clone()))
                .collect(),
        }
    }
}

/// `POST /v1/mixing` and `GET /v1/mixing/{cache_key}`: the result document with its cache
/// key.
///
/// The service stores the document once and writes `cache_key` and `cached` after it per
/// response ([`with_cache_fields`]); this type is the schema of that body, and a test holds
/// the two to the same JSON. Every member is there unless `?fields=` leaves it out;
/// `cache_key` always is.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MixingResponse<'a> {
    /// The result document.
    #[serde(flatten)]
    pub document: MixingDocument<'a>,
    /// The result's key in the cache: 64 hex digits of a BLAKE3 hash of the validated
    /// request (defaults applied, DOFs as a set) and the method version. The same request
    /// gets the same key on every replica; `GET /v1/mixing/{cache_key}` fetches it again.
    pub cache_key: String,
    /// Whether the result came from the cache rather than being computed for this request.
    pub cached: bool,
}

/// `POST /v1/saturation`: the saturation check of every demand.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SaturationResponse {
    /// The controlled directions in canonical order (roll, pitch, yaw, ax, ay, az): the
    /// order of every `demand` and `achieved`.
    pub dofs: Vec<&'static str>,
    /// One per command, in the order of every `commands` and `utilization`.
    pub outputs: Vec<OutputDocument>,
    /// One check per demand, in request order.
    pub saturation: Vec<SaturationDocument>,
    /// Sentences about the vehicle and the matrix worth a look.
    pub warnings: Vec<String>,
}

impl SaturationResponse {
    /// The saturation part of `report`.
    pub fn new(report: &MixingReport) -> Self {
        let heading = Heading {
            name: String::new(),
            title: String::new(),
        };
        let MixingDocument {
            dofs,
            outputs,
            saturation,
            warnings,
            ..
        } = MixingDocument::new(report, &heading);
        Self {
            dofs,
            outputs,
            saturation: saturation.unwrap_or_default(),
            warnings: warnings.to_vec(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_serialize_as_nested_vectors_of_the_rows() {
        let matrix = Mat::from_fn(3, 2, |i, j| (i * 2 + j) as f64 / 7.0 - 0.5);
        assert_eq!(
            serde_json::to_string(&Rows(&matrix)).unwrap(),
            serde_json::to_string(&rows_of(&matrix)).unwrap()
        );
        let empty = Mat::<f64>::zeros(0, 4);
        assert_eq!(serde_json::to_string(&Rows(&empty)).unwrap(), "[]");
    }
}
