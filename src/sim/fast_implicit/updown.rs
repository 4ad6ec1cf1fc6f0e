//! The inner loop of a rank-one update or downdate of the Cholesky factor: one column's
//! off-diagonal entries against the update vector, in f64.
//!
//! Within a column every row is distinct, so the entries are independent: the AVX-512 path
//! does eight at a time with a gather and a scatter of the update vector. It rounds exactly as
//! the scalar loop (the same f64 multiplies, subtractions and additions, no FMA, one rounding
//! to f32 per entry), so both give the same bits and the factor does not depend on the CPU.

use crate::sim::simd::Isa;
use crate::sim::Real;

/// Coefficients of one column's step of the Davis–Hager update (CSparse `cs_updown`).
#[derive(Clone, Copy, Debug)]
pub(super) struct ColumnStep {
    /// `w_j / L_jj`.
    pub alpha: f64,
    /// Scale of the old entry.
    pub delta: f64,
    /// Scale of the update vector's entry.
    pub gamma: f64,
    /// An update (the old workspace value enters the entry) or a downdate (the new one).
    pub up: bool,
}

/// `ws[r] −= α·l; l = δ·l + γ·(update ? old ws[r] : new ws[r])` for each row `r` of the column.
///
/// # Safety
/// Every row index is below `ws.len()` and the rows are distinct.
pub(super) unsafe fn update_column(
    isa: Isa,
    rows: &[u32],
    col: &mut [Real],
    ws: &mut [f64],
    k: ColumnStep,
) {
    debug_assert_eq!(rows.len(), col.len());
    #[cfg(all(target_arch = "x86_64", cloth_avx512))]
    if isa == Isa::Avx512 {
        // SAFETY: the CPU has AVX-512F (the Isa was detected); the caller vouches for the rows.
        let done = unsafe { avx512(rows, col, ws, k) };
        // SAFETY: as above, for the remainder.
        unsafe { scalar(&rows[done..], &mut col[done..], ws, k) };
        return;
    }
    let _ = isa;
    // SAFETY: the caller vouches for the rows.
    unsafe { scalar(rows, col, ws, k) }
}

/// The reference loop.
#[inline(always)]
unsafe fn scalar(rows: &[u32], col: &mut [Real], ws: &mut [f64], k: ColumnStep) {
    for (&r, lq) in rows.iter().zip(col.iter_mut()) {
        // SAFETY: the caller vouches for the rows.
        let t = unsafe { ws.get_unchecked_mut(r as usize) };
        let (w1, l) = (*t, *lq as f64);
        let w2 = w1 - k.alpha * l;
        *t = w2;
        let wu = if k.up { w1 } else { w2 };
        *lq = (k.delta * l + k.gamma * wu) as Real;
    }
}

/// Whole groups of eight entries; returns how many it did.
#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[target_feature(enable = "avx512f")]
#[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
unsafe fn avx512(rows: &[u32], col: &mut [Real], ws: &mut [f64], k: ColumnStep) -> usize {
    use std::arch::x86_64::*;
    let n = rows.len() / 8 * 8;
    let (alpha, delta, gamma) = (
        _mm512_set1_pd(k.alpha),
        _mm512_set1_pd(k.delta),
        _mm512_set1_pd(k.gamma),
    );
    let base = ws.as_mut_ptr();
    let mut q = 0;
    while q < n {
        // SAFETY: q + 8 ≤ rows.len() = col.len(); every row is inside `ws` (the caller).
        unsafe {
            let idx = _mm256_loadu_si256(rows.as_ptr().add(q) as *const __m256i);
            let l = _mm512_cvtps_pd(_mm256_loadu_ps(col.as_ptr().add(q)));
            let w1 = _mm512_i32gather_pd::<8>(idx, base);
            let w2 = _mm512_sub_pd(w1, _mm512_mul_pd(alpha, l));
            _mm512_i32scatter_pd::<8>(base, idx, w2);
            let wu = if k.up { w1 } else { w2 };
            let nl = _mm512_add_pd(_mm512_mul_pd(delta, l), _mm512_mul_pd(gamma, wu));
            _mm256_storeu_ps(col.as_mut_ptr().add(q), _mm512_cvtpd_ps(nl));
        }
        q += 8;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX-512 path gives the scalar loop's bits, for updates and downdates, with a
    /// remainder, and leaves the rows outside the column alone.
    #[test]
    fn the_vector_path_gives_the_scalar_bits() {
        let rows: Vec<u32> = (0..29u32).map(|i| (i * 7 + 3) % 61).collect();
        for up in [true, false] {
            let k = ColumnStep {
                alpha: 0.37,
                delta: 0.91,
                gamma: if up { 0.21 } else { -0.13 },
                up,
            };
            let col0: Vec<Real> = (0..29).map(|i| 1.0 / (i as Real + 1.5)).collect();
            let ws0: Vec<f64> = (0..61).map(|i| (i as f64 * 0.7).sin()).collect();
            let (mut c1, mut w1) = (col0.clone(), ws0.clone());
            let (mut c2, mut w2) = (col0.clone(), ws0.clone());
            // SAFETY: rows are distinct and below 61.
            unsafe {
                scalar(&rows, &mut c1, &mut w1, k);
                update_column(Isa::detect(), &rows, &mut c2, &mut w2, k);
            }
            assert_eq!(
                c1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                c2.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(
                w1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                w2.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_ne!(c1, col0, "the column changed");
            for (r, (a, b)) in w1.iter().zip(&ws0).enumerate() {
                assert_eq!(rows.contains(&(r as u32)), a != b, "row {r}");
            }
        }
    }
}
