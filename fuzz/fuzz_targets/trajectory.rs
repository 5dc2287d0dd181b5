//! The trajectory CSV of motion compensation (`Trajectory::from_csv`) on arbitrary bytes,
//! under every validation policy, then the read poses applied to points at times across and
//! beyond their range. Whatever is accepted must give finite points or a clear error.
#![no_main]

use rotbatch::trajectory::{Deskew, Trajectory};
use rotbatch::{Engine, Validation};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    for policy in [Validation::Strict, Validation::Normalize, Validation::SkipAndFlag] {
        let Ok(tr) = Trajectory::from_csv(data, "fuzz.csv", policy) else { continue };
        let (t0, t1) = tr.time_range();
        assert!(t0.is_finite() && t1.is_finite() && t0 <= t1, "range {t0}..{t1}");
        let mid = t0 + (t1 - t0) / 2.0;
        let times = [t0, mid, t1, t1 + 1.0, t0 - 1.0, mid, t0];
        for clamp in [false, true] {
            let (mut x, mut y, mut z) = (vec![1.0; 7], vec![-2.0; 7], vec![0.5; 7]);
            let opts = Deskew { inverse: clamp, clamp };
            if tr.apply(&Engine::best(), &times, &mut x, &mut y, &mut z, &opts).is_ok() {
                // Far from zero, t ± 1 rounds back onto the range: only then may it pass.
                let outside = t1 + 1.0 > t1 || t0 - 1.0 < t0;
                assert!(clamp || !outside, "points outside the range were accepted without clamp");
                let all = x.iter().chain(&y).chain(&z);
                assert!(all.clone().all(|v| v.is_finite()), "{x:?} {y:?} {z:?}");
            }
        }
        let _ = tr.pose_at(mid);
    }
});
