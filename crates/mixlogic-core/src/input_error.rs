//! Input faults located by a path into the request.
//!
//! The domain names fields by the v1 contract's names (`thrust`, `max_pitch_deg`) and
//! knows nothing of JSON; a [`FieldPath`] renders as an RFC 6901 JSON pointer only because
//! that is the plainest way to write a path down.

use std::borrow::Cow;
use std::fmt;

/// One step of a [`FieldPath`]: an object member or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathSegment {
    /// An object member, by name (the contract's field names are static; names taken from
    /// the request are owned).
    Key(Cow<'static, str>),
    /// An array element, by zero-based index.
    Index(usize),
}

/// Where in a request a value sits, outermost segment first.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FieldPath {
    segments: Vec<PathSegment>,
}

impl FieldPath {
    /// The path of the whole document.
    pub fn root() -> Self {
        Self::default()
    }

    /// This path extended by one object member.
    pub fn key(mut self, name: impl Into<Cow<'static, str>>) -> Self {
        self.segments.push(PathSegment::Key(name.into()));
        self
    }

    /// This path extended by one array index.
    pub fn index(mut self, index: usize) -> Self {
        self.segments.push(PathSegment::Index(index));
        self
    }

    /// `prefix` followed by this path.
    pub fn under(self, prefix: &FieldPath) -> Self {
        let mut segments = prefix.segments.clone();
        segments.extend(self.segments);
        Self { segments }
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[PathSegment] {
        &self.segments
    }
}

/// Renders the path as an RFC 6901 JSON pointer (`/vehicle/engines/2/thrust`); the root is
/// the empty string. `~` and `/` inside member names are escaped as `~0` and `~1`.
impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for segment in &self.segments {
            match segment {
                PathSegment::Key(name) => {
                    write!(f, "/{}", name.replace('~', "~0").replace('/', "~1"))?
                }
                PathSegment::Index(index) => write!(f, "/{index}")?,
            }
        }
        Ok(())
    }
}

/// One fault in a request: where it is and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The faulty field.
    pub path: FieldPath,
    /// What is wrong, as a sentence fragment a user can act on (`must be > 0, got -3`).
    pub message: String,
}

impl InputError {
    /// A fault at `path`.
    pub fn new(path: FieldPath, message: impl Into<String>) -> Self {
        Self {
            path,
            message: message.into(),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pointer = self.path.to_string();
        let shown = if pointer.is_empty() { "/" } else { &pointer };
        write!(f, "{shown}: {}", self.message)
    }
}

impl std::error::Error for InputError {}

/// Every fault found in one request, in the order they were found (never empty when
/// returned as an error).
pub type InputErrors = Vec<InputError>;

/// Collects faults while a validated value is being built, so that a request with several
/// faults reports all of them at once.
#[derive(Debug, Default)]
pub(crate) struct Faults {
    errors: InputErrors,
}

impl Faults {
    pub(crate) fn push(&mut self, path: FieldPath, message: impl Into<String>) {
        self.errors.push(InputError::new(path, message));
    }

    /// Keeps the value of `result`, or records its faults under `prefix`.
    pub(crate) fn take<T>(
        &mut self,
        prefix: &FieldPath,
        result: Result<T, InputErrors>,
    ) -> Option<T> {
        match result {
            Ok(value) => Some(value),
            Err(errors) => {
                self.errors.extend(
                    errors
                        .into_iter()
                        .map(|e| InputError::new(e.path.under(prefix), e.message)),
                );
                None
            }
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// `Ok(value)` when no fault was recorded, else every fault.
    pub(crate) fn finish<T>(self, value: impl FnOnce() -> T) -> Result<T, InputErrors> {
        if self.errors.is_empty() {
            Ok(value())
        } else {
            Err(self.errors)
        }
    }

    /// Checks that `value` is finite and within
    /// [`MAX_ABS_INPUT`](super::tolerances::MAX_ABS_INPUT), recording a fault at `path()`
    /// otherwise. Returns whether it passed. The path is made only for a fault: checks run on every
    /// field of every request.
    pub(crate) fn finite(&mut self, path: impl FnOnce() -> FieldPath, value: f64) -> bool {
        self.record(path, finite_problem(value))
    }

    /// Checks that a name, title or unit has no control character, recording a fault at
    /// `path()` otherwise: it is written into the text formats, where a line break would end
    /// a MATLAB comment (and start code) or split a Flixan header line.
    pub(crate) fn plain_text(&mut self, path: impl FnOnce() -> FieldPath, text: &str) {
        if text.chars().any(char::is_control) {
            self.push(
                path(),
                "must not contain control characters (a line break, a tab): it is written \
                 into the text formats",
            );
        }
    }

    /// Checks `low < value < high` (exclusive bounds) after [`Faults::finite`].
    pub(crate) fn open_range(
        &mut self,
        path: impl FnOnce() -> FieldPath,
        value: f64,
        low: f64,
        high: f64,
    ) -> bool {
        let problem = finite_problem(value).or_else(|| {
            (!(value > low && value < high))
                .then(|| format!("must be in ({low}, {high}), got {value}"))
        });
        self.record(path, problem)
    }

    /// Checks `value > 0`, and at least
    /// [`MIN_POSITIVE_INPUT`](super::tolerances::MIN_POSITIVE_INPUT), after [`Faults::finite`].
    pub(crate) fn positive(&mut self, path: impl FnOnce() -> FieldPath, value: f64) -> bool {
        let smallest = super::tolerances::MIN_POSITIVE_INPUT;
        let problem = finite_problem(value).or_else(|| {
            if value <= 0.0 {
                Some(format!("must be > 0, got {value}"))
            } else if value < smallest {
                Some(format!(
                    "{value:e} is below the smallest accepted positive value {smallest:e}"
                ))
            } else {
                None
            }
        });
        self.record(path, problem)
    }

    /// Records `problem`, if any, at `path()`; returns whether there was none.
    fn record(&mut self, path: impl FnOnce() -> FieldPath, problem: Option<String>) -> bool {
        match problem {
            None => true,
            Some(message) => {
                self.push(path(), message);
                false
            }
        }
    }
}

/// What is wrong with `value` as an input number, if anything: not finite, or beyond
/// [`MAX_ABS_INPUT`](super::tolerances::MAX_ABS_INPUT).
fn finite_problem(value: f64) -> Option<String> {
    if !value.is_finite() {
        Some(format!("must be a finite number, got {value}"))
    } else if value.abs() > super::tolerances::MAX_ABS_INPUT {
        Some(format!(
            "magnitude {value:e} is beyond the accepted {:e}",
            super::tolerances::MAX_ABS_INPUT
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pointer_escapes_tilde_and_slash() {
        let path = FieldPath::root().key("vehicle").key("a/b~c").index(2);
        assert_eq!(path.to_string(), "/vehicle/a~1b~0c/2");
    }

    #[test]
    fn nested_faults_are_prefixed() {
        let mut faults = Faults::default();
        let inner: Result<(), InputErrors> = Err(vec![InputError::new(
            FieldPath::root().key("thrust"),
            "bad",
        )]);
        faults.take(&FieldPath::root().key("engines").index(1), inner);
        let errors = faults.finish(|| ()).unwrap_err();
        assert_eq!(errors[0].path.to_string(), "/engines/1/thrust");
    }
}
