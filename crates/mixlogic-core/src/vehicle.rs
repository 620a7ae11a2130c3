//! The vehicle: mass properties, engines, aerosurfaces and flight condition.
//!
//! [`VehicleSpec`] is the vehicle as a request states it, in the contract's units (angles in
//! degrees) with every default applied; [`Vehicle`] is a spec that passed every rule, so the
//! maths downstream never meets a zero mass, a singular inertia or a 95° gimbal.
//! Body axes throughout: x forward, y right, z down, all positions from one common origin.

use super::input_error::{Faults, FieldPath, InputErrors};
use super::tolerances::{
    INERTIA_PIVOT_RELATIVE, MAX_DEFLECTION_DEG, MAX_EFFECTORS, MAX_MOUNTING_ANGLE_DEG,
    MAX_THROTTLE_FRACTION, MIN_THROTTLE_FRACTION,
};
use std::sync::Arc;

/// Moments and products of inertia about the CG, in mass·length² (slug·ft² in the examples).
///
/// The products enter the inertia matrix with a minus sign (eq. 6.1 in docs/method.md):
/// `[[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaSpec {
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    pub ixy: f64,
    pub ixz: f64,
    pub iyz: f64,
}

impl InertiaSpec {
    /// The inertia matrix of eq. 6.1 in docs/method.md.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.ixx, -self.ixy, -self.ixz],
            [-self.ixy, self.iyy, -self.iyz],
            [-self.ixz, -self.iyz, self.izz],
        ]
    }
}

/// Aerodynamic reference data and the flight condition's dynamic pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroSpec {
    /// Q̄, force per area (lbf/ft² in the examples); 0 is allowed (surfaces then have no
    /// authority).
    pub dynamic_pressure: f64,
    /// S_ref, area.
    pub reference_area: f64,
    /// Mean aerodynamic chord l_ch, length: scales the pitch moment.
    pub chord: f64,
    /// Span l_sp, length: scales the roll and yaw moments.
    pub span: f64,
    /// The point the surfaces' moment coefficients `cl`, `cm`, `cn` are taken about, length,
    /// body axes (the same frame as the CG and the engine positions). `None`: they are
    /// taken about the CG. With a reference point the moments are transferred to the CG
    /// (eq. 5.3 in docs/method.md; see [`crate::effectiveness`]).
    pub moment_reference: Option<[f64; 3]>,
}

/// How an engine's nozzle gimbals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GimbalSpec {
    /// Gimbals in pitch (δy) and yaw (δz), each normalized by its own maximum (eq. 2.1 to 2.4 in
    /// docs/method.md). Both maxima are magnitudes in degrees, each in (0, 90).
    Double {
        max_pitch_deg: f64,
        max_yaw_deg: f64,
    },
    /// Gimbals along one skewed axis (section 2 of docs/method.md) whose direction is the
    /// vector `(max_pitch_deg, max_yaw_deg)`: γ = atan2(max_yaw, max_pitch) (eq. 3.1 in
    /// docs/method.md) and δγmax = hypot(max_pitch, max_yaw), which must be in (0°, 90°).
    /// Signs matter.
    Single {
        max_pitch_deg: f64,
        max_yaw_deg: f64,
    },
}

/// An engine or RCS jet. At zero thrust it is off at this flight condition: its outputs
/// keep their rows, held at exact zeros, and the others are solved without them.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineSpec {
    /// Unique among all effectors of the vehicle. Shared, not copied, by every output the
    /// effector drives.
    pub name: Arc<str>,
    /// Nominal thrust T_e, force (lbf in the examples), >= 0; 0 is an engine that is off.
    pub thrust: f64,
    /// Gimbal (or nozzle) position, length, body axes.
    pub position: [f64; 3],
    /// Fixed mounting angle ΔE in pitch, degrees (eq. 1.1 in docs/method.md).
    pub elevation_deg: f64,
    /// Fixed mounting angle ΔZ in yaw, degrees (eq. 1.1 in docs/method.md).
    pub azimuth_deg: f64,
    /// `None`: the nozzle is fixed.
    pub gimbal: Option<GimbalSpec>,
    /// Throttle authority D_Th,max: thrust rises by up to this fraction of nominal (eq. 4.1 and
    /// 4.2 in docs/method.md); in (0, 1]. `None`: fixed thrust.
    pub throttle_max_fraction: Option<f64>,
    /// The lowest throttle command D_Th,min, a fraction of nominal thrust in [−1, 0] (nominal
    /// thrust stays admissible): 0 for a jet that only pushes, −0.35 for a throttle that runs down
    /// to 65 % of nominal. `None`: −D_Th,max (symmetric). Ignored without `throttle_max_fraction`.
    pub throttle_min_fraction: Option<f64>,
}

/// An aerodynamic control surface, with per-radian control derivatives (eq. 5.1, 5.2 in
/// docs/method.md).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceSpec {
    /// Unique among all effectors of the vehicle. Shared, not copied, by every output the
    /// effector drives.
    pub name: Arc<str>,
    /// Maximum deflection δcs,max, degrees, in (0, 90).
    pub max_deflection_deg: f64,
    /// Minimum deflection δcs,min, degrees, in (−90, 0] (zero deflection stays admissible):
    /// 0 for a spoiler that deflects one way. `None`: −δcs,max (symmetric).
    pub min_deflection_deg: Option<f64>,
    /// Roll moment derivative Clδ, per radian (scaled by span).
    pub cl: f64,
    /// Pitch moment derivative Cmδ, per radian (scaled by chord).
    pub cm: f64,
    /// Yaw moment derivative Cnδ, per radian (scaled by span).
    pub cn: f64,
    /// Axial force derivative CAδ, per radian; the x force is −Q̄·S·CA.
    pub ca: f64,
    /// Side force derivative CYδ, per radian.
    pub cy: f64,
    /// Normal (z) force derivative CZδ, per radian.
    pub cz: f64,
}

/// A vehicle as stated, with defaults applied but not yet checked.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    pub title: String,
    /// Vehicle mass m_v (slug in the examples).
    pub mass: f64,
    /// Centre of gravity, length, body axes.
    pub cg: [f64; 3],
    pub inertia: InertiaSpec,
    /// Required when there are surfaces.
    pub aero: Option<AeroSpec>,
    pub engines: Vec<EngineSpec>,
    pub surfaces: Vec<SurfaceSpec>,
}

/// A vehicle that satisfies every rule of the contract: positive mass, positive-definite
/// inertia, limits inside their ranges, unique effector names, aero data for surfaces.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    spec: VehicleSpec,
    inertia_inverse: [[f64; 3]; 3],
}

impl Vehicle {
    /// Checks every rule; faults carry paths relative to the vehicle (`engines/2/thrust`).
    pub fn new(spec: VehicleSpec) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        faults.plain_text(|| FieldPath::root().key("title"), &spec.title);
        faults.positive(|| FieldPath::root().key("mass"), spec.mass);
        for (axis, value) in spec.cg.iter().enumerate() {
            faults.finite(|| FieldPath::root().key("cg").index(axis), *value);
        }
        let inertia_inverse = check_inertia(&mut faults, &spec.inertia);
        if let Some(aero) = &spec.aero {
            let at = || FieldPath::root().key("aero");
            if faults.finite(|| at().key("dynamic_pressure"), aero.dynamic_pressure)
                && aero.dynamic_pressure < 0.0
            {
                faults.push(
                    at().key("dynamic_pressure"),
                    format!("must be >= 0, got {}", aero.dynamic_pressure),
                );
            }
            faults.positive(|| at().key("reference_area"), aero.reference_area);
            faults.positive(|| at().key("chord"), aero.chord);
            faults.positive(|| at().key("span"), aero.span);
            if let Some(reference) = aero.moment_reference {
                for (axis, value) in reference.iter().enumerate() {
                    faults.finite(|| at().key("moment_reference").index(axis), *value);
                }
            }
        }
        if !spec.surfaces.is_empty() && spec.aero.is_none() {
            faults.push(
                FieldPath::root().key("aero"),
                "is required when the vehicle has surfaces (their moments scale with dynamic pressure, area, chord and span)",
            );
        }
        let effectors = spec.engines.len() + spec.surfaces.len();
        if effectors > MAX_EFFECTORS {
            faults.push(
                FieldPath::root(),
                format!("has {effectors} effectors (engines plus surfaces); at most {MAX_EFFECTORS} are accepted"),
            );
        }
        for (index, engine) in spec.engines.iter().enumerate() {
            check_engine(
                &mut faults,
                &|| FieldPath::root().key("engines").index(index),
                engine,
            );
        }
        for (index, surface) in spec.surfaces.iter().enumerate() {
            check_surface(
                &mut faults,
                &|| FieldPath::root().key("surfaces").index(index),
                surface,
            );
        }
        check_unique_names(&mut faults, &spec);
        let inertia_inverse = inertia_inverse.unwrap_or([[0.0; 3]; 3]);
        faults.finish(|| Self {
            spec,
            inertia_inverse,
        })
    }

    /// The vehicle as stated (contract units, defaults applied).
    pub fn spec(&self) -> &VehicleSpec {
        &self.spec
    }

    /// The inverse of the inertia matrix of eq. 6.1 in docs/method.md, I_n⁻¹.
    pub fn inertia_inverse(&self) -> &[[f64; 3]; 3] {
        &self.inertia_inverse
    }

    pub fn engines(&self) -> &[EngineSpec] {
        &self.spec.engines
    }

    pub fn surfaces(&self) -> &[SurfaceSpec] {
        &self.spec.surfaces
    }

    /// Whether engine `index` is off at this flight condition: it has commands (a gimbal or
    /// a throttle) but zero thrust, so none of them has any effect.
    pub fn engine_is_off(&self, index: usize) -> bool {
        self.spec.engines.get(index).is_some_and(EngineSpec::is_off)
    }
}

impl EngineSpec {
    /// Whether the engine is off: it has commands (a gimbal or a throttle) and zero thrust.
    pub fn is_off(&self) -> bool {
        // Exactly zero (−0.0 included): the thrust is stated, not computed, and only 0
        // means off.
        let zero = self.thrust == 0.0;
        zero && (self.gimbal.is_some() || self.throttle_max_fraction.is_some())
    }
}

/// Checks the moments and that the inertia matrix is positive definite; returns its inverse.
fn check_inertia(faults: &mut Faults, inertia: &InertiaSpec) -> Option<[[f64; 3]; 3]> {
    let at = || FieldPath::root().key("inertia");
    let moments_ok = [
        ("ixx", inertia.ixx),
        ("iyy", inertia.iyy),
        ("izz", inertia.izz),
    ]
    .into_iter()
    .fold(true, |ok, (name, value)| {
        faults.positive(|| at().key(name), value) && ok
    });
    let products_ok = [
        ("ixy", inertia.ixy),
        ("ixz", inertia.ixz),
        ("iyz", inertia.iyz),
    ]
    .into_iter()
    .fold(true, |ok, (name, value)| {
        faults.finite(|| at().key(name), value) && ok
    });
    if !(moments_ok && products_ok) {
        return None;
    }
    let matrix = inertia.matrix();
    if !is_positive_definite(&matrix) {
        faults.push(
            at(),
            "the inertia matrix [[Ixx,-Ixy,-Ixz],[-Ixy,Iyy,-Iyz],[-Ixz,-Iyz,Izz]] is not positive definite: \
             the products of inertia are too large for the moments",
        );
        return None;
    }
    Some(invert_symmetric_3x3(&matrix))
}

/// Cholesky test: every pivot must exceed [`INERTIA_PIVOT_RELATIVE`] times the largest
/// diagonal entry.
fn is_positive_definite(m: &[[f64; 3]; 3]) -> bool {
    let scale = m[0][0].max(m[1][1]).max(m[2][2]);
    let floor = INERTIA_PIVOT_RELATIVE * scale;
    let l00_sq = m[0][0];
    if l00_sq <= floor {
        return false;
    }
    let l00 = l00_sq.sqrt();
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let l11_sq = m[1][1] - l10 * l10;
    if l11_sq <= floor {
        return false;
    }
    let l11 = l11_sq.sqrt();
    let l21 = (m[2][1] - l20 * l10) / l11;
    let l22_sq = m[2][2] - l20 * l20 - l21 * l21;
    l22_sq > floor
}

/// Inverse of a symmetric positive-definite 3×3 matrix by its adjugate.
fn invert_symmetric_3x3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let c11 = m[0][0] * m[2][2] - m[0][2] * m[2][0];
    let c12 = m[0][1] * m[2][0] - m[0][0] * m[2][1];
    let c22 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let determinant = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    let inverse_det = 1.0 / determinant;
    [
        [c00 * inverse_det, c01 * inverse_det, c02 * inverse_det],
        [c01 * inverse_det, c11 * inverse_det, c12 * inverse_det],
        [c02 * inverse_det, c12 * inverse_det, c22 * inverse_det],
    ]
}

/// Checks one engine; `at` makes the path of the engine, called only for a fault: checks
/// run on every engine of every request.
fn check_engine(faults: &mut Faults, at: &dyn Fn() -> FieldPath, engine: &EngineSpec) {
    if engine.name.trim().is_empty() {
        faults.push(at().key("name"), "must not be empty");
    }
    faults.plain_text(|| at().key("name"), &engine.name);
    // A thrust of 0 is an engine that is off at this flight condition (burnout, shutdown).
    if faults.finite(|| at().key("thrust"), engine.thrust) && engine.thrust < 0.0 {
        faults.push(
            at().key("thrust"),
            format!("must be >= 0, got {}", engine.thrust),
        );
    }
    for (axis, value) in engine.position.iter().enumerate() {
        faults.finite(|| at().key("position").index(axis), *value);
    }
    for (name, value) in [
        ("elevation_deg", engine.elevation_deg),
        ("azimuth_deg", engine.azimuth_deg),
    ] {
        if faults.finite(|| at().key(name), value) && value.abs() > MAX_MOUNTING_ANGLE_DEG {
            faults.push(
                at().key(name),
                format!("must be within ±{MAX_MOUNTING_ANGLE_DEG}°, got {value}"),
            );
        }
    }
    let gimbal_at = || at().key("gimbal");
    match engine.gimbal {
        Some(GimbalSpec::Double {
            max_pitch_deg,
            max_yaw_deg,
        }) => {
            faults.open_range(
                || gimbal_at().key("max_pitch_deg"),
                max_pitch_deg,
                0.0,
                MAX_DEFLECTION_DEG,
            );
            faults.open_range(
                || gimbal_at().key("max_yaw_deg"),
                max_yaw_deg,
                0.0,
                MAX_DEFLECTION_DEG,
            );
        }
        Some(GimbalSpec::Single {
            max_pitch_deg,
            max_yaw_deg,
        }) => {
            let pitch_ok = faults.finite(|| gimbal_at().key("max_pitch_deg"), max_pitch_deg);
            let yaw_ok = faults.finite(|| gimbal_at().key("max_yaw_deg"), max_yaw_deg);
            let magnitude = max_pitch_deg.hypot(max_yaw_deg);
            if pitch_ok && yaw_ok && !(magnitude > 0.0 && magnitude < MAX_DEFLECTION_DEG) {
                faults.push(
                    gimbal_at(),
                    format!(
                        "a single gimbal's deflection hypot(max_pitch_deg, max_yaw_deg) must be in (0, {MAX_DEFLECTION_DEG}) degrees, got {magnitude}"
                    ),
                );
            }
        }
        None => {}
    }
    if let Some(fraction) = engine.throttle_max_fraction {
        let path = || at().key("throttle").key("max_fraction");
        if faults.finite(path, fraction) && !(fraction > 0.0 && fraction <= MAX_THROTTLE_FRACTION) {
            faults.push(
                path(),
                format!("must be in (0, {MAX_THROTTLE_FRACTION}], got {fraction}"),
            );
        }
        if let Some(low) = engine.throttle_min_fraction {
            let path = || at().key("throttle").key("min_fraction");
            // u = 0, nominal thrust, is the point eq. 6.4 in docs/method.md linearizes about: it
            // must be admissible.
            if faults.finite(path, low) && !(MIN_THROTTLE_FRACTION..=0.0).contains(&low) {
                faults.push(
                    path(),
                    format!(
                        "must be in [{MIN_THROTTLE_FRACTION}, 0] (nominal thrust must be admissible), got {low}"
                    ),
                );
            }
        }
    }
}

/// Checks one surface; `at` makes its path, as for [`check_engine`].
fn check_surface(faults: &mut Faults, at: &dyn Fn() -> FieldPath, surface: &SurfaceSpec) {
    if surface.name.trim().is_empty() {
        faults.push(at().key("name"), "must not be empty");
    }
    faults.plain_text(|| at().key("name"), &surface.name);
    faults.open_range(
        || at().key("max_deflection_deg"),
        surface.max_deflection_deg,
        0.0,
        MAX_DEFLECTION_DEG,
    );
    if let Some(low) = surface.min_deflection_deg {
        let path = || at().key("min_deflection_deg");
        // Zero deflection, the point eq. 6.4 in docs/method.md linearizes about, must be
        // admissible.
        if faults.finite(path, low) && !(low > -MAX_DEFLECTION_DEG && low <= 0.0) {
            faults.push(
                path(),
                format!(
                    "must be in (-{MAX_DEFLECTION_DEG}, 0] (zero deflection must be admissible), got {low}"
                ),
            );
        }
    }
    for (name, value) in [
        ("cl", surface.cl),
        ("cm", surface.cm),
        ("cn", surface.cn),
        ("ca", surface.ca),
        ("cy", surface.cy),
        ("cz", surface.cz),
    ] {
        faults.finite(|| at().key(name), value);
    }
}

/// Effector names are the handles of failures and reports, so engines and surfaces share
/// one namespace. Names are sorted rather than hashed (a vehicle has at most
/// [`MAX_EFFECTORS`]), and paths are made only for duplicates.
fn check_unique_names(faults: &mut Faults, spec: &VehicleSpec) {
    let path_of = |position: usize| {
        if position < spec.engines.len() {
            FieldPath::root().key("engines").index(position).key("name")
        } else {
            FieldPath::root()
                .key("surfaces")
                .index(position - spec.engines.len())
                .key("name")
        }
    };
    let mut named: Vec<(&str, usize)> = spec
        .engines
        .iter()
        .map(|engine| &*engine.name)
        .chain(spec.surfaces.iter().map(|surface| &*surface.name))
        .enumerate()
        .map(|(position, name)| (name, position))
        .collect();
    named.sort_unstable();
    let mut duplicates: Vec<(usize, usize)> = named
        .windows(2)
        .filter(|pair| pair[0].0 == pair[1].0)
        .map(|pair| (pair[1].1, pair[0].1))
        .collect();
    // Report each duplicate against the first use of its name, in request order.
    duplicates.sort_unstable();
    for (position, earlier) in duplicates {
        let name = named
            .iter()
            .find(|(_, p)| *p == position)
            .map_or("", |(name, _)| *name);
        let first = named
            .iter()
            .filter(|(n, _)| *n == name)
            .map(|(_, p)| *p)
            .min()
            .unwrap_or(earlier);
        // The first use in words: a pointer here would be the vehicle's own, not the
        // request's, in which the vehicle is a member.
        let first_use = if first < spec.engines.len() {
            format!("engine {}", first + 1)
        } else {
            format!("surface {}", first - spec.engines.len() + 1)
        };
        faults.push(
            path_of(position),
            format!("duplicate effector name `{name}` (first used by {first_use})"),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inertia(ixx: f64, iyy: f64, izz: f64, ixy: f64, ixz: f64, iyz: f64) -> InertiaSpec {
        InertiaSpec {
            ixx,
            iyy,
            izz,
            ixy,
            ixz,
            iyz,
        }
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let spec = inertia(2.9e7, 3.1e8, 3.2e8, 4.0e5, 1.2e7, 2.0e5);
        let m = spec.matrix();
        let inv = invert_symmetric_3x3(&m);
        for (i, row) in m.iter().enumerate() {
            for j in 0..3 {
                let product: f64 = (0..3).map(|k| row[k] * inv[k][j]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((product - expected).abs() < 1e-12, "({i},{j}) = {product}");
            }
        }
    }

    #[test]
    fn positive_definiteness_rejects_large_products() {
        assert!(is_positive_definite(
            &inertia(1.0, 1.0, 1.0, 0.0, 0.0, 0.0).matrix()
        ));
        assert!(!is_positive_definite(
            &inertia(1.0, 1.0, 1.0, 1.0, 0.0, 0.0).matrix()
        ));
        assert!(!is_positive_definite(
            &inertia(1.0, 1.0, 1.0, 0.6, 0.6, 0.6).matrix()
        ));
    }
}
