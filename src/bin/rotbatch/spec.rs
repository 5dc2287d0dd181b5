//! Parsing of the rotation and transform options, and lowering them to one 3×4 affine.

use glam::{DMat3, DVec3};
use rotbatch::io::ORTHONORMAL_TOLERANCE;
use rotbatch::{DRotation, DTransform, EulerSeq};

/// max |(A·Aᵀ − I)ᵢⱼ| and det A of a row-major 3×3.
fn orthonormality(a: &[f64; 9]) -> (f64, f64) {
    let mut err = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| a[3 * i + k] * a[3 * j + k]).sum();
            err = err.max((d - f64::from(u8::from(i == j))).abs());
        }
    }
    let det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
        + a[2] * (a[3] * a[7] - a[4] * a[6]);
    (err, det)
}

/// How the rotation was given.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RotationSpec {
    /// An Euler sequence and three angles, first angle to first axis.
    Euler { seq: EulerSeq, angles: [f64; 3] },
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
    let seq: EulerSeq = seq.trim().parse().map_err(|e: rotbatch::Error| e.to_string())?;
    Ok(RotationSpec::Euler { seq, angles: exactly::<3>(angles, "three angles A,B,C")? })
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
    /// The rotation option as a transform (a --matrix may carry its own translation);
    /// notes for stderr.
    fn stage(&self, notes: &mut Vec<String>) -> Result<DTransform, String> {
        let to_rad = |a: f64| if self.radians { a } else { a.to_radians() };
        let e = |e: rotbatch::Error| e.to_string();
        Ok(match &self.rotation {
            RotationSpec::Euler { seq, angles } => DTransform::from_rotation(
                DRotation::from_euler(*seq, angles.map(to_rad)).map_err(e)?,
            ),
            RotationSpec::Quat(q) => {
                let r = DRotation::try_from_quat_coeffs(*q).map_err(|x| format!("--quat: {x}"))?;
                let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                if (n - 1.0).abs() > 1e-12 {
                    notes.push(format!("quaternion normalized (its norm was {n})"));
                }
                DTransform::from_rotation(r)
            }
            RotationSpec::AxisAngle { axis, angle } => DTransform::from_rotation(
                DRotation::try_from_axis_angle(DVec3::from_array(*axis), to_rad(*angle))
                    .map_err(|x| format!("--axis-angle: {x}"))?,
            ),
            RotationSpec::Matrix(m) if self.allow_affine => {
                DTransform::try_from_rows34(*m).map_err(|x| format!("--matrix: {x}"))?
            }
            RotationSpec::Matrix(m) => {
                let a = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
                let (err, det) = orthonormality(&a);
                if err > ORTHONORMAL_TOLERANCE || det <= 0.0 {
                    return Err(format!(
                        "--matrix: the 3×3 part is not a rotation (orthonormal within \
                         {ORTHONORMAL_TOLERANCE} with determinant +1; it is off by {err:e} with \
                         determinant {det}); pass --allow-affine to apply it as it is"
                    ));
                }
                // Matrices printed with 7–9 digits are a few 1e-8 off: snap to the nearest
                // rotation rather than carry the error into every point.
                let r =
                    DRotation::from_matrix_orthonormalized(DMat3::from_cols_array(&a).transpose())
                        .map_err(|x| format!("--matrix: {x}"))?;
                DTransform::from_rotation(r).then_translate(DVec3::new(m[3], m[7], m[11]))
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
        let c = DVec3::from_array(self.center);
        let mut t = DTransform::from_translation(-c)
            .then(self.stage(notes)?)
            .then_uniform_scale(self.scale)
            .then_translate(c + DVec3::from_array(self.translate));
        if self.inverse {
            t = t.inverse().map_err(|e| format!("--inverse: {e}"))?;
        }
        Ok(t.to_affine_coeffs())
    }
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
