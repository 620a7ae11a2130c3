//! The canonical encoding of a checked mixing problem: the bytes a cache key hashes.
//!
//! The encoding sees the problem after every default was applied and after the DOFs became a
//! canonical set (and the demands were reordered to match), so key order, white space, number
//! spelling (`1`, `1.0`, `1e0`), omitted defaults and the order of `dofs` never change it, while
//! any value that changes the result does. The labels of the answer (the matrix's name and title,
//! the vehicle's title) are not encoded: they change no number. Floats enter by their bit pattern
//! with −0.0 folded into 0.0. Every struct is destructured without `..`, so a field added to the
//! model fails to compile here until the encoding takes it in. It lives beside the types it
//! encodes, whose checked invariants keep their fields private.

use crate::allocation::failures::{Failures, OutputState};
use crate::allocation::weights::Weights;
use crate::dof::{Dof, DofSet};
use crate::mixing::MixingOptions;
use crate::plant::{GivenEffectiveness, GivenOutputSpec, Plant};
use crate::vehicle::{AeroSpec, EngineSpec, GimbalSpec, InertiaSpec, SurfaceSpec, VehicleSpec};
use crate::{Adjustments, MixingProblem};

/// Appends to `out` the canonical encoding of `problem`, after `version` (a text that names
/// the method and the result document, so that a change of either changes every encoding).
pub fn encode(version: &str, problem: &MixingProblem, out: &mut Vec<u8>) {
    let mut encoder = Encoder(out);
    encoder.text(version);
    encoder.problem(problem);
}

/// Writes the canonical encoding to be hashed: fixed-width little-endian integers,
/// length-prefixed strings and lists, a tag byte before every optional or enum value.
struct Encoder<'a>(&'a mut Vec<u8>);

impl Encoder<'_> {
    fn tag(&mut self, tag: u8) {
        self.0.push(tag);
    }

    fn length(&mut self, length: usize) {
        self.0.extend_from_slice(&(length as u64).to_le_bytes());
    }

    fn text(&mut self, text: &str) {
        self.length(text.len());
        self.0.extend_from_slice(text.as_bytes());
    }

    fn number(&mut self, value: f64) {
        // −0.0 == 0.0, so this folds −0.0 into +0.0 and leaves every other value alone.
        let value = if value == 0.0 { 0.0 } else { value };
        self.0.extend_from_slice(&value.to_bits().to_le_bytes());
    }

    fn numbers(&mut self, values: &[f64]) {
        self.length(values.len());
        for value in values {
            self.number(*value);
        }
    }

    fn optional_number(&mut self, value: Option<f64>) {
        match value {
            None => self.tag(0),
            Some(value) => {
                self.tag(1);
                self.number(value);
            }
        }
    }

    fn problem(&mut self, problem: &MixingProblem) {
        let MixingProblem {
            // The matrix's name and title label the answer, they change no number: the
            // same flight condition under another name is the same result.
            name: _,
            title: _,
            dofs,
            plant,
            options,
            demands,
            adjustments,
        } = problem;
        self.dofs(*dofs);
        match plant {
            Plant::Vehicle(vehicle) => {
                self.tag(0);
                self.vehicle(vehicle.spec());
            }
            Plant::Given(given) => {
                self.tag(1);
                self.given(given);
            }
        }
        self.options(options);
        self.length(demands.len());
        for demand in demands {
            self.numbers(demand);
        }
        // Without failures and weights nothing more is encoded, so such a request keeps the
        // key of the releases before them; the encoding stays prefix-free, as what precedes
        // is self-delimiting and the hash input ends here.
        if let Some(Adjustments { failures, weights }) = adjustments {
            self.tag(1);
            self.failures(failures);
            self.weights(weights);
        }
    }

    fn failures(&mut self, failures: &Failures) {
        // The names are those of the failed outputs' effectors, listed in request order:
        // the states say everything that changes the result.
        let Failures {
            states,
            effectors: _,
        } = failures;
        self.length(states.len());
        for state in states {
            match state {
                OutputState::Free => self.tag(0),
                OutputState::Off => self.tag(1),
                OutputState::Stuck { normalized } => {
                    self.tag(2);
                    self.number(*normalized);
                }
            }
        }
    }

    fn weights(&mut self, weights: &Weights) {
        // √w follows from w.
        let Weights {
            effort,
            effort_sqrt: _,
            dof,
        } = weights;
        self.numbers(effort);
        self.numbers(dof);
    }

    fn dofs(&mut self, dofs: DofSet) {
        let mask = Dof::ALL
            .iter()
            .filter(|dof| dofs.contains(**dof))
            .fold(0u8, |mask, dof| mask | 1 << dof.index());
        self.tag(mask);
    }

    fn options(&mut self, options: &MixingOptions) {
        let MixingOptions {
            rank_tolerance,
            condition_warning,
        } = options;
        self.optional_number(*rank_tolerance);
        self.number(*condition_warning);
    }

    fn vehicle(&mut self, vehicle: &VehicleSpec) {
        let VehicleSpec {
            // Free text: it enters the answer only through the default title.
            title: _,
            mass,
            cg,
            inertia,
            aero,
            engines,
            surfaces,
        } = vehicle;
        self.number(*mass);
        self.numbers(cg);
        let InertiaSpec {
            ixx,
            iyy,
            izz,
            ixy,
            ixz,
            iyz,
        } = inertia;
        self.numbers(&[*ixx, *iyy, *izz, *ixy, *ixz, *iyz]);
        match aero {
            None => self.tag(0),
            Some(AeroSpec {
                dynamic_pressure,
                reference_area,
                chord,
                span,
                moment_reference,
            }) => {
                self.tag(1);
                self.numbers(&[*dynamic_pressure, *reference_area, *chord, *span]);
                match moment_reference {
                    None => self.tag(0),
                    Some(reference) => {
                        self.tag(1);
                        self.numbers(reference);
                    }
                }
            }
        }
        self.length(engines.len());
        for engine in engines {
            self.engine(engine);
        }
        self.length(surfaces.len());
        for surface in surfaces {
            self.surface(surface);
        }
    }

    fn engine(&mut self, engine: &EngineSpec) {
        let EngineSpec {
            name,
            thrust,
            position,
            elevation_deg,
            azimuth_deg,
            gimbal,
            throttle_max_fraction,
            throttle_min_fraction,
        } = engine;
        self.text(name);
        self.number(*thrust);
        self.numbers(position);
        self.number(*elevation_deg);
        self.number(*azimuth_deg);
        match gimbal {
            None => self.tag(0),
            Some(GimbalSpec::Double {
                max_pitch_deg,
                max_yaw_deg,
            }) => {
                self.tag(1);
                self.numbers(&[*max_pitch_deg, *max_yaw_deg]);
            }
            Some(GimbalSpec::Single {
                max_pitch_deg,
                max_yaw_deg,
            }) => {
                self.tag(2);
                self.numbers(&[*max_pitch_deg, *max_yaw_deg]);
            }
        }
        self.optional_number(*throttle_max_fraction);
        // The resolved lower bound: a symmetric limit stated or left out is one problem.
        self.optional_number(
            throttle_max_fraction.map(|max| throttle_min_fraction.unwrap_or(-max)),
        );
    }

    /// A stated matrix: per output its name, limits, unit and column (canonical DOF order;
    /// the DOFs themselves are encoded before).
    fn given(&mut self, given: &GivenEffectiveness) {
        self.length(given.outputs().len());
        for (output, column) in given.outputs().iter().zip(given.columns()) {
            let GivenOutputSpec {
                name,
                min,
                max,
                unit,
            } = output;
            self.text(name);
            self.numbers(&[*min, *max]);
            match unit {
                None => self.tag(0),
                Some(unit) => {
                    self.tag(1);
                    self.text(unit);
                }
            }
            self.numbers(column);
        }
    }

    fn surface(&mut self, surface: &SurfaceSpec) {
        let SurfaceSpec {
            name,
            max_deflection_deg,
            min_deflection_deg,
            cl,
            cm,
            cn,
            ca,
            cy,
            cz,
        } = surface;
        self.text(name);
        let min_deflection_deg = min_deflection_deg.unwrap_or(-max_deflection_deg);
        self.numbers(&[
            *max_deflection_deg,
            min_deflection_deg,
            *cl,
            *cm,
            *cn,
            *ca,
            *cy,
            *cz,
        ]);
    }
}
