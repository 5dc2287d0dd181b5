//! The deterministic frames workload of the alignment benchmark, shared with
//! `examples/align_frames.rs` (which writes it for the Python peers): a reference of M points
//! and F frames, each the reference turned by a random rotation, moved, and jittered.
#![allow(dead_code)]

/// SplitMix64 (fixed seed).
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [−1, 1).
    pub(crate) fn signed(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// F frames of M points, frame-major SoA in f32, and the reference (M points).
pub(crate) struct Frames {
    pub(crate) frames: [Vec<f32>; 3],
    pub(crate) reference: [Vec<f32>; 3],
    pub(crate) m: usize,
}

/// The workload: a reference in a 3-unit box (a protein in nm), frames turned by a uniform
/// random rotation, moved by up to 5 units and jittered by up to 0.05 per coordinate.
pub(crate) fn frames(f: usize, m: usize) -> Frames {
    let mut g = SplitMix(0xa11e_0000_0000_0012 ^ ((f as u64) << 20) ^ m as u64);
    let reference: Vec<[f64; 3]> =
        (0..m).map(|_| [g.signed() * 1.5, g.signed() * 1.5, g.signed() * 1.5]).collect();
    let mut out: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(f * m));
    for _ in 0..f {
        // A uniform rotation: a quaternion from the 4-ball by rejection.
        let q = loop {
            let q = [g.signed(), g.signed(), g.signed(), g.signed()];
            let n2: f64 = q.iter().map(|v| v * v).sum();
            if n2 > 1e-6 && n2 <= 1.0 {
                break q.map(|v| v / n2.sqrt());
            }
        };
        let [w, x, y, z] = q;
        let r = [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ];
        let t = [g.signed() * 5.0, g.signed() * 5.0, g.signed() * 5.0];
        for p in &reference {
            for k in 0..3 {
                let v = r[k][0] * p[0] + r[k][1] * p[1] + r[k][2] * p[2] + t[k];
                out[k].push((v + 0.05 * g.signed()) as f32);
            }
        }
    }
    let reference = std::array::from_fn(|k| reference.iter().map(|p| p[k] as f32).collect());
    Frames { frames: out, reference, m }
}
