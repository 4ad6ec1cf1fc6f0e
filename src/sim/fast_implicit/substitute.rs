//! The forward and back substitutions with the simplicial factor `L` (compressed columns,
//! diagonal first), three right-hand sides at once as `V4` rows.
//!
//! The forward pass is column by column (`w_r −= L_rj·w_j`, rows distinct within a column); the
//! back pass is a dot product per column, summed in four partial sums (entry `q` of the column
//! into sum `q mod 4`, the remainder into the first) so that the subtractions do not wait on one
//! another. On x86-64 with AVX2 the same loops are compiled with VEX encoding, which broadcasts a
//! factor value from memory instead of by a shuffle (an AVX-512 version, four rows a vector,
//! was no faster: its inserts and permutes compete for one port). No FMA, so every CPU gives
//! the same bits.

use super::V4;
use crate::sim::simd::Isa;
use crate::sim::Real;

/// The factor's columns: `cp` column starts, `ri` row indices, `lv` values.
#[derive(Clone, Copy)]
pub(super) struct Columns<'a> {
    pub cp: &'a [u32],
    pub ri: &'a [u32],
    pub lv: &'a [Real],
}

/// `L Lᵀ x = w` in place.
///
/// # Safety
/// `cp` has `w.len() + 1` non-decreasing entries within `ri` and `lv`, every column starts with
/// its diagonal, and every row index is below `w.len()` and distinct within its column.
pub(super) unsafe fn solve(isa: Isa, l: Columns<'_>, w: &mut [V4]) {
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Scalar {
        // SAFETY: AVX2 was detected (AVX-512 CPUs have it); the caller vouches for the structure.
        return unsafe { avx2(l, w) };
    }
    let _ = isa;
    // SAFETY: the caller vouches for the structure.
    unsafe { scalar(l, w) }
}

/// The loops compiled for AVX2: the same operations (no FMA), but a factor value is broadcast
/// straight from memory instead of by a shuffle.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2(l: Columns<'_>, w: &mut [V4]) {
    // SAFETY: the caller vouches for the structure.
    unsafe { scalar(l, w) }
}

/// The reference loops.
#[inline(always)]
unsafe fn scalar(l: Columns<'_>, w: &mut [V4]) {
    let Columns { cp, ri, lv } = l;
    let n = w.len();
    for j in 0..n {
        let (s, e) = (cp[j] as usize, cp[j + 1] as usize);
        let wj = w[j].scale(1.0 / lv[s]);
        w[j] = wj;
        for (&r, &l) in ri[s + 1..e].iter().zip(&lv[s + 1..e]) {
            // SAFETY: the caller vouches for the rows.
            unsafe { w.get_unchecked_mut(r as usize) }.sub_scaled(l, wj);
        }
    }
    for j in (0..n).rev() {
        let (s, e) = (cp[j] as usize, cp[j + 1] as usize);
        let (rows, vals) = (&ri[s + 1..e], &lv[s + 1..e]);
        let mut acc = [w[j], V4::default(), V4::default(), V4::default()];
        let (rq, vq) = (rows.chunks_exact(4), vals.chunks_exact(4));
        let tail = rq.remainder().iter().zip(vq.remainder());
        for (r4, l4) in rq.zip(vq) {
            for u in 0..4 {
                // SAFETY: the caller vouches for the rows.
                acc[u].sub_scaled(l4[u], *unsafe { w.get_unchecked(r4[u] as usize) });
            }
        }
        for (&r, &l) in tail {
            // SAFETY: as above.
            acc[0].sub_scaled(l, *unsafe { w.get_unchecked(r as usize) });
        }
        let sum = acc[0].plus(acc[1]).plus(acc[2].plus(acc[3]));
        w[j] = sum.scale(1.0 / lv[s]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small lower-triangular factor with columns of every length mod 4.
    fn factor(n: usize) -> (Vec<u32>, Vec<u32>, Vec<Real>) {
        let (mut cp, mut ri, mut lv) = (vec![0u32], vec![], vec![]);
        for j in 0..n {
            ri.push(j as u32);
            lv.push(2.0 + (j as Real * 0.37).sin());
            for r in (j + 1..n).filter(|r| (r * 5 + j * 3) % 7 < 3) {
                ri.push(r as u32);
                lv.push(0.3 * ((r * j) as Real * 0.11).cos());
            }
            cp.push(ri.len() as u32);
        }
        (cp, ri, lv)
    }

    /// The detected path gives the plain build's bits, and the loops solve `L Lᵀ x = b`.
    #[test]
    fn the_vector_path_gives_the_scalar_bits_and_solves() {
        let n = 41;
        let (cp, ri, lv) = factor(n);
        let l = Columns {
            cp: &cp,
            ri: &ri,
            lv: &lv,
        };
        let b: Vec<V4> = (0..n)
            .map(|i| V4([(i as Real).sin(), 1.0, (0.3 * i as Real).cos(), 0.0]))
            .collect();
        let (mut x1, mut x2) = (b.clone(), b.clone());
        // SAFETY: `factor` builds a valid structure.
        unsafe {
            scalar(l, &mut x1);
            solve(Isa::detect(), l, &mut x2);
        }
        let bits = |x: &[V4]| {
            x.iter()
                .flat_map(|v| v.0.map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&x1), bits(&x2));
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
