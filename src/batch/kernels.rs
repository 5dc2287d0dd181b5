//! Per-element arithmetic for the plain loops: the algebra, the conversions, and the
//! per-element path of the validated applies (the tier kernels are in `vector`).
//!
//! Every function is `#[inline(always)]` plain arithmetic, with selects rather than branches,
//! so loops over re-sliced inputs vectorize for the build's target. No `mul_add`: without FMA
//! in the build it becomes a library call. Trigonometric functions (`sin_cos`, `atan2`) here
//! are the library's and keep their loops scalar.

use crate::Real;

/// Hamilton product `a·b`, `[w, x, y, z]`.
#[inline(always)]
pub(crate) fn qmul<T: Real>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn norm2<T: Real>(q: [T; 4]) -> T {
    q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
}

/// `v + s·w(u×v) + s·u×(u×v)` with `s = 2` for unit `q`, or `s = 2/|q|²` to rotate by the
/// normalized quaternion without normalizing it (one division, no square root).
#[inline(always)]
pub(crate) fn sandwich_scaled<T: Real>(q: [T; 4], s: T, v: [T; 3]) -> [T; 3] {
    let [w, ux, uy, uz] = q;
    let tx = s * (uy * v[2] - uz * v[1]);
    let ty = s * (uz * v[0] - ux * v[2]);
    let tz = s * (ux * v[1] - uy * v[0]);
    [
        v[0] + w * tx + (uy * tz - uz * ty),
        v[1] + w * ty + (uz * tx - ux * tz),
        v[2] + w * tz + (ux * ty - uy * tx),
    ]
}

/// Row-major 3×3 matrix of `q`, scaled by `s` as in [`sandwich_scaled`] (`s = 2` for unit).
#[inline(always)]
pub(crate) fn to_matrix_scaled<T: Real>(q: [T; 4], s: T) -> [T; 9] {
    let [w, x, y, z] = q;
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    [
        T::ONE - (yy + zz),
        xy - wz,
        xz + wy,
        xy + wz,
        T::ONE - (xx + zz),
        yz - wx,
        xz - wy,
        yz + wx,
        T::ONE - (xx + yy),
    ]
}

/// Branch-free select, written so the compiler emits a blend.
#[inline(always)]
pub(crate) fn sel<T: Real>(c: bool, a: T, b: T) -> T {
    if c { a } else { b }
}

/// The same rotation with `w ≥ 0`; for `w = 0` the first non-zero of `x, y, z` is made
/// positive, so that `q` and `−q` always map to the same representative.
#[inline(always)]
pub(crate) fn canonical<T: Real>(q: [T; 4]) -> [T; 4] {
    let z = T::ZERO;
    let lead = sel(q[0] != z, q[0], sel(q[1] != z, q[1], sel(q[2] != z, q[2], q[3])));
    let s = sel(lead < z, -T::ONE, T::ONE);
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// Rotation angle of `conj(a)·b` in [0, π]: `2·atan2(|vec|, |w|)`, accurate for tiny angles
/// where `2·acos(|a·b|)` loses half the digits.
#[inline(always)]
pub(crate) fn angle_between<T: Real>(a: [T; 4], b: [T; 4]) -> T {
    let r = qmul([a[0], -a[1], -a[2], -a[3]], b);
    let v = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
    T::TWO * v.atan2(r[0].abs())
}

/// Shortest-path slerp weights for unit `a`, `b` at `t`: returns `(wa, wb)` with `wb` already
/// carrying the sign flip that picks the short way round.
#[inline(always)]
pub(crate) fn slerp_weights<T: Real>(a: [T; 4], b: [T; 4], t: T) -> (T, T) {
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    let flip = sel(d < T::ZERO, -T::ONE, T::ONE);
    // The half-angle from the chord lengths |a−b| and |a+b| is accurate at both ends,
    // where acos(d) is not.
    let mut dm = T::ZERO;
    let mut dp = T::ZERO;
    for k in 0..4 {
        let bk = b[k] * flip;
        dm += (a[k] - bk) * (a[k] - bk);
        dp += (a[k] + bk) * (a[k] + bk);
    }
    let theta = T::TWO * dm.sqrt().atan2(dp.sqrt());
    let sin_theta = theta.sin_cos().0;
    // Below this the sine ratios are 0/0 noise and linear weights are exact to rounding.
    if sin_theta <= T::EPSILON {
        (T::ONE - t, t * flip)
    } else {
        let wa = ((T::ONE - t) * theta).sin_cos().0 / sin_theta;
        let wb = (t * theta).sin_cos().0 / sin_theta;
        (wa, wb * flip)
    }
}

/// Geodesic from unit `q0` to unit `q1`, precomputed for many `t`:
/// `q(t) = cos(tφ/2)·q0 + sin(tφ/2)·p` with `p = q0·(0, n)`, where `(φ, n)` is the shortest
/// relative rotation `q0⁻¹q1`. One `sin_cos` and eight products per element.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geodesic<T: Real> {
    pub(crate) q0: [T; 4],
    pub(crate) p: [T; 4],
    pub(crate) half_phi: T,
}

impl<T: Real> Geodesic<T> {
    pub(crate) fn new(q0: [T; 4], q1: [T; 4]) -> Self {
        let r = canonical(qmul([q0[0], -q0[1], -q0[2], -q0[3]], q1));
        let vn = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
        let half_phi = vn.atan2(r[0]);
        let n = if vn > T::ZERO { [r[1] / vn, r[2] / vn, r[3] / vn] } else { [T::ZERO; 3] };
        let p = qmul(q0, [T::ZERO, n[0], n[1], n[2]]);
        Self { q0, p, half_phi }
    }

    /// The rotation at any finite `t` (library sine and cosine).
    pub(crate) fn at(&self, t: T) -> [T; 4] {
        self.combine((t * self.half_phi).sin_cos())
    }

    #[inline(always)]
    fn combine(&self, (s, c): (T, T)) -> [T; 4] {
        [
            c * self.q0[0] + s * self.p[0],
            c * self.q0[1] + s * self.p[1],
            c * self.q0[2] + s * self.p[2],
            c * self.q0[3] + s * self.p[3],
        ]
    }
}

/// The axes of `seq` as indices 0 (x), 1 (y), 2 (z), in the order the angles are given.
pub(crate) fn axis_indices(seq: super::EulerSeq) -> [usize; 3] {
    use crate::rotation::Axis;
    seq.axes().map(|a| match a {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    })
}

/// The axes of a convention in composition order: the quaternion is
/// `q = q_i(a)·q_j(b)·q_k(c)` (for extrinsic conventions the angles are reversed first).
#[derive(Clone, Copy, Debug)]
pub(crate) struct EulerPlan {
    /// Component slots (1 = x, 2 = y, 3 = z) that receive the canonical `qi, qj, qk`.
    pub(crate) slot: [usize; 3],
    pub(crate) proper: bool,
    /// +1 for an even permutation (i, j, k) of (x, y, z), −1 for odd.
    pub(crate) parity: f64,
    /// Extrinsic: the angle arrays are consumed in reverse order.
    pub(crate) reversed: bool,
}

impl EulerPlan {
    pub(crate) fn new(seq: super::EulerSeq) -> Self {
        let mut ax = axis_indices(seq);
        let reversed = !seq.is_intrinsic();
        if reversed {
            ax.reverse();
        }
        let (i, j) = (ax[0], ax[1]);
        let proper = ax[0] == ax[2];
        let k = if proper { 3 - i - j } else { ax[2] };
        let parity = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        Self { slot: [i + 1, j + 1, k + 1], proper, parity, reversed }
    }
}

/// Canonical quaternion `(w, qi, qj, qk)` of `q_i(a)·q_j(b)·q_{i or k}(c)` from the half-angle
/// sines and cosines. Derived by expanding the three-factor product with `e_i×e_j = σ e_k`.
#[inline(always)]
pub(crate) fn euler_canonical<T: Real>(proper: bool, sigma: T, h: [(T, T); 3]) -> [T; 4] {
    let [(sa, ca), (sb, cb), (sc, cc)] = h;
    let w0 = ca * cb;
    let a = sa * cb;
    let b = ca * sb;
    let c = sa * sb;
    if proper {
        [w0 * cc - a * sc, a * cc + w0 * sc, b * cc + c * sc, sigma * (c * cc - b * sc)]
    } else {
        [
            w0 * cc - sigma * c * sc,
            a * cc + sigma * b * sc,
            b * cc - sigma * a * sc,
            sigma * c * cc + w0 * sc,
        ]
    }
}

/// Euler angles of the unit quaternion `q` (`[w, x, y, z]`) for the convention with
/// extrinsic composition axes `(i, j, k)` — the direct method of Bernardes & Viollet (PLOS ONE
/// 2022, doi:10.1371/journal.pone.0276302), also used by scipy. Returns the angles in the
/// convention's own order and whether the middle angle is within `eps` of a singularity; at
/// a singularity the third angle is set to zero and the first carries the whole rotation.
#[inline(always)]
pub(crate) fn quat_to_euler<T: Real>(
    q: [T; 4],
    ext: [usize; 3],
    proper: bool,
    sigma: T,
    intrinsic: bool,
    eps: T,
) -> ([T; 3], bool) {
    let pi = T::from_f64(std::f64::consts::PI);
    let half_pi = T::from_f64(std::f64::consts::FRAC_PI_2);
    let [i, j, k] = ext;
    let (qw, qi, qj, qk) = (q[0], q[i + 1], q[j + 1], q[k + 1] * sigma);
    let (a, b, c, d) = if proper { (qw, qi, qj, qk) } else { (qw - qj, qi + qk, qj + qw, qk - qi) };
    let hyp = |u: T, v: T| (u * u + v * v).sqrt();
    let mid = T::TWO * hyp(c, d).atan2(hyp(a, b));
    let at_zero = mid.abs() <= eps;
    let at_pi = (mid - pi).abs() <= eps;
    let locked = at_zero || at_pi;
    let half_sum = b.atan2(a);
    let half_diff = (-d).atan2(c);
    let mut e = [half_sum + half_diff, mid, half_sum - half_diff];
    if locked {
        // Put the whole rotation in the convention's first angle and zero its third:
        // in extrinsic order that is slot 2 for intrinsic conventions (reversed below).
        let whole = if at_zero { T::TWO * half_sum } else { T::TWO * half_diff };
        if intrinsic {
            e[0] = T::ZERO;
            e[2] = if at_zero { whole } else { -whole };
        } else {
            e[2] = T::ZERO;
            e[0] = whole;
        }
    }
    for v in &mut e {
        *v = sel(*v < -pi, *v + T::TWO * pi, sel(*v > pi, *v - T::TWO * pi, *v));
    }
    if !proper {
        e[2] *= sigma;
        e[1] -= half_pi;
    }
    if intrinsic {
        e.swap(0, 2);
    }
    (e, locked)
}
