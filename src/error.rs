//! The one error type of the fallible edges: parsing, IO and bad input.
//!
//! Math that cannot fail returns plain values. Everything that can be handed bad input
//! (a zero quaternion, a matrix that is not a rotation, a malformed Euler sequence, a
//! truncated file) returns [`Result`], and the error says which value, where, and what
//! was expected.

use std::fmt;

/// What kind of failure an [`Error`] reports. Match on this; the message is for people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// A value that must be finite was NaN or infinite.
    NonFinite,
    /// A quaternion that cannot describe a rotation (zero, or not finite).
    InvalidQuaternion,
    /// A matrix that is not a rotation (not orthonormal, determinant not +1) or not affine
    /// (4×4 bottom row other than 0 0 0 1).
    NotARotation,
    /// An Euler-angle sequence string that is not one of the 24 conventions.
    InvalidSequence,
    /// Arrays that must have equal lengths do not.
    LengthMismatch,
    /// A caller buffer lacks the alignment an operation needs.
    Misaligned,
    /// A SIMD tier that is unknown or that this CPU cannot run.
    Tier,
    /// Text or bytes that do not parse as expected.
    Parse,
    /// A file format feature this crate does not handle.
    Unsupported,
    /// A value outside the range an operation accepts.
    OutOfRange,
    /// Any other invalid argument.
    InvalidArgument,
    /// An operating-system input/output error.
    Io,
}

/// The error type of every fallible operation in this crate.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    message: String,
    index: Option<usize>,
    source: Option<std::io::Error>,
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error of `kind` with a human-readable `message` (what was wrong, what was expected).
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into(), index: None, source: None }
    }

    /// An IO error, with `context` naming the file or operation.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Self { kind: ErrorKind::Io, message: context.into(), index: None, source: Some(source) }
    }

    /// The same error, tagged with the index of the offending element in a batch.
    #[must_use]
    pub fn at_index(mut self, index: usize) -> Self {
        self.index = Some(index);
        self
    }

    /// The same error with `context` (a file name, an option name) put in front of the message.
    #[must_use]
    pub fn context(mut self, context: impl fmt::Display) -> Self {
        self.message = format!("{context}: {}", self.message);
        self
    }

    /// What kind of failure this is.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The message, without the index.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The index of the offending element, when the error concerns one element of a batch.
    pub fn index(&self) -> Option<usize> {
        self.index
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)?;
        if let Some(i) = self.index {
            write!(f, " (at index {i})")?;
        }
        if let Some(e) = &self.source {
            write!(f, ": {e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_ref().map(|e| e as _)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_index_and_source() {
        let e = Error::new(ErrorKind::InvalidQuaternion, "zero quaternion").at_index(7);
        assert_eq!(e.to_string(), "zero quaternion (at index 7)");
        assert_eq!(e.kind(), ErrorKind::InvalidQuaternion);
        let io = Error::io("reading cloud.ply", std::io::Error::other("disk on fire"));
        assert_eq!(io.to_string(), "reading cloud.ply: disk on fire");
        assert!(std::error::Error::source(&io).is_some());
        let c = Error::new(ErrorKind::Parse, "expected a number").context("--quat");
        assert_eq!(c.to_string(), "--quat: expected a number");
    }
}
