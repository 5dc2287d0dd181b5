//! Borrowed SoA views over caller-owned coordinate arrays.

use crate::{Error, ErrorKind, Real, Result};

pub(crate) fn check_lens(what: &str, lens: &[(&str, usize)]) -> Result<usize> {
    let n = lens[0].1;
    if lens.iter().all(|&(_, l)| l == n) {
        Ok(n)
    } else {
        let list: Vec<String> = lens.iter().map(|(name, l)| format!("{name} has {l}")).collect();
        Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("{what}: arrays must have equal lengths, but {}", list.join(", ")),
        ))
    }
}

/// Shared view of SoA points: three equal-length coordinate slices.
#[derive(Debug, Clone, Copy)]
pub struct SoaRef<'a, T> {
    x: &'a [T],
    y: &'a [T],
    z: &'a [T],
}

/// Exclusive view of SoA points: three equal-length coordinate slices.
#[derive(Debug)]
pub struct SoaMut<'a, T> {
    x: &'a mut [T],
    y: &'a mut [T],
    z: &'a mut [T],
}

impl<'a, T: Real> SoaRef<'a, T> {
    /// A view over `x`, `y`, `z`; an [`ErrorKind::LengthMismatch`] error unless their
    /// lengths are equal.
    pub fn new(x: &'a [T], y: &'a [T], z: &'a [T]) -> Result<Self> {
        check_lens("SoA view", &[("x", x.len()), ("y", y.len()), ("z", z.len())])?;
        Ok(SoaRef { x, y, z })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The x coordinates.
    pub fn x(&self) -> &'a [T] {
        self.x
    }

    /// The y coordinates.
    pub fn y(&self) -> &'a [T] {
        self.y
    }

    /// The z coordinates.
    pub fn z(&self) -> &'a [T] {
        self.z
    }

    /// The three slices.
    pub fn slices(&self) -> [&'a [T]; 3] {
        [self.x, self.y, self.z]
    }

    /// Point `i`, if in range.
    pub fn get(&self, i: usize) -> Option<[T; 3]> {
        Some([*self.x.get(i)?, *self.y.get(i)?, *self.z.get(i)?])
    }

    /// Splits at point `mid` (clamped to the length).
    pub fn split_at(&self, mid: usize) -> (Self, Self) {
        let mid = mid.min(self.len());
        let (x0, x1) = self.x.split_at(mid);
        let (y0, y1) = self.y.split_at(mid);
        let (z0, z1) = self.z.split_at(mid);
        (SoaRef { x: x0, y: y0, z: z0 }, SoaRef { x: x1, y: y1, z: z1 })
    }

    /// Consecutive views of `n` points (the last may be shorter; `n = 0` is taken as 1).
    pub fn chunks(&self, n: usize) -> impl Iterator<Item = SoaRef<'a, T>> + use<'a, T> {
        let n = n.max(1);
        self.x.chunks(n).zip(self.y.chunks(n)).zip(self.z.chunks(n)).map(|((x, y), z)| SoaRef {
            x,
            y,
            z,
        })
    }

    /// The points as `[x, y, z]` triples.
    pub fn iter(&self) -> impl Iterator<Item = [T; 3]> + use<'a, T> {
        let (x, y, z) = (self.x, self.y, self.z);
        x.iter().zip(y).zip(z).map(|((&x, &y), &z)| [x, y, z])
    }

    /// Copies the points into interleaved triples.
    pub fn to_aos(&self) -> Vec<[T; 3]> {
        self.iter().collect()
    }
}

impl<'a, T: Real> SoaMut<'a, T> {
    /// A view over `x`, `y`, `z`; an [`ErrorKind::LengthMismatch`] error unless their
    /// lengths are equal.
    pub fn new(x: &'a mut [T], y: &'a mut [T], z: &'a mut [T]) -> Result<Self> {
        check_lens("SoA view", &[("x", x.len()), ("y", y.len()), ("z", z.len())])?;
        Ok(SoaMut { x, y, z })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// A shorter-lived exclusive view of the same points.
    pub fn reborrow(&mut self) -> SoaMut<'_, T> {
        SoaMut { x: self.x, y: self.y, z: self.z }
    }

    /// A shared view of the same points.
    pub fn as_soa(&self) -> SoaRef<'_, T> {
        SoaRef { x: self.x, y: self.y, z: self.z }
    }

    /// The x, y and z coordinates, mutably.
    pub fn slices_mut(&mut self) -> [&mut [T]; 3] {
        [self.x, self.y, self.z]
    }

    /// The three slices, for the view's whole lifetime.
    pub fn into_slices(self) -> [&'a mut [T]; 3] {
        [self.x, self.y, self.z]
    }

    /// Splits at point `mid` (clamped to the length).
    pub fn split_at_mut(self, mid: usize) -> (Self, Self) {
        let mid = mid.min(self.len());
        let (x0, x1) = self.x.split_at_mut(mid);
        let (y0, y1) = self.y.split_at_mut(mid);
        let (z0, z1) = self.z.split_at_mut(mid);
        (SoaMut { x: x0, y: y0, z: z0 }, SoaMut { x: x1, y: y1, z: z1 })
    }

    /// Consecutive exclusive views of `n` points (the last may be shorter; `n = 0` is
    /// taken as 1).
    pub fn chunks_mut(self, n: usize) -> impl Iterator<Item = SoaMut<'a, T>> {
        let n = n.max(1);
        self.x
            .chunks_mut(n)
            .zip(self.y.chunks_mut(n))
            .zip(self.z.chunks_mut(n))
            .map(|((x, y), z)| SoaMut { x, y, z })
    }
}

/// Shared view of planar SoA points: two equal-length coordinate slices.
#[derive(Debug, Clone, Copy)]
pub struct Soa2Ref<'a, T> {
    x: &'a [T],
    y: &'a [T],
}

/// Exclusive view of planar SoA points.
#[derive(Debug)]
pub struct Soa2Mut<'a, T> {
    x: &'a mut [T],
    y: &'a mut [T],
}

impl<'a, T: Real> Soa2Ref<'a, T> {
    /// A view over `x`, `y`; an [`ErrorKind::LengthMismatch`] error unless equally long.
    pub fn new(x: &'a [T], y: &'a [T]) -> Result<Self> {
        check_lens("planar SoA view", &[("x", x.len()), ("y", y.len())])?;
        Ok(Soa2Ref { x, y })
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// The two slices.
    pub fn slices(&self) -> [&'a [T]; 2] {
        [self.x, self.y]
    }
}

impl<'a, T: Real> Soa2Mut<'a, T> {
    /// A view over `x`, `y`; an [`ErrorKind::LengthMismatch`] error unless equally long.
    pub fn new(x: &'a mut [T], y: &'a mut [T]) -> Result<Self> {
        check_lens("planar SoA view", &[("x", x.len()), ("y", y.len())])?;
        Ok(Soa2Mut { x, y })
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// The two slices, for the view's whole lifetime.
    pub fn into_slices(self) -> [&'a mut [T]; 2] {
        [self.x, self.y]
    }
}

// Crate-internal constructors for stores whose lengths are equal by construction.
impl<'a, T> SoaRef<'a, T> {
    pub(crate) fn from_equal_parts(x: &'a [T], y: &'a [T], z: &'a [T]) -> Self {
        SoaRef { x, y, z }
    }
}
impl<'a, T> SoaMut<'a, T> {
    pub(crate) fn from_equal_parts(x: &'a mut [T], y: &'a mut [T], z: &'a mut [T]) -> Self {
        SoaMut { x, y, z }
    }
}
impl<'a, T> Soa2Ref<'a, T> {
    pub(crate) fn from_equal_parts(x: &'a [T], y: &'a [T]) -> Self {
        Soa2Ref { x, y }
    }
}
impl<'a, T> Soa2Mut<'a, T> {
    pub(crate) fn from_equal_parts(x: &'a mut [T], y: &'a mut [T]) -> Self {
        Soa2Mut { x, y }
    }
}
