//! The Euler-angle convention the batch functions take.
//!
//! The batch layer needs only three facts about a convention: its axes in order, and whether
//! the rotations are intrinsic (about the moving body axes) or extrinsic (about the fixed
//! axes). Strings follow scipy: upper case is intrinsic (`"ZYX"`), lower case extrinsic
//! (`"xyz"`); 12 axis orders × 2 = 24 conventions.

use crate::{Error, ErrorKind, Result};
use std::fmt;
use std::str::FromStr;

/// One of the 24 Euler-angle conventions: three axes (no two consecutive equal), intrinsic
/// or extrinsic. Parse scipy-style strings: `"ZYX"` intrinsic, `"xyz"` extrinsic.
///
/// ```
/// use rotbatch::batch::EulerSeq;
/// let s: EulerSeq = "ZYX".parse().unwrap();
/// assert!(s.is_intrinsic());
/// assert_eq!(s.axes(), [2, 1, 0]);
/// assert!("xxy".parse::<EulerSeq>().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerSeq {
    axes: [u8; 3],
    intrinsic: bool,
}

impl EulerSeq {
    /// The convention with `axes` (0 = x, 1 = y, 2 = z), intrinsic or extrinsic.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidSequence`] if an axis is not 0, 1 or 2, or two consecutive axes
    /// are equal.
    pub fn new(axes: [usize; 3], intrinsic: bool) -> Result<Self> {
        if axes.iter().any(|&a| a > 2) || axes[0] == axes[1] || axes[1] == axes[2] {
            return Err(Error::new(
                ErrorKind::InvalidSequence,
                format!(
                    "Euler axes {axes:?}: expected three of 0 (x), 1 (y), 2 (z) with no two \
                     consecutive axes equal"
                ),
            ));
        }
        Ok(Self { axes: axes.map(|a| a as u8), intrinsic })
    }

    /// The three axes in the order the angles are given (0 = x, 1 = y, 2 = z).
    pub fn axes(self) -> [usize; 3] {
        self.axes.map(usize::from)
    }

    /// True for rotations about the moving (body) axes, false for the fixed axes.
    pub fn is_intrinsic(self) -> bool {
        self.intrinsic
    }

    /// True when first and third axes are equal (e.g. `ZXZ`): a proper Euler sequence
    /// rather than Tait–Bryan.
    pub fn is_proper(self) -> bool {
        self.axes[0] == self.axes[2]
    }
}

impl FromStr for EulerSeq {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            Error::new(
                ErrorKind::InvalidSequence,
                format!(
                    "Euler sequence {s:?}: expected three axes from \"XYZ\" (intrinsic) or \
                     \"xyz\" (extrinsic), all one case, no two consecutive equal, e.g. \"ZYX\""
                ),
            )
        };
        let b = s.as_bytes();
        if b.len() != 3 {
            return Err(bad());
        }
        let upper = b.iter().all(|c| matches!(c, b'X' | b'Y' | b'Z'));
        let lower = b.iter().all(|c| matches!(c, b'x' | b'y' | b'z'));
        if !(upper || lower) {
            return Err(bad());
        }
        let axes = [0, 1, 2].map(|k| usize::from(b[k].to_ascii_lowercase() - b'x'));
        Self::new(axes, upper).map_err(|_| bad())
    }
}

impl fmt::Display for EulerSeq {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let base = if self.intrinsic { b'X' } else { b'x' };
        for a in self.axes {
            write!(f, "{}", char::from(base + a))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_24_parse_and_print_back() {
        let mut n = 0;
        for a in "xyz".chars() {
            for b in "xyz".chars() {
                for c in "xyz".chars() {
                    let s: String = [a, b, c].iter().collect();
                    let ok = a != b && b != c;
                    for t in [s.clone(), s.to_uppercase()] {
                        match t.parse::<EulerSeq>() {
                            Ok(seq) => {
                                assert!(ok, "{t}");
                                assert_eq!(seq.to_string(), t);
                                n += 1;
                            }
                            Err(e) => {
                                assert!(!ok, "{t}");
                                assert_eq!(e.kind(), ErrorKind::InvalidSequence);
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(n, 24);
        assert!("xYz".parse::<EulerSeq>().is_err());
        assert!("xy".parse::<EulerSeq>().is_err());
    }
}
