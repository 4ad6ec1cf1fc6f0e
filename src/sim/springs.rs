//! Springs: the cloth's internal forces (tensile, shear, bending) as Hooke springs with a
//! dashpot along each spring.
//!
//! A grid garment's springs come in *families*: every spring of a family joins particle `p` to
//! `p + offset`, for `p` in `0..len`, so the force pass reads contiguous slices instead of
//! scattering over an index list. Springs that do not fit a family (the seam of a tube, where
//! column `C-1` joins column `0`) go to a plain index list. Missing springs of a family (at a
//! sheet's edge) have `k = c = 0`, which contributes exactly nothing.
//!
//! Force on `p` from spring (p, q): `f = (k' (L - L0) + c (Δv·d)) d`, with `d = (x_q - x_p)/L`,
//! `k' = k` in tension and `k' = k·compression` below the rest length (1 for Hooke springs).
//! A zero-length spring has no direction and contributes no force (guarded, never NaN).
//! This module holds the topology and constants; the one force kernel that evaluates them is
//! the simulation's sweep (`sim::forces`, the list regrouped into families there).
//!
//! Compression: real cloth buckles under the smallest compressive load (its Euler load is set by
//! the bending rigidity, orders below the tensile modulus), so a compressed cloth spring that
//! pushes back as hard as it pulls makes gathered fabric puff out instead of folding. Choi & Ko
//! 2002 ("Stable but responsive cloth", SIGGRAPH) model the post-buckling response: once
//! buckled, the compressive force is of the order of the bending resistance. A garment whose
//! springs rest compressed ([`Springs::buckles`], the gathered pāʻū) therefore gets, per family,
//! `compression = bend / own sheet stiffness` (at most 1): a compressed stretch or shear spring
//! resists as a bend spring of its length would, a bend spring is unchanged. Other garments keep
//! `compression = 1`, bit for bit the Hooke springs of the seed paper.

use crate::sim::simd::{Vector, MAX_LANES};
use crate::sim::Real;

/// Which cloth property a spring models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpringKind {
    /// Warp and weft neighbours (tensile).
    Stretch,
    /// Diagonal neighbours (shear).
    Shear,
    /// Two-apart neighbours along warp and weft (bending).
    Bend,
}

impl SpringKind {
    /// All kinds, in index order.
    pub const ALL: [SpringKind; 3] = [SpringKind::Stretch, SpringKind::Shear, SpringKind::Bend];

    /// Index into per-kind arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Springs `(p, p + offset)` for `p in 0..len()`.
#[derive(Clone, Debug)]
pub struct SpringFamily {
    /// Index distance between the two ends.
    pub offset: usize,
    /// What the family models (all its springs are of one kind).
    pub kind: Option<SpringKind>,
    /// Rest length, m.
    pub rest: Vec<Real>,
    /// Geometric factor `w / L0` that turns a sheet stiffness into a spring constant; 0 where
    /// the spring does not exist.
    pub factor: Vec<Real>,
    /// Spring constant, N/m (derived: sheet stiffness · factor).
    pub k: Vec<Real>,
    /// Dashpot coefficient, N·s/m (derived from the damping ratio).
    pub c: Vec<Real>,
    /// Factor on `k` below the rest length (1 = Hooke; derived in [`Springs::set_stiffness`]).
    pub compression: Real,
}

impl Default for SpringFamily {
    fn default() -> Self {
        SpringFamily {
            offset: 0,
            kind: None,
            rest: Vec::new(),
            factor: Vec::new(),
            k: Vec::new(),
            c: Vec::new(),
            compression: 1.0,
        }
    }
}

impl SpringFamily {
    /// Number of slots (existing springs plus masked edge slots).
    pub fn len(&self) -> usize {
        self.rest.len()
    }

    /// True when the family has no slots.
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }
}

/// Springs given by explicit end indices.
#[derive(Clone, Debug, Default)]
pub struct SpringList {
    /// First end.
    pub i: Vec<u32>,
    /// Second end.
    pub j: Vec<u32>,
    /// Kind of each spring.
    pub kind: Vec<SpringKind>,
    /// Rest length, m.
    pub rest: Vec<Real>,
    /// Geometric factor `w / L0`.
    pub factor: Vec<Real>,
    /// Spring constant, N/m.
    pub k: Vec<Real>,
    /// Dashpot coefficient, N·s/m.
    pub c: Vec<Real>,
    /// Factor on `k` below the rest length (see [`SpringFamily::compression`]).
    pub compression: Vec<Real>,
}

/// All springs of a garment.
#[derive(Clone, Debug, Default)]
pub struct Springs {
    /// Stencil families.
    pub families: Vec<SpringFamily>,
    /// Everything else.
    pub list: SpringList,
    /// The springs buckle under compression (a garment resting compressed: see the module
    /// docs); false keeps them Hooke both ways.
    pub buckles: bool,
}

/// Factor on a compressed spring's constant: bend over the spring's own sheet stiffness when
/// the garment buckles (at most 1), else 1.
pub fn compression_factor(buckles: bool, own: Real, bend: Real) -> Real {
    if buckles && own > 0.0 {
        (bend / own).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// `k` below the rest length (`stretch < 0`), `k` otherwise.
#[inline(always)]
fn effective_k(k: Real, stretch: Real, compression: Real) -> Real {
    if stretch < 0.0 {
        k * compression
    } else {
        k
    }
}

/// Shortest spring length treated as having a direction, m.
pub const MIN_SPRING_LENGTH: Real = 1e-9;

impl Springs {
    /// Number of springs that exist (k factor > 0).
    pub fn count(&self) -> usize {
        let fam: usize = self
            .families
            .iter()
            .map(|f| f.factor.iter().filter(|&&w| w > 0.0).count())
            .sum();
        fam + self.list.i.len()
    }

    /// Count of existing springs of one kind.
    pub fn count_kind(&self, kind: SpringKind) -> usize {
        let fam: usize = self
            .families
            .iter()
            .filter(|f| f.kind == Some(kind))
            .map(|f| f.factor.iter().filter(|&&w| w > 0.0).count())
            .sum();
        fam + self.list.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Set spring constants and dashpots from sheet stiffnesses (N/m, indexed by
    /// [`SpringKind::index`]), a damping ratio and the particle masses (0 for pinned).
    ///
    /// The dashpot of a spring is `c = 2 ζ √(k μ)` with `μ` the reduced mass of its two ends
    /// (the free end's mass when the other is pinned): the spring alone would then be damped
    /// at ratio ζ, whatever the resolution or material.
    pub fn set_stiffness(&mut self, sheet: [Real; 3], damping_ratio: Real, mass: &[Real]) {
        let reduced = |a: Real, b: Real| -> Real {
            match (a > 0.0, b > 0.0) {
                (true, true) => a * b / (a + b),
                (true, false) => a,
                (false, true) => b,
                (false, false) => 0.0,
            }
        };
        let bend = sheet[SpringKind::Bend.index()];
        for fam in &mut self.families {
            let s = fam.kind.map_or(0.0, |k| sheet[k.index()]);
            fam.compression = compression_factor(self.buckles, s, bend);
            for p in 0..fam.len() {
                let k = s * fam.factor[p];
                fam.k[p] = k;
                let mu = reduced(mass[p], mass[p + fam.offset]);
                fam.c[p] = 2.0 * damping_ratio * (k * mu).sqrt();
            }
        }
        let l = &mut self.list;
        l.compression.resize(l.i.len(), 1.0);
        for s in 0..l.i.len() {
            let own = sheet[l.kind[s].index()];
            l.compression[s] = compression_factor(self.buckles, own, bend);
            let k = own * l.factor[s];
            l.k[s] = k;
            let mu = reduced(mass[l.i[s] as usize], mass[l.j[s] as usize]);
            l.c[s] = 2.0 * damping_ratio * (k * mu).sqrt();
        }
    }

    /// Sum of spring constants and dashpots at each particle (for the stability bound).
    pub fn per_particle_sums(&self, k_sum: &mut [Real], c_sum: &mut [Real]) {
        k_sum.iter_mut().for_each(|v| *v = 0.0);
        c_sum.iter_mut().for_each(|v| *v = 0.0);
        for fam in &self.families {
            for p in 0..fam.len() {
                let q = p + fam.offset;
                k_sum[p] += fam.k[p];
                k_sum[q] += fam.k[p];
                c_sum[p] += fam.c[p];
                c_sum[q] += fam.c[p];
            }
        }
        let l = &self.list;
        for s in 0..l.i.len() {
            let (i, j) = (l.i[s] as usize, l.j[s] as usize);
            k_sum[i] += l.k[s];
            k_sum[j] += l.k[s];
            c_sum[i] += l.c[s];
            c_sum[j] += l.c[s];
        }
    }

    /// Elastic energy `Σ ½ k (L - L0)²`, J.
    pub fn energy(&self, x: &[Real], y: &[Real], z: &[Real]) -> f64 {
        let len = |i: usize, j: usize| -> Real {
            let (dx, dy, dz) = (x[j] - x[i], y[j] - y[i], z[j] - z[i]);
            (dx * dx + dy * dy + dz * dz).sqrt()
        };
        let isa = crate::sim::simd::Isa::detect();
        let mut e = 0.0f64;
        for fam in &self.families {
            e += family_energy(isa, fam, [x, y, z]);
        }
        let l = &self.list;
        for s in 0..l.i.len() {
            let d = len(l.i[s] as usize, l.j[s] as usize) - l.rest[s];
            let k = effective_k(l.k[s], d, list_compression(l, s)) as f64;
            e += 0.5 * k * (d as f64) * (d as f64);
        }
        e
    }
}

crate::sim::simd::simd_dispatch! {
    /// `Σ ½ k' (L − L0)²` over the springs of `fam` at positions `x` (in spring order, in f64).
    fn family_energy(fam: &SpringFamily, x: [&[Real]; 3]) -> f64 => family_energy_with
}

/// The lengths and constants in vectors, the sum lane by lane in f64: the same bits as a
/// scalar loop (the square root was most of the frame's energy, 2 % of a replay).
#[inline(always)]
fn family_energy_with<V: Vector>(fam: &SpringFamily, x: [&[Real]; 3]) -> f64 {
    let (o, n) = (fam.offset, fam.len());
    assert!(x.iter().all(|a| a.len() >= n + o) && fam.k.len() == n);
    let mut e = 0.0f64;
    let mut add = |d: Real, k: Real| {
        let k = effective_k(k, d, fam.compression) as f64;
        e += 0.5 * k * (d as f64) * (d as f64);
    };
    let mut p = 0;
    let (mut d, mut k) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    while p + V::LANES <= n {
        // SAFETY: p + o + LANES ≤ n + o ≤ every array's length (asserted).
        unsafe {
            let ld = |a: &[Real], i: usize| V::load(a.as_ptr().add(i));
            let [dx, dy, dz] = x.map(|a| ld(a, p + o) - ld(a, p));
            let l = (dx * dx + dy * dy + dz * dz).sqrt();
            (l - ld(&fam.rest, p)).store(d.as_mut_ptr());
            ld(&fam.k, p).store(k.as_mut_ptr());
        }
        for lane in 0..V::LANES {
            add(d[lane], k[lane]);
        }
        p += V::LANES;
    }
    for p in p..n {
        let [dx, dy, dz] = x.map(|a| a[p + o] - a[p]);
        add((dx * dx + dy * dy + dz * dz).sqrt() - fam.rest[p], fam.k[p]);
    }
    e
}

/// Positions and velocities of all particles, as slices (structure of arrays).
#[derive(Clone, Copy)]
pub struct StateView<'a> {
    /// Positions, m.
    pub x: &'a [Real],
    /// Positions, m.
    pub y: &'a [Real],
    /// Positions, m.
    pub z: &'a [Real],
    /// Velocities, m/s.
    pub vx: &'a [Real],
    /// Velocities, m/s.
    pub vy: &'a [Real],
    /// Velocities, m/s.
    pub vz: &'a [Real],
}

/// Positions and velocities of particles, as mutable slices of one length (the mutable twin
/// of [`StateView`]).
pub struct StateViewMut<'a> {
    /// Positions, m.
    pub x: &'a mut [Real],
    /// Positions, m.
    pub y: &'a mut [Real],
    /// Positions, m.
    pub z: &'a mut [Real],
    /// Velocities, m/s.
    pub vx: &'a mut [Real],
    /// Velocities, m/s.
    pub vy: &'a mut [Real],
    /// Velocities, m/s.
    pub vz: &'a mut [Real],
}

impl<'a> StateView<'a> {
    /// Particles at `x, y, z` at rest (`zero`: as many zeros, for the velocities).
    pub fn at_rest(x: &'a [Real], y: &'a [Real], z: &'a [Real], zero: &'a [Real]) -> Self {
        StateView {
            x,
            y,
            z,
            vx: zero,
            vy: zero,
            vz: zero,
        }
    }
}

impl StateViewMut<'_> {
    /// Particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// One spring's ends and constants, as [`Springs::for_each`] hands them out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringRef {
    /// First end.
    pub i: usize,
    /// Second end.
    pub j: usize,
    /// Rest length, m.
    pub rest: Real,
    /// Spring constant, N/m.
    pub k: Real,
    /// Dashpot coefficient, N·s/m.
    pub c: Real,
    /// Factor on `k` below the rest length.
    pub compression: Real,
}

impl Springs {
    /// Every spring one by one, the families' slots in order and then the list (slots without a
    /// spring have `k = 0`): for scalar passes that need each spring's ends, not the sweep.
    pub fn for_each(&self, mut f: impl FnMut(SpringRef)) {
        for fam in &self.families {
            for s in 0..fam.len() {
                f(SpringRef {
                    i: s,
                    j: s + fam.offset,
                    rest: fam.rest[s],
                    k: fam.k[s],
                    c: fam.c[s],
                    compression: fam.compression,
                });
            }
        }
        let l = &self.list;
        for s in 0..l.i.len() {
            f(SpringRef {
                i: l.i[s] as usize,
                j: l.j[s] as usize,
                rest: l.rest[s],
                k: l.k[s],
                c: l.c[s],
                compression: list_compression(l, s),
            });
        }
    }
}

/// A list spring's compression factor (1 before [`Springs::set_stiffness`] has set them).
fn list_compression(l: &SpringList, s: usize) -> Real {
    l.compression.get(s).copied().unwrap_or(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::forces::spring_forces;

    fn two_particle_list(rest: Real, k: Real) -> Springs {
        Springs {
            families: vec![],
            list: SpringList {
                i: vec![0],
                j: vec![1],
                kind: vec![SpringKind::Stretch],
                rest: vec![rest],
                factor: vec![1.0],
                k: vec![k],
                c: vec![0.0],
                compression: vec![1.0],
            },
            buckles: false,
        }
    }

    fn view<'a>(x: &'a [Real], y: &'a [Real], z: &'a [Real], v: &'a [Real]) -> StateView<'a> {
        StateView {
            x,
            y,
            z,
            vx: v,
            vy: v,
            vz: v,
        }
    }

    #[test]
    fn hooke_force_is_equal_and_opposite_along_the_spring() {
        let sp = two_particle_list(1.0, 10.0);
        let (x, y, z) = ([0.0, 1.5], [0.0, 0.0], [0.0, 0.0]);
        let [fx, fy, fz] = spring_forces(&sp, view(&x, &y, &z, &[0.0; 2]));
        // k (L − L0) = 10 · 0.5 = 5 N, pulling the ends together.
        assert!((fx[0] - 5.0).abs() < 1e-6 && (fx[1] + 5.0).abs() < 1e-6);
        assert!(fy.iter().chain(&fz).all(|v| *v == 0.0));
    }

    /// Force on particle 0 and elastic energy of a lone list spring of `kind` at length `len`.
    fn lone_spring(kind: SpringKind, buckles: bool, len: Real) -> (Real, f64) {
        let mut sp = two_particle_list(1.0, 0.0);
        sp.list.kind[0] = kind;
        sp.buckles = buckles;
        sp.set_stiffness([2000.0, 50.0, 0.3], 0.0, &[1e-3, 1e-3]);
        let (x, y, z) = ([0.0, len], [0.0; 2], [0.0; 2]);
        let [fx, _, _] = spring_forces(&sp, view(&x, &y, &z, &[0.0; 2]));
        (fx[0], sp.energy(&x, &y, &z))
    }

    #[test]
    fn buckling_springs_resist_compression_as_bend_springs_and_tension_as_before() {
        // Sheet stiffnesses 2000 (stretch), 50 (shear), 0.3 (bend) N/m, factor 1.
        for (kind, k) in [
            (SpringKind::Stretch, 2000.0),
            (SpringKind::Shear, 50.0),
            (SpringKind::Bend, 0.3),
        ] {
            // Stretched by 0.2: Hooke, buckling or not.
            for buckles in [false, true] {
                let (f, e) = lone_spring(kind, buckles, 1.2);
                assert!((f - k * 0.2).abs() < 1e-4 * k, "{kind:?} {f}");
                assert!((e - 0.5 * k as f64 * 0.04).abs() < 1e-4 * k as f64);
            }
            // Compressed by 0.4: Hooke pushes back with k; a buckling spring with the bend
            // stiffness (a bend spring is unchanged).
            let (f, _) = lone_spring(kind, false, 0.6);
            assert!((f + k * 0.4).abs() < 1e-4 * k, "{kind:?} {f}");
            let (f, e) = lone_spring(kind, true, 0.6);
            assert!((f + 0.3 * 0.4).abs() < 1e-5, "{kind:?} buckling {f}");
            assert!((e - 0.5 * 0.3 * 0.16).abs() < 1e-6, "{kind:?} {e}");
        }
    }

    #[test]
    fn zero_length_spring_gives_no_force_and_no_nan() {
        let sp = two_particle_list(0.1, 10.0);
        let p = [0.3, 0.3];
        let [fx, fy, fz] = spring_forces(&sp, view(&p, &p, &p, &[0.0; 2]));
        assert!(fx.iter().chain(&fy).chain(&fz).all(|v| *v == 0.0));
    }

    /// A 4-particle chain as one family (offset 1) and as a list, against the spring formula
    /// evaluated here in f64, spring by spring.
    #[test]
    fn family_and_list_match_the_formula() {
        let n = 4;
        let (rest, k, c) = (0.5, 7.0, 0.3);
        let fam = SpringFamily {
            offset: 1,
            kind: Some(SpringKind::Stretch),
            rest: vec![rest; 3],
            factor: vec![1.0; 3],
            k: vec![k; 3],
            c: vec![c; 3],
            compression: 1.0,
        };
        let as_family = Springs {
            families: vec![fam],
            list: SpringList::default(),
            buckles: false,
        };
        let as_list = Springs {
            families: vec![],
            list: SpringList {
                i: vec![0, 1, 2],
                j: vec![1, 2, 3],
                kind: vec![SpringKind::Stretch; 3],
                rest: vec![rest; 3],
                factor: vec![1.0; 3],
                k: vec![k; 3],
                c: vec![c; 3],
                compression: vec![1.0; 3],
            },
            buckles: false,
        };
        let x = [0.0, 0.6, 1.0, 1.7];
        let y = [0.0, 0.1, -0.1, 0.2];
        let z = [0.0, 0.0, 0.05, 0.0];
        let v = [0.1, -0.2, 0.3, 0.0];
        let mut want = [[0.0f64; 3]; 4];
        for p in 0..n - 1 {
            let q = p + 1;
            let d = [x[q] - x[p], y[q] - y[p], z[q] - z[p]].map(|a| a as f64);
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let dv = (v[q] - v[p]) as f64 * (d[0] + d[1] + d[2]) / l;
            let m = (k as f64 * (l - rest as f64) + c as f64 * dv) / l;
            for a in 0..3 {
                want[p][a] += m * d[a];
                want[q][a] -= m * d[a];
            }
        }
        for sp in [&as_family, &as_list] {
            let f = spring_forces(sp, view(&x, &y, &z, &v));
            for (p, w) in want.iter().enumerate() {
                for a in 0..3 {
                    assert!((f[a][p] as f64 - w[a]).abs() < 1e-5, "{p} {a}: {}", f[a][p]);
                }
            }
            // Internal forces sum to zero.
            assert!(f[0].iter().sum::<Real>().abs() < 1e-5);
        }
    }

    #[test]
    fn energy_gives_the_scalar_rules_bits_on_every_instruction_set() {
        use crate::sim::garment::{Cloth, GarmentSpec};
        // A pāʻū (buckling bend springs, softer in compression) bent out of its rest shape,
        // so that springs are stretched and compressed, past the vectors' remainders too.
        let mut cloth = Cloth::build(&GarmentSpec::Pau(crate::sim::PauSpec::default())).unwrap();
        let n = cloth.len();
        cloth
            .springs
            .set_stiffness([50.0, 20.0, 0.5], 0.05, &vec![1e-3; n]);
        let wave = |i: usize, a: Real| 0.01 * ((i as Real) * a).sin();
        let x: Vec<Real> = (0..n).map(|i| cloth.rest[i][0] + wave(i, 0.7)).collect();
        let y: Vec<Real> = (0..n).map(|i| cloth.rest[i][1] + wave(i, 1.3)).collect();
        let z: Vec<Real> = (0..n).map(|i| cloth.rest[i][2] + wave(i, 0.3)).collect();
        let sp = &cloth.springs;
        assert!(sp.families.iter().any(|f| f.compression != 1.0));
        for fam in &sp.families {
            let mut want = 0.0f64;
            let (mut stretched, mut compressed) = (0, 0);
            for p in 0..fam.len() {
                let q = p + fam.offset;
                let (dx, dy, dz) = (x[q] - x[p], y[q] - y[p], z[q] - z[p]);
                let d = (dx * dx + dy * dy + dz * dz).sqrt() - fam.rest[p];
                let k = if d < 0.0 {
                    fam.k[p] * fam.compression
                } else {
                    fam.k[p]
                } as f64;
                want += 0.5 * k * (d as f64) * (d as f64);
                (stretched, compressed) = (
                    stretched + (d > 0.0) as usize,
                    compressed + (d < 0.0) as usize,
                );
            }
            assert!(stretched > 0 && compressed > 0 && want > 0.0);
            for isa in crate::sim::simd::isas() {
                let got = family_energy(isa, fam, [&x, &y, &z]);
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{isa:?}, offset {}",
                    fam.offset
                );
            }
        }
    }
}
