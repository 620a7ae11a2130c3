//! `?fields=`: which top-level members of a document an answer carries.
//!
//! A selection is a set of the document's members, read from a comma-separated list of
//! their names (`matrix,diagnostics`); an unknown name is refused with the list of the
//! known ones. Some members are kept whatever the selection (a batch point's `t` and
//! `cache_key`, a result's `cache_key`): without them a selected member cannot be placed.

use std::marker::PhantomData;

/// The top-level members of a document, in the order it writes them.
pub trait Members: Copy + Eq + 'static {
    /// Every member, in document order (at most 32).
    const ALL: &'static [Self];

    /// The member's name in the document.
    fn name(self) -> &'static str;

    /// Whether the member is written whatever the selection says.
    fn kept(self) -> bool;

    /// The member's bit in a selection.
    fn bit(self) -> u32 {
        let position = Self::ALL
            .iter()
            .position(|member| *member == self)
            .unwrap_or(0);
        1 << position
    }
}

/// A selection of the members `M` of a document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fields<M> {
    bits: u32,
    members: PhantomData<M>,
}

impl<M: Members> Fields<M> {
    /// Every member: the whole document.
    pub const ALL: Self = Self {
        bits: u32::MAX,
        members: PhantomData,
    };

    /// Every member: the whole document.
    pub fn all() -> Self {
        Self::ALL
    }

    /// The members named in `list` (comma-separated, white space around a name ignored),
    /// and those kept whatever the selection. Refuses an unknown or empty name, naming the
    /// members there are.
    pub fn parse(list: &str) -> Result<Self, String> {
        let mut bits = M::ALL
            .iter()
            .filter(|member| member.kept())
            .fold(0, |bits, member| bits | member.bit());
        for name in list.split(',').map(str::trim) {
            if name.is_empty() {
                return Err(format!(
                    "`fields` has an empty member name; it lists members separated by commas: {}",
                    Self::known()
                ));
            }
            let member = M::ALL
                .iter()
                .find(|member| member.name() == name)
                .ok_or_else(|| {
                    format!(
                        "`fields` names the unknown member `{name}`; the members are {}",
                        Self::known()
                    )
                })?;
            bits |= member.bit();
        }
        Ok(Self {
            bits,
            members: PhantomData,
        })
    }

    /// The JSON Schema `pattern` of the lists [`Fields::parse`] accepts, written without
    /// spaces: member names, comma-separated.
    pub fn pattern() -> String {
        let names = M::ALL
            .iter()
            .map(|member| member.name())
            .collect::<Vec<_>>()
            .join("|");
        format!("^({names})(,({names}))*$")
    }

    /// Whether `member` is selected.
    pub fn contains(self, member: M) -> bool {
        self.bits & member.bit() != 0
    }

    /// Whether every member is selected: the whole document.
    pub fn is_all(self) -> bool {
        M::ALL.iter().all(|member| self.contains(*member))
    }

    /// The selected members' names in document order, joined by `separator`.
    pub fn names(self, separator: char) -> String {
        let mut text = String::new();
        for member in M::ALL.iter().filter(|member| self.contains(**member)) {
            if !text.is_empty() {
                text.push(separator);
            }
            text.push_str(member.name());
        }
        text
    }

    /// The names of every member, for messages.
    fn known() -> String {
        let mut text = String::new();
        for (index, member) in M::ALL.iter().enumerate() {
            if index > 0 {
                text.push_str(", ");
            }
            text.push_str(member.name());
        }
        text
    }
}

impl<M: Members> Default for Fields<M> {
    fn default() -> Self {
        Self::all()
    }
}

/// The members of the result of `POST /v1/mixing` and `GET /v1/mixing/{cache_key}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultMember {
    Name,
    Title,
    Dofs,
    Inputs,
    Outputs,
    Matrix,
    NormalizedMatrix,
    Effectiveness,
    Diagnostics,
    Warnings,
    Saturation,
    Reconfiguration,
    CacheKey,
    Cached,
}

impl Members for ResultMember {
    const ALL: &'static [Self] = &[
        Self::Name,
        Self::Title,
        Self::Dofs,
        Self::Inputs,
        Self::Outputs,
        Self::Matrix,
        Self::NormalizedMatrix,
        Self::Effectiveness,
        Self::Diagnostics,
        Self::Warnings,
        Self::Saturation,
        Self::Reconfiguration,
        Self::CacheKey,
        Self::Cached,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Name => "name",
            Self::Title => "title",
            Self::Dofs => "dofs",
            Self::Inputs => "inputs",
            Self::Outputs => "outputs",
            Self::Matrix => "matrix",
            Self::NormalizedMatrix => "normalized_matrix",
            Self::Effectiveness => "effectiveness",
            Self::Diagnostics => "diagnostics",
            Self::Warnings => "warnings",
            Self::Saturation => "saturation",
            Self::Reconfiguration => "reconfiguration",
            Self::CacheKey => "cache_key",
            Self::Cached => "cached",
        }
    }

    fn kept(self) -> bool {
        self == Self::CacheKey
    }
}

/// The members of a point of `POST /v1/mixing/batch`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointMember {
    T,
    CacheKey,
    Cached,
    Dofs,
    Outputs,
    Matrix,
    Diagnostics,
    Warnings,
    Reconfiguration,
    Continuity,
    Error,
}

impl Members for PointMember {
    const ALL: &'static [Self] = &[
        Self::T,
        Self::CacheKey,
        Self::Cached,
        Self::Dofs,
        Self::Outputs,
        Self::Matrix,
        Self::Diagnostics,
        Self::Warnings,
        Self::Reconfiguration,
        Self::Continuity,
        Self::Error,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::T => "t",
            Self::CacheKey => "cache_key",
            Self::Cached => "cached",
            Self::Dofs => "dofs",
            Self::Outputs => "outputs",
            Self::Matrix => "matrix",
            Self::Diagnostics => "diagnostics",
            Self::Warnings => "warnings",
            Self::Reconfiguration => "reconfiguration",
            Self::Continuity => "continuity",
            Self::Error => "error",
        }
    }

    fn kept(self) -> bool {
        matches!(self, Self::T | Self::CacheKey | Self::Error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_selection_keeps_what_it_names_and_what_is_always_kept() {
        let fields = Fields::<PointMember>::parse("matrix, diagnostics").expect("known");
        for member in PointMember::ALL {
            let expected = matches!(
                member,
                PointMember::T
                    | PointMember::CacheKey
                    | PointMember::Error
                    | PointMember::Matrix
                    | PointMember::Diagnostics
            );
            assert_eq!(fields.contains(*member), expected, "{}", member.name());
        }
        assert_eq!(fields.names(','), "t,cache_key,matrix,diagnostics,error");
        assert!(!fields.is_all());
        assert!(Fields::<ResultMember>::all().is_all());
    }

    #[test]
    fn an_unknown_or_missing_member_is_refused_by_name() {
        let error = Fields::<ResultMember>::parse("matrix,matrx").unwrap_err();
        assert!(error.contains("`matrx`"), "{error}");
        assert!(error.contains("normalized_matrix"), "{error}");
        assert!(Fields::<ResultMember>::parse("").is_err());
        assert!(Fields::<ResultMember>::parse(" , ").is_err());
    }
}
