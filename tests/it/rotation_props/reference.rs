//! An f64 reference written from the paper, independent of glam and of the library:
//! plain `[[f64; 3]; 3]` matrices (eqs. 3–5, 7) and `[w, x, y, z]` quaternions (eqs. 11, 12,
//! 19, 26).

pub(crate) type M3 = [[f64; 3]; 3];
/// `[w, x, y, z]`: the paper's q₁ + q₂i + q₃j + q₄k.
pub(crate) type Q = [f64; 4];

/// Rx(α), eq. (5).
pub(crate) fn rx(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

/// Ry(β), eq. (4).
pub(crate) fn ry(b: f64) -> M3 {
    let (s, c) = b.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// Rz(γ), eq. (3).
pub(crate) fn rz(g: f64) -> M3 {
    let (s, c) = g.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// The elemental rotation about axis 0 (x), 1 (y) or 2 (z).
pub(crate) fn elemental(axis: usize, angle: f64) -> M3 {
    match axis {
        0 => rx(angle),
        1 => ry(angle),
        _ => rz(angle),
    }
}

pub(crate) fn mul(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub(crate) fn transpose(m: &M3) -> M3 {
    [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]]
}

pub(crate) fn det(m: &M3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// max |aᵢⱼ − bᵢⱼ|.
pub(crate) fn max_diff(a: &M3, b: &M3) -> f64 {
    let mut d = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            d = d.max((a[i][j] - b[i][j]).abs());
        }
    }
    d
}

/// Row-major `[f64; 9]` as rows.
pub(crate) fn from_rows9(m: [f64; 9]) -> M3 {
    [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]
}

/// Parses a sequence string the way scipy spells it, independently of the library:
/// axes as indices and whether it is intrinsic (upper case).
pub(crate) fn parse_seq(s: &str) -> ([usize; 3], bool) {
    let b = s.as_bytes();
    let ax = |c: u8| match c.to_ascii_lowercase() {
        b'x' => 0,
        b'y' => 1,
        _ => 2,
    };
    ([ax(b[0]), ax(b[1]), ax(b[2])], b[0].is_ascii_uppercase())
}

/// The matrix of Euler angles: intrinsic "ABC" = R_A(a)·R_B(b)·R_C(c); extrinsic "abc" =
/// R_c(c)·R_b(b)·R_a(a).
pub(crate) fn euler_matrix(seq: &str, angles: [f64; 3]) -> M3 {
    let (axes, intrinsic) = parse_seq(seq);
    let e = [0, 1, 2].map(|i| elemental(axes[i], angles[i]));
    if intrinsic { mul(&mul(&e[0], &e[1]), &e[2]) } else { mul(&mul(&e[2], &e[1]), &e[0]) }
}

/// Hamilton product, eq. (11).
pub(crate) fn qmul(p: Q, q: Q) -> Q {
    let [p1, p2, p3, p4] = p;
    let [q1, q2, q3, q4] = q;
    [
        p1 * q1 - p2 * q2 - p3 * q3 - p4 * q4,
        p1 * q2 + p2 * q1 + p3 * q4 - p4 * q3,
        p1 * q3 + p3 * q1 + p4 * q2 - p2 * q4,
        p1 * q4 + p4 * q1 + p2 * q3 - p3 * q2,
    ]
}

/// Conjugate, eq. (12).
pub(crate) fn qconj(q: Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

/// q·p·q̄ of eq. (19) for a point p (eq. 16).
pub(crate) fn qrotate(q: Q, p: [f64; 3]) -> [f64; 3] {
    let r = qmul(qmul(q, [0.0, p[0], p[1], p[2]]), qconj(q));
    [r[1], r[2], r[3]]
}

/// The matrix of the general operator, eq. (26), with a, b, c, d of eq. (25) = x, y, z, w.
pub(crate) fn qmatrix(q: Q) -> M3 {
    let [d, a, b, c] = q;
    [
        [a * a - b * b - c * c + d * d, 2.0 * (a * b - c * d), 2.0 * (b * d + a * c)],
        [2.0 * (a * b + c * d), -a * a + b * b - c * c + d * d, 2.0 * (b * c - a * d)],
        [2.0 * (a * c - b * d), 2.0 * (b * c + a * d), -a * a - b * b + c * c + d * d],
    ]
}

/// Rodrigues' formula: rotation by `angle` about the unit `axis`.
pub(crate) fn axis_angle_matrix(axis: [f64; 3], angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
