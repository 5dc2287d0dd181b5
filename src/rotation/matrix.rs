//! Rotation matrices: the axis rotations of eqs. (3)–(5) as 3×3 and homogeneous 4×4
//! matrices, the change of handedness, and (crate-internal) the quaternion ↔ matrix
//! conversions of eq. (26) and Shepperd's method.
//!
//! All matrices are right-handed and act on column vectors: p′ = M·p.
//!
//! ```
//! use rotbatch::rotation::matrix;
//! use glam::Vec3;
//!
//! let m = matrix::rot_z(90_f32.to_radians());
//! assert!((m * Vec3::X - Vec3::Y).length() < 1e-6); // x turns toward y
//! // In the frame mirrored in z the same motion is a turn of −90° about the mirrored axis.
//! let left = matrix::flip_handedness(m);
//! assert!(left.abs_diff_eq(matrix::rot_z(90_f32.to_radians()), 1e-6));
//! let mx = matrix::flip_handedness(matrix::rot_x(0.3));
//! assert!(mx.abs_diff_eq(matrix::rot_x(-0.3), 1e-6));
//! ```

use glam::{DMat3, DMat4, DVec3, DVec4, Mat3, Mat4, Vec3, Vec4};

use crate::{Error, ErrorKind, Real, Result};

/// The rotation matrix of the unit quaternion `[w, x, y, z]`: the general operator of
/// eq. (26), with the paper's a, b, c, d = x, y, z, w. Row-major.
#[inline]
pub(crate) fn quat_to_matrix<T: Real>(q: [T; 4]) -> [T; 9] {
    let [d, a, b, c] = q;
    let two = T::TWO;
    let (aa, bb, cc, dd) = (a * a, b * b, c * c, d * d);
    [
        aa - bb - cc + dd,
        two * (a * b - c * d),
        two * (b * d + a * c),
        two * (a * b + c * d),
        -aa + bb - cc + dd,
        two * (b * c - a * d),
        two * (a * c - b * d),
        two * (b * c + a * d),
        -aa - bb + cc + dd,
    ]
}

/// The unit quaternion `[w, x, y, z]` (w ≥ 0) of a rotation matrix (row-major).
///
/// Shepperd's method: of the four candidates 4w², 4x², 4y², 4z² (trace and diagonal
/// combinations) it takes the root of the largest, so the divisor is never smaller than 1/2
/// and every rotation, including half turns, converts accurately (S. W. Shepperd,
/// "Quaternion from rotation matrix", J. Guidance and Control 1(3), 1978).
pub(crate) fn matrix_to_quat<T: Real>(m: [T; 9]) -> [T; 4] {
    let [m00, m01, m02, m10, m11, m12, m20, m21, m22] = m;
    let one = T::ONE;
    let quarter = T::from_f64(0.25);
    let half = T::from_f64(0.5);
    let trace = m00 + m11 + m22;
    let q = if trace >= m00 && trace >= m11 && trace >= m22 {
        let w = half * (one + trace).max(T::ZERO).sqrt();
        let s = quarter / w;
        [w, (m21 - m12) * s, (m02 - m20) * s, (m10 - m01) * s]
    } else if m00 >= m11 && m00 >= m22 {
        let x = half * (one + m00 - m11 - m22).max(T::ZERO).sqrt();
        let s = quarter / x;
        [(m21 - m12) * s, x, (m01 + m10) * s, (m02 + m20) * s]
    } else if m11 >= m22 {
        let y = half * (one - m00 + m11 - m22).max(T::ZERO).sqrt();
        let s = quarter / y;
        [(m02 - m20) * s, (m01 + m10) * s, y, (m12 + m21) * s]
    } else {
        let z = half * (one - m00 - m11 + m22).max(T::ZERO).sqrt();
        let s = quarter / z;
        [(m10 - m01) * s, (m02 + m20) * s, (m12 + m21) * s, z]
    };
    let n = super::quat::norm_squared(q).sqrt();
    let sign = if q[0] < T::ZERO { -one } else { one };
    let k = sign / n;
    [q[0] * k, q[1] * k, q[2] * k, q[3] * k]
}

/// The cofactor matrix of a row-major 3×3 (row-major too): cof(M) = det(M)·M⁻ᵀ.
pub(crate) fn cofactors<T: Real>(a: &[T; 9]) -> [T; 9] {
    [
        a[4] * a[8] - a[5] * a[7],
        a[5] * a[6] - a[3] * a[8],
        a[3] * a[7] - a[4] * a[6],
        a[2] * a[7] - a[1] * a[8],
        a[0] * a[8] - a[2] * a[6],
        a[1] * a[6] - a[0] * a[7],
        a[1] * a[5] - a[2] * a[4],
        a[2] * a[3] - a[0] * a[5],
        a[0] * a[4] - a[1] * a[3],
    ]
}

/// Determinant of a row-major 3×3.
#[inline]
pub(crate) fn det3<T: Real>(m: &[T; 9]) -> T {
    m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
        + m[2] * (m[3] * m[7] - m[4] * m[6])
}

/// max |(MᵀM − I)ᵢⱼ|: how far the columns are from orthonormal.
pub(crate) fn orthonormality_error<T: Real>(m: &[T; 9]) -> T {
    let mut worst = T::ZERO;
    for i in 0..3 {
        for j in 0..3 {
            let dot = m[i] * m[j] + m[3 + i] * m[3 + j] + m[6 + i] * m[6 + j];
            let target = if i == j { T::ONE } else { T::ZERO };
            worst = worst.max((dot - target).abs());
        }
    }
    worst
}

/// The rotation nearest to `m` in the Frobenius norm: the orthogonal factor of the polar
/// decomposition, by the Newton iteration X ← (X + X⁻ᵀ)/2 (Higham, "Computing the polar
/// decomposition", SIAM J. Sci. Stat. Comput. 7(4), 1986), which converges quadratically.
pub(crate) fn nearest_rotation<T: Real>(m: [T; 9]) -> Result<[T; 9]> {
    super::check_finite("matrix", &m)?;
    let scale = m.iter().fold(T::ZERO, |a, v| a.max(v.abs()));
    if scale == T::ZERO {
        return Err(Error::new(ErrorKind::NotARotation, "the zero matrix has no nearest rotation"));
    }
    let mut x = m.map(|v| v / scale);
    let det = det3(&x);
    // A relative threshold: far below this the polar factor is dominated by rounding.
    let tiny = T::EPSILON * T::from_f64(64.0);
    if det.abs() <= tiny {
        return Err(Error::new(
            ErrorKind::NotARotation,
            format!("matrix is singular (scaled determinant {det}); no nearest rotation"),
        ));
    }
    if det < T::ZERO {
        return Err(Error::new(
            ErrorKind::NotARotation,
            format!(
                "matrix has negative determinant ({det} after scaling): it contains a \
                 reflection, and no rotation is near it"
            ),
        ));
    }
    let half = T::from_f64(0.5);
    for _ in 0..100 {
        let d = det3(&x);
        // X⁻ᵀ = cof(X) / det(X).
        let cof = cofactors(&x);
        let mut change = T::ZERO;
        for (xi, ci) in x.iter_mut().zip(cof) {
            let next = half * (*xi + ci / d);
            change = change.max((next - *xi).abs());
            *xi = next;
        }
        if change <= T::EPSILON * T::from_f64(4.0) {
            break;
        }
    }
    Ok(x)
}

/// Row-major `[T; 9]` of a glam 3×3 (glam stores columns).
#[inline]
pub(crate) fn mat3_to_rows(m: Mat3) -> [f32; 9] {
    m.transpose().to_cols_array()
}

/// Row-major `[T; 9]` of a glam f64 3×3.
#[inline]
pub(crate) fn dmat3_to_rows(m: DMat3) -> [f64; 9] {
    m.transpose().to_cols_array()
}

/// glam 3×3 from row-major coefficients.
#[inline]
pub(crate) fn mat3_from_rows(r: [f32; 9]) -> Mat3 {
    Mat3::from_cols_array(&r).transpose()
}

/// glam f64 3×3 from row-major coefficients.
#[inline]
pub(crate) fn dmat3_from_rows(r: [f64; 9]) -> DMat3 {
    DMat3::from_cols_array(&r).transpose()
}

macro_rules! axis_matrices {
    (
        $T:ident, $Mat3:ident, $Mat4:ident, $Vec3:ident, $Vec4:ident,
        $rot_x:ident, $rot_y:ident, $rot_z:ident,
        $rot_x_h:ident, $rot_y_h:ident, $rot_z_h:ident, $flip:ident, $flip_h:ident
    ) => {
        #[doc = concat!("Rotation by `alpha` about x, the 3×3 block of eq. (5): ",
            "[[1, 0, 0], [0, cos α, −sin α], [0, sin α, cos α]] (", stringify!($T), ").")]
        #[inline]
        pub fn $rot_x(alpha: $T) -> $Mat3 {
            let (s, c) = alpha.sin_cos();
            $Mat3::from_cols($Vec3::new(1.0, 0.0, 0.0), $Vec3::new(0.0, c, s), $Vec3::new(0.0, -s, c))
        }

        #[doc = concat!("Rotation by `beta` about y, the 3×3 block of eq. (4): ",
            "[[cos β, 0, sin β], [0, 1, 0], [−sin β, 0, cos β]] (", stringify!($T), ").")]
        #[inline]
        pub fn $rot_y(beta: $T) -> $Mat3 {
            let (s, c) = beta.sin_cos();
            $Mat3::from_cols($Vec3::new(c, 0.0, -s), $Vec3::new(0.0, 1.0, 0.0), $Vec3::new(s, 0.0, c))
        }

        #[doc = concat!("Rotation by `gamma` about z, the 3×3 block of eq. (3): ",
            "[[cos γ, −sin γ, 0], [sin γ, cos γ, 0], [0, 0, 1]] (", stringify!($T), ").")]
        #[inline]
        pub fn $rot_z(gamma: $T) -> $Mat3 {
            let (s, c) = gamma.sin_cos();
            $Mat3::from_cols($Vec3::new(c, s, 0.0), $Vec3::new(-s, c, 0.0), $Vec3::new(0.0, 0.0, 1.0))
        }

        #[doc = concat!("The homogeneous 4×4 form of [`", stringify!($rot_x), "`], eq. (5).")]
        #[inline]
        pub fn $rot_x_h(alpha: $T) -> $Mat4 {
            $Mat4::from_mat3($rot_x(alpha))
        }

        #[doc = concat!("The homogeneous 4×4 form of [`", stringify!($rot_y), "`], eq. (4).")]
        #[inline]
        pub fn $rot_y_h(beta: $T) -> $Mat4 {
            $Mat4::from_mat3($rot_y(beta))
        }

        #[doc = concat!("The homogeneous 4×4 form of [`", stringify!($rot_z), "`], eq. (3).")]
        #[inline]
        pub fn $rot_z_h(gamma: $T) -> $Mat4 {
            $Mat4::from_mat3($rot_z(gamma))
        }

        #[doc = concat!(
            "Re-expresses a linear map in the frame mirrored in z: S·M·S with S = diag(1, 1, −1).\n\n",
            "This converts between a right-handed and the left-handed frame that shares x and y ",
            "and flips z. It is its own inverse. A rotation by θ about the axis u becomes a rotation ",
            "by −θ about S·u: `", stringify!($rot_x), "(θ)` becomes `", stringify!($rot_x),
            "(−θ)`, while `", stringify!($rot_z), "(θ)` (about the mirrored axis) keeps its matrix."
        )]
        #[inline]
        pub fn $flip(m: $Mat3) -> $Mat3 {
            let s = $Vec3::new(1.0, 1.0, -1.0);
            // S·M·S scales row i by s_i and column j by s_j.
            $Mat3::from_cols(m.x_axis * s, m.y_axis * s, m.z_axis * s * -1.0)
        }

        #[doc = concat!("[`", stringify!($flip), "`] for a homogeneous 4×4 (S = diag(1, 1, −1, 1)).")]
        #[inline]
        pub fn $flip_h(m: $Mat4) -> $Mat4 {
            let s = $Vec4::new(1.0, 1.0, -1.0, 1.0);
            $Mat4::from_cols(m.x_axis * s, m.y_axis * s, m.z_axis * s * -1.0, m.w_axis * s)
        }
    };
}

axis_matrices!(
    f32,
    Mat3,
    Mat4,
    Vec3,
    Vec4,
    rot_x,
    rot_y,
    rot_z,
    rot_x_homogeneous,
    rot_y_homogeneous,
    rot_z_homogeneous,
    flip_handedness,
    flip_handedness_homogeneous
);
axis_matrices!(
    f64,
    DMat3,
    DMat4,
    DVec3,
    DVec4,
    drot_x,
    drot_y,
    drot_z,
    drot_x_homogeneous,
    drot_y_homogeneous,
    drot_z_homogeneous,
    dflip_handedness,
    dflip_handedness_homogeneous
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shepperd_handles_half_turns() {
        // 180° about x, y, z and about (1, 1, 0)/√2: the trace is −1, so w = 0.
        for q in [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] {
            let back = matrix_to_quat(quat_to_matrix(q));
            for k in 0..4 {
                assert!((back[k] - q[k]).abs() < 1e-15, "{q:?} -> {back:?}");
            }
        }
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = [0.0, h, h, 0.0];
        let back = matrix_to_quat(quat_to_matrix(q));
        assert!(back.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-15), "{back:?}");
    }

    #[test]
    fn nearest_rotation_rejects_reflection_and_singular() {
        let refl = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
        assert_eq!(nearest_rotation(refl).unwrap_err().kind(), ErrorKind::NotARotation);
        let sing = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(nearest_rotation(sing).unwrap_err().kind(), ErrorKind::NotARotation);
        let scaled = [2.0, 0.1, 0.0, -0.1, 2.0, 0.0, 0.0, 0.0, 2.0];
        let r = nearest_rotation(scaled).unwrap();
        assert!(orthonormality_error(&r) < 1e-14 && (det3(&r) - 1.0).abs() < 1e-14);
    }
}
