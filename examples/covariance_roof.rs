//! The covariance pass of `align_points` against the read roof of the same six arrays, timed
//! in alternating samples so that both see the same memory bandwidth (which moves by up to 2×
//! from one second to the next on a shared machine, more than criterion's one-after-the-other
//! groups can separate from the pass itself).
//!
//! ```sh
//! cargo run --release --example covariance_roof -- [--points N] [--rounds R]
//! ```
//!
//! For f32 and f64 input, one and two threads, every round takes the best of five samples of
//! each of the two roofs (prefetching as the pass does, and the hardware prefetcher alone) and
//! of the pass, in turn, and prints the pass's fraction of the faster roof; then the median
//! fraction over the rounds.

#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/align/roof.rs"]
mod roof;

use std::hint::black_box;
use std::time::Instant;

use rotbatch::kernel::covariance::PREFETCH_BYTES;
use rotbatch::{SimdReal, Tier};

use roof::{clouds, covariance, read_roof};

/// The best of `samples` timings of `f`, in milliseconds.
fn best_ms(samples: usize, f: &mut dyn FnMut() -> f64) -> f64 {
    (0..samples)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

/// One line a round and the median fraction for input `a` on `threads` threads.
fn compare<T: SimdReal>(label: &str, a: [&[T]; 6], threads: usize, rounds: usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let (tier, par) = (Tier::best(), threads > 1);
    let mut fractions = Vec::with_capacity(rounds);
    pool.install(|| {
        // Warm-up: page faults and the pool's first spawn stay out of the samples.
        black_box(covariance(tier, a, par) + read_roof(tier, a, par, PREFETCH_BYTES));
        for r in 0..rounds {
            let pf = best_ms(5, &mut || read_roof(tier, a, par, PREFETCH_BYTES));
            let hw = best_ms(5, &mut || read_roof(tier, a, par, 0));
            let cov = best_ms(5, &mut || covariance(tier, a, par));
            let f = pf.min(hw) / cov;
            fractions.push(f);
            let gbs = (a[0].len() * 6 * std::mem::size_of::<T>()) as f64 / pf.min(hw) / 1e6;
            println!(
                "{label} {threads}t round {r}: roof {pf:.2} ms (hw {hw:.2}), covariance \
                 {cov:.2} ms, fraction {f:.2}, roof {gbs:.1} GB/s"
            );
        }
    });
    fractions.sort_by(f64::total_cmp);
    let (lo, hi) = (fractions[0], fractions[rounds - 1]);
    println!(
        "{label} {threads}t: median fraction {:.2} (range {lo:.2}–{hi:.2}, {rounds} rounds, {tier})",
        fractions[rounds / 2]
    );
}

fn main() {
    let mut points = 10_000_000;
    let mut rounds = 7;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().and_then(|v| v.parse::<usize>().ok());
        match (flag.as_str(), value) {
            ("--points", Some(v)) if v > 0 => points = v,
            ("--rounds", Some(v)) if v > 0 => rounds = v,
            _ => {
                eprintln!(
                    "covariance_roof: expected --points N and --rounds R (positive integers), \
                     got {flag:?}"
                );
                std::process::exit(2);
            }
        }
    }
    let v = clouds(points);
    let a = [&v[0][..], &v[1], &v[2], &v[3], &v[4], &v[5]];
    for threads in [1, 2] {
        compare("f32", a, threads, rounds);
    }
    let v64: Vec<Vec<f64>> = v.iter().map(|c| c.iter().map(|&x| f64::from(x)).collect()).collect();
    drop(v);
    let a64 = [&v64[0][..], &v64[1], &v64[2], &v64[3], &v64[4], &v64[5]];
    for threads in [1, 2] {
        compare("f64", a64, threads, rounds);
    }
}
