//! From request bytes to a checked domain problem, with every fault located by JSON pointer.

use super::request::{AllocateRequest, FailureWhatIfRequest, MixingRequest, SaturationRequest};
use mixlogic_core::allocation::problem::{AllocationProblem, WhatIfProblem};
use mixlogic_core::input_error::{FieldPath, InputError, InputErrors};
use mixlogic_core::{MixingProblem, ProblemSpec};
use serde::de::DeserializeOwned;
use serde_json::error::Category;

/// Why a request body was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// The body is not JSON at all (or is cut short): no field can be named.
    #[error("not valid JSON at line {line} column {column}: {message}")]
    Syntax {
        message: String,
        line: usize,
        column: usize,
    },
    /// The body is JSON but breaks the schema or the rules; every fault has its pointer.
    #[error("invalid request:{}", faults_as_lines(.0))]
    Invalid(InputErrors),
}

/// One indented line per fault, each `pointer: message`.
fn faults_as_lines(errors: &InputErrors) -> String {
    errors.iter().map(|error| format!("\n  {error}")).collect()
}

/// Parses `bytes` as a document of type `T`, naming the field of the first type or schema
/// fault by pointer.
///
/// A valid document is read without tracking the path (which costs a `String` per member:
/// a third of the time of a batch of 10,000 small patches); only a refused one is read again
/// with it, for its pointer.
pub fn parse_document<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, RequestError> {
    if let Some(document) = parse_well_formed(bytes) {
        return Ok(document);
    }
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let document: crate::wire::request::Object<T> =
        serde_path_to_error::deserialize(&mut deserializer).map_err(|error| {
            // A schema fault inside a body that is not JSON as a whole (`{} {}`, a truncated
            // document) is reported as what it is: not JSON. Checked on this error path only.
            match serde_json::from_slice::<serde::de::IgnoredAny>(bytes) {
                Err(not_json) if not_json.classify() != Category::Data => syntax(&not_json),
                _ => located(error),
            }
        })?;
    // Anything but white space after the document is not JSON.
    deserializer.end().map_err(|error| syntax(&error))?;
    Ok(document.0)
}

/// `bytes` as a `T` document when it is one, or `None`: the fast path for well-formed
/// bodies, which tracks no field paths. The body's UTF-8 is checked once, whole, and
/// serde_json then reads it as text: reading bytes, it checks every string and key again
/// (an eighth of the parse of a typical request).
pub fn parse_well_formed<T: DeserializeOwned>(bytes: &[u8]) -> Option<T> {
    let text = std::str::from_utf8(bytes).ok()?;
    serde_json::from_str::<crate::wire::request::Object<T>>(text)
        .ok()
        .map(|crate::wire::request::Object(document)| document)
}

/// Parses and checks a mixing request.
pub fn parse_problem<T>(bytes: &[u8]) -> Result<MixingProblem, RequestError>
where
    T: DeserializeOwned + Into<ProblemSpec>,
{
    let document: T = parse_document(bytes)?;
    MixingProblem::new(document.into()).map_err(RequestError::Invalid)
}

/// A request document and the checked domain request it becomes.
pub trait Checkable: DeserializeOwned {
    /// The checked request.
    type Checked;

    /// Checks the document; faults are located from the request's root.
    fn check(self) -> Result<Self::Checked, InputErrors>;
}

impl Checkable for MixingRequest {
    type Checked = MixingProblem;

    fn check(self) -> Result<MixingProblem, InputErrors> {
        MixingProblem::new(self.into())
    }
}

impl Checkable for SaturationRequest {
    type Checked = MixingProblem;

    fn check(self) -> Result<MixingProblem, InputErrors> {
        MixingProblem::new(self.into())
    }
}

impl Checkable for AllocateRequest {
    type Checked = AllocationProblem;

    fn check(self) -> Result<AllocationProblem, InputErrors> {
        AllocationProblem::new(self.into())
    }
}

impl Checkable for FailureWhatIfRequest {
    type Checked = WhatIfProblem;

    fn check(self) -> Result<WhatIfProblem, InputErrors> {
        WhatIfProblem::new(self.into())
    }
}

/// Parses and checks a request of type `T`.
pub fn parse_checked<T: Checkable>(bytes: &[u8]) -> Result<T::Checked, RequestError> {
    let document: T = parse_document(bytes)?;
    document.check().map_err(RequestError::Invalid)
}

fn syntax(error: &serde_json::Error) -> RequestError {
    RequestError::Syntax {
        message: message_without_position(error),
        line: error.line(),
        column: error.column(),
    }
}

/// serde_json appends ` at line L column C` to its messages; the pointer says it better.
fn message_without_position(error: &serde_json::Error) -> String {
    let text = error.to_string();
    match text.rfind(" at line ") {
        Some(cut) => text[..cut].to_string(),
        None => text,
    }
}

/// The fault of a body that passed the whole-document check but is not of the expected
/// shape, at its field; a syntax error that check does not see (a lone surrogate, nesting
/// too deep for the typed reading) stays one.
fn located(error: serde_path_to_error::Error<serde_json::Error>) -> RequestError {
    let inner = error.inner();
    if inner.classify() != Category::Data && !is_out_of_range(inner) && !is_too_long(inner) {
        return syntax(inner);
    }
    RequestError::Invalid(vec![data_fault(&error)])
}

/// Whether `error` is an array longer than the fixed-size one it fills (a 3-vector of 4
/// numbers): serde_json finds the element after the last as trailing characters, a syntax
/// error, though the document is JSON.
fn is_too_long(error: &serde_json::Error) -> bool {
    error.classify() == Category::Syntax && message_without_position(error) == "trailing characters"
}

fn is_out_of_range(error: &serde_json::Error) -> bool {
    message_without_position(error).starts_with("number out of range")
}

/// The fault of a document that is JSON but not of the expected shape, at the pointer of the
/// offending field.
pub(crate) fn data_fault(error: &serde_path_to_error::Error<serde_json::Error>) -> InputError {
    let inner = error.inner();
    let message = message_without_position(inner);
    let mut path = field_path(error.path());
    // A missing, unknown or repeated field is reported at its parent; name the field itself.
    for prefix in ["missing field `", "unknown field `", "duplicate field `"] {
        if let Some(rest) = message.strip_prefix(prefix)
            && let Some(name) = rest.split('`').next()
            && !path_ends_with(&path, name)
        {
            path = path.key(name.to_string());
        }
    }
    let message = if is_out_of_range(inner) {
        "number out of range: it does not fit a 64-bit float".to_string()
    } else if is_too_long(inner) {
        "has more elements than it takes".to_string()
    } else {
        message
    };
    InputError::new(path, message)
}

fn field_path(path: &serde_path_to_error::Path) -> FieldPath {
    path.iter()
        .fold(FieldPath::root(), |path, segment| match segment {
            serde_path_to_error::Segment::Seq { index } => path.index(*index),
            serde_path_to_error::Segment::Map { key } => path.key(key.to_string()),
            serde_path_to_error::Segment::Enum { variant } => path.key(variant.to_string()),
            serde_path_to_error::Segment::Unknown => path,
        })
}

fn path_ends_with(path: &FieldPath, name: &str) -> bool {
    matches!(path.segments().last(), Some(mixlogic_core::input_error::PathSegment::Key(last)) if last == name)
}
