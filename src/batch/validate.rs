//! What a batch apply does with bad input, and what it reports.

use crate::{Error, ErrorKind, Real};

/// How the validated batch functions treat elements that cannot be applied as given.
///
/// In every mode zero, NaN and infinite rotations and non-finite points are counted in the
/// returned [`BatchReport`] (or the error message); nothing is silently turned into NaN.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Validation {
    /// Refuse the whole batch: the error names the first bad index and why, with the counts
    /// of every kind of bad element. Out of place the check runs in the same pass as the
    /// rotation, so it costs nothing measurable, and on error the destination's contents
    /// are unspecified (the source is never written). In place every rotation and point is
    /// checked before anything is written: one extra read-only pass over the rotations and
    /// the points (measured figures in `docs/benchmarks.md`), and the points are unchanged
    /// on error.
    #[default]
    Strict,
    /// Rescale non-unit quaternions (rotate by `q/|q|`, counted as non-unit); elements that
    /// cannot be fixed (zero or non-finite rotation, non-finite point) are left unrotated
    /// and reported as in [`SkipAndFlag`](Self::SkipAndFlag).
    Normalize,
    /// Leave every bad element (including non-unit quaternions) unrotated — copied through
    /// unchanged — and list its index in [`BatchReport::skipped`].
    SkipAndFlag,
}

/// `|‖q‖² − 1|` above which a quaternion counts as non-unit: `√ε` of the type (3.5e-4 for
/// f32, 1.5e-8 for f64), loose enough for quaternions read back from text with the type's
/// usual printed precision. Accepted quaternions are still applied as `q/|q|`, so the
/// tolerance decides acceptance, not accuracy.
pub fn unit_tolerance<T: Real>() -> T {
    T::EPSILON.sqrt()
}

/// What a validated batch operation found and did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BatchReport {
    /// Number of elements processed.
    pub len: usize,
    /// Rotations given as the zero quaternion.
    pub zero_rotations: usize,
    /// Rotations with a NaN or infinite component (quaternion, Euler angle or time).
    pub nonfinite_rotations: usize,
    /// Finite, non-zero quaternions with `|‖q‖² − 1|` above [`unit_tolerance`]: rescaled
    /// under [`Validation::Normalize`], skipped under [`Validation::SkipAndFlag`].
    pub nonunit_rotations: usize,
    /// Points with a NaN or infinite coordinate.
    pub nonfinite_points: usize,
    /// Indices left unrotated, ascending.
    pub skipped: Vec<usize>,
}

impl BatchReport {
    /// True when every element was rotated as given.
    pub fn is_clean(&self) -> bool {
        self.zero_rotations == 0
            && self.nonfinite_rotations == 0
            && self.nonunit_rotations == 0
            && self.nonfinite_points == 0
    }

    /// Number of elements that were rotated.
    pub fn rotated(&self) -> usize {
        self.len - self.skipped.len()
    }

    pub(crate) fn merge(&mut self, other: BatchReport) {
        self.len += other.len;
        self.zero_rotations += other.zero_rotations;
        self.nonfinite_rotations += other.nonfinite_rotations;
        self.nonunit_rotations += other.nonunit_rotations;
        self.nonfinite_points += other.nonfinite_points;
        self.skipped.extend(other.skipped);
    }
}

/// Careful verdict on one rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Class {
    Ok,
    NonUnit,
    Zero,
    NonFinite,
}

impl Class {
    pub(crate) fn why(self) -> &'static str {
        match self {
            Class::Ok => "is valid",
            Class::NonUnit => "is not unit length (normalize it or use Validation::Normalize)",
            Class::Zero => "is the zero quaternion",
            Class::NonFinite => "has a NaN or infinite component",
        }
    }
}

/// The error of [`Validation::Strict`]: the first bad element, why, and the batch's counts.
pub(crate) fn strict_error(
    what: &str,
    first: usize,
    first_is_point: bool,
    class: Class,
    r: &BatchReport,
) -> Error {
    let head = if first_is_point {
        format!("point {first} has a NaN or infinite coordinate")
    } else {
        format!("{what} {first} {}", class.why())
    };
    let kind = if first_is_point || class == Class::NonFinite {
        ErrorKind::NonFinite
    } else {
        ErrorKind::InvalidQuaternion
    };
    Error::new(
        kind,
        format!(
            "{head}; the batch of {} has {} zero, {} non-finite, {} non-unit rotations and {} \
             non-finite points",
            r.len, r.zero_rotations, r.nonfinite_rotations, r.nonunit_rotations, r.nonfinite_points
        ),
    )
    .at_index(first)
}
