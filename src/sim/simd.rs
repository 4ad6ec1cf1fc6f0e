//! Explicit SIMD for the hot kernels: one generic kernel source ([`Vector`]), instantiated three
//! times — AVX-512 (16 lanes), AVX2 (8 lanes) and scalar (1 lane) — and chosen at run time.
//!
//! Every primitive rounds as IEEE 754 does (add, sub, mul, div and sqrt exactly rounded, no FMA
//! contraction), and `min`, `max` and `select` behave as the x86 instructions (`minps` returns
//! its second operand unless the first is smaller), so the three instantiations give
//! bit-identical results: the scalar one is the reference the others are tested against, and a
//! result does not depend on which CPU ran it. The AVX-512 path needs Rust 1.89 (its intrinsics
//! and target feature); `build.rs` sets `cloth_avx512` on such compilers, and older ones
//! (the MSRV) build the AVX2 and scalar paths only.
//!
//! The vector types are only ever made inside kernels that were dispatched after
//! [`Isa::detect`] found the CPU features (the module is private to the engine).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Not, Sub};

use crate::sim::Real;

/// Most lanes of any instantiation (AVX-512 f32).
pub(crate) const MAX_LANES: usize = 16;

/// The instruction set the kernels run on, detected once.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Isa {
    /// AVX-512F (16 f32 lanes).
    #[cfg_attr(not(all(target_arch = "x86_64", cloth_avx512)), allow(dead_code))]
    Avx512,
    /// AVX2 (8 f32 lanes).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Avx2,
    /// Plain scalar code (1 lane).
    #[default]
    Scalar,
}

impl Isa {
    /// The widest instruction set this CPU and this build support.
    pub(crate) fn detect() -> Isa {
        #[cfg(all(target_arch = "x86_64", cloth_avx512))]
        if has_avx512() {
            return Isa::Avx512;
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            return Isa::Avx2;
        }
        Isa::Scalar
    }
}

// The kernels count and find lanes in masks on every (vector, capsule) pair: without the
// POPCNT and BMI1 instructions enabled with the vectors, `count_ones` and `trailing_zeros`
// compile to bit tricks (a tenth of the contact sweep). Every CPU with AVX2 has both.

/// AVX-512F with POPCNT and BMI1, the features the `avx512` kernels are compiled for.
#[cfg(all(target_arch = "x86_64", cloth_avx512))]
fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f") && has_bits()
}

/// AVX2 with POPCNT and BMI1, the features the `avx2` kernels are compiled for.
#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && has_bits()
}

#[cfg(target_arch = "x86_64")]
fn has_bits() -> bool {
    std::arch::is_x86_feature_detected!("popcnt") && std::arch::is_x86_feature_detected!("bmi1")
}

/// `fn NAME(isa, ARGS) -> R` that runs the generic kernel `KERNEL::<V>(ARGS)` on the
/// instruction set `isa`: one `#[target_feature]` wrapper per vector type, so the kernel's
/// `#[inline(always)]` body is compiled once for each and chosen at run time.
macro_rules! simd_dispatch {
    ($(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty
        => $kernel:ident) => {
        $(#[$attr])*
        $vis fn $name(isa: $crate::sim::simd::Isa, $($arg: $ty),*) -> $ret {
            #[cfg(all(target_arch = "x86_64", cloth_avx512))]
            #[target_feature(enable = "avx512f,popcnt,bmi1")]
            #[allow(clippy::incompatible_msrv)] // Built only by compilers that have it (build.rs).
            unsafe fn avx512($($arg: $ty),*) -> $ret {
                $kernel::<$crate::sim::simd::Avx512>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,popcnt,bmi1")]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
                $kernel::<$crate::sim::simd::Avx2>($($arg),*)
            }
            match isa {
                #[cfg(all(target_arch = "x86_64", cloth_avx512))]
                // SAFETY: Isa::Avx512 is only detected on CPUs with AVX-512F, POPCNT and BMI1.
                $crate::sim::simd::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: Isa::Avx2 is only detected on CPUs with AVX2, POPCNT and BMI1.
                $crate::sim::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => $kernel::<$crate::sim::simd::Scalar>($($arg),*),
            }
        }
    };
}
pub(crate) use simd_dispatch;

/// A lane mask of a [`Vector`].
pub(crate) trait Mask:
    Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
    /// Every lane `b`.
    fn splat(b: bool) -> Self;
    /// True when any lane is set.
    fn any(self) -> bool;
    /// Number of lanes set.
    fn count(self) -> u32;
    /// Lane i set → bit i.
    fn bits(self) -> u32;
}

/// A vector of `LANES` f32.
pub(crate) trait Vector:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Lanes.
    const LANES: usize;
    /// Its mask type.
    type M: Mask;
    /// Every lane `v`.
    fn splat(v: Real) -> Self;
    /// Load `LANES` values.
    ///
    /// # Safety
    /// `p..p + LANES` is readable.
    unsafe fn load(p: *const Real) -> Self;
    /// Store `LANES` values.
    ///
    /// # Safety
    /// `p..p + LANES` is writable.
    unsafe fn store(self, p: *mut Real);
    /// Square root (exactly rounded).
    fn sqrt(self) -> Self;
    /// `if self < o { self } else { o }` per lane.
    fn min(self, o: Self) -> Self;
    /// `if self > o { self } else { o }` per lane.
    fn max(self, o: Self) -> Self;
    /// `self < o` (false for NaN).
    fn lt(self, o: Self) -> Self::M;
    /// `self <= o` (false for NaN).
    fn le(self, o: Self) -> Self::M;
    /// `self > o` (false for NaN).
    fn gt(self, o: Self) -> Self::M;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    /// Smallest lane (by `min`).
    fn reduce_min(self) -> Real;
    /// Largest lane (by `max`).
    fn reduce_max(self) -> Real;

    /// Load the first `src.len() ≤ LANES` lanes from `src`, the rest `pad`.
    #[inline(always)]
    fn load_partial(src: &[Real], pad: Real) -> Self {
        let mut a = [pad; MAX_LANES];
        for (d, s) in a.iter_mut().zip(src) {
            *d = *s;
        }
        // SAFETY: `a` holds MAX_LANES ≥ LANES values.
        unsafe { Self::load(a.as_ptr()) }
    }

    /// Store the first `dst.len() ≤ LANES` lanes into `dst`.
    #[inline(always)]
    fn store_partial(self, dst: &mut [Real]) {
        let mut a = [0.0; MAX_LANES];
        // SAFETY: `a` holds MAX_LANES ≥ LANES values.
        unsafe { self.store(a.as_mut_ptr()) };
        for (d, s) in dst.iter_mut().zip(&a) {
            *d = *s;
        }
    }
}

/// One lane: the reference instantiation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scalar(pub Real);

macro_rules! scalar_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Scalar {
            type Output = Scalar;
            #[inline(always)]
            fn $f(self, o: Scalar) -> Scalar {
                Scalar(self.0 $op o.0)
            }
        }
    };
}
scalar_op!(Add, add, +);
scalar_op!(Sub, sub, -);
scalar_op!(Mul, mul, *);
scalar_op!(Div, div, /);

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn count(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        self as u32
    }
}

impl Vector for Scalar {
    const LANES: usize = 1;
    type M = bool;
    #[inline(always)]
    fn splat(v: Real) -> Scalar {
        Scalar(v)
    }
    #[inline(always)]
    unsafe fn load(p: *const Real) -> Scalar {
        Scalar(unsafe { *p })
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut Real) {
        unsafe { *p = self.0 }
    }
    #[inline(always)]
    fn sqrt(self) -> Scalar {
        Scalar(self.0.sqrt())
    }
    #[inline(always)]
    fn min(self, o: Scalar) -> Scalar {
        if self.0 < o.0 {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn max(self, o: Scalar) -> Scalar {
        if self.0 > o.0 {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn lt(self, o: Scalar) -> bool {
        self.0 < o.0
    }
    #[inline(always)]
    fn le(self, o: Scalar) -> bool {
        self.0 <= o.0
    }
    #[inline(always)]
    fn gt(self, o: Scalar) -> bool {
        self.0 > o.0
    }
    #[inline(always)]
    fn select(m: bool, a: Scalar, b: Scalar) -> Scalar {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn reduce_min(self) -> Real {
        self.0
    }
    #[inline(always)]
    fn reduce_max(self) -> Real {
        self.0
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::Avx2;
#[cfg(all(target_arch = "x86_64", cloth_avx512))]
pub(crate) use x86_512::Avx512;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Mask, Real, Vector};
    use std::arch::x86_64::*;
    use std::ops::{Add, BitAnd, BitOr, Div, Mul, Not, Sub};

    // SAFETY (every `unsafe` block below): these types are only made inside functions compiled
    // with `#[target_feature(enable = "avx2")]` that were called after detecting AVX2.

    /// 8 lanes of AVX2.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256);

    /// An AVX2 lane mask (all-ones lanes).
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2Mask(__m256);

    macro_rules! op {
        ($t:ident, $tr:ident, $f:ident, $intr:ident) => {
            impl $tr for $t {
                type Output = $t;
                #[inline(always)]
                fn $f(self, o: $t) -> $t {
                    $t(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    op!(Avx2, Add, add, _mm256_add_ps);
    op!(Avx2, Sub, sub, _mm256_sub_ps);
    op!(Avx2, Mul, mul, _mm256_mul_ps);
    op!(Avx2, Div, div, _mm256_div_ps);
    op!(Avx2Mask, BitAnd, bitand, _mm256_and_ps);
    op!(Avx2Mask, BitOr, bitor, _mm256_or_ps);

    impl Not for Avx2Mask {
        type Output = Avx2Mask;
        #[inline(always)]
        fn not(self) -> Avx2Mask {
            Avx2Mask(unsafe { _mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1))) })
        }
    }

    impl Mask for Avx2Mask {
        #[inline(always)]
        fn splat(b: bool) -> Self {
            Avx2Mask(unsafe { _mm256_castsi256_ps(_mm256_set1_epi32(-(b as i32))) })
        }
        #[inline(always)]
        fn any(self) -> bool {
            unsafe { _mm256_movemask_ps(self.0) != 0 }
        }
        #[inline(always)]
        fn count(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) }.count_ones()
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
    }

    impl Vector for Avx2 {
        const LANES: usize = 8;
        type M = Avx2Mask;
        #[inline(always)]
        fn splat(v: Real) -> Self {
            Avx2(unsafe { _mm256_set1_ps(v) })
        }
        #[inline(always)]
        unsafe fn load(p: *const Real) -> Self {
            Avx2(unsafe { _mm256_loadu_ps(p) })
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut Real) {
            unsafe { _mm256_storeu_ps(p, self.0) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Avx2(unsafe { _mm256_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Avx2(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Avx2Mask {
            Avx2Mask(unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Avx2Mask {
            Avx2Mask(unsafe { _mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Avx2Mask {
            Avx2Mask(unsafe { _mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
            Avx2(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn reduce_min(self) -> Real {
            unsafe {
                let m = _mm_min_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let m = _mm_min_ps(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32(_mm_min_ss(m, _mm_shuffle_ps::<1>(m, m)))
            }
        }
        #[inline(always)]
        fn reduce_max(self) -> Real {
            unsafe {
                let m = _mm_max_ps(
                    _mm256_castps256_ps128(self.0),
                    _mm256_extractf128_ps::<1>(self.0),
                );
                let m = _mm_max_ps(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32(_mm_max_ss(m, _mm_shuffle_ps::<1>(m, m)))
            }
        }
    }
}

#[cfg(all(target_arch = "x86_64", cloth_avx512))]
#[allow(clippy::incompatible_msrv)] // Only built by compilers that have these (build.rs).
mod x86_512 {
    use super::{Real, Vector};
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    // SAFETY (every `unsafe` block below): these types are only made inside functions compiled
    // with `#[target_feature(enable = "avx512f")]` that were called after detecting AVX-512F.

    /// 16 lanes of AVX-512.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    macro_rules! op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for Avx512 {
                type Output = Avx512;
                #[inline(always)]
                fn $f(self, o: Avx512) -> Avx512 {
                    Avx512(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    op!(Add, add, _mm512_add_ps);
    op!(Sub, sub, _mm512_sub_ps);
    op!(Mul, mul, _mm512_mul_ps);
    op!(Div, div, _mm512_div_ps);

    /// An AVX-512 lane mask.
    #[derive(Clone, Copy)]
    pub(crate) struct Mask16(u16);

    impl std::ops::BitAnd for Mask16 {
        type Output = Mask16;
        #[inline(always)]
        fn bitand(self, o: Mask16) -> Mask16 {
            Mask16(self.0 & o.0)
        }
    }
    impl std::ops::BitOr for Mask16 {
        type Output = Mask16;
        #[inline(always)]
        fn bitor(self, o: Mask16) -> Mask16 {
            Mask16(self.0 | o.0)
        }
    }
    impl std::ops::Not for Mask16 {
        type Output = Mask16;
        #[inline(always)]
        fn not(self) -> Mask16 {
            Mask16(!self.0)
        }
    }
    impl super::Mask for Mask16 {
        #[inline(always)]
        fn splat(b: bool) -> Self {
            Mask16(if b { u16::MAX } else { 0 })
        }
        #[inline(always)]
        fn any(self) -> bool {
            self.0 != 0
        }
        #[inline(always)]
        fn count(self) -> u32 {
            self.0.count_ones()
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            self.0 as u32
        }
    }

    impl Vector for Avx512 {
        const LANES: usize = 16;
        type M = Mask16;
        #[inline(always)]
        fn splat(v: Real) -> Self {
            Avx512(unsafe { _mm512_set1_ps(v) })
        }
        #[inline(always)]
        unsafe fn load(p: *const Real) -> Self {
            Avx512(unsafe { _mm512_loadu_ps(p) })
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut Real) {
            unsafe { _mm512_storeu_ps(p, self.0) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            Avx512(unsafe { _mm512_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            Avx512(unsafe { _mm512_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Mask16 {
            Mask16(unsafe { _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> Mask16 {
            Mask16(unsafe { _mm512_cmp_ps_mask::<_CMP_LE_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Mask16 {
            Mask16(unsafe { _mm512_cmp_ps_mask::<_CMP_GT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Mask16, a: Self, b: Self) -> Self {
            Avx512(unsafe { _mm512_mask_blend_ps(m.0, b.0, a.0) })
        }
        #[inline(always)]
        fn reduce_min(self) -> Real {
            unsafe { _mm512_reduce_min_ps(self.0) }
        }
        #[inline(always)]
        fn reduce_max(self) -> Real {
            unsafe { _mm512_reduce_max_ps(self.0) }
        }
    }
}

/// One cache line of [`Real`]s: the unit of [`Lanes`] storage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct Line([Real; MAX_LANES]);

/// A fixed-length array of [`Real`] whose first element starts a cache line, used as a slice.
///
/// The kernels load [`MAX_LANES`] values at particle indices that are multiples of the vector
/// width; from a `Vec<f32>` (16-byte aligned by malloc, at an offset that depends on what was
/// allocated before) every such 64-byte load can straddle two cache lines. Measured on the
/// 64² throughput scene: the same instructions ran 5–10 % slower or faster with the allocation
/// history alone (issue 12, README § Speed). The storage is whole lines, so the padding after
/// `len` is readable and stays zero.
#[derive(Clone, Default)]
pub struct Lanes {
    lines: Vec<Line>,
    len: usize,
}

impl Lanes {
    /// `n` zeros.
    pub fn zeros(n: usize) -> Self {
        Lanes {
            lines: vec![Line::default(); n.div_ceil(MAX_LANES)],
            len: n,
        }
    }

    /// A copy of `v`.
    pub fn from_slice(v: &[Real]) -> Self {
        let mut l = Lanes::zeros(v.len());
        l.copy_from_slice(v);
        l
    }
}

impl std::ops::Deref for Lanes {
    type Target = [Real];
    #[inline(always)]
    fn deref(&self) -> &[Real] {
        // SAFETY: `Line` is `repr(C)` around `[Real; MAX_LANES]`, so the lines are
        // `lines.len() · MAX_LANES ≥ len` contiguous, initialised `Real`s.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast::<Real>(), self.len) }
    }
}

impl std::ops::DerefMut for Lanes {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [Real] {
        // SAFETY: as in `deref`, uniquely borrowed.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast::<Real>(), self.len) }
    }
}

impl std::fmt::Debug for Lanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl PartialEq for Lanes {
    fn eq(&self, o: &Self) -> bool {
        **self == **o
    }
}

impl From<Vec<Real>> for Lanes {
    fn from(v: Vec<Real>) -> Self {
        Lanes::from_slice(&v)
    }
}

impl FromIterator<Real> for Lanes {
    fn from_iter<I: IntoIterator<Item = Real>>(it: I) -> Self {
        Lanes::from(it.into_iter().collect::<Vec<_>>())
    }
}

impl<'a> IntoIterator for &'a Lanes {
    type Item = &'a Real;
    type IntoIter = std::slice::Iter<'a, Real>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl<'a> IntoIterator for &'a mut Lanes {
    type Item = &'a mut Real;
    type IntoIter = std::slice::IterMut<'a, Real>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter_mut()
    }
}

/// Subnormal floats flushed to zero (inputs and results) on this thread while it lives; the
/// previous mode comes back on drop.
///
/// `fast_implicit`'s factor entries decay with the distance between particles, and at 16k
/// particles the numeric refactorization came to make tens of thousands of subnormal values,
/// each a microcode assist: the same factorization took 20 ms at first and up to 100 ms later
/// in a dance. Flushing them is deterministic (every x86-64 CPU flushes alike, whatever
/// instruction set the kernels use) and changes only values below 1.2·10⁻³⁸.
pub(crate) struct FlushSubnormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

/// MXCSR's flush-to-zero (bit 15) and denormals-are-zero (bit 6).
#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

#[cfg(target_arch = "x86_64")]
fn mxcsr() -> u32 {
    let mut c: u32 = 0;
    // SAFETY: stores the SSE control register (part of x86-64) into `c`.
    unsafe { std::arch::asm!("stmxcsr [{}]", in(reg) &mut c, options(nostack)) };
    c
}

#[cfg(target_arch = "x86_64")]
fn set_mxcsr(c: u32) {
    // SAFETY: loads the SSE control register from `c`; callers only change its FTZ and DAZ
    // bits (no exception unmasked, rounding unchanged).
    unsafe { std::arch::asm!("ldmxcsr [{}]", in(reg) &c, options(nostack, readonly)) };
}

impl FlushSubnormals {
    pub(crate) fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = mxcsr();
            set_mxcsr(saved | FTZ_DAZ);
            FlushSubnormals { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushSubnormals {}
    }
}

impl Drop for FlushSubnormals {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        set_mxcsr(self.saved);
    }
}

/// Every instruction set this CPU and build can run, scalar first (for tests that compare them).
#[cfg(test)]
pub(crate) fn isas() -> Vec<Isa> {
    let mut v = vec![Isa::Scalar];
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        v.push(Isa::Avx2);
    }
    #[cfg(all(target_arch = "x86_64", cloth_avx512))]
    if has_avx512() {
        v.push(Isa::Avx512);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inside the guard a subnormal product is zero and a subnormal input counts as zero;
    /// outside it, and after it, they are kept.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn flushing_subnormals_is_scoped_to_the_guard() {
        use std::hint::black_box as opaque;
        // Operands made opaque at each use, so that no product is computed once and reused
        // across a change of mode (the compiler assumes the mode never changes).
        let product = || opaque(opaque(Real::MIN_POSITIVE) * opaque(0.5));
        let sum = || opaque(opaque(Real::MIN_POSITIVE / 4.0) + opaque(Real::MIN_POSITIVE / 4.0));
        assert!(product().is_subnormal() && sum().is_subnormal());
        {
            let _g = FlushSubnormals::new();
            assert_eq!((product(), sum()), (0.0, 0.0));
            {
                let _inner = FlushSubnormals::new();
            }
            // A nested guard restores the outer one's mode.
            assert_eq!(product(), 0.0);
        }
        assert!(product().is_subnormal() && sum().is_subnormal());
    }

    #[test]
    fn lanes_start_a_cache_line_and_act_as_a_slice() {
        // Allocations of odd sizes in between, so malloc's placement would vary.
        let mut keep = Vec::new();
        for n in [0usize, 1, 15, 16, 17, 960, 4097] {
            keep.push(vec![0u8; 24 + n]);
            let mut l = Lanes::zeros(n);
            assert_eq!(l.len(), n);
            assert_eq!(l.as_ptr() as usize % 64, 0, "{n} values");
            l.iter_mut().enumerate().for_each(|(i, v)| *v = i as Real);
            let c = l.clone();
            assert_eq!(c.as_ptr() as usize % 64, 0);
            assert!(c == l && c.iter().enumerate().all(|(i, v)| *v == i as Real));
            assert_eq!(Lanes::from_slice(&c), l);
        }
    }
}
