//! What the benches share: a result's fingerprint, CPU and wall-clock
//! timing, and running a closure on every compiled copy of the numeric kernels.

use std::time::Instant;
use trmeta::numeric::{pin_thread, Simd};
use trmeta::policy::Policy;

/// FNV-1a over the bits of `values`: a short fingerprint of a result.
pub fn digest(values: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for byte in v.to_bits().to_le_bytes() {
            h = (h ^ byte as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// Process CPU time (user + system) in seconds, from /proc/self/stat; `None` off Linux.
/// Assumes the usual 100 clock ticks per second (`getconf CLK_TCK`).
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// (median wall ms, mean CPU ms) over `reps` calls of `f`.
pub fn median_wall_and_cpu_ms(reps: usize, mut f: impl FnMut()) -> (f64, Option<f64>) {
    let cpu_start = cpu_seconds();
    let mut wall: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let cpu = cpu_seconds()
        .zip(cpu_start)
        .map(|(end, start)| (end - start) * 1e3 / reps as f64);
    wall.sort_by(f64::total_cmp);
    (wall[reps / 2], cpu)
}

/// `f()` on a pool of `threads` threads pinned to each kernel copy the CPU runs, narrowest
/// first: (copy, result) per copy.
pub fn on_every_copy<T: Send>(threads: usize, f: impl Fn() -> T + Sync) -> Vec<(Simd, T)> {
    Simd::supported()
        .into_iter()
        .map(|simd| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .start_handler(move |_| pin_thread(Some(simd)))
                .build()
                .expect("a rayon pool");
            (simd, pool.install(&f))
        })
        .collect()
}

/// A linear balancing controller (no network): a = x + 2ẋ + 20θ + 4θ̇.
// Each bench compiles this module and uses part of it (trpo and kernels need no rollouts).
#[allow(dead_code)]
pub fn balance(o: &[f64]) -> f64 {
    o[0] + 2.0 * o[1] + 20.0 * o[2] + 4.0 * o[3]
}

/// The worst-case mean: the MLP output plus a linear balancing controller.
#[allow(dead_code)]
pub fn balancing_mean<'a>(
    policy: &'a Policy,
    mlp_out: &'a mut [f64],
) -> impl FnMut(&[f64], &mut [f64]) + 'a {
    move |obs: &[f64], out: &mut [f64]| {
        let k = out.len();
        policy.mean(obs, &mut mlp_out[..k]);
        for (j, a) in out.iter_mut().enumerate() {
            let o = &obs[j * 4..(j + 1) * 4];
            *a = mlp_out[j] + balance(o);
        }
    }
}
