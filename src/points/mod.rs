//! The structure-of-arrays point store: an owned cloud with separate, 64-byte aligned x, y
//! and z arrays ([`PointCloud`]), borrowed views over caller slices ([`SoaRef`],
//! [`SoaMut`]), AoS and glam conversions, chunking, and the planar store ([`PointCloud2`]).
//!
//! ```
//! use rotbatch::points::PointCloud;
//! let cloud = PointCloud::from_aos(&[[1.0_f32, 2.0, 3.0], [4.0, 5.0, 6.0]]);
//! assert_eq!(cloud.len(), 2);
//! assert_eq!(cloud.y(), &[2.0, 5.0]);
//! assert_eq!(cloud.x().as_ptr() as usize % rotbatch::points::ALIGN, 0);
//! assert_eq!(cloud.to_aos(), vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
//! ```

pub(crate) mod aligned;
mod view;

pub use aligned::ALIGN;
pub use view::{Soa2Mut, Soa2Ref, SoaMut, SoaRef};

use crate::{Real, Result};
use aligned::AlignedBuf;
use view::check_lens;

/// An owned SoA point cloud: x, y and z in three arrays of equal length, each starting on a
/// 64-byte ([`ALIGN`]) boundary so aligned and streaming stores reach the whole array.
#[derive(Clone)]
pub struct PointCloud<T: Real> {
    x: AlignedBuf<T>,
    y: AlignedBuf<T>,
    z: AlignedBuf<T>,
}

impl<T: Real> std::fmt::Debug for PointCloud<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointCloud").field("len", &self.len()).finish_non_exhaustive()
    }
}

impl<T: Real> Default for PointCloud<T> {
    fn default() -> Self {
        Self::zeros(0)
    }
}

impl<T: Real> PartialEq for PointCloud<T> {
    fn eq(&self, o: &Self) -> bool {
        self.x() == o.x() && self.y() == o.y() && self.z() == o.z()
    }
}

impl<T: Real> PointCloud<T> {
    /// `n` points at the origin.
    pub fn zeros(n: usize) -> Self {
        PointCloud { x: AlignedBuf::zeroed(n), y: AlignedBuf::zeroed(n), z: AlignedBuf::zeroed(n) }
    }

    /// Copies three coordinate slices; an [`crate::ErrorKind::LengthMismatch`] error naming
    /// the lengths unless they are equal.
    pub fn try_from_slices(x: &[T], y: &[T], z: &[T]) -> Result<Self> {
        check_lens("PointCloud", &[("x", x.len()), ("y", y.len()), ("z", z.len())])?;
        Ok(PointCloud {
            x: AlignedBuf::from_slice(x),
            y: AlignedBuf::from_slice(y),
            z: AlignedBuf::from_slice(z),
        })
    }

    /// Takes three coordinate vectors (copied once into aligned storage); an
    /// [`crate::ErrorKind::LengthMismatch`] error unless their lengths are equal.
    pub fn try_from_vecs(x: Vec<T>, y: Vec<T>, z: Vec<T>) -> Result<Self> {
        Self::try_from_slices(&x, &y, &z)
    }

    /// Copies a view.
    pub fn from_soa(v: SoaRef<'_, T>) -> Self {
        let [x, y, z] = v.slices();
        PointCloud {
            x: AlignedBuf::from_slice(x),
            y: AlignedBuf::from_slice(y),
            z: AlignedBuf::from_slice(z),
        }
    }

    /// Splits interleaved `[x, y, z]` points into a cloud.
    pub fn from_aos(pts: &[[T; 3]]) -> Self {
        let n = pts.len();
        PointCloud {
            x: AlignedBuf::from_iter_exact(n, pts.iter().map(|p| p[0])),
            y: AlignedBuf::from_iter_exact(n, pts.iter().map(|p| p[1])),
            z: AlignedBuf::from_iter_exact(n, pts.iter().map(|p| p[2])),
        }
    }

    /// `n` points computed by `f(i)`.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize) -> [T; 3]) -> Self {
        let mut c = Self::zeros(n);
        let [x, y, z] = c.as_soa_mut().into_slices();
        for (i, ((x, y), z)) in x.iter_mut().zip(y.iter_mut()).zip(z.iter_mut()).enumerate() {
            [*x, *y, *z] = f(i);
        }
        c
    }

    /// Interleaves the points.
    pub fn to_aos(&self) -> Vec<[T; 3]> {
        self.as_soa().to_aos()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.as_slice().len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The x coordinates.
    pub fn x(&self) -> &[T] {
        self.x.as_slice()
    }
    /// The y coordinates.
    pub fn y(&self) -> &[T] {
        self.y.as_slice()
    }
    /// The z coordinates.
    pub fn z(&self) -> &[T] {
        self.z.as_slice()
    }

    /// Point `i`, if in range.
    pub fn get(&self, i: usize) -> Option<[T; 3]> {
        self.as_soa().get(i)
    }

    /// Sets point `i`; false (and nothing changed) if out of range.
    pub fn set(&mut self, i: usize, p: [T; 3]) -> bool {
        let [x, y, z] = self.as_soa_mut().into_slices();
        match (x.get_mut(i), y.get_mut(i), z.get_mut(i)) {
            (Some(x), Some(y), Some(z)) => {
                [*x, *y, *z] = p;
                true
            }
            _ => false,
        }
    }

    /// A shared view.
    pub fn as_soa(&self) -> SoaRef<'_, T> {
        SoaRef::from_equal_parts(self.x.as_slice(), self.y.as_slice(), self.z.as_slice())
    }

    /// An exclusive view (the coordinates can be changed, the length cannot).
    pub fn as_soa_mut(&mut self) -> SoaMut<'_, T> {
        SoaMut::from_equal_parts(
            self.x.as_mut_slice(),
            self.y.as_mut_slice(),
            self.z.as_mut_slice(),
        )
    }

    /// The points as `[x, y, z]` triples.
    pub fn iter(&self) -> impl Iterator<Item = [T; 3]> + '_ {
        self.as_soa().iter()
    }

    /// Consecutive shared views of `n` points (the last may be shorter).
    pub fn chunks(&self, n: usize) -> impl Iterator<Item = SoaRef<'_, T>> {
        self.as_soa().chunks(n)
    }

    /// Consecutive exclusive views of `n` points (the last may be shorter).
    pub fn chunks_mut(&mut self, n: usize) -> impl Iterator<Item = SoaMut<'_, T>> {
        self.as_soa_mut().chunks_mut(n)
    }
}

impl PointCloud<f32> {
    /// Copies glam `Vec3`s.
    pub fn from_vec3s(v: &[glam::Vec3]) -> Self {
        let n = v.len();
        PointCloud {
            x: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.x)),
            y: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.y)),
            z: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.z)),
        }
    }
    /// The points as glam `Vec3`s.
    pub fn to_vec3s(&self) -> Vec<glam::Vec3> {
        self.iter().map(glam::Vec3::from_array).collect()
    }
}

impl PointCloud<f64> {
    /// Copies glam `DVec3`s.
    pub fn from_dvec3s(v: &[glam::DVec3]) -> Self {
        let n = v.len();
        PointCloud {
            x: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.x)),
            y: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.y)),
            z: AlignedBuf::from_iter_exact(n, v.iter().map(|p| p.z)),
        }
    }
    /// The points as glam `DVec3`s.
    pub fn to_dvec3s(&self) -> Vec<glam::DVec3> {
        self.iter().map(glam::DVec3::from_array).collect()
    }
}

impl<'a, T: Real> From<&'a PointCloud<T>> for SoaRef<'a, T> {
    fn from(c: &'a PointCloud<T>) -> Self {
        c.as_soa()
    }
}

impl<'a, T: Real> From<&'a mut PointCloud<T>> for SoaMut<'a, T> {
    fn from(c: &'a mut PointCloud<T>) -> Self {
        c.as_soa_mut()
    }
}

impl<'a, T: Real> From<&'a SoaMut<'_, T>> for SoaRef<'a, T> {
    fn from(v: &'a SoaMut<'_, T>) -> Self {
        v.as_soa()
    }
}

/// Interleaved points a kernel can rotate in place: `[[T; 3]]`, `[glam::Vec3]`,
/// `[glam::DVec3]`.
pub trait AosPoints<T: Real> {
    /// The points as `[x, y, z]` triples, in place.
    fn as_arrays_mut(&mut self) -> &mut [[T; 3]];
}

impl<T: Real> AosPoints<T> for [[T; 3]] {
    fn as_arrays_mut(&mut self) -> &mut [[T; 3]] {
        self
    }
}

impl AosPoints<f32> for [glam::Vec3] {
    fn as_arrays_mut(&mut self) -> &mut [[f32; 3]] {
        crate::dispatch::vec3_as_arrays_mut(self)
    }
}

impl AosPoints<f64> for [glam::DVec3] {
    fn as_arrays_mut(&mut self) -> &mut [[f64; 3]] {
        crate::dispatch::dvec3_as_arrays_mut(self)
    }
}

/// An owned planar point cloud: x and y in two aligned arrays of equal length (the paper's
/// 2D rotation, eqs. (1)–(2)).
#[derive(Clone)]
pub struct PointCloud2<T: Real> {
    x: AlignedBuf<T>,
    y: AlignedBuf<T>,
}

impl<T: Real> std::fmt::Debug for PointCloud2<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointCloud2").field("len", &self.len()).finish_non_exhaustive()
    }
}

impl<T: Real> PointCloud2<T> {
    /// `n` points at the origin.
    pub fn zeros(n: usize) -> Self {
        PointCloud2 { x: AlignedBuf::zeroed(n), y: AlignedBuf::zeroed(n) }
    }
    /// Copies two coordinate slices; [`crate::ErrorKind::LengthMismatch`] unless equally long.
    pub fn try_from_slices(x: &[T], y: &[T]) -> Result<Self> {
        check_lens("PointCloud2", &[("x", x.len()), ("y", y.len())])?;
        Ok(PointCloud2 { x: AlignedBuf::from_slice(x), y: AlignedBuf::from_slice(y) })
    }
    /// Splits interleaved `[x, y]` points.
    pub fn from_aos(pts: &[[T; 2]]) -> Self {
        let n = pts.len();
        PointCloud2 {
            x: AlignedBuf::from_iter_exact(n, pts.iter().map(|p| p[0])),
            y: AlignedBuf::from_iter_exact(n, pts.iter().map(|p| p[1])),
        }
    }
    /// Interleaves the points.
    pub fn to_aos(&self) -> Vec<[T; 2]> {
        self.x().iter().zip(self.y()).map(|(&x, &y)| [x, y]).collect()
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.as_slice().len()
    }
    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The x coordinates.
    pub fn x(&self) -> &[T] {
        self.x.as_slice()
    }
    /// The y coordinates.
    pub fn y(&self) -> &[T] {
        self.y.as_slice()
    }
    /// A shared view.
    pub fn as_soa(&self) -> Soa2Ref<'_, T> {
        Soa2Ref::from_equal_parts(self.x.as_slice(), self.y.as_slice())
    }
    /// An exclusive view.
    pub fn as_soa_mut(&mut self) -> Soa2Mut<'_, T> {
        Soa2Mut::from_equal_parts(self.x.as_mut_slice(), self.y.as_mut_slice())
    }
}

impl<'a, T: Real> From<&'a PointCloud2<T>> for Soa2Ref<'a, T> {
    fn from(c: &'a PointCloud2<T>) -> Self {
        c.as_soa()
    }
}

impl<'a, T: Real> From<&'a mut PointCloud2<T>> for Soa2Mut<'a, T> {
    fn from(c: &'a mut PointCloud2<T>) -> Self {
        c.as_soa_mut()
    }
}
