//! The numeric room's matrix products at the policies' hot shape, (10000 × 64)·(64 × 64):
//! achieved GFLOP/s of every compiled copy this CPU runs, next to the no-FMA peak of one core
//! measured in the same run (issue 10: ≥ 75% of it for the widest copy).
//!
//! `cargo bench --bench kernels`
//!
//! The peak is a register-blocked loop of independent multiply chains and as many independent
//! add chains of the widest vectors the CPU has (`_mm512_mul_pd` / `_mm512_add_pd` with
//! AVX-512), each mul or add counted as one flop per lane; a product counts 2·m·k·n flops.
//! The chains must all live in registers: 8 + 8 with AVX-512's 32, 6 + 6 with the 16 of AVX2
//! and SSE2 (8 + 8 there spilled three chains to the stack, and the store-to-load latency
//! capped the "peak" at a third of what the kernels reach on an AMD EPYC). Six chains per
//! operation cover a 3-cycle latency on two pipes (AMD Zen) and, with both on two shared
//! ports, a 4-cycle one (Intel). The bench also prints the hidden layers' tanh per value. Peak and
//! kernel runs alternate, each taken as the best of many short runs, so that a shared,
//! busy machine slows both alike. One thread throughout.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Instant;
use trmeta::numeric::{matmul_acc, matmul_t_acc, tanh_in_place, Simd};
use trmeta::rng::Rng;

const M: usize = 10_000;
const K: usize = 64;
const N: usize = 64;

fn normals(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| rng.normal()).collect()
}

/// `iters` rounds of 8 independent vector multiplies and 8 independent vector adds of the
/// widest copy `simd`; returns the flops done (a value is returned so nothing is elided).
fn peak_loop(simd: Simd, iters: usize) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        macro_rules! chains {
            ($iters:ident, $set1:ident, $mul:ident, $add:ident, $lanes:expr, $vec:ty, $chains:expr) => {{
                let c_mul = $set1(1.000_000_001);
                let c_add = $set1(1e-9);
                let mut prods: [$vec; $chains] = [$set1(1.0); $chains];
                let mut sums: [$vec; $chains] = [$set1(1.0); $chains];
                for _ in 0..$iters {
                    for q in 0..$chains {
                        prods[q] = $mul(prods[q], c_mul);
                        sums[q] = $add(sums[q], c_add);
                    }
                }
                let mut keep = 0.0;
                for q in 0..$chains {
                    let mut lanes = [0.0f64; $lanes];
                    std::ptr::copy_nonoverlapping(
                        &$add(prods[q], sums[q]) as *const $vec as *const f64,
                        lanes.as_mut_ptr(),
                        $lanes,
                    );
                    keep += lanes.iter().sum::<f64>();
                }
                (2.0 * $chains as f64 * $lanes as f64 * $iters as f64, keep)
            }};
        }
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512(iters: usize) -> (f64, f64) {
            chains!(
                iters,
                _mm512_set1_pd,
                _mm512_mul_pd,
                _mm512_add_pd,
                8,
                __m512d,
                8
            )
        }
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(iters: usize) -> (f64, f64) {
            chains!(
                iters,
                _mm256_set1_pd,
                _mm256_mul_pd,
                _mm256_add_pd,
                4,
                __m256d,
                6
            )
        }
        unsafe fn sse2(iters: usize) -> (f64, f64) {
            chains!(iters, _mm_set1_pd, _mm_mul_pd, _mm_add_pd, 2, __m128d, 6)
        }
        // SAFETY: `simd` comes from `Simd::detected`, so the CPU has its instruction set.
        unsafe {
            match simd {
                Simd::Avx512 => avx512(iters),
                Simd::Avx2 => avx2(iters),
                Simd::Baseline => sse2(iters),
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = simd;
        (f64::NAN, iters as f64)
    }
}

/// Seconds of the fastest of `reps` runs of `f`.
fn best_seconds(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn report_gflops() {
    let x = normals(M * K, 1);
    let w = normals(K * N, 2);
    let b = normals(M * N, 3);
    let mut y = normals(M * N, 4);
    let mut c = normals(K * N, 5);
    let flops = 2.0 * (M * K * N) as f64;
    let widest = Simd::detected();
    // As many peak flops per run as one product has.
    let (flops_per_iter, _) = peak_loop(widest, 1);
    let iters = (flops / flops_per_iter) as usize;
    let (mut peak, mut fwd, mut bwd) = (0.0f64, vec![0.0f64; 3], vec![0.0f64; 3]);
    for _round in 0..30 {
        let t = best_seconds(3, || {
            black_box(peak_loop(widest, iters));
        });
        peak = peak.max(flops_per_iter * iters as f64 / t / 1e9);
        for simd in Simd::supported() {
            let i = simd as usize;
            let t = best_seconds(3, || matmul_acc(simd, &x, &w, &mut y, M, K, N));
            fwd[i] = fwd[i].max(flops / t / 1e9);
            let t = best_seconds(3, || matmul_t_acc(simd, &x, &b, &mut c, M, K, N));
            bwd[i] = bwd[i].max(flops / t / 1e9);
        }
    }
    black_box((&y, &c));
    eprintln!(
        "no-FMA peak of one core ({}, {c} mul + {c} add chains): {peak:.1} GFLOP/s",
        widest.name(),
        c = if widest == Simd::Avx512 { 8 } else { 6 }
    );
    let z0 = normals(M * N, 6);
    let mut tanh_ns = [0.0f64; 3];
    for _round in 0..10 {
        for simd in Simd::supported() {
            let mut z = z0.clone();
            let t = best_seconds(3, || {
                z.copy_from_slice(&z0);
                tanh_in_place(simd, &mut z);
            });
            let i = simd as usize;
            let ns = 1e9 * t / z.len() as f64;
            tanh_ns[i] = if tanh_ns[i] == 0.0 {
                ns
            } else {
                tanh_ns[i].min(ns)
            };
        }
    }
    for simd in Simd::supported() {
        let i = simd as usize;
        eprintln!(
            "{:>8}: tanh {:.2} ns per value ({} values, copy of the input included), 1 thread",
            simd.name(),
            tanh_ns[i],
            M * N
        );
    }
    for simd in Simd::supported() {
        let i = simd as usize;
        eprintln!(
            "{:>8}: forward y += x·w {:.1} GFLOP/s ({:.0}% of peak), backward c += aᵀ·b {:.1} GFLOP/s ({:.0}% of peak), {M}×{K}·{K}×{N}, 1 thread",
            simd.name(),
            fwd[i],
            100.0 * fwd[i] / peak,
            bwd[i],
            100.0 * bwd[i] / peak
        );
    }
}

fn bench_kernels(c: &mut Criterion) {
    report_gflops();
    let x = normals(M * K, 1);
    let w = normals(K * N, 2);
    let b = normals(M * N, 3);
    let mut y = normals(M * N, 4);
    let mut out = normals(K * N, 5);
    let simd = Simd::detected();
    let mut group = c.benchmark_group("kernels");
    group.bench_function(format!("forward 10000x64x64 {}", simd.name()), |bench| {
        bench.iter(|| matmul_acc(simd, &x, &w, &mut y, M, K, N))
    });
    group.bench_function(format!("backward 10000x64x64 {}", simd.name()), |bench| {
        bench.iter(|| matmul_t_acc(simd, &x, &b, &mut out, M, K, N))
    });
    group.finish();
}

criterion_group!(benches, bench_kernels);
criterion_main!(benches);
