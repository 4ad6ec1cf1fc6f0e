//! The local step's spring pulls in vectors.
//!
//! Each stencil family (springs `p → p + offset`) is swept in particle order: the pull
//! `w·(x_p − x_{p+o})`, `w = h²kL/|x_p − x_{p+o}|`, of every spring into scratch (16 or 8 lanes
//! a vector), then added to end `p` and subtracted from end `p + o` by two element-wise passes.
//! A particle's sum therefore runs in the same order on every instruction set, and so gives
//! the same bits on every CPU.

use crate::sim::simd::Vector;
use crate::sim::Real;

/// One stencil family in the solver's spring order.
#[derive(Clone, Copy, Debug)]
pub(super) struct LocalFamily {
    /// Index distance between the ends.
    pub offset: usize,
    /// Its springs' `h² k L` at `kr[start..start + len]` (0 where the family has no spring).
    pub start: usize,
    /// Springs `0..len` (particle `p` to `p + offset`).
    pub len: usize,
}

crate::sim::simd::simd_dispatch! {
    /// `pull[a][p] = w_p (x_p − x_{p+o})_a` for the springs `0..kr.len()` of one family (0 for
    /// a missing or degenerate spring).
    pub(super) fn family_pull(
        x: [&[Real]; 3],
        kr: &[Real],
        offset: usize,
        pull: [&mut [Real]; 3],
    ) -> () => family_pull_with
}

#[inline(always)]
fn family_pull_with<V: Vector>(x: [&[Real]; 3], kr: &[Real], o: usize, pull: [&mut [Real]; 3]) {
    let n = kr.len();
    assert!(x.iter().all(|a| a.len() >= n + o) && pull.iter().all(|a| a.len() >= n));
    let [px, py, pz] = pull;
    let out = [px.as_mut_ptr(), py.as_mut_ptr(), pz.as_mut_ptr()];
    let tiny = V::splat(1e-24);
    let mut p = 0;
    while p + V::LANES <= n {
        // SAFETY: p + o + LANES ≤ n + o ≤ every position array's length, p + LANES ≤ n ≤ the
        // pulls' and kr's (asserted).
        unsafe {
            let ld = |a: &[Real], i: usize| V::load(a.as_ptr().add(i));
            let d = x.map(|a| ld(a, p) - ld(a, p + o));
            let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let ok = tiny.lt(len2);
            // A degenerate spring's lanes divide by 1 and are then zeroed.
            let w = V::select(
                ok,
                ld(kr, p) / V::select(ok, len2, V::splat(1.0)).sqrt(),
                V::splat(0.0),
            );
            for a in 0..3 {
                (w * d[a]).store(out[a].add(p));
            }
        }
        p += V::LANES;
    }
    for p in p..n {
        let d = x.map(|a| a[p] - a[p + o]);
        let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let w = if 1e-24 < len2 {
            kr[p] / len2.sqrt()
        } else {
            0.0
        };
        for a in 0..3 {
            // SAFETY: p < n ≤ the pulls' length (asserted).
            unsafe { *out[a].add(p) = w * d[a] };
        }
    }
}

/// `acc[p] += pull[p]`, then `acc[p + o] −= pull[p]`, for `p` in `0..len`.
#[inline(always)]
pub(super) fn spread(acc: &mut [Real], pull: &[Real], offset: usize, len: usize) {
    for (a, &f) in acc[..len].iter_mut().zip(&pull[..len]) {
        *a += f;
    }
    for (a, &f) in acc[offset..offset + len].iter_mut().zip(&pull[..len]) {
        *a -= f;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::simd::Isa;

    /// The detected path gives the one-lane loop's bits (with a remainder and a degenerate
    /// spring), and the pull is `w·d` as the spring list computes it.
    #[test]
    fn pulls_are_the_same_on_every_instruction_set() {
        let (n, o) = (37, 3);
        let x: [Vec<Real>; 3] = [0.0f32, 1.0, 2.0].map(|s| {
            (0..n + o)
                .map(|i| (i as Real * 0.31 + s).sin() * 0.1)
                .collect()
        });
        let mut x = x;
        // Spring 5 has both ends at the same place.
        for a in 0..3 {
            x[a][5 + o] = x[a][5];
        }
        let kr: Vec<Real> = (0..n)
            .map(|p| {
                if p % 11 == 4 {
                    0.0
                } else {
                    0.01 + p as Real * 1e-3
                }
            })
            .collect();
        let run = |isa: Isa| {
            let mut pull = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let [a, b, c] = &mut pull;
            family_pull(isa, [&x[0], &x[1], &x[2]], &kr, o, [a, b, c]);
            pull
        };
        let (got, one) = (run(Isa::detect()), run(Isa::Scalar));
        assert_eq!(
            got.iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            one.iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        );
        for p in 0..n {
            let d: Vec<Real> = (0..3).map(|a| x[a][p] - x[a][p + o]).collect();
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for a in 0..3 {
                let want = if p == 5 { 0.0 } else { kr[p] / l * d[a] };
                assert!(
                    (got[a][p] - want).abs() <= 1e-6 * want.abs().max(1e-9),
                    "spring {p}"
                );
            }
        }
        let mut acc = vec![1.0; n + o];
        spread(&mut acc, &got[0], o, n);
        assert_eq!(acc[0], 1.0 + got[0][0]);
        assert_eq!(acc[n + o - 1], 1.0 - got[0][n - 1]);
    }
}
