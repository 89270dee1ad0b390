//! The two matrix products of a dense layer's forward and backward passes, each written once
//! over [`Lanes`] and register-tiled: `y += x·w` (forward, and the Jacobian-vector product)
//! and `c += aᵀ·b` (the weight gradient). Every output keeps its own accumulator and adds its
//! terms in the reference order of the naive loop onto its old value; vector lanes and tile
//! entries hold different outputs, so neither the lane width nor the tile shape (which
//! differ per instruction set) can change a bit.

use super::lanes::Lanes;

/// Samples per pass of [`matmul_t_acc_body`] over its output tiles: a block of a and b
/// (32 samples × 64 columns × 2 operands × 8 bytes = 32 KiB for the policies' 64-wide layers)
/// stays in the L1 cache while every tile runs over it; with 256 the tiles ran at about 65%
/// of the no-FMA peak instead of about 78% (AVX-512, `cargo bench --bench kernels`). Each
/// tile's partial sums go back to c between blocks and are reloaded for the next (an exact
/// round trip), so blocking keeps every sum in sample order.
const SAMPLE_BLOCK: usize = 32;

/// Where each output of [`matmul_body`] starts its sum.
#[derive(Clone, Copy)]
pub(super) enum Start<'a> {
    /// Its old value in y: y += x·w.
    Output,
    /// b_j, one row shared by every sample: y = b + x·w (y's old values are never read).
    Row(&'a [f64]),
    /// 0: y = x·w (y's old values are never read). The same bits as zeroing y first and
    /// then accumulating, without the pass over y.
    Zero,
}

/// y += x·w for x (m × k), w (k × n), y (m × n), all row-major ([`matmul_body`]).
///
/// # Safety
///
/// `L`'s instruction set must be enabled in the caller (see [`Lanes`]).
#[inline(always)]
pub(super) unsafe fn matmul_acc_body<L: Lanes, const R: usize, const V: usize>(
    x: &[f64],
    w: &[f64],
    y: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    matmul_body::<L, R, V>(x, w, Start::Output, y, m, k, n)
}

/// y = b + x·w (b one row of n, or zeros when `None`): [`matmul_body`] from a fresh start.
///
/// # Safety
///
/// `L`'s instruction set must be enabled in the caller (see [`Lanes`]).
#[inline(always)]
pub(super) unsafe fn affine_body<L: Lanes, const R: usize, const V: usize>(
    x: &[f64],
    w: &[f64],
    b: Option<&[f64]>,
    y: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    matmul_body::<L, R, V>(x, w, b.map_or(Start::Zero, Start::Row), y, m, k, n)
}

/// Every y_sj (x m × k, w k × n, y m × n, row-major) starts at `start` and adds its k terms
/// x_si·w_ij in i order. Tiles of R rows × V vectors of columns, then single vectors, then
/// single columns; the last m mod R rows one at a time.
///
/// # Safety
///
/// `L`'s instruction set must be enabled in the caller (see [`Lanes`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn matmul_body<L: Lanes, const R: usize, const V: usize>(
    x: &[f64],
    w: &[f64],
    start: Start<'_>,
    y: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    assert!(
        x.len() >= m * k && w.len() >= k * n && y.len() >= m * n,
        "matmul: a slice is shorter than its shape"
    );
    let start = match start {
        Start::Output => TileStart::Output,
        Start::Row(b) => {
            assert!(b.len() >= n, "matmul: the bias row is shorter than n");
            TileStart::Row(b.as_ptr())
        }
        Start::Zero => TileStart::Zero,
    };
    let p = Operands {
        a: x.as_ptr(),
        b: w.as_ptr(),
        out: y.as_mut_ptr(),
        k,
        n,
        start,
    };
    if n < L::WIDTH {
        match n {
            1 => return forward_narrow_all::<L, 1>(&p, m),
            2 => return forward_narrow_all::<L, 2>(&p, m),
            3 => return forward_narrow_all::<L, 3>(&p, m),
            _ => {}
        }
    }
    let mut s0 = 0;
    while s0 + R <= m {
        forward_rows::<L, R, V>(&p, s0);
        s0 += R;
    }
    while s0 < m {
        forward_rows::<L, 1, V>(&p, s0);
        s0 += 1;
    }
}

/// Row vectors per narrow tile ([`forward_narrow`], [`gradient_narrow`]): enough independent
/// sums to cover the add latency, few enough registers for three columns.
const NARROW_BLOCKS: usize = 4;

/// Every row of a product with J < `L::WIDTH` output columns, lanes over rows
/// ([`forward_narrow`]); the last m mod `WIDTH` rows one at a time as before.
#[inline(always)]
unsafe fn forward_narrow_all<L: Lanes, const J: usize>(p: &Operands, m: usize) {
    let mut s0 = 0;
    while s0 + NARROW_BLOCKS * L::WIDTH <= m {
        forward_narrow::<L, NARROW_BLOCKS, J>(p, s0);
        s0 += NARROW_BLOCKS * L::WIDTH;
    }
    while s0 + L::WIDTH <= m {
        forward_narrow::<L, 1, J>(p, s0);
        s0 += L::WIDTH;
    }
    while s0 < m {
        forward_rows::<L, 1, 1>(p, s0);
        s0 += 1;
    }
}

/// y[s0 + b·W + lane, j] = start + Σ_i x[s0 + b·W + lane, i]·w[i, j], i in order, for the
/// n = J columns: with fewer columns than lanes, the lanes hold B·W consecutive rows (x's
/// column i gathered) instead of columns, so the width is not wasted; each lane is still
/// one output's own sum in the reference order.
#[inline(always)]
unsafe fn forward_narrow<L: Lanes, const B: usize, const J: usize>(p: &Operands, s0: usize) {
    let (x, w, y, k, n) = (p.a, p.b, p.out, p.k, p.n);
    let mut acc = [[L::splat(0.0); J]; B];
    for (b, acc_b) in acc.iter_mut().enumerate() {
        let row = s0 + b * L::WIDTH;
        for (j, acc_bj) in acc_b.iter_mut().enumerate() {
            *acc_bj = match p.start {
                TileStart::Output => L::gather(y.add(row * n + j), n),
                TileStart::Row(bias) => L::splat(*bias.add(j)),
                TileStart::Zero => L::splat(0.0),
            };
        }
    }
    for i in 0..k {
        let mut w_i = [L::splat(0.0); J];
        for (j, w_ij) in w_i.iter_mut().enumerate() {
            *w_ij = L::splat(*w.add(i * n + j));
        }
        for (b, acc_b) in acc.iter_mut().enumerate() {
            let x_bi = L::gather(x.add((s0 + b * L::WIDTH) * k + i), k);
            for (acc_bj, &w_ij) in acc_b.iter_mut().zip(&w_i) {
                *acc_bj = acc_bj.add(x_bi.mul(w_ij));
            }
        }
    }
    for (b, acc_b) in acc.iter().enumerate() {
        for (j, acc_bj) in acc_b.iter().enumerate() {
            acc_bj.scatter(y.add((s0 + b * L::WIDTH) * n + j), n);
        }
    }
}

/// c += aᵀ·b for a (m × k), b (m × n), c (k × n): every c_ij adds a_si·b_sj in sample order
/// s onto its old value. Per block of [`SAMPLE_BLOCK`] samples, tiles of R values of i × V
/// vectors of columns (then single vectors, single columns; the last k mod R values of i one
/// at a time).
///
/// # Safety
///
/// `L`'s instruction set must be enabled in the caller (see [`Lanes`]).
#[inline(always)]
pub(super) unsafe fn matmul_t_acc_body<L: Lanes, const R: usize, const V: usize>(
    a: &[f64],
    b: &[f64],
    c: &mut [f64],
    m: usize,
    k: usize,
    n: usize,
) {
    assert!(
        a.len() >= m * k && b.len() >= m * n && c.len() >= k * n,
        "matmul_t_acc: a slice is shorter than its shape"
    );
    let mut s_begin = 0;
    while s_begin < m {
        let s_end = m.min(s_begin + SAMPLE_BLOCK);
        let p = Operands {
            a: a[s_begin * k..].as_ptr(),
            b: b[s_begin * n..].as_ptr(),
            out: c.as_mut_ptr(),
            k,
            n,
            start: TileStart::Output,
        };
        let samples = s_end - s_begin;
        let mut i0 = 0;
        if n < L::WIDTH {
            match n {
                1 => i0 = gradient_narrow_all::<L, 1>(&p, k, samples),
                2 => i0 = gradient_narrow_all::<L, 2>(&p, k, samples),
                3 => i0 = gradient_narrow_all::<L, 3>(&p, k, samples),
                _ => {}
            }
        }
        while i0 + R <= k {
            gradient_rows::<L, R, V>(&p, i0, samples);
            i0 += R;
        }
        while i0 < k {
            gradient_rows::<L, 1, V>(&p, i0, samples);
            i0 += 1;
        }
        s_begin = s_end;
    }
}

/// The narrow tiles ([`gradient_narrow`]) of a product with J < `L::WIDTH` columns over one
/// block of samples, for every whole vector of values of i; returns the first i left to the
/// one-at-a-time tiles.
#[inline(always)]
unsafe fn gradient_narrow_all<L: Lanes, const J: usize>(
    p: &Operands,
    k: usize,
    samples: usize,
) -> usize {
    let mut i0 = 0;
    while i0 + NARROW_BLOCKS * L::WIDTH <= k {
        gradient_narrow::<L, NARROW_BLOCKS, J>(p, i0, samples);
        i0 += NARROW_BLOCKS * L::WIDTH;
    }
    while i0 + L::WIDTH <= k {
        gradient_narrow::<L, 1, J>(p, i0, samples);
        i0 += L::WIDTH;
    }
    i0
}

/// c[i0 + b·W + lane, j] += Σ_s a[s, i0 + b·W + lane]·b[s, j] over the block's samples in
/// order, for the n = J columns: the lanes hold B·W consecutive values of i (a row of a is
/// contiguous in i), each lane one output's own sum in sample order.
#[inline(always)]
unsafe fn gradient_narrow<L: Lanes, const B: usize, const J: usize>(
    p: &Operands,
    i0: usize,
    samples: usize,
) {
    let (a, bm, c, k, n) = (p.a, p.b, p.out, p.k, p.n);
    let mut acc = [[L::splat(0.0); J]; B];
    for (b, acc_b) in acc.iter_mut().enumerate() {
        for (j, acc_bj) in acc_b.iter_mut().enumerate() {
            *acc_bj = L::gather(c.add((i0 + b * L::WIDTH) * n + j), n);
        }
    }
    for s in 0..samples {
        let mut b_s = [L::splat(0.0); J];
        for (j, b_sj) in b_s.iter_mut().enumerate() {
            *b_sj = L::splat(*bm.add(s * n + j));
        }
        for (b, acc_b) in acc.iter_mut().enumerate() {
            let a_sb = L::load(a.add(s * k + i0 + b * L::WIDTH));
            for (acc_bj, &b_sj) in acc_b.iter_mut().zip(&b_s) {
                *acc_bj = acc_bj.add(a_sb.mul(b_sj));
            }
        }
    }
    for (b, acc_b) in acc.iter().enumerate() {
        for (j, acc_bj) in acc_b.iter().enumerate() {
            acc_bj.scatter(c.add((i0 + b * L::WIDTH) * n + j), n);
        }
    }
}

/// Raw views of one product's operands (`a`, `b` the inputs, `out` the output), its inner
/// sizes and where its sums start; the bodies checked the slice lengths before making one.
struct Operands {
    a: *const f64,
    b: *const f64,
    out: *mut f64,
    k: usize,
    n: usize,
    start: TileStart,
}

/// [`Start`] as a tile reads it.
#[derive(Clone, Copy)]
enum TileStart {
    Output,
    Row(*const f64),
    Zero,
}

/// The column panels of an output row block: `Wide` (V vectors), then `Vector` (one), then
/// `Column` (one column, one lane) for what no vector covers.
#[derive(Clone, Copy)]
enum Panel {
    Wide,
    Vector,
    Column,
}

/// (first column, kind) of each panel over n columns, for vectors of `width` lanes.
#[inline(always)]
fn panels(n: usize, width: usize, vectors: usize) -> impl Iterator<Item = (usize, Panel)> {
    let wide_end = n - n % (width * vectors);
    let vector_end = n - n % width;
    let wide = (0..wide_end)
        .step_by(width * vectors)
        .map(|j| (j, Panel::Wide));
    let vector = (wide_end..vector_end)
        .step_by(width)
        .map(|j| (j, Panel::Vector));
    wide.chain(vector)
        .chain((vector_end..n).map(|j| (j, Panel::Column)))
}

/// Every forward tile of rows s0..s0 + R.
#[inline(always)]
unsafe fn forward_rows<L: Lanes, const R: usize, const V: usize>(p: &Operands, s0: usize) {
    for (j0, panel) in panels(p.n, L::WIDTH, V) {
        match panel {
            Panel::Wide => forward_tile::<L, R, V>(p, s0, j0),
            Panel::Vector => forward_tile::<L, R, 1>(p, s0, j0),
            Panel::Column => forward_tile::<f64, R, 1>(p, s0, j0),
        }
    }
}

/// Every gradient tile of rows i0..i0 + R of c, over one block of samples.
#[inline(always)]
unsafe fn gradient_rows<L: Lanes, const R: usize, const V: usize>(
    p: &Operands,
    i0: usize,
    samples: usize,
) {
    for (j0, panel) in panels(p.n, L::WIDTH, V) {
        match panel {
            Panel::Wide => gradient_tile::<L, R, V>(p, i0, j0, samples),
            Panel::Vector => gradient_tile::<L, R, 1>(p, i0, j0, samples),
            Panel::Column => gradient_tile::<f64, R, 1>(p, i0, j0, samples),
        }
    }
}

/// y[s0 + r, j0 + v·W + lane] = start + Σ_i x[s0 + r, i]·w[i, j0 + v·W + lane], i in order,
/// the R × V accumulators kept in registers across the whole i loop.
#[inline(always)]
unsafe fn forward_tile<L: Lanes, const R: usize, const V: usize>(
    p: &Operands,
    s0: usize,
    j0: usize,
) {
    let (x, w, y, k, n) = (p.a, p.b, p.out, p.k, p.n);
    let mut acc = [[L::splat(0.0); V]; R];
    for (r, acc_r) in acc.iter_mut().enumerate() {
        for (v, acc_rv) in acc_r.iter_mut().enumerate() {
            let j = j0 + v * L::WIDTH;
            *acc_rv = match p.start {
                TileStart::Output => L::load(y.add((s0 + r) * n + j)),
                TileStart::Row(b) => L::load(b.add(j)),
                TileStart::Zero => L::splat(0.0),
            };
        }
    }
    for i in 0..k {
        let w_i = w.add(i * n + j0);
        let mut w_iv = [L::splat(0.0); V];
        for (v, w_v) in w_iv.iter_mut().enumerate() {
            *w_v = L::load(w_i.add(v * L::WIDTH));
        }
        for (r, acc_r) in acc.iter_mut().enumerate() {
            let x_ri = L::splat(*x.add((s0 + r) * k + i));
            for (acc_rv, &w_v) in acc_r.iter_mut().zip(&w_iv) {
                *acc_rv = acc_rv.add(x_ri.mul(w_v));
            }
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        for (v, acc_rv) in acc_r.iter().enumerate() {
            acc_rv.store(y.add((s0 + r) * n + j0 + v * L::WIDTH));
        }
    }
}

/// c[i0 + r, j0 + v·W + lane] += Σ_s a[s, i0 + r]·b[s, j0 + v·W + lane] over the block's
/// samples in order, the R × V accumulators kept in registers across the sample loop.
#[inline(always)]
unsafe fn gradient_tile<L: Lanes, const R: usize, const V: usize>(
    p: &Operands,
    i0: usize,
    j0: usize,
    samples: usize,
) {
    let (a, b, c, k, n) = (p.a, p.b, p.out, p.k, p.n);
    let mut acc = [[L::splat(0.0); V]; R];
    for (r, acc_r) in acc.iter_mut().enumerate() {
        for (v, acc_rv) in acc_r.iter_mut().enumerate() {
            *acc_rv = L::load(c.add((i0 + r) * n + j0 + v * L::WIDTH));
        }
    }
    for s in 0..samples {
        let b_s = b.add(s * n + j0);
        let mut b_sv = [L::splat(0.0); V];
        for (v, b_v) in b_sv.iter_mut().enumerate() {
            *b_v = L::load(b_s.add(v * L::WIDTH));
        }
        for (r, acc_r) in acc.iter_mut().enumerate() {
            let a_sr = L::splat(*a.add(s * k + i0 + r));
            for (acc_rv, &b_v) in acc_r.iter_mut().zip(&b_sv) {
                *acc_rv = acc_rv.add(a_sr.mul(b_v));
            }
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        for (v, acc_rv) in acc_r.iter().enumerate() {
            acc_rv.store(c.add((i0 + r) * n + j0 + v * L::WIDTH));
        }
    }
}
