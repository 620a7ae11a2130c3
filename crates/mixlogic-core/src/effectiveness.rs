//! The normalized effectiveness matrix A of eq. 6.3 in docs/method.md and the outputs (rows of
//! Kmix) it stands for.
//!
//! Each output is one normalized effector input u = δ/δscale, with δscale = max(|δmin|, |δmax|) the
//! larger magnitude of its two bounds (δmax itself for symmetric limits), so that u ∈ [δmin/δscale,
//! δmax/δscale] ⊆ [−1, 1]. Its column of A holds the accelerations that u = 1 produces: I_n⁻¹·V for
//! the rotations (eq. 6.1 in docs/method.md) and U/m_v for the translations (eq. 6.2 in
//! docs/method.md), restricted to the selected directions.

use super::dof::DofSet;
use super::vehicle::{EngineSpec, GimbalSpec, Vehicle};
use faer::Mat;
use std::fmt;
use std::sync::Arc;

/// What an output drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OutputKind {
    /// Pitch deflection δy of a double-gimbal engine, rad.
    PitchGimbal,
    /// Yaw deflection δz of a double-gimbal engine, rad.
    YawGimbal,
    /// Deflection δγ of a single-gimbal engine along its skewed axis, rad.
    SingleGimbal,
    /// Throttle command D_Th, the thrust variation as a fraction of nominal thrust.
    Throttle,
    /// Deflection δcs of an aerosurface, rad.
    Surface,
    /// An output of an effectiveness matrix stated directly, in its own unit.
    Given,
}

impl OutputKind {
    /// The contract name (`pitch_gimbal`, ...).
    pub fn name(self) -> &'static str {
        match self {
            OutputKind::PitchGimbal => "pitch_gimbal",
            OutputKind::YawGimbal => "yaw_gimbal",
            OutputKind::SingleGimbal => "single_gimbal",
            OutputKind::Throttle => "throttle",
            OutputKind::Surface => "surface",
            OutputKind::Given => "given",
        }
    }

    /// Unit of the command and of its limit (a given output's own unit is on its
    /// [`Output`]).
    pub fn unit(self) -> &'static str {
        match self {
            OutputKind::Throttle => "fraction",
            OutputKind::Given => "unit",
            _ => "rad",
        }
    }
}

/// Which effector of the vehicle an output belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EffectorRef {
    /// Index into the vehicle's engines.
    Engine(usize),
    /// Index into the vehicle's surfaces.
    Surface(usize),
    /// Index into the outputs of a stated effectiveness matrix.
    Given(usize),
}

/// The bounds of one normalized command u = δ/δscale: lower ≤ u ≤ upper, lower < upper,
/// both within [−1, 1] and one of them ±1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub lower: f64,
    pub upper: f64,
}

impl Bounds {
    /// [−1, 1]: a symmetric limit.
    pub const SYMMETRIC: Bounds = Bounds {
        lower: -1.0,
        upper: 1.0,
    };

    /// The normalized bounds of the physical limits [min, max] (min < max, not both 0),
    /// with the scale δscale = max(|min|, |max|) they are divided by.
    pub fn of_limits(min: f64, max: f64) -> (f64, Bounds) {
        let scale = min.abs().max(max.abs());
        (
            scale,
            Bounds {
                lower: min / scale,
                upper: max / scale,
            },
        )
    }

    /// Whether lower = −upper exactly (the command may go as far either way): the
    /// normalized bounds of symmetric limits are exactly ∓1.
    #[expect(
        clippy::float_cmp,
        reason = "symmetric limits normalize to exactly -1 and 1; any other pair is asymmetric"
    )]
    pub fn is_symmetric(self) -> bool {
        -self.lower == self.upper
    }
}

/// One row of Kmix: one effector command.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    pub kind: OutputKind,
    pub effector: EffectorRef,
    /// The effector's name, shared with the vehicle.
    pub effector_name: Arc<str>,
    /// The command's normalization δscale = max(|δmin|, |δmax|): rad for gimbals and
    /// surfaces, a fraction for throttles; for symmetric limits the limit δmax itself. The
    /// diagonal of D_max in eq. 6.4 in docs/method.md.
    pub max: f64,
    /// The normalized bounds [δmin/δscale, δmax/δscale].
    pub bounds: Bounds,
    /// The physical limits [δmin, δmax] as the vehicle states them, in the command's unit.
    /// Kept beside `bounds`, since `bounds.lower · max` can differ from δmin in its last bit
    /// (−0.24 with a δmax of 1.61 gives back −0.23999999999999996).
    pub limits: CommandLimits,
    /// The unit of an output of a stated matrix; `None`: its kind's.
    pub unit: Option<Arc<str>>,
}

/// The physical limits of one command, in its unit (rad, or a fraction of thrust): δmin < δmax.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    pub min: f64,
    pub max: f64,
}

impl CommandLimits {
    /// [−max, max]: a symmetric limit.
    pub fn symmetric(max: f64) -> Self {
        Self { min: -max, max }
    }
}

impl Output {
    /// The command's unit.
    pub fn unit(&self) -> &str {
        self.unit.as_deref().unwrap_or(self.kind.unit())
    }

    /// The physical lower limit δmin, in the command's unit, as stated.
    pub fn min_command(&self) -> f64 {
        self.limits.min
    }

    /// The physical upper limit δmax, in the command's unit, as stated.
    pub fn max_command(&self) -> f64 {
        self.limits.max
    }
}

impl Output {
    /// Flixan's label (`Dy(engine): 1 Pitch Deflection`); numbers are 1-based positions in
    /// the vehicle's engine or surface list. Written on demand: most computations never show
    /// it.
    pub fn label(&self) -> OutputLabel {
        let number = match self.effector {
            EffectorRef::Engine(index)
            | EffectorRef::Surface(index)
            | EffectorRef::Given(index) => index + 1,
        };
        OutputLabel {
            kind: self.kind,
            number,
            effector_name: Arc::clone(&self.effector_name),
        }
    }
}

/// The label of an [`Output`], as [`Output::label`] makes it; its text is its `Display`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputLabel {
    kind: OutputKind,
    /// The 1-based position of the effector in the vehicle's engines or surfaces.
    number: usize,
    /// Part of a surface's label.
    effector_name: Arc<str>,
}

impl fmt::Display for OutputLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let number = self.number;
        match self.kind {
            OutputKind::PitchGimbal => write!(f, "Dy(engine): {number} Pitch Deflection"),
            OutputKind::YawGimbal => write!(f, "Dz(engine): {number} Yaw Deflection"),
            OutputKind::SingleGimbal => write!(f, "Dg(engine): {number} Single Gimbal Deflect"),
            OutputKind::Throttle => write!(f, "Delta(throttle) of Engine No: {number}"),
            OutputKind::Surface => write!(
                f,
                "Control Surface: {number} {} Deflection (radians)",
                self.effector_name
            ),
            OutputKind::Given => write!(f, "{}", self.effector_name),
        }
    }
}

impl Effectiveness {
    /// Holds `outputs` in place of its own list when the two are equal (so that results
    /// with the same outputs share one), and tells whether it does.
    pub fn share_outputs(&mut self, outputs: &Arc<[Output]>) -> bool {
        if Arc::ptr_eq(&self.outputs, outputs) {
            return true;
        }
        let equal = *self.outputs == **outputs;
        if equal {
            self.outputs = Arc::clone(outputs);
        }
        equal
    }
}

/// A over the selected directions, and the outputs in Flixan's order (section 4 of docs/method.md):
/// pitch deflections of all double-gimbal engines in engine order, then their yaw deflections, then
/// single-gimbal deflections, then throttles, then surfaces.
#[derive(Debug, Clone)]
pub struct Effectiveness {
    pub dofs: DofSet,
    /// Shared, not copied, where two results have the same outputs: the points of a
    /// trajectory, whose outputs change only where an engine goes off or a patch changes
    /// the effectors, hold one list (a third of a `multi_boost_6dof` result's memory).
    pub outputs: Arc<[Output]>,
    /// Rows: `dofs` in canonical order; columns: `outputs`.
    pub matrix: Mat<f64>,
}

/// Forces (and the moments they cause) per unit normalized input, before I_n⁻¹ and 1/m_v.
struct Column {
    moment: [f64; 3],
    force: [f64; 3],
}

/// The moment l × F of a force F acting at lever arm l from the CG: the skew matrix of
/// eq. 1.5 in docs/method.md times F.
fn moment_of(lever: [f64; 3], force: [f64; 3]) -> [f64; 3] {
    [
        lever[1] * force[2] - lever[2] * force[1],
        lever[2] * force[0] - lever[0] * force[2],
        lever[0] * force[1] - lever[1] * force[0],
    ]
}

fn scaled(vector: [f64; 3], factor: f64) -> [f64; 3] {
    vector.map(|component| component * factor)
}

/// Mounting-angle sines and cosines of one engine, with its thrust and lever arm.
struct EngineFrame {
    thrust: f64,
    lever: [f64; 3],
    sin_e: f64,
    cos_e: f64,
    sin_z: f64,
    cos_z: f64,
}

impl EngineFrame {
    fn new(engine: &EngineSpec, cg: [f64; 3]) -> Self {
        let (sin_e, cos_e) = engine.elevation_deg.to_radians().sin_cos();
        let (sin_z, cos_z) = engine.azimuth_deg.to_radians().sin_cos();
        Self {
            thrust: engine.thrust,
            lever: [
                engine.position[0] - cg[0],
                engine.position[1] - cg[1],
                engine.position[2] - cg[2],
            ],
            sin_e,
            cos_e,
            sin_z,
            cos_z,
        }
    }

    fn column(&self, direction: [f64; 3], limit: f64) -> Column {
        let force = scaled(direction, self.thrust * limit);
        Column {
            moment: moment_of(self.lever, force),
            force,
        }
    }

    /// Eq. 2.1 and 2.4 in docs/method.md, pitch column: F = T·δy,max·(−cΔZ·sΔE, −sΔZ·sΔE, −cΔE).
    fn pitch_gimbal(&self, max_pitch_rad: f64) -> Column {
        self.column(
            [
                -self.cos_z * self.sin_e,
                -self.sin_z * self.sin_e,
                -self.cos_e,
            ],
            max_pitch_rad,
        )
    }

    /// Eq. 2.1 and 2.4 in docs/method.md, yaw column: F = T·δz,max·(−cΔE·sΔZ, cΔE·cΔZ, 0).
    fn yaw_gimbal(&self, max_yaw_rad: f64) -> Column {
        self.column(
            [-self.cos_e * self.sin_z, self.cos_e * self.cos_z, 0.0],
            max_yaw_rad,
        )
    }

    /// Eq. 3.2 and 3.3 in docs/method.md: the pitch and yaw columns combined along γ,
    /// F = T·δγ,max·(−cΔZ·sΔE·cγ − cΔE·sΔZ·sγ, −sΔZ·sΔE·cγ + cΔE·cΔZ·sγ, −cΔE·cγ).
    fn single_gimbal(&self, direction_rad: f64, max_rad: f64) -> Column {
        let (sin_g, cos_g) = direction_rad.sin_cos();
        self.column(
            [
                -self.cos_z * self.sin_e * cos_g - self.cos_e * self.sin_z * sin_g,
                -self.sin_z * self.sin_e * cos_g + self.cos_e * self.cos_z * sin_g,
                -self.cos_e * cos_g,
            ],
            max_rad,
        )
    }

    /// Eq. 4.1 and 4.2 in docs/method.md: F = D_Th,scale·T·(cΔE·cΔZ, cΔE·sΔZ, −sΔE), the thrust
    /// direction of eq. 1.1 in docs/method.md, with D_Th,scale = max(|D_Th,min|, D_Th,max)
    /// (D_Th,max when symmetric).
    fn throttle(&self, max_fraction: f64) -> Column {
        self.column(
            [
                self.cos_e * self.cos_z,
                self.cos_e * self.sin_z,
                -self.sin_e,
            ],
            max_fraction,
        )
    }
}

/// Builds A (eq. 6.3 in docs/method.md) and the outputs for `vehicle` over `dofs`.
pub fn effectiveness(vehicle: &Vehicle, dofs: DofSet) -> Effectiveness {
    let spec = vehicle.spec();
    let frames: Vec<EngineFrame> = spec
        .engines
        .iter()
        .map(|e| EngineFrame::new(e, spec.cg))
        .collect();
    let double_gimbals = || {
        spec.engines
            .iter()
            .enumerate()
            .filter_map(|(index, engine)| match engine.gimbal {
                Some(GimbalSpec::Double {
                    max_pitch_deg,
                    max_yaw_deg,
                }) => Some((index, max_pitch_deg.to_radians(), max_yaw_deg.to_radians())),
                _ => None,
            })
    };
    let single_gimbals = || {
        spec.engines
            .iter()
            .enumerate()
            .filter_map(|(index, engine)| match engine.gimbal {
                Some(GimbalSpec::Single {
                    max_pitch_deg,
                    max_yaw_deg,
                }) => Some((
                    index,
                    max_yaw_deg.atan2(max_pitch_deg),
                    max_pitch_deg.hypot(max_yaw_deg).to_radians(),
                )),
                _ => None,
            })
    };
    let throttles = || {
        spec.engines
            .iter()
            .enumerate()
            .filter_map(|(index, engine)| {
                let max = engine.throttle_max_fraction?;
                Some((index, engine.throttle_min_fraction.unwrap_or(-max), max))
            })
    };
    let surfaces = spec.aero.map_or(&[][..], |_| &spec.surfaces[..]);
    let count = 2 * double_gimbals().count()
        + single_gimbals().count()
        + throttles().count()
        + surfaces.len();

    // Each column is written into A as soon as it is known: I_n⁻¹·moment for the rotations
    // (eq. 6.1 in docs/method.md), force/m_v for the translations (eq. 6.2 in docs/method.md).
    let inertia_inverse = vehicle.inertia_inverse();
    let inverse_mass = 1.0 / spec.mass;
    let mut axes = [0; 6];
    for (row, dof) in dofs.iter().enumerate() {
        axes[row] = dof.index();
    }
    let axes = &axes[..dofs.len()];
    let mut matrix = Mat::zeros(dofs.len(), count);
    let mut outputs = Vec::with_capacity(count);
    let mut push = |output: Output, Column { moment, force }: Column| {
        let column = matrix.col_as_slice_mut(outputs.len());
        for (entry, &axis) in column.iter_mut().zip(axes) {
            *entry = if axis < 3 {
                let r = &inertia_inverse[axis];
                r[0] * moment[0] + r[1] * moment[1] + r[2] * moment[2]
            } else {
                force[axis - 3] * inverse_mass
            };
        }
        outputs.push(output);
    };
    let engine_output = |kind, index: usize, max, bounds, limits| Output {
        kind,
        effector: EffectorRef::Engine(index),
        effector_name: Arc::clone(&spec.engines[index].name),
        max,
        bounds,
        limits,
        unit: None,
    };

    for (index, max_pitch_rad, _) in double_gimbals() {
        push(
            engine_output(
                OutputKind::PitchGimbal,
                index,
                max_pitch_rad,
                Bounds::SYMMETRIC,
                CommandLimits::symmetric(max_pitch_rad),
            ),
            frames[index].pitch_gimbal(max_pitch_rad),
        );
    }
    for (index, _, max_yaw_rad) in double_gimbals() {
        push(
            engine_output(
                OutputKind::YawGimbal,
                index,
                max_yaw_rad,
                Bounds::SYMMETRIC,
                CommandLimits::symmetric(max_yaw_rad),
            ),
            frames[index].yaw_gimbal(max_yaw_rad),
        );
    }
    for (index, direction_rad, max_rad) in single_gimbals() {
        push(
            engine_output(
                OutputKind::SingleGimbal,
                index,
                max_rad,
                Bounds::SYMMETRIC,
                CommandLimits::symmetric(max_rad),
            ),
            frames[index].single_gimbal(direction_rad, max_rad),
        );
    }
    for (index, min_fraction, max_fraction) in throttles() {
        let (scale, bounds) = Bounds::of_limits(min_fraction, max_fraction);
        let limits = CommandLimits {
            min: min_fraction,
            max: max_fraction,
        };
        push(
            engine_output(OutputKind::Throttle, index, scale, bounds, limits),
            frames[index].throttle(scale),
        );
    }
    if let Some(aero) = spec.aero {
        let pressure_area = aero.dynamic_pressure * aero.reference_area;
        // The lever from the CG to the moment reference point, when the coefficients are
        // taken about one.
        let transfer = aero.moment_reference.map(|reference| {
            [
                reference[0] - spec.cg[0],
                reference[1] - spec.cg[1],
                reference[2] - spec.cg[2],
            ]
        });
        for (index, surface) in surfaces.iter().enumerate() {
            let max_deg = surface.max_deflection_deg;
            let min_deg = surface.min_deflection_deg.unwrap_or(-max_deg);
            let (scale_deg, bounds) = Bounds::of_limits(min_deg, max_deg);
            let max_rad = scale_deg.to_radians();
            let scale = pressure_area * max_rad;
            // Eq. 5.1 and 5.2 in docs/method.md: moments V = Q̄·S·δmax·(span·Cl, chord·Cm, span·Cn)
            // about the point the coefficients are taken about, forces U = Q̄·S·δmax·(−CA, CY, CZ).
            let force = [-scale * surface.ca, scale * surface.cy, scale * surface.cz];
            let about_reference = [
                scale * aero.span * surface.cl,
                scale * aero.chord * surface.cm,
                scale * aero.span * surface.cn,
            ];
            // About the CG (eq. 5.3 in docs/method.md): V_cg = V_ref + (r_ref − r_cg) × U.
            let moment = match transfer {
                None => about_reference,
                Some(lever) => {
                    let arm = moment_of(lever, force);
                    [
                        about_reference[0] + arm[0],
                        about_reference[1] + arm[1],
                        about_reference[2] + arm[2],
                    ]
                }
            };
            push(
                Output {
                    kind: OutputKind::Surface,
                    effector: EffectorRef::Surface(index),
                    effector_name: Arc::clone(&surface.name),
                    max: max_rad,
                    bounds,
                    limits: CommandLimits {
                        min: min_deg.to_radians(),
                        max: max_deg.to_radians(),
                    },
                    unit: None,
                },
                Column { moment, force },
            );
        }
    }
    Effectiveness {
        dofs,
        outputs: outputs.into(),
        matrix,
    }
}

/// Throttles of engines 0, 1, … named `names`, each within ±1: the outputs of the tests'
/// simplest vehicles.
#[cfg(test)]
pub(crate) fn throttle_outputs(names: &[&str]) -> Arc<[Output]> {
    names
        .iter()
        .enumerate()
        .map(|(index, name)| Output {
            kind: OutputKind::Throttle,
            effector: EffectorRef::Engine(index),
            effector_name: Arc::from(*name),
            max: 1.0,
            bounds: Bounds::SYMMETRIC,
            limits: CommandLimits::symmetric(1.0),
            unit: None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{Bounds, Effectiveness, throttle_outputs};
    use crate::dof::{Dof, DofSet};
    use faer::Mat;
    use std::sync::Arc;

    fn throttles(names: &[&str]) -> Effectiveness {
        Effectiveness {
            dofs: DofSet::new(&[Dof::Pitch]).expect("DOFs"),
            outputs: throttle_outputs(names),
            matrix: Mat::zeros(1, names.len()),
        }
    }

    /// Equal outputs are shared, different ones kept; sharing changes no output.
    #[test]
    fn equal_outputs_are_shared() {
        let first = throttles(&["E1", "E2"]);
        let mut second = throttles(&["E1", "E2"]);
        assert!(!Arc::ptr_eq(&first.outputs, &second.outputs));
        assert!(second.share_outputs(&first.outputs));
        assert!(Arc::ptr_eq(&first.outputs, &second.outputs));
        assert!(second.share_outputs(&first.outputs), "shared already");
        for names in [&["E1", "E3"][..], &["E1"]] {
            let mut other = throttles(names);
            let own = Arc::clone(&other.outputs);
            assert!(!other.share_outputs(&first.outputs), "{names:?}");
            assert!(Arc::ptr_eq(&own, &other.outputs), "{names:?}");
        }
    }

    #[test]
    fn limits_normalize_by_the_larger_magnitude() {
        // (min, max) → δscale and the normalized bounds.
        let cases = [
            ((-0.375, 0.375), 0.375, (-1.0, 1.0), true),
            ((0.0, 1.0), 1.0, (0.0, 1.0), false),
            ((-0.35, 0.09), 0.35, (-1.0, 0.09 / 0.35), false),
            ((-0.1, 0.375), 0.375, (-0.1 / 0.375, 1.0), false),
            ((0.0, 9600.0), 9600.0, (0.0, 1.0), false),
        ];
        for ((min, max), scale, (lower, upper), symmetric) in cases {
            let (found, bounds) = Bounds::of_limits(min, max);
            assert!(
                (found - scale).abs() <= f64::EPSILON * scale,
                "{min}..{max}: {found}"
            );
            assert!(
                (bounds.lower - lower).abs() <= f64::EPSILON
                    && (bounds.upper - upper).abs() <= f64::EPSILON,
                "{min}..{max}: {bounds:?}"
            );
            assert_eq!(bounds.is_symmetric(), symmetric, "{min}..{max}");
        }
    }
}
