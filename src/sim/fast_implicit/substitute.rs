//! The forward and back substitutions with the simplicial factor `L` (compressed columns,
//! diagonal first), three right-hand sides at once as `V4` rows, a supernode at a time.
//!
//! A fundamental supernode is a run of columns `s..e` whose patterns nest: column `c` has the
//! rows `c, c + 1, …, e − 1` and then the rows `R` below the run, the same for every column
//! (85 % of the entries at 96×40 are in runs of 4 columns or more). Its rows are copied into a
//! contiguous buffer (`s..e`, then `R`), so that each column's entries meet contiguous values:
//! the forward pass is an axpy per column (`w_r −= L_rc·w_c`), the back pass a dot product per
//! column, summed in four partial sums (entry `q` of the column into sum `q mod 4`, the
//! remainder into the first) so that the subtractions do not wait on one another. A row index
//! is read once per supernode instead of once per entry, and the values `w_r` come from the
//! buffer instead of scattered rows. A run of one column (four runs in five on the skirts, with
//! 14 % of the entries at 48×20) skips the buffer and works on its rows in place: for a single
//! column, copying each row in and out costs more than the indexed access it saves (at 48×20
//! the substitutions' share of the frame fell from 41–43 % to 38 %; README, "Session 12
//! window"). Every row receives the same operations in the same order as
//! column by column, so the bits are those of the plain column loop (tested). On x86-64 with
//! AVX2 the same loops are compiled with VEX encoding, which broadcasts a factor value from
//! memory instead of by a shuffle; with AVX-512 the buffered runs take four rows a vector
//! ([`Zmm`]). No FMA, so every CPU gives the same bits.

use super::V4;
use crate::sim::simd::Isa;
use crate::sim::Real;

/// The factor's columns: `cp` column starts, `ri` row indices, `lv` values, and `sn` the
/// supernodes' first columns (with `n` last).
#[derive(Clone, Copy)]
pub(super) struct Columns<'a> {
    pub cp: &'a [u32],
    pub ri: &'a [u32],
    pub lv: &'a [Real],
    pub sn: &'a [u32],
}

/// The fundamental supernodes of a factor whose columns start with their diagonal and have
/// distinct rows: the first column of each run (and `n` last). Columns `j` and `j + 1` are in
/// one run when column `j`'s rows are `j` followed by column `j + 1`'s.
pub(super) fn supernodes(cp: &[u32], ri: &[u32]) -> Vec<u32> {
    let n = cp.len().saturating_sub(1);
    let rows = |j: usize| &ri[cp[j] as usize..cp[j + 1] as usize];
    let mut sn = vec![0u32];
    for j in 1..n {
        if rows(j - 1).get(1..) != Some(rows(j)) {
            sn.push(j as u32);
        }
    }
    if n > 0 {
        sn.push(n as u32);
    }
    sn
}

/// `L Lᵀ x = w` in place; `buf` is scratch of at least `w.len()` rows.
///
/// # Safety
/// `cp` has `w.len() + 1` non-decreasing entries within `ri` and `lv`, every column starts with
/// its diagonal, every row index is below `w.len()` and distinct within its column, and `sn` is
/// [`supernodes`] of `cp` and `ri`.
pub(super) unsafe fn solve(isa: Isa, l: Columns<'_>, w: &mut [V4], buf: &mut [V4]) {
    assert!(buf.len() >= w.len());
    #[cfg(all(target_arch = "x86_64", cloth_avx512))]
    if isa == Isa::Avx512 {
        // SAFETY: AVX-512F was detected; the caller vouches for the structure.
        return unsafe { avx512(l, w, buf) };
    }
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Scalar {
        // SAFETY: AVX2 was detected (AVX-512 CPUs have it); the caller vouches for the structure.
        return unsafe { avx2(l, w, buf) };
    }
    let _ = isa;
    // SAFETY: the caller vouches for the structure.
    unsafe { scalar(l, w, buf) }
}

/// The plain loops.
unsafe fn scalar(l: Columns<'_>, w: &mut [V4], buf: &mut [V4]) {
    // SAFETY: the caller vouches for the structure.
    unsafe { by_runs::<Plain>(l, w, buf) }
}

/// The loops compiled for AVX2: the same operations (no FMA), but a factor value is broadcast
/// straight from memory instead of by a shuffle.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2(l: Columns<'_>, w: &mut [V4], buf: &mut [V4]) {
    // SAFETY: the caller vouches for the structure.
    unsafe { by_runs::<Sse>(l, w, buf) }
}

/// The loops with four rows a 512-bit vector ([`Zmm`]): the same operations per lane.
#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[target_feature(enable = "avx512f")]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
unsafe fn avx512(l: Columns<'_>, w: &mut [V4], buf: &mut [V4]) {
    // SAFETY: the caller vouches for the structure.
    unsafe { by_runs::<Zmm>(l, w, buf) }
}

/// The row operations of the passes. With contiguous rows the compiler would vectorize the
/// plain loops across rows (two rows a 256-bit vector, with a shuffle per lane), which ran
/// 30 % slower than a row a 128-bit vector; the x86-64 version says so explicitly.
trait Rows {
    /// `xs[k] −= vals[k]·wc`.
    fn axpy(xs: &mut [V4], vals: &[Real], wc: V4);
    /// `xs[k] −= vals[a][k]·wc[a]` for `a = 0, 1, 2, 3` in turn.
    fn axpy4(xs: &mut [V4], vals: [&[Real]; 4], wc: [V4; 4]);
    /// `w − Σ_q vals[q]·xs[q]` in four partial sums (entry `q` into sum `q mod 4`, the
    /// remainder into the first).
    fn dot_back(w: V4, xs: &[V4], vals: &[Real]) -> V4;
}

/// Plain Rust.
struct Plain;

impl Rows for Plain {
    #[inline(always)]
    fn axpy(xs: &mut [V4], vals: &[Real], wc: V4) {
        for (x, &v) in xs.iter_mut().zip(vals) {
            x.sub_scaled(v, wc);
        }
    }

    #[inline(always)]
    fn axpy4(xs: &mut [V4], vals: [&[Real]; 4], wc: [V4; 4]) {
        for (k, x) in xs.iter_mut().enumerate() {
            for a in 0..4 {
                x.sub_scaled(vals[a][k], wc[a]);
            }
        }
    }

    #[inline(always)]
    fn dot_back(w: V4, xs: &[V4], vals: &[Real]) -> V4 {
        dot_back(w, xs, vals)
    }
}

/// A row a 128-bit vector (the same multiply and subtract per lane as [`Plain`]).
#[cfg(target_arch = "x86_64")]
struct Sse;

#[cfg(target_arch = "x86_64")]
impl Rows for Sse {
    #[inline(always)]
    fn axpy(xs: &mut [V4], vals: &[Real], wc: V4) {
        use std::arch::x86_64::*;
        let n = xs.len().min(vals.len());
        // SAFETY: SSE is part of x86-64; every index is below n, within both slices.
        unsafe {
            let c = _mm_loadu_ps(wc.0.as_ptr());
            let (xp, vp) = (xs.as_mut_ptr().cast::<f32>(), vals.as_ptr());
            for k in 0..n {
                let x = _mm_loadu_ps(xp.add(4 * k));
                let v = _mm_set1_ps(*vp.add(k));
                _mm_storeu_ps(xp.add(4 * k), _mm_sub_ps(x, _mm_mul_ps(v, c)));
            }
        }
    }

    #[inline(always)]
    fn axpy4(xs: &mut [V4], vals: [&[Real]; 4], wc: [V4; 4]) {
        use std::arch::x86_64::*;
        let n = vals.iter().fold(xs.len(), |n, v| n.min(v.len()));
        // SAFETY: SSE is part of x86-64; every index is below n, within every slice.
        unsafe {
            let c = wc.map(|w| _mm_loadu_ps(w.0.as_ptr()));
            let v = vals.map(|v| v.as_ptr());
            let xp = xs.as_mut_ptr().cast::<f32>();
            for k in 0..n {
                let mut x = _mm_loadu_ps(xp.add(4 * k));
                for a in 0..4 {
                    x = _mm_sub_ps(x, _mm_mul_ps(_mm_set1_ps(*v[a].add(k)), c[a]));
                }
                _mm_storeu_ps(xp.add(4 * k), x);
            }
        }
    }

    #[inline(always)]
    fn dot_back(w: V4, xs: &[V4], vals: &[Real]) -> V4 {
        use std::arch::x86_64::*;
        let n = xs.len().min(vals.len());
        let full = n / 4 * 4;
        // SAFETY: SSE is part of x86-64; every index is below n, within both slices.
        unsafe {
            let (xp, vp) = (xs.as_ptr().cast::<f32>(), vals.as_ptr());
            let term = |k: usize| _mm_mul_ps(_mm_set1_ps(*vp.add(k)), _mm_loadu_ps(xp.add(4 * k)));
            let mut acc = [
                _mm_loadu_ps(w.0.as_ptr()),
                _mm_setzero_ps(),
                _mm_setzero_ps(),
                _mm_setzero_ps(),
            ];
            let mut k = 0;
            while k < full {
                for (u, a) in acc.iter_mut().enumerate() {
                    *a = _mm_sub_ps(*a, term(k + u));
                }
                k += 4;
            }
            while k < n {
                acc[0] = _mm_sub_ps(acc[0], term(k));
                k += 1;
            }
            let sum = _mm_add_ps(_mm_add_ps(acc[0], acc[1]), _mm_add_ps(acc[2], acc[3]));
            let mut out = V4::default();
            _mm_storeu_ps(out.0.as_mut_ptr(), sum);
            out
        }
    }
}

/// Four contiguous rows a 512-bit vector: four factor values are loaded at once and each is
/// spread over its row's four lanes by one permute (instead of a broadcast per row), so a
/// vector of four entries costs a load, a permute, a multiply and a subtract. Each lane gets
/// the multiply and subtract it gets in [`Sse`] and [`Plain`], in the same order, so the bits
/// are theirs; the back pass's four partial sums are the vector's four 128-bit lanes.
#[cfg(all(target_arch = "x86_64", cloth_avx512))]
struct Zmm;

#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
impl Zmm {
    /// Four values from `v`, each repeated over one row's lanes.
    ///
    /// # Safety
    /// AVX-512F; `v..v + 4` is readable.
    #[inline(always)]
    unsafe fn spread(v: *const Real) -> std::arch::x86_64::__m512 {
        use std::arch::x86_64::*;
        // SAFETY: as the caller vouches.
        unsafe {
            let idx = _mm512_set_epi32(3, 3, 3, 3, 2, 2, 2, 2, 1, 1, 1, 1, 0, 0, 0, 0);
            _mm512_permutexvar_ps(idx, _mm512_castps128_ps512(_mm_loadu_ps(v)))
        }
    }
}

#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
impl Rows for Zmm {
    #[inline(always)]
    fn axpy(xs: &mut [V4], vals: &[Real], wc: V4) {
        use std::arch::x86_64::*;
        let n = xs.len().min(vals.len());
        let full = n / 4 * 4;
        // SAFETY: only called from `avx512` (AVX-512F); every index is below n.
        unsafe {
            let c = _mm512_broadcast_f32x4(_mm_loadu_ps(wc.0.as_ptr()));
            let (xp, vp) = (xs.as_mut_ptr().cast::<f32>(), vals.as_ptr());
            let mut k = 0;
            while k < full {
                let x = _mm512_loadu_ps(xp.add(4 * k));
                let v = Self::spread(vp.add(k));
                _mm512_storeu_ps(xp.add(4 * k), _mm512_sub_ps(x, _mm512_mul_ps(v, c)));
                k += 4;
            }
        }
        Sse::axpy(&mut xs[full..n], &vals[full..n], wc);
    }

    #[inline(always)]
    fn axpy4(xs: &mut [V4], vals: [&[Real]; 4], wc: [V4; 4]) {
        use std::arch::x86_64::*;
        let n = vals.iter().fold(xs.len(), |n, v| n.min(v.len()));
        let full = n / 4 * 4;
        // SAFETY: only called from `avx512` (AVX-512F); every index is below n.
        unsafe {
            let c = wc.map(|w| _mm512_broadcast_f32x4(_mm_loadu_ps(w.0.as_ptr())));
            let v = vals.map(|v| v.as_ptr());
            let xp = xs.as_mut_ptr().cast::<f32>();
            let mut k = 0;
            while k < full {
                let mut x = _mm512_loadu_ps(xp.add(4 * k));
                for a in 0..4 {
                    x = _mm512_sub_ps(x, _mm512_mul_ps(Self::spread(v[a].add(k)), c[a]));
                }
                _mm512_storeu_ps(xp.add(4 * k), x);
                k += 4;
            }
        }
        Sse::axpy4(&mut xs[full..n], vals.map(|v| &v[full..n]), wc);
    }

    #[inline(always)]
    fn dot_back(w: V4, xs: &[V4], vals: &[Real]) -> V4 {
        use std::arch::x86_64::*;
        let n = xs.len().min(vals.len());
        let full = n / 4 * 4;
        // SAFETY: only called from `avx512` (AVX-512F); every index is below n.
        unsafe {
            let (xp, vp) = (xs.as_ptr().cast::<f32>(), vals.as_ptr());
            // Lanes 4u..4u + 4 hold partial sum u: entries q ≡ u (mod 4); w starts sum 0.
            let mut acc = _mm512_zextps128_ps512(_mm_loadu_ps(w.0.as_ptr()));
            let mut k = 0;
            while k < full {
                let t = _mm512_mul_ps(Self::spread(vp.add(k)), _mm512_loadu_ps(xp.add(4 * k)));
                acc = _mm512_sub_ps(acc, t);
                k += 4;
            }
            let mut a0 = _mm512_castps512_ps128(acc);
            while k < n {
                a0 = _mm_sub_ps(
                    a0,
                    _mm_mul_ps(_mm_set1_ps(*vp.add(k)), _mm_loadu_ps(xp.add(4 * k))),
                );
                k += 1;
            }
            let (a1, a2, a3) = (
                _mm512_extractf32x4_ps::<1>(acc),
                _mm512_extractf32x4_ps::<2>(acc),
                _mm512_extractf32x4_ps::<3>(acc),
            );
            let sum = _mm_add_ps(_mm_add_ps(a0, a1), _mm_add_ps(a2, a3));
            let mut out = V4::default();
            _mm_storeu_ps(out.0.as_mut_ptr(), sum);
            out
        }
    }
}

/// One supernode: its columns `s..e` and the rows `R` below them.
struct Run<'a> {
    s: usize,
    e: usize,
    tail: &'a [u32],
}

impl<'a> Run<'a> {
    #[inline(always)]
    fn of(l: &Columns<'a>, t: usize) -> Self {
        let (s, e) = (l.sn[t] as usize, l.sn[t + 1] as usize);
        let last = e - 1;
        Run {
            s,
            e,
            tail: &l.ri[l.cp[last] as usize + 1..l.cp[last + 1] as usize],
        }
    }

    /// The run's rows into `buf`: its own, then `R`.
    #[inline(always)]
    unsafe fn gather(&self, w: &[V4], buf: &mut [V4]) {
        let wd = self.e - self.s;
        buf[..wd].copy_from_slice(&w[self.s..self.e]);
        for (b, &r) in buf[wd..wd + self.tail.len()].iter_mut().zip(self.tail) {
            // SAFETY: the caller vouches for the rows.
            *b = *unsafe { w.get_unchecked(r as usize) };
        }
    }
}

/// Both passes, a supernode at a time.
#[inline(always)]
unsafe fn by_runs<K: Rows>(l: Columns<'_>, w: &mut [V4], buf: &mut [V4]) {
    let Columns { cp, lv, sn, .. } = l;
    let runs = sn.len().saturating_sub(1);
    for t in 0..runs {
        let run = Run::of(&l, t);
        let wd = run.e - run.s;
        if wd == 1 {
            // SAFETY: the caller vouches for the rows.
            unsafe { lone_forward(&run, cp, lv, w) };
            continue;
        }
        // SAFETY: the caller vouches for the rows.
        unsafe { run.gather(w, buf) };
        let end = wd + run.tail.len();
        let mut i0 = 0;
        while i0 < wd {
            // Four columns at a time: their own rows first, then the rows below them each
            // loaded once for the four (every row still gets the columns in order).
            let g = (wd - i0).min(4);
            let mut wcs = [V4::default(); 4];
            let mut col = [0usize; 4];
            for a in 0..g {
                let i = i0 + a;
                let p = cp[run.s + i] as usize;
                let wc = buf[i].scale(1.0 / lv[p]);
                buf[i] = wc;
                wcs[a] = wc;
                // Column i's entry for buffer row m is at p + (m − i).
                for m in i + 1..i0 + g {
                    buf[m].sub_scaled(lv[p + m - i], wc);
                }
                col[a] = p + (i0 + g - i);
            }
            let rows = &mut buf[i0 + g..end];
            if g == 4 {
                let v = col.map(|c| &lv[c..c + rows.len()]);
                K::axpy4(rows, v, wcs);
            } else {
                for a in 0..g {
                    K::axpy(rows, &lv[col[a]..col[a] + rows.len()], wcs[a]);
                }
            }
            i0 += g;
        }
        w[run.s..run.e].copy_from_slice(&buf[..wd]);
        for (b, &r) in buf[wd..wd + run.tail.len()].iter().zip(run.tail) {
            // SAFETY: as above.
            *unsafe { w.get_unchecked_mut(r as usize) } = *b;
        }
    }
    for t in (0..runs).rev() {
        let run = Run::of(&l, t);
        let wd = run.e - run.s;
        if wd == 1 {
            // SAFETY: as above.
            unsafe { lone_back(&run, cp, lv, w) };
            continue;
        }
        // SAFETY: as above.
        unsafe { run.gather(w, buf) };
        for i in (0..wd).rev() {
            let (p, q) = (cp[run.s + i] as usize, cp[run.s + i + 1] as usize);
            buf[i] = K::dot_back(buf[i], &buf[i + 1..i + q - p], &lv[p + 1..q]).scale(1.0 / lv[p]);
        }
        w[run.s..run.e].copy_from_slice(&buf[..wd]);
    }
}

/// A run of one column, forward: its rows straight in `w` (a buffer would copy every row in
/// and out for one use). The operations and their order are the buffered pass's.
#[inline(always)]
unsafe fn lone_forward(run: &Run<'_>, cp: &[u32], lv: &[Real], w: &mut [V4]) {
    let p = cp[run.s] as usize;
    let wc = w[run.s].scale(1.0 / lv[p]);
    w[run.s] = wc;
    for (&r, &v) in run.tail.iter().zip(&lv[p + 1..]) {
        // SAFETY: the caller vouches for the rows.
        unsafe { w.get_unchecked_mut(r as usize) }.sub_scaled(v, wc);
    }
}

/// A run of one column, back: [`dot_back`]'s sums over its rows read in place.
#[inline(always)]
unsafe fn lone_back(run: &Run<'_>, cp: &[u32], lv: &[Real], w: &mut [V4]) {
    let p = cp[run.s] as usize;
    let vals = &lv[p + 1..p + 1 + run.tail.len()];
    // SAFETY: the caller vouches for the rows.
    let row = |q: usize| *unsafe { w.get_unchecked(*run.tail.get_unchecked(q) as usize) };
    w[run.s] = dot_back_by(w[run.s], vals, row).scale(1.0 / lv[p]);
}

/// `w − Σ_q v_q·x_q` in four partial sums (entry `q` into sum `q mod 4`, the remainder into
/// the first).
#[inline(always)]
fn dot_back(w: V4, xs: &[V4], vals: &[Real]) -> V4 {
    let vals = &vals[..vals.len().min(xs.len())];
    dot_back_by(w, vals, |q| xs[q])
}

/// [`dot_back`] with row `q` of the column given by `row(q)`, for `q` below `vals.len()`.
#[inline(always)]
fn dot_back_by(w: V4, vals: &[Real], row: impl Fn(usize) -> V4) -> V4 {
    let mut acc = [w, V4::default(), V4::default(), V4::default()];
    let done = vals.len() / 4 * 4;
    for (c, v4) in vals.chunks_exact(4).enumerate() {
        for u in 0..4 {
            acc[u].sub_scaled(v4[u], row(4 * c + u));
        }
    }
    for (q, &v) in vals[done..].iter().enumerate() {
        acc[0].sub_scaled(v, row(done + q));
    }
    acc[0].plus(acc[1]).plus(acc[2].plus(acc[3]))
}

/// The plain column loops (the substitutions before supernodes), to test against.
#[cfg(test)]
pub(super) fn column_reference(cp: &[u32], ri: &[u32], lv: &[Real], w: &mut [V4]) {
    let n = w.len();
    for j in 0..n {
        let (s, e) = (cp[j] as usize, cp[j + 1] as usize);
        let wj = w[j].scale(1.0 / lv[s]);
        w[j] = wj;
        for (&r, &l) in ri[s + 1..e].iter().zip(&lv[s + 1..e]) {
            w[r as usize].sub_scaled(l, wj);
        }
    }
    for j in (0..n).rev() {
        let (s, e) = (cp[j] as usize, cp[j + 1] as usize);
        let xs: Vec<V4> = ri[s + 1..e].iter().map(|&r| w[r as usize]).collect();
        w[j] = dot_back(w[j], &xs, &lv[s + 1..e]).scale(1.0 / lv[s]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lower-triangular factor with columns of every length mod 4: random patterns (runs of
    /// one column) from `0..n / 2`, then a dense block (one run) below.
    fn factor(n: usize) -> (Vec<u32>, Vec<u32>, Vec<Real>) {
        let (mut cp, mut ri, mut lv) = (vec![0u32], vec![], vec![]);
        for j in 0..n {
            ri.push(j as u32);
            lv.push(2.0 + (j as Real * 0.37).sin());
            let below = |r: usize| {
                if j < n / 2 {
                    (r * 5 + j * 3) % 7 < 3
                } else {
                    true
                }
            };
            for r in (j + 1..n).filter(|&r| below(r)) {
                ri.push(r as u32);
                lv.push(0.3 * ((r * j) as Real * 0.11).cos());
            }
            cp.push(ri.len() as u32);
        }
        (cp, ri, lv)
    }

    fn bits(x: &[V4]) -> Vec<u32> {
        x.iter()
            .flat_map(|v| v.0.map(f32::to_bits))
            .collect::<Vec<_>>()
    }

    #[test]
    fn supernodes_are_the_runs_of_nested_columns() {
        let (cp, ri, _) = factor(41);
        let sn = supernodes(&cp, &ri);
        assert_eq!(sn.last(), Some(&41));
        // Both kinds of run are there: lone columns (solved in place) and wider (buffered).
        assert!(sn.windows(2).any(|w| w[1] - w[0] == 1), "{sn:?}");
        assert!(sn.windows(2).any(|w| w[1] - w[0] >= 4), "{sn:?}");
        assert!(sn.windows(2).all(|w| w[0] < w[1]));
        // The dense lower half is one run; its first column may join the run before it.
        assert!(sn[..sn.len() - 1].iter().all(|&s| s <= 21), "{sn:?}");
        // Every run nests: each column is its diagonal followed by the next column's rows.
        for w in sn.windows(2) {
            for j in w[0] as usize + 1..w[1] as usize {
                let rows = |j: usize| &ri[cp[j] as usize..cp[j + 1] as usize];
                assert_eq!(&rows(j - 1)[1..], rows(j));
            }
        }
    }

    /// The detected path and the scalar one give the column loops' bits, and solve `L Lᵀ x = b`.
    #[test]
    fn supernodes_give_the_column_loops_bits_and_solve() {
        let n = 41;
        let (cp, ri, lv) = factor(n);
        let sn = supernodes(&cp, &ri);
        let l = Columns {
            cp: &cp,
            ri: &ri,
            lv: &lv,
            sn: &sn,
        };
        let b: Vec<V4> = (0..n)
            .map(|i| V4([(i as Real).sin(), 1.0, (0.3 * i as Real).cos(), 0.0]))
            .collect();
        let (mut x0, mut x1) = (b.clone(), b.clone());
        let mut buf = vec![V4::default(); n];
        column_reference(&cp, &ri, &lv, &mut x0);
        // SAFETY: `factor` builds a valid structure and `sn` is its supernodes.
        unsafe { scalar(l, &mut x1, &mut buf) };
        assert_eq!(bits(&x0), bits(&x1));
        for isa in crate::sim::simd::isas() {
            let mut x2 = b.clone();
            // SAFETY: as above.
            unsafe { solve(isa, l, &mut x2, &mut buf) };
            assert_eq!(bits(&x0), bits(&x2), "{isa:?}");
        }
        // Residual of L (Lᵀ x) against b, in f64.
        let mut y = vec![[0.0f64; 3]; n];
        for j in 0..n {
            for q in cp[j] as usize..cp[j + 1] as usize {
                let r = ri[q] as usize;
                for a in 0..3 {
                    y[j][a] += lv[q] as f64 * x1[r].0[a] as f64;
                }
            }
        }
        let mut lly = vec![[0.0f64; 3]; n];
        for j in 0..n {
            for q in cp[j] as usize..cp[j + 1] as usize {
                let r = ri[q] as usize;
                for a in 0..3 {
                    lly[r][a] += lv[q] as f64 * y[j][a];
                }
            }
        }
        for i in 0..n {
            for a in 0..3 {
                let d = (lly[i][a] - b[i].0[a] as f64).abs();
                assert!(d < 1e-5, "row {i} axis {a}: residual {d}");
            }
        }
    }
}
