//! The SoA quaternion batch, its borrowed views, and the SoA batch of 3×3 matrices.

use crate::points::aligned::AlignedBuf;
use crate::{Error, ErrorKind, Real, Result};

/// N quaternions stored as four 64-byte aligned arrays `w`, `x`, `y`, `z` (scalar first, as in
/// the paper). Element `i` is the quaternion `w[i] + x[i]·i + y[i]·j + z[i]·k`; for a rotation
/// it should be unit length (the validated apply functions check, see
/// [`Validation`](super::Validation)).
#[derive(Clone, Debug)]
pub struct QuatBatch<T: Real> {
    w: AlignedBuf<T>,
    x: AlignedBuf<T>,
    y: AlignedBuf<T>,
    z: AlignedBuf<T>,
}

/// A borrowed, read-only quaternion batch over four caller slices of equal length.
#[derive(Clone, Copy, Debug)]
pub struct QuatBatchRef<'a, T: Real> {
    pub(crate) w: &'a [T],
    pub(crate) x: &'a [T],
    pub(crate) y: &'a [T],
    pub(crate) z: &'a [T],
}

/// A borrowed, writable quaternion batch over four caller slices of equal length.
#[derive(Debug)]
pub struct QuatBatchMut<'a, T: Real> {
    pub(crate) w: &'a mut [T],
    pub(crate) x: &'a mut [T],
    pub(crate) y: &'a mut [T],
    pub(crate) z: &'a mut [T],
}

fn check_lens(what: &str, lens: &[usize]) -> Result<usize> {
    let n = lens[0];
    match lens.iter().position(|&l| l != n) {
        None => Ok(n),
        Some(k) => Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("{what}: array {k} has length {} but array 0 has length {n}", lens[k]),
        )),
    }
}

impl<'a, T: Real> QuatBatchRef<'a, T> {
    /// A view over four component slices `w`, `x`, `y`, `z`.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] if the slices differ in length.
    pub fn new(w: &'a [T], x: &'a [T], y: &'a [T], z: &'a [T]) -> Result<Self> {
        check_lens("quaternion batch", &[w.len(), x.len(), y.len(), z.len()])?;
        Ok(Self { w, x, y, z })
    }

    /// Number of quaternions.
    #[inline]
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// True when the batch holds no quaternion.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }

    /// Quaternion `i` as `[w, x, y, z]`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<[T; 4]> {
        (i < self.len()).then(|| [self.w[i], self.x[i], self.y[i], self.z[i]])
    }

    /// The four component slices `[w, x, y, z]`.
    pub fn components(&self) -> [&'a [T]; 4] {
        [self.w, self.x, self.y, self.z]
    }

    /// Elements `start..end` as a view of their own.
    ///
    /// # Panics
    /// If the range is out of bounds, as slice indexing does.
    pub fn slice(&self, start: usize, end: usize) -> Self {
        Self {
            w: &self.w[start..end],
            x: &self.x[start..end],
            y: &self.y[start..end],
            z: &self.z[start..end],
        }
    }

    /// An owned, aligned copy.
    pub fn to_owned(&self) -> QuatBatch<T> {
        QuatBatch {
            w: AlignedBuf::from_slice(self.w),
            x: AlignedBuf::from_slice(self.x),
            y: AlignedBuf::from_slice(self.y),
            z: AlignedBuf::from_slice(self.z),
        }
    }
}

impl<'a, T: Real> QuatBatchMut<'a, T> {
    /// A writable view over four component slices `w`, `x`, `y`, `z`.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] if the slices differ in length.
    pub fn new(w: &'a mut [T], x: &'a mut [T], y: &'a mut [T], z: &'a mut [T]) -> Result<Self> {
        check_lens("quaternion batch", &[w.len(), x.len(), y.len(), z.len()])?;
        Ok(Self { w, x, y, z })
    }

    /// Number of quaternions.
    #[inline]
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// True when the batch holds no quaternion.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }

    /// A read-only view of the same elements.
    pub fn as_ref(&self) -> QuatBatchRef<'_, T> {
        QuatBatchRef { w: self.w, x: self.x, y: self.y, z: self.z }
    }

    /// A shorter-lived writable view of the same elements (to pass on without giving it up).
    pub fn reborrow(&mut self) -> QuatBatchMut<'_, T> {
        QuatBatchMut { w: self.w, x: self.x, y: self.y, z: self.z }
    }

    /// Writes quaternion `i` from `[w, x, y, z]`.
    ///
    /// # Panics
    /// If `i` is out of bounds, as slice indexing does.
    pub fn set(&mut self, i: usize, q: [T; 4]) {
        self.w[i] = q[0];
        self.x[i] = q[1];
        self.y[i] = q[2];
        self.z[i] = q[3];
    }
}

impl<T: Real> QuatBatch<T> {
    /// `n` identity rotations.
    pub fn identity(n: usize) -> Self {
        Self {
            w: AlignedBuf::filled(n, T::ONE),
            x: AlignedBuf::filled(n, T::ZERO),
            y: AlignedBuf::filled(n, T::ZERO),
            z: AlignedBuf::filled(n, T::ZERO),
        }
    }

    /// Number of quaternions.
    #[inline]
    pub fn len(&self) -> usize {
        self.w.as_slice().len()
    }

    /// True when the batch holds no quaternion.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A borrowed read-only view.
    #[inline]
    pub fn as_ref(&self) -> QuatBatchRef<'_, T> {
        QuatBatchRef {
            w: self.w.as_slice(),
            x: self.x.as_slice(),
            y: self.y.as_slice(),
            z: self.z.as_slice(),
        }
    }

    /// A borrowed writable view.
    #[inline]
    pub fn as_mut(&mut self) -> QuatBatchMut<'_, T> {
        QuatBatchMut {
            w: self.w.as_mut_slice(),
            x: self.x.as_mut_slice(),
            y: self.y.as_mut_slice(),
            z: self.z.as_mut_slice(),
        }
    }

    /// The scalar parts.
    pub fn w(&self) -> &[T] {
        self.w.as_slice()
    }
    /// The `i` parts.
    pub fn x(&self) -> &[T] {
        self.x.as_slice()
    }
    /// The `j` parts.
    pub fn y(&self) -> &[T] {
        self.y.as_slice()
    }
    /// The `k` parts.
    pub fn z(&self) -> &[T] {
        self.z.as_slice()
    }

    /// Quaternion `i` as `[w, x, y, z]`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<[T; 4]> {
        self.as_ref().get(i)
    }

    /// Builds a batch from scalar-first quaternions `[w, x, y, z]` (the paper's order).
    /// Values are copied as given; nothing is normalized.
    pub fn from_wxyz(q: &[[T; 4]]) -> Self {
        Self::from_fn(q.len(), |i| q[i])
    }

    /// Builds a batch from scalar-last quaternions `[x, y, z, w]` (glam, scipy, ROS order).
    /// Values are copied as given; nothing is normalized.
    pub fn from_xyzw(q: &[[T; 4]]) -> Self {
        Self::from_fn(q.len(), |i| [q[i][3], q[i][0], q[i][1], q[i][2]])
    }

    /// The quaternions as scalar-first `[w, x, y, z]` arrays.
    pub fn to_wxyz(&self) -> Vec<[T; 4]> {
        (0..self.len()).map(|i| [self.w()[i], self.x()[i], self.y()[i], self.z()[i]]).collect()
    }

    /// The quaternions as scalar-last `[x, y, z, w]` arrays.
    pub fn to_xyzw(&self) -> Vec<[T; 4]> {
        (0..self.len()).map(|i| [self.x()[i], self.y()[i], self.z()[i], self.w()[i]]).collect()
    }

    /// A batch of `n` whose element `i` is `f(i)` as `[w, x, y, z]`.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize) -> [T; 4]) -> Self {
        let mut b = Self::identity(n);
        let mut m = b.as_mut();
        for i in 0..n {
            m.set(i, f(i));
        }
        b
    }
}

/// N 3×3 matrices stored as nine 64-byte aligned arrays, one per coefficient, in the crate's
/// row-major coefficient order: array `k` holds coefficient `m[k]` of every matrix, with
/// `x' = m[0]x + m[1]y + m[2]z`, `y' = m[3]x + …`, `z' = m[6]x + …`.
#[derive(Clone, Debug)]
pub struct MatBatch<T: Real> {
    pub(crate) m: [AlignedBuf<T>; 9],
}

impl<T: Real> MatBatch<T> {
    /// `n` zero matrices, to be filled.
    pub(crate) fn zeroed(n: usize) -> Self {
        Self { m: std::array::from_fn(|_| AlignedBuf::filled(n, T::ZERO)) }
    }

    /// Number of matrices.
    pub fn len(&self) -> usize {
        self.m[0].as_slice().len()
    }

    /// True when the batch holds no matrix.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Coefficient `k` (0..9, row-major) of every matrix.
    ///
    /// # Panics
    /// If `k >= 9`.
    pub fn coeff(&self, k: usize) -> &[T] {
        self.m[k].as_slice()
    }

    /// All nine coefficient arrays, row-major.
    pub fn coeffs(&self) -> [&[T]; 9] {
        std::array::from_fn(|k| self.m[k].as_slice())
    }

    pub(crate) fn coeffs_mut(&mut self) -> [&mut [T]; 9] {
        let [a, b, c, d, e, f, g, h, i] = &mut self.m;
        [
            a.as_mut_slice(),
            b.as_mut_slice(),
            c.as_mut_slice(),
            d.as_mut_slice(),
            e.as_mut_slice(),
            f.as_mut_slice(),
            g.as_mut_slice(),
            h.as_mut_slice(),
            i.as_mut_slice(),
        ]
    }

    /// Matrix `i` as row-major `[T; 9]`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<[T; 9]> {
        (i < self.len()).then(|| std::array::from_fn(|k| self.m[k].as_slice()[i]))
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for crate::Rotation {}
    impl Sealed for crate::DRotation {}
}

/// A rotation value of the scalar layer a batch can hold: [`Rotation`](crate::Rotation) in an
/// f32 batch, [`DRotation`](crate::DRotation) in an f64 batch.
pub trait BatchRotation: Copy + sealed::Sealed {
    /// The batch's element type.
    type Real: Real;
    /// The unit quaternion `[w, x, y, z]`.
    fn to_coeffs(self) -> [Self::Real; 4];
    /// The rotation of `q` (normalized).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidQuaternion`] for a zero or non-finite `q`.
    fn try_from_coeffs(q: [Self::Real; 4]) -> Result<Self>;
}

macro_rules! batch_rotation {
    ($t:ty, $rot:ident) => {
        impl BatchRotation for crate::$rot {
            type Real = $t;
            fn to_coeffs(self) -> [$t; 4] {
                self.to_quat_coeffs()
            }
            fn try_from_coeffs(q: [$t; 4]) -> Result<Self> {
                crate::$rot::try_from_quat_coeffs(q)
            }
        }
    };
}
batch_rotation!(f32, Rotation);
batch_rotation!(f64, DRotation);

impl<T: Real> QuatBatch<T> {
    /// A batch of the unit quaternions of scalar-layer rotations.
    ///
    /// ```
    /// use rotbatch::{QuatBatch, Rotation};
    /// let r = [Rotation::from_rotation_z(0.5), Rotation::from_rotation_x(1.0)];
    /// let b = QuatBatch::from_rotations(&r);
    /// let back: Vec<Rotation> = b.to_rotations()?;
    /// assert!(back[0].approx_eq(r[0], 1e-6));
    /// # Ok::<(), rotbatch::Error>(())
    /// ```
    pub fn from_rotations<R: BatchRotation<Real = T>>(r: &[R]) -> Self {
        Self::from_fn(r.len(), |i| r[i].to_coeffs())
    }

    /// Every element as a scalar-layer rotation (normalized).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidQuaternion`] naming the first zero or non-finite element.
    pub fn to_rotations<R: BatchRotation<Real = T>>(&self) -> Result<Vec<R>> {
        (0..self.len())
            .map(|i| {
                let q = [self.w()[i], self.x()[i], self.y()[i], self.z()[i]];
                R::try_from_coeffs(q).map_err(|e| e.at_index(i))
            })
            .collect()
    }
}
