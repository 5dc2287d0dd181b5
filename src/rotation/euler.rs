//! Euler angles: the 12 axis sequences, each intrinsic or extrinsic (24 conventions), to and
//! from rotations, with canonical ranges and an explicit gimbal-lock flag.
//!
//! Angles → rotation multiplies the three elemental quaternions (eqs. 20–25). Rotation →
//! angles uses the direct method of Bernardes and Viollet ("Quaternion to Euler angles
//! conversion: a direct, general and computationally efficient method", PLoS ONE 17(11),
//! 2022), which handles all twelve sequences with one formula; intrinsic sequences are
//! computed as the reversed extrinsic sequence.

use std::fmt;
use std::str::FromStr;

use super::quat::hamilton;
use super::{DRotation, Rotation, check_finite, pi, wrap_angle};
use crate::{Error, ErrorKind, Real, Result};

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The x axis (i).
    X,
    /// The y axis (j).
    Y,
    /// The z axis (k).
    Z,
}

impl Axis {
    #[inline]
    const fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    const fn from_index(i: usize) -> Axis {
        match i {
            0 => Axis::X,
            1 => Axis::Y,
            _ => Axis::Z,
        }
    }
}

/// One of the 24 Euler-angle conventions: three axes (no axis twice in a row), applied
/// intrinsically (about the rotating body axes) or extrinsically (about the fixed axes).
///
/// Parses and prints the way scipy spells them: upper case is intrinsic, lower case is
/// extrinsic, and the first angle belongs to the first letter.
///
/// - Intrinsic `"ABC"` with angles (a, b, c) is R_A(a)·R_B(b)·R_C(c): turn about A, then
///   about the new B, then about the newest C.
/// - Extrinsic `"abc"` with angles (a, b, c) is R_c(c)·R_b(b)·R_a(a): turn about the fixed
///   a, then the fixed b, then the fixed c.
///
/// So intrinsic `"ABC"` with (a, b, c) equals extrinsic `"cba"` with (c, b, a). The paper's
/// yaw–pitch–roll matrix T = Rz(γ)·Ry(β)·Rx(α) (eqs. 6–7) is intrinsic `"ZYX"` with angles
/// (γ, β, α), or equally extrinsic `"xyz"` with (α, β, γ).
///
/// ```
/// use rotbatch::{EulerSeq, ErrorKind};
/// let s: EulerSeq = "ZYX".parse()?;
/// assert!(s.is_intrinsic() && !s.is_proper());
/// assert_eq!(s.to_string(), "ZYX");
/// assert_eq!(s.to_extrinsic().to_string(), "xyz");
/// assert_eq!("zXz".parse::<EulerSeq>().unwrap_err().kind(), ErrorKind::InvalidSequence);
/// # Ok::<(), rotbatch::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerSeq {
    axes: [Axis; 3],
    intrinsic: bool,
}

const fn seq(a: usize, b: usize, c: usize, intrinsic: bool) -> EulerSeq {
    EulerSeq { axes: [Axis::from_index(a), Axis::from_index(b), Axis::from_index(c)], intrinsic }
}

impl EulerSeq {
    /// All 24 conventions: the six Tait–Bryan and six proper Euler sequences, intrinsic
    /// first, then extrinsic.
    pub const ALL: [EulerSeq; 24] = {
        const AXES: [[usize; 3]; 12] = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
            [0, 1, 0],
            [0, 2, 0],
            [1, 0, 1],
            [1, 2, 1],
            [2, 0, 2],
            [2, 1, 2],
        ];
        let mut out = [seq(0, 1, 2, true); 24];
        let mut i = 0;
        while i < 12 {
            let [a, b, c] = AXES[i];
            out[i] = seq(a, b, c, true);
            out[i + 12] = seq(a, b, c, false);
            i += 1;
        }
        out
    };

    /// The paper's T = Rz(γ)·Ry(β)·Rx(α) (eqs. 6–7): intrinsic `"ZYX"`, angles (γ, β, α).
    pub const PAPER_ZYX: EulerSeq = seq(2, 1, 0, true);

    /// An intrinsic sequence (about the rotating axes).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidSequence`] when two consecutive axes are equal.
    pub fn intrinsic(axes: [Axis; 3]) -> Result<Self> {
        Self::new(axes, true)
    }

    /// An extrinsic sequence (about the fixed axes).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidSequence`] when two consecutive axes are equal.
    pub fn extrinsic(axes: [Axis; 3]) -> Result<Self> {
        Self::new(axes, false)
    }

    fn new(axes: [Axis; 3], intrinsic: bool) -> Result<Self> {
        if axes[0] == axes[1] || axes[1] == axes[2] {
            return Err(Error::new(
                ErrorKind::InvalidSequence,
                format!(
                    "Euler sequence {axes:?} repeats an axis back to back; consecutive axes \
                     must differ"
                ),
            ));
        }
        Ok(Self { axes, intrinsic })
    }

    /// The three axes, in the order the angles are given.
    #[inline]
    pub const fn axes(self) -> [Axis; 3] {
        self.axes
    }

    /// True for rotations about the rotating (body) axes: upper case.
    #[inline]
    pub const fn is_intrinsic(self) -> bool {
        self.intrinsic
    }

    /// True for rotations about the fixed axes: lower case.
    #[inline]
    pub const fn is_extrinsic(self) -> bool {
        !self.intrinsic
    }

    /// True for the proper Euler sequences, whose first and last axes are equal (`"ZXZ"`);
    /// false for the Tait–Bryan sequences (`"ZYX"`).
    #[inline]
    pub const fn is_proper(self) -> bool {
        self.axes[0].index() == self.axes[2].index()
    }

    /// The extrinsic sequence describing the same rotations with the angles reversed:
    /// intrinsic `"ABC"` (a, b, c) is extrinsic `"cba"` (c, b, a). Identity on extrinsic
    /// sequences.
    pub const fn to_extrinsic(self) -> Self {
        if self.intrinsic {
            Self { axes: [self.axes[2], self.axes[1], self.axes[0]], intrinsic: false }
        } else {
            self
        }
    }

    /// The intrinsic counterpart of [`Self::to_extrinsic`].
    pub const fn to_intrinsic(self) -> Self {
        if self.intrinsic {
            self
        } else {
            Self { axes: [self.axes[2], self.axes[1], self.axes[0]], intrinsic: true }
        }
    }

    /// The matching glam [`glam::EulerRot`] (glam's `ZYX` is intrinsic, `ZYXEx` extrinsic,
    /// angles in the same order as here).
    pub fn to_glam(self) -> glam::EulerRot {
        use glam::EulerRot as E;
        let [a, b, c] = self.axes.map(Axis::index);
        let i = match (a, b, c) {
            (2, 1, 0) => 0,
            (2, 0, 1) => 1,
            (1, 0, 2) => 2,
            (1, 2, 0) => 3,
            (0, 1, 2) => 4,
            (0, 2, 1) => 5,
            (2, 1, 2) => 6,
            (2, 0, 2) => 7,
            (1, 0, 1) => 8,
            (1, 2, 1) => 9,
            (0, 1, 0) => 10,
            _ => 11, // (0, 2, 0): the only sequence left
        };
        const IN: [E; 12] = [
            E::ZYX,
            E::ZXY,
            E::YXZ,
            E::YZX,
            E::XYZ,
            E::XZY,
            E::ZYZ,
            E::ZXZ,
            E::YXY,
            E::YZY,
            E::XYX,
            E::XZX,
        ];
        const EX: [E; 12] = [
            E::ZYXEx,
            E::ZXYEx,
            E::YXZEx,
            E::YZXEx,
            E::XYZEx,
            E::XZYEx,
            E::ZYZEx,
            E::ZXZEx,
            E::YXYEx,
            E::YZYEx,
            E::XYXEx,
            E::XZXEx,
        ];
        if self.intrinsic { IN[i] } else { EX[i] }
    }
}

impl From<glam::EulerRot> for EulerSeq {
    /// The sequence glam means by `rot` (see [`EulerSeq::to_glam`]).
    fn from(rot: glam::EulerRot) -> Self {
        // Every EulerRot is one of the 24, so the search always succeeds.
        EulerSeq::ALL.into_iter().find(|s| s.to_glam() == rot).unwrap_or(EulerSeq::PAPER_ZYX)
    }
}

impl FromStr for EulerSeq {
    type Err = Error;

    /// Parses scipy's spelling: three letters from x, y, z, all upper case (intrinsic) or
    /// all lower case (extrinsic), with no axis twice in a row.
    fn from_str(s: &str) -> Result<Self> {
        let bad = |why: &str| {
            Error::new(
                ErrorKind::InvalidSequence,
                format!(
                    "invalid Euler sequence {s:?}: {why}; expected three axis letters, all upper \
                     case for intrinsic (e.g. \"ZYX\") or all lower case for extrinsic (e.g. \
                     \"xyz\"), with no axis twice in a row"
                ),
            )
        };
        let chars: Vec<char> = s.chars().collect();
        if chars.len() != 3 {
            return Err(bad(&format!("{} characters", chars.len())));
        }
        let mut axes = [Axis::X; 3];
        let mut upper = [false; 3];
        for (k, &ch) in chars.iter().enumerate() {
            axes[k] = match ch {
                'x' | 'X' => Axis::X,
                'y' | 'Y' => Axis::Y,
                'z' | 'Z' => Axis::Z,
                _ => return Err(bad(&format!("{ch:?} is not an axis"))),
            };
            upper[k] = ch.is_ascii_uppercase();
        }
        if upper[0] != upper[1] || upper[1] != upper[2] {
            return Err(bad("upper and lower case are mixed"));
        }
        if axes[0] == axes[1] || axes[1] == axes[2] {
            return Err(bad("an axis repeats back to back"));
        }
        Ok(Self { axes, intrinsic: upper[0] })
    }
}

impl fmt::Display for EulerSeq {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let letters = if self.intrinsic { ['X', 'Y', 'Z'] } else { ['x', 'y', 'z'] };
        for a in self.axes {
            write!(f, "{}", letters[a.index()])?;
        }
        Ok(())
    }
}

/// The quaternion `[w, x, y, z]` of `angles` in `seq`: the product of the elemental
/// quaternions cos(θ/2) + e·sin(θ/2), in the order of eq. (24).
pub(crate) fn euler_to_quat<T: Real>(seq: EulerSeq, angles: [T; 3]) -> [T; 4] {
    let half = T::from_f64(0.5);
    let elemental = |axis: Axis, angle: T| {
        let (s, c) = (angle * half).sin_cos();
        let mut q = [c, T::ZERO, T::ZERO, T::ZERO];
        q[1 + axis.index()] = s;
        q
    };
    let [a, b, c] = seq.axes;
    let (qa, qb, qc) = (elemental(a, angles[0]), elemental(b, angles[1]), elemental(c, angles[2]));
    if seq.intrinsic { hamilton(hamilton(qa, qb), qc) } else { hamilton(hamilton(qc, qb), qa) }
}

/// Angles in canonical ranges for the unit quaternion `q` in `seq`, and whether the middle
/// angle lies within `tol` of a singularity (then the third angle is set to 0).
pub(crate) fn quat_to_euler<T: Real>(q: [T; 4], seq: EulerSeq, tol: T) -> ([T; 3], bool) {
    let ext = seq.to_extrinsic();
    let i = ext.axes[0].index();
    let j = ext.axes[1].index();
    let proper = ext.is_proper();
    let k = if proper { 3 - i - j } else { ext.axes[2].index() };
    // +1 when (i, j, k) is an even permutation of (x, y, z).
    let sign = if (i + 1) % 3 == j { T::ONE } else { -T::ONE };
    let w = q[0];
    let v = [q[1], q[2], q[3]];
    // Step 1 of Bernardes–Viollet: a Tait–Bryan sequence is turned into a proper one by a
    // fixed 90° rotation, which mixes the components.
    let (a, b, c, d) = if proper {
        (w, v[i], v[j], v[k] * sign)
    } else {
        (w - v[j], v[i] + v[k] * sign, v[j] + w, v[k] * sign - v[i])
    };
    let two = T::TWO;
    let pi = pi::<T>();
    let mut mid = two * (c * c + d * d).sqrt().atan2((a * a + b * b).sqrt());
    let half_sum = b.atan2(a);
    let half_diff = d.atan2(c);
    let near_zero = mid <= tol;
    let near_pi = pi - mid <= tol;
    let lock = near_zero || near_pi;
    // e1 and e3 are the first and last angle of the extrinsic sequence. At a singularity
    // only e1 + e3 (mid = 0) or e3 − e1 (mid = π) is defined; the caller's *third* angle is
    // set to 0, which is e3 for an extrinsic and e1 for an intrinsic sequence.
    let (e1, mut e3) = if !lock {
        (half_sum - half_diff, half_sum + half_diff)
    } else if seq.intrinsic {
        (T::ZERO, if near_zero { two * half_sum } else { two * half_diff })
    } else {
        (if near_zero { two * half_sum } else { -two * half_diff }, T::ZERO)
    };
    if !proper {
        e3 *= sign;
        mid -= pi * T::from_f64(0.5);
    }
    let (e1, e3) = (wrap_angle(e1), wrap_angle(e3));
    let angles = if seq.intrinsic { [e3, mid, e1] } else { [e1, mid, e3] };
    (angles, lock)
}

macro_rules! euler_angles_type {
    ($E:ident, $T:ident, $Rot:ident, $tol:expr) => {
        #[doc = concat!(
            "Euler angles (", stringify!($T), ", radians) in a given [`EulerSeq`], as returned by [`",
            stringify!($Rot), "::to_euler`].\n\n",
            "Canonical ranges: for Tait–Bryan sequences the middle angle is in [−π/2, π/2], for ",
            "proper Euler sequences in [0, π]; the first and third are in (−π, π].\n\n",
            "**Gimbal lock.** When the middle angle is within [`", stringify!($E),
            "::GIMBAL_TOLERANCE`] of a singularity (±π/2 for Tait–Bryan, 0 or π for proper), the ",
            "first and third axes (nearly) coincide and only their sum or difference is defined. ",
            "Then `gimbal_lock` is true and the **third angle is set to 0**, the first angle ",
            "carrying the whole turn. The angles still describe the rotation, to within about ",
            "twice the tolerance."
        )]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $E {
            /// The sequence the angles are in.
            pub seq: EulerSeq,
            /// The three angles in radians; the first belongs to the first axis of `seq`.
            pub angles: [$T; 3],
            /// True at or near a singularity; then `angles[2]` is 0 by convention.
            pub gimbal_lock: bool,
        }

        impl $E {
            #[doc = concat!(
                "Distance (radians) of the middle angle from a singularity below which ",
                "`gimbal_lock` is set: `", stringify!($tol), "`, about the square root of the ",
                "precision, where the split between first and third angle has lost half its digits."
            )]
            pub const GIMBAL_TOLERANCE: $T = $tol;

            /// The angles in degrees.
            pub fn to_degrees(&self) -> [$T; 3] {
                self.angles.map(|a| a.to_degrees())
            }

            /// The rotation these angles describe.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] when an angle is NaN or infinite (the fields are
            /// public, so the value may not come from `to_euler`).
            pub fn to_rotation(&self) -> Result<$Rot> {
                $Rot::from_euler(self.seq, self.angles)
            }
        }

        impl $Rot {
            /// From Euler angles in radians; `angles[0]` belongs to the first axis of `seq`.
            /// Intrinsic `"ABC"` is R_A(a)·R_B(b)·R_C(c), extrinsic `"abc"` is
            /// R_c(c)·R_b(b)·R_a(a) (see [`EulerSeq`]).
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] when an angle is NaN or infinite.
            pub fn from_euler(seq: EulerSeq, angles: [$T; 3]) -> Result<Self> {
                // The message is built only on failure: this runs once per rotation in bulk
                // conversions, where an allocation per call tripled the cost.
                if !angles.iter().all(|a| a.is_finite()) {
                    check_finite(&format!("Euler angles ({seq})"), &angles)?;
                }
                Ok(Self::from_unit_array(euler_to_quat(seq, angles)))
            }

            /// [`Self::from_euler`] with the angles in degrees.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] when an angle is NaN or infinite.
            pub fn from_euler_degrees(seq: EulerSeq, degrees: [$T; 3]) -> Result<Self> {
                if !degrees.iter().all(|a| a.is_finite()) {
                    check_finite(&format!("Euler angles in degrees ({seq})"), &degrees)?;
                }
                Self::from_euler(seq, degrees.map(|d| d.to_radians()))
            }

            #[doc = concat!(
                "The Euler angles of this rotation in `seq`, in canonical ranges, with the ",
                "gimbal-lock flag (see [`", stringify!($E), "`])."
            )]
            pub fn to_euler(self, seq: EulerSeq) -> $E {
                let q = [self.0.w, self.0.x, self.0.y, self.0.z];
                let (angles, gimbal_lock) = quat_to_euler(q, seq, $E::GIMBAL_TOLERANCE);
                $E { seq, angles, gimbal_lock }
            }
        }
    };
}

euler_angles_type!(EulerAngles, f32, Rotation, 3e-4);
euler_angles_type!(DEulerAngles, f64, DRotation, 1e-8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glam_mapping_is_a_bijection() {
        for s in EulerSeq::ALL {
            assert_eq!(EulerSeq::from(s.to_glam()), s);
        }
    }

    #[test]
    fn all_is_24_distinct_and_round_trips_through_strings() {
        let mut names: Vec<String> = EulerSeq::ALL.iter().map(|s| s.to_string()).collect();
        for (s, n) in EulerSeq::ALL.iter().zip(&names) {
            assert_eq!(n.parse::<EulerSeq>().unwrap(), *s);
        }
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 24);
    }
}
