//! One value of each of eight examples side by side, on the widest vector the CPU has:
//! `wide`'s eight-lane vector everywhere (two SSE registers on x86-64, NEON on ARM) and
//! one AVX register where the CPU has AVX. Every operation is lane by lane, one IEEE
//! operation each and never a fused multiply-add, so each lane gets the scalar result
//! bit for bit, on either implementation.

/// Examples side by side.
pub const LANES: usize = 8;

pub trait Lanes: Copy {
    fn zero() -> Self;
    fn splat(v: f32) -> Self;
    fn of(v: &[f32; LANES]) -> Self;
    fn to_array(self) -> [f32; LANES];
    fn add(self, other: Self) -> Self;
    fn sub(self, other: Self) -> Self;
    fn mul(self, other: Self) -> Self;
    /// `self` where `gate` is above zero, else +0.
    fn where_positive(self, gate: Self) -> Self;

    /// `self + a·b`, as a multiply then an add.
    #[inline(always)]
    fn add_product(self, a: Self, b: Self) -> Self {
        self.add(a.mul(b))
    }

    /// The lanes added in a fixed tree.
    #[inline(always)]
    fn sum(self) -> f32 {
        let v = self.to_array();
        ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))
    }
}

/// On any CPU.
#[derive(Clone, Copy)]
pub struct Portable(wide::f32x8);

impl Lanes for Portable {
    #[inline(always)]
    fn zero() -> Self {
        Portable(wide::f32x8::ZERO)
    }
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Portable(wide::f32x8::splat(v))
    }
    #[inline(always)]
    fn of(v: &[f32; LANES]) -> Self {
        Portable(wide::f32x8::from(*v))
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        self.0.to_array()
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        Portable(self.0 + other.0)
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        Portable(self.0 - other.0)
    }
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        Portable(self.0 * other.0)
    }
    #[inline(always)]
    fn where_positive(self, gate: Self) -> Self {
        Portable(self.0 & gate.0.simd_gt(wide::f32x8::ZERO))
    }
}

/// One AVX register. Only code compiled for AVX and reached after
/// `is_x86_feature_detected!("avx")` uses it (`classifier`'s `*_avx` functions).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Avx(std::arch::x86_64::__m256);

// SAFETY (every block below): AVX is present, see the type's documentation.
#[cfg(target_arch = "x86_64")]
impl Lanes for Avx {
    #[inline(always)]
    fn zero() -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_setzero_ps()) }
    }
    #[inline(always)]
    fn splat(v: f32) -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_set1_ps(v)) }
    }
    #[inline(always)]
    fn of(v: &[f32; LANES]) -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_loadu_ps(v.as_ptr())) }
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        let mut out = [0.0; LANES];
        unsafe { std::arch::x86_64::_mm256_storeu_ps(out.as_mut_ptr(), self.0) };
        out
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_add_ps(self.0, other.0)) }
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_sub_ps(self.0, other.0)) }
    }
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        unsafe { Avx(std::arch::x86_64::_mm256_mul_ps(self.0, other.0)) }
    }
    #[inline(always)]
    fn where_positive(self, gate: Self) -> Self {
        use std::arch::x86_64::*;
        unsafe {
            let above = _mm256_cmp_ps::<_CMP_GT_OQ>(gate.0, _mm256_setzero_ps());
            Avx(_mm256_and_ps(self.0, above))
        }
    }
}
