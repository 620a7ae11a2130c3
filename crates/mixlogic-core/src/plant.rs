//! What a problem allocates over: a vehicle, whose effectiveness matrix A follows from its
//! mass properties and effectors (eq. 1.1 to 6.3 in docs/method.md), or an effectiveness
//! matrix B stated directly (from an aircraft model, a multicopter mixer, a published test
//! case), with each output's limits.
//!
//! A stated B holds accelerations per unit of each output, rows in the request's DOF order.
//! It is normalized like a vehicle's outputs: column i of A is B's column times
//! δscale_i = max(|min_i|, |max_i|), so that for outputs from 0 to 1 A = B and Kmix = D·Kn is
//! the plain pseudo-inverse of B on the outputs' own scale.

use crate::dof::{Dof, DofSet};
use crate::effectiveness::{Bounds, CommandLimits, Effectiveness, EffectorRef, Output, OutputKind};
use crate::input_error::{Faults, FieldPath, InputErrors};
use crate::tolerances::{MAX_ABS_INPUT, MAX_EFFECTORS};
use crate::vehicle::Vehicle;
use faer::Mat;
use std::sync::Arc;

/// One output of a stated effectiveness matrix, as a request states it.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenOutputSpec {
    /// Unique among the outputs: the handle of failures and weights.
    pub name: String,
    /// The lowest command, in the output's unit; ≤ 0 (the point B linearizes about must be
    /// admissible).
    pub min: f64,
    /// The highest command, in the output's unit; ≥ 0 and > min.
    pub max: f64,
    /// The output's unit, free text (`N`, `rad`, `fraction`); `None`: `unit`.
    pub unit: Option<String>,
}

/// A stated effectiveness matrix, not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenEffectivenessSpec {
    /// B, one row per DOF in the order the request lists its DOFs, one column per output:
    /// accelerations (rad/s² or length/s²) per unit of each output.
    pub matrix: Vec<Vec<f64>>,
    pub outputs: Vec<GivenOutputSpec>,
}

/// A stated effectiveness matrix that passed every rule.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenEffectiveness {
    /// The DOFs B's rows stand for, canonical order.
    dofs: DofSet,
    /// B per output (column), rows in canonical DOF order.
    columns: Vec<Vec<f64>>,
    outputs: Vec<GivenOutputSpec>,
}

impl GivenEffectiveness {
    /// Checks `spec` for the DOFs `listed` (request order) at `at`: one row per DOF, one
    /// value per output in each, finite and within ±[`MAX_ABS_INPUT`]; at least one and at
    /// most [`MAX_EFFECTORS`] outputs, names non-empty and unique, min ≤ 0 ≤ max, min < max.
    pub fn new(
        spec: GivenEffectivenessSpec,
        listed: &[Dof],
        dofs: DofSet,
        at: &FieldPath,
    ) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        let n = spec.outputs.len();
        let outputs_at = at.clone().key("outputs");
        if n == 0 || n > MAX_EFFECTORS {
            faults.push(
                outputs_at.clone(),
                format!("must list 1 to {MAX_EFFECTORS} outputs, got {n}"),
            );
        }
        let matrix_at = at.clone().key("matrix");
        if spec.matrix.len() != listed.len() {
            faults.push(
                matrix_at.clone(),
                format!(
                    "has {} rows; it has one per listed DOF ({})",
                    spec.matrix.len(),
                    listed.len()
                ),
            );
        }
        for (r, row) in spec.matrix.iter().enumerate() {
            let row_at = matrix_at.clone().index(r);
            if row.len() != n {
                faults.push(
                    row_at,
                    format!("has {} values; it has one per output ({n})", row.len()),
                );
                continue;
            }
            for (c, value) in row.iter().enumerate() {
                if faults.finite(|| row_at.clone().index(c), *value) && value.abs() > MAX_ABS_INPUT
                {
                    faults.push(
                        row_at.clone().index(c),
                        format!("must be within ±{MAX_ABS_INPUT:e}, got {value}"),
                    );
                }
            }
        }
        let mut names: Vec<&str> = Vec::with_capacity(n);
        for (index, output) in spec.outputs.iter().enumerate() {
            let output_at = outputs_at.clone().index(index);
            if output.name.trim().is_empty() {
                faults.push(output_at.clone().key("name"), "must not be empty");
            } else if names.contains(&output.name.as_str()) {
                faults.push(
                    output_at.clone().key("name"),
                    format!("duplicate output name `{}`", output.name),
                );
            }
            names.push(&output.name);
            faults.plain_text(|| output_at.clone().key("name"), &output.name);
            if let Some(unit) = &output.unit {
                faults.plain_text(|| output_at.clone().key("unit"), unit);
            }
            let min_ok = faults.finite(|| output_at.clone().key("min"), output.min);
            let max_ok = faults.finite(|| output_at.clone().key("max"), output.max);
            if min_ok && output.min > 0.0 {
                faults.push(
                    output_at.clone().key("min"),
                    format!(
                        "must be <= 0 (the point B linearizes about must be admissible), got {}",
                        output.min
                    ),
                );
            }
            if max_ok && output.max < 0.0 {
                faults.push(
                    output_at.clone().key("max"),
                    format!(
                        "must be >= 0 (the point B linearizes about must be admissible), got {}",
                        output.max
                    ),
                );
            }
            if min_ok && max_ok && output.min >= output.max {
                faults.push(
                    output_at.key("max"),
                    format!("must exceed min ({}), got {}", output.min, output.max),
                );
            }
        }
        faults.finish(|| {
            let columns = (0..n)
                .map(|column| {
                    dofs.iter()
                        .map(|dof| {
                            let row = listed.iter().position(|listed| *listed == dof);
                            row.map_or(0.0, |row| spec.matrix[row][column])
                        })
                        .collect()
                })
                .collect();
            Self {
                dofs,
                columns,
                outputs: spec.outputs,
            }
        })
    }

    /// The outputs as stated.
    pub fn outputs(&self) -> &[GivenOutputSpec] {
        &self.outputs
    }

    /// B per output, rows in canonical DOF order.
    pub fn columns(&self) -> &[Vec<f64>] {
        &self.columns
    }

    /// A and its outputs, in the order stated.
    pub fn effectiveness(&self) -> Effectiveness {
        let m = self.dofs.len();
        let mut matrix = Mat::zeros(m, self.outputs.len());
        let outputs: Vec<Output> = self
            .outputs
            .iter()
            .enumerate()
            .map(|(index, output)| {
                let (scale, bounds) = Bounds::of_limits(output.min, output.max);
                for (row, value) in self.columns[index].iter().enumerate() {
                    matrix[(row, index)] = value * scale;
                }
                Output {
                    kind: OutputKind::Given,
                    effector: EffectorRef::Given(index),
                    effector_name: Arc::from(output.name.as_str()),
                    max: scale,
                    bounds,
                    limits: CommandLimits {
                        min: output.min,
                        max: output.max,
                    },
                    unit: Some(Arc::from(output.unit.as_deref().unwrap_or("unit"))),
                }
            })
            .collect();
        Effectiveness {
            dofs: self.dofs,
            outputs: outputs.into(),
            matrix,
        }
    }
}

/// What a problem allocates over, as stated.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    Vehicle(crate::vehicle::VehicleSpec),
    Given(GivenEffectivenessSpec),
}

/// What a problem allocates over, checked.
#[derive(Debug, Clone, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "one per problem, and the vehicle is the common case: boxing it would cost an allocation per request"
)]
pub enum Plant {
    Vehicle(Vehicle),
    Given(GivenEffectiveness),
}

impl Plant {
    /// A over `dofs` and its outputs (for a stated B, the DOFs it was checked for).
    pub fn effectiveness(&self, dofs: DofSet) -> Effectiveness {
        match self {
            Plant::Vehicle(vehicle) => crate::effectiveness::effectiveness(vehicle, dofs),
            Plant::Given(given) => given.effectiveness(),
        }
    }

    /// The vehicle, when the problem has one.
    pub fn vehicle(&self) -> Option<&Vehicle> {
        match self {
            Plant::Vehicle(vehicle) => Some(vehicle),
            Plant::Given(_) => None,
        }
    }
}
