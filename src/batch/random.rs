//! Haar-uniform random rotations in bulk, deterministic from a seed.
//!
//! Shoemake's subgroup method ("Uniform random rotations", Graphics Gems III, 1992): with
//! `u1, u2, u3` uniform on [0, 1),
//! `q = (√(1−u1)·sin 2πu2, √(1−u1)·cos 2πu2, √u1·sin 2πu3, √u1·cos 2πu3)` is uniform on the
//! unit 3-sphere, hence its rotation is Haar-distributed on SO(3). (Picking a uniform axis and
//! a uniform angle is not: it over-weights small angles, whose true density is
//! `(1 − cos θ)/π`.)

use super::store::QuatBatch;
use crate::Real;

/// xoshiro256** (Blackman & Vigna, 2018), seeded through splitmix64 as its authors
/// recommend. Small, fast, and reproducible on every platform.
#[derive(Clone, Debug)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    /// A generator whose whole stream is fixed by `seed`.
    pub fn from_seed(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self { s: [next(), next(), next(), next()] }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform on [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// One Haar-uniform unit quaternion `[w, x, y, z]`, computed in f64.
pub(crate) fn haar_quat(rng: &mut Xoshiro256) -> [f64; 4] {
    let tau = std::f64::consts::TAU;
    let (u1, u2, u3) = (rng.next_f64(), rng.next_f64(), rng.next_f64());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (s2, c2) = (tau * u2).sin_cos();
    let (s3, c3) = (tau * u3).sin_cos();
    [b * c3, a * s2, a * c2, b * s3]
}

impl<T: Real> QuatBatch<T> {
    /// `n` independent Haar-uniform random rotations (unit quaternions), the same for the
    /// same `seed` on every platform and for both f32 and f64 (up to rounding).
    ///
    /// ```
    /// use rotbatch::batch::QuatBatch;
    /// let q = QuatBatch::<f32>::random(1000, 7);
    /// assert_eq!(q.len(), 1000);
    /// assert_eq!(q.to_wxyz(), QuatBatch::<f32>::random(1000, 7).to_wxyz());
    /// ```
    pub fn random(n: usize, seed: u64) -> Self {
        let mut rng = Xoshiro256::from_seed(seed);
        Self::from_fn(n, |_| {
            let q = haar_quat(&mut rng);
            // Normalizing in f64 before rounding keeps f32 norms within one rounding of 1.
            q.map(T::from_f64)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_reference_stream() {
        // First outputs of xoshiro256** from the state (1, 2, 3, 4), as in the authors'
        // reference implementation.
        let mut r = Xoshiro256 { s: [1, 2, 3, 4] };
        let got: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(got, [11520, 0, 1509978240]);
    }

    #[test]
    fn uniform_in_unit_interval() {
        let mut r = Xoshiro256::from_seed(0);
        for _ in 0..10_000 {
            let u = r.next_f64();
            assert!((0.0..1.0).contains(&u));
        }
    }
}
