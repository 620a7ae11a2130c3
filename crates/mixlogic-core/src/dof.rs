//! The controlled directions (degrees of freedom) and sets of them.

use super::input_error::{Faults, FieldPath, InputErrors};

/// One direction the flight control system can command: three rotational accelerations
/// (rad/s² about the body axes) and three translational ones (length/s² along them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dof {
    /// Roll acceleration ṗ about body x.
    Roll,
    /// Pitch acceleration q̇ about body y.
    Pitch,
    /// Yaw acceleration ṙ about body z.
    Yaw,
    /// Acceleration along body x (forward).
    Ax,
    /// Acceleration along body y (right).
    Ay,
    /// Acceleration along body z (down).
    Az,
}

impl Dof {
    /// All six in canonical order: the order of rows of A and columns of Kmix.
    pub const ALL: [Dof; 6] = [Dof::Roll, Dof::Pitch, Dof::Yaw, Dof::Ax, Dof::Ay, Dof::Az];

    /// Position in [`Dof::ALL`]: 0..3 rotations, 3..6 translations.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The contract name (`roll`, `ax`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Dof::Roll => "roll",
            Dof::Pitch => "pitch",
            Dof::Yaw => "yaw",
            Dof::Ax => "ax",
            Dof::Ay => "ay",
            Dof::Az => "az",
        }
    }

    /// Flixan's label of the matrix input (column) for this direction.
    pub fn input_label(self) -> &'static str {
        match self {
            Dof::Roll => "P-dot Roll Accel Demand About X Axis",
            Dof::Pitch => "Q-dot Pitch Accel Demand About Y Axis",
            Dof::Yaw => "R-dot Yaw Accel Demand About Z Axis",
            Dof::Ax => "Ax Forward Accel Demand Along X Axis",
            Dof::Ay => "Ay Lateral Accel Demand Along Y Axis",
            Dof::Az => "Az Normal Accel Demand Along Z Axis",
        }
    }

    /// Short column heading of Flixan's listing (`1-Roll`).
    pub fn column_heading(self) -> &'static str {
        match self {
            Dof::Roll => "Roll",
            Dof::Pitch => "Pitch",
            Dof::Yaw => "Yaw",
            Dof::Ax => "Axial",
            Dof::Ay => "Lateral-Ny",
            Dof::Az => "Normal-Nz",
        }
    }
}

/// A non-empty set of directions, always iterated in canonical order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DofSet {
    bits: u8,
}

impl DofSet {
    /// The set of the directions listed, refusing an empty list and duplicates; faults name
    /// the list (`""` prefix) or the duplicate's index.
    pub fn new(listed: &[Dof]) -> Result<Self, InputErrors> {
        let mut faults = Faults::default();
        if listed.is_empty() {
            faults.push(
                FieldPath::root(),
                "must list at least one of roll, pitch, yaw, ax, ay, az",
            );
        }
        let mut bits = 0u8;
        for (position, dof) in listed.iter().enumerate() {
            let bit = 1u8 << dof.index();
            if bits & bit != 0 {
                faults.push(
                    FieldPath::root().index(position),
                    format!("`{}` is listed twice", dof.name()),
                );
            }
            bits |= bit;
        }
        faults.finish(|| Self { bits })
    }

    /// Whether `dof` is in the set.
    pub fn contains(self, dof: Dof) -> bool {
        self.bits & (1 << dof.index()) != 0
    }

    /// The members in canonical order.
    pub fn iter(self) -> impl Iterator<Item = Dof> {
        Dof::ALL.into_iter().filter(move |dof| self.contains(*dof))
    }

    /// How many directions (1 to 6).
    pub fn len(self) -> usize {
        self.bits.count_ones() as usize
    }

    /// Never true for a constructed set; present for the `len` convention.
    pub fn is_empty(self) -> bool {
        self.bits == 0
    }

    /// Position of `dof` among the members in canonical order.
    pub fn position(self, dof: Dof) -> Option<usize> {
        self.iter().position(|member| member == dof)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iterates_in_canonical_order() {
        let set = DofSet::new(&[Dof::Az, Dof::Roll, Dof::Yaw]).unwrap();
        assert_eq!(
            set.iter().collect::<Vec<_>>(),
            vec![Dof::Roll, Dof::Yaw, Dof::Az]
        );
        assert_eq!(set.position(Dof::Az), Some(2));
    }

    #[test]
    fn refuses_duplicates_and_empty() {
        let errors = DofSet::new(&[Dof::Roll, Dof::Pitch, Dof::Roll]).unwrap_err();
        assert_eq!(errors[0].path.to_string(), "/2");
        assert!(errors[0].message.contains("twice"));
        assert!(DofSet::new(&[]).is_err());
    }
}
