//! Parsing of the rotation and transform options, and lowering them to one 3×4 affine.

use rotbatch::io::ORTHONORMAL_TOLERANCE;

/// A 3×3 row-major matrix.
pub(crate) type M3 = [f64; 9];

/// How the rotation was given.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RotationSpec {
    /// Axis letters (upper case: intrinsic) and three angles, first angle to first letter.
    Euler { seq: String, angles: [f64; 3] },
    /// A quaternion [w, x, y, z].
    Quat([f64; 4]),
    /// A unit axis and an angle.
    AxisAngle { axis: [f64; 3], angle: f64 },
    /// A row-major 3×4 (the 3×3 part and translation of a 4×4, or a 3×3 with zero
    /// translation).
    Matrix([f64; 12]),
}

/// Splits "1,2,-3" (commas and/or whitespace) into numbers.
pub(crate) fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            let v: f64 = t.parse().map_err(|_| format!("{t:?} is not a number"))?;
            if v.is_finite() { Ok(v) } else { Err(format!("{t:?} is not finite")) }
        })
        .collect()
}

fn exactly<const N: usize>(s: &str, what: &str) -> Result<[f64; N], String> {
    let v = numbers(s)?;
    v.as_slice()
        .try_into()
        .map_err(|_| format!("expected {what} ({N} numbers), got {} number(s)", v.len()))
}

pub(crate) fn parse_euler(s: &str) -> Result<RotationSpec, String> {
    let (seq, angles) =
        s.split_once(':').ok_or_else(|| format!("{s:?}: expected SEQ:A,B,C, e.g. ZYX:10,20,30"))?;
    let seq = seq.trim();
    let upper = seq.chars().all(|c| matches!(c, 'X' | 'Y' | 'Z'));
    let lower = seq.chars().all(|c| matches!(c, 'x' | 'y' | 'z'));
    let b = seq.as_bytes();
    if b.len() != 3 || !(upper || lower) || b[0] == b[1] || b[1] == b[2] {
        return Err(format!(
            "{seq:?} is not an Euler sequence: expected three axis letters, all upper case \
             (intrinsic, e.g. ZYX) or all lower case (extrinsic, e.g. xyz), no letter twice in a row"
        ));
    }
    Ok(RotationSpec::Euler {
        seq: seq.to_string(),
        angles: exactly::<3>(angles, "three angles A,B,C")?,
    })
}

pub(crate) fn parse_quat(s: &str) -> Result<RotationSpec, String> {
    Ok(RotationSpec::Quat(exactly::<4>(s, "W,X,Y,Z")?))
}

pub(crate) fn parse_quat_xyzw(s: &str) -> Result<RotationSpec, String> {
    let [x, y, z, w] = exactly::<4>(s, "X,Y,Z,W")?;
    Ok(RotationSpec::Quat([w, x, y, z]))
}

pub(crate) fn parse_axis_angle(s: &str) -> Result<RotationSpec, String> {
    let [x, y, z, angle] = exactly::<4>(s, "X,Y,Z,ANGLE")?;
    Ok(RotationSpec::AxisAngle { axis: [x, y, z], angle })
}

pub(crate) fn parse_matrix(s: &str) -> Result<RotationSpec, String> {
    let v = numbers(s)?;
    match v.len() {
        9 => Ok(RotationSpec::Matrix([
            v[0], v[1], v[2], 0., v[3], v[4], v[5], 0., v[6], v[7], v[8], 0.,
        ])),
        16 => {
            if v[12..] != [0.0, 0.0, 0.0, 1.0] {
                return Err(format!(
                    "bottom row is {} {} {} {}; a 4×4 transform must end in 0 0 0 1",
                    v[12], v[13], v[14], v[15]
                ));
            }
            Ok(RotationSpec::Matrix(v[..12].try_into().unwrap_or_default()))
        }
        n => Err(format!("expected 16 numbers (row-major 4×4) or 9 (3×3), got {n}")),
    }
}

pub(crate) fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    exactly::<3>(s, "X,Y,Z")
}

pub(crate) fn parse_scale(s: &str) -> Result<f64, String> {
    let [v] = exactly::<1>(s, "a number")?;
    if v == 0.0 {
        return Err("scale 0 collapses every point onto the center".into());
    }
    Ok(v)
}

/// The center of rotation and scaling.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Center {
    Origin,
    Centroid,
    At([f64; 3]),
}

pub(crate) fn parse_center(s: &str) -> Result<Center, String> {
    match s.trim() {
        "origin" => Ok(Center::Origin),
        "centroid" => Ok(Center::Centroid),
        other => parse_triple(other)
            .map(Center::At)
            .map_err(|e| format!("expected origin, centroid or X,Y,Z: {e}")),
    }
}

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            c[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * k + j]).sum();
        }
    }
    c
}

fn axis_rotation(axis: u8, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    match axis {
        b'x' => [1., 0., 0., 0., c, -s, 0., s, c],
        b'y' => [c, 0., s, 0., 1., 0., -s, 0., c],
        _ => [c, -s, 0., s, c, 0., 0., 0., 1.],
    }
}

fn det(a: &M3) -> f64 {
    a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
        + a[2] * (a[3] * a[7] - a[4] * a[6])
}

fn is_orthonormal(a: &M3) -> bool {
    (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f64 = (0..3).map(|k| a[3 * i + k] * a[3 * j + k]).sum();
            (d - f64::from(u8::from(i == j))).abs() <= ORTHONORMAL_TOLERANCE
        })
    })
}

/// Row-major 3×3 of a unit quaternion [w, x, y, z] (active rotation, column vectors).
pub(crate) fn quat_matrix([w, x, y, z]: [f64; 4]) -> M3 {
    [
        1. - 2. * (y * y + z * z),
        2. * (x * y - w * z),
        2. * (x * z + w * y),
        2. * (x * y + w * z),
        1. - 2. * (x * x + z * z),
        2. * (y * z - w * x),
        2. * (x * z - w * y),
        2. * (y * z + w * x),
        1. - 2. * (x * x + y * y),
    ]
}

/// Everything the rotate command was told, lowered to one 3×4.
#[derive(Debug, Clone)]
pub(crate) struct TransformSpec {
    pub(crate) rotation: RotationSpec,
    pub(crate) translate: [f64; 3],
    pub(crate) scale: f64,
    pub(crate) center: [f64; 3],
    pub(crate) inverse: bool,
    pub(crate) radians: bool,
    pub(crate) allow_affine: bool,
}

impl TransformSpec {
    /// The 3×3 (and own translation) of the rotation option; notes for stderr.
    fn linear(&self, notes: &mut Vec<String>) -> Result<(M3, [f64; 3]), String> {
        let to_rad = |a: f64| if self.radians { a } else { a.to_radians() };
        Ok(match &self.rotation {
            RotationSpec::Euler { seq, angles } => {
                let b = seq.as_bytes();
                let ang = angles.map(to_rad);
                let r = |k: usize| axis_rotation(b[k].to_ascii_lowercase(), ang[k]);
                // Intrinsic: R = R1·R2·R3 (each turn about the already-turned axes).
                // Extrinsic: R = R3·R2·R1 (each turn about the fixed axes).
                let m = if b[0].is_ascii_uppercase() {
                    mul(&mul(&r(0), &r(1)), &r(2))
                } else {
                    mul(&mul(&r(2), &r(1)), &r(0))
                };
                (m, [0.0; 3])
            }
            RotationSpec::Quat(q) => {
                let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                if !(n.is_finite() && n > 0.0) {
                    return Err(format!("--quat: {q:?} is zero or not finite; no rotation"));
                }
                if (n - 1.0).abs() > 1e-12 {
                    notes.push(format!("quaternion normalized (its norm was {n})"));
                }
                (quat_matrix(q.map(|v| v / n)), [0.0; 3])
            }
            RotationSpec::AxisAngle { axis, angle } => {
                let n = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
                if n.is_nan() || n <= 0.0 {
                    return Err("--axis-angle: the axis is zero".into());
                }
                let h = to_rad(*angle) / 2.0;
                let (s, c) = h.sin_cos();
                (quat_matrix([c, s * axis[0] / n, s * axis[1] / n, s * axis[2] / n]), [0.0; 3])
            }
            RotationSpec::Matrix(m) => {
                let a = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
                if !self.allow_affine {
                    let d = det(&a);
                    if !is_orthonormal(&a) || (d - 1.0).abs() > 3.0 * ORTHONORMAL_TOLERANCE {
                        return Err(format!(
                            "--matrix: the 3×3 part is not a rotation (orthonormal with determinant \
                             +1 within {ORTHONORMAL_TOLERANCE}; determinant is {d}); pass \
                             --allow-affine to apply it anyway"
                        ));
                    }
                }
                (a, [m[3], m[7], m[11]])
            }
        })
    }

    /// The effective row-major 3×4: p′ = s·(A(p − c) + t_A) + c + t, or its inverse.
    pub(crate) fn to_affine(&self, notes: &mut Vec<String>) -> Result<[f64; 12], String> {
        if self.scale < 0.0 && !self.allow_affine {
            return Err("--scale: a negative scale is a reflection, not a rotation; pass \
                        --allow-affine to apply it anyway"
                .into());
        }
        let (a, ta) = self.linear(notes)?;
        let (s, c, t) = (self.scale, self.center, self.translate);
        let mut m = [0.0; 12];
        for r in 0..3 {
            let ac: f64 = (0..3).map(|k| a[3 * r + k] * c[k]).sum();
            for k in 0..3 {
                m[4 * r + k] = s * a[3 * r + k];
            }
            m[4 * r + 3] = s * (ta[r] - ac) + c[r] + t[r];
        }
        if self.inverse {
            m = invert(&m).ok_or("--inverse: the transform is singular")?;
        }
        Ok(m)
    }
}

/// Inverse of a 3×4 affine.
pub(crate) fn invert(m: &[f64; 12]) -> Option<[f64; 12]> {
    let a = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
    let d = det(&a);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let inv = [
        (a[4] * a[8] - a[5] * a[7]) / d,
        (a[2] * a[7] - a[1] * a[8]) / d,
        (a[1] * a[5] - a[2] * a[4]) / d,
        (a[5] * a[6] - a[3] * a[8]) / d,
        (a[0] * a[8] - a[2] * a[6]) / d,
        (a[2] * a[3] - a[0] * a[5]) / d,
        (a[3] * a[7] - a[4] * a[6]) / d,
        (a[1] * a[6] - a[0] * a[7]) / d,
        (a[0] * a[4] - a[1] * a[3]) / d,
    ];
    let t = [m[3], m[7], m[11]];
    let mut out = [0.0; 12];
    for r in 0..3 {
        for k in 0..3 {
            out[4 * r + k] = inv[3 * r + k];
        }
        out[4 * r + 3] = -(0..3).map(|k| inv[3 * r + k] * t[k]).sum::<f64>();
    }
    Some(out)
}

/// PDAL's `filters.transformation` string: the row-major 4×4, space-separated.
pub(crate) fn pdal_string(m: &[f64; 12]) -> String {
    let mut v: Vec<String> = m
        .iter()
        .map(|&x| {
            // Shortest round-trip digits; scientific outside the everyday range.
            let a = x.abs();
            if a == 0.0 || (1e-5..1e16).contains(&a) { format!("{x}") } else { format!("{x:e}") }
        })
        .collect();
    v.extend(["0", "0", "0", "1"].map(String::from));
    v.join(" ")
}
