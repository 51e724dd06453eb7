//! `flexjoint-bench ROUNDS sine`: what the loop's own sine costs (`flexjoint_core::lane::sin`,
//! T-eq. 56) against the platform's `f64::sin`, per value, one at a time and 4 or 8 side by
//! side (`Wide<N>`, as compiled for the baseline target and with AVX2 where the CPU has it).
//! Each variant sums the sines of the same 4,096 arguments (uniform in [-50, 50]: the loop's
//! 5t for t <= 10 s and its q), round by round interleaved; medians, ns per value.

use std::hint::black_box;
use std::time::Instant;

use flexjoint_core::lane::{self, Lane, Wide};

const VALUES: usize = 4096;
const REPEATS: usize = 200;

fn arguments() -> Vec<f64> {
    let mut u = 0x9E3779B97F4A7C15u64;
    (0..VALUES)
        .map(|_| {
            u = u.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((u >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 100.0
        })
        .collect()
}

#[inline(never)]
fn platform(xs: &[f64]) -> f64 {
    xs.iter().map(|&x| x.sin()).sum()
}

#[inline(never)]
fn scalar(xs: &[f64]) -> f64 {
    xs.iter().map(|&x| lane::sin(x)).sum()
}

#[inline(always)]
fn wide<const N: usize>(xs: &[f64]) -> f64 {
    let mut acc = Wide::<N>::splat(0.0);
    for group in xs.chunks_exact(N) {
        acc += lane::sin(Wide::<N>::from_fn(|i| group[i]));
    }
    acc.0.iter().sum()
}

#[inline(never)]
fn wide4(xs: &[f64]) -> f64 {
    wide::<4>(xs)
}

#[inline(never)]
fn wide8(xs: &[f64]) -> f64 {
    wide::<8>(xs)
}

/// The same kernels compiled for AVX2 (no FMA: the bits stay those of the baseline build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn wide8_avx2(xs: &[f64]) -> f64 {
    wide::<8>(xs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn wide4_avx2(xs: &[f64]) -> f64 {
    wide::<4>(xs)
}

fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// ns per value of each variant (median over `rounds`); the variants are checked to sum the
/// same sines first, so that the timings compare the same work.
pub fn main(rounds: usize) {
    let xs = arguments();
    let mut variants: Vec<(&str, Box<dyn Fn(&[f64]) -> f64>)> = vec![
        ("platform_sin", Box::new(platform)),
        ("sin_f64", Box::new(scalar)),
        ("sin_wide4", Box::new(wide4)),
        ("sin_wide8", Box::new(wide8)),
    ];
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: the CPU has AVX2 (checked just above).
        variants.push(("sin_wide4_avx2", Box::new(|xs| unsafe { wide4_avx2(xs) })));
        variants.push(("sin_wide8_avx2", Box::new(|xs| unsafe { wide8_avx2(xs) })));
    }
    let ours: Vec<f64> = xs.iter().map(|&x| lane::sin(x)).collect();
    for (name, f) in &variants[1..] {
        // Summed in another order than one at a time; the values themselves are equal (tests).
        assert!((f(&xs) - ours.iter().sum::<f64>()).abs() < 1e-9, "{name}");
    }
    let mut times = vec![Vec::new(); variants.len()];
    for _ in 0..rounds {
        for (i, (_, f)) in variants.iter().enumerate() {
            let t0 = Instant::now();
            for _ in 0..REPEATS {
                black_box(f(black_box(&xs)));
            }
            times[i].push(t0.elapsed().as_secs_f64() / (REPEATS * VALUES) as f64 * 1e9);
        }
    }
    let fields: Vec<String> = variants.iter().zip(times).map(|((name, _), t)| format!("\"{name}_ns\": {:.3}", median(t))).collect();
    println!("{{\"values\": {VALUES}, \"rounds\": {rounds}, {}}}", fields.join(", "));
}
