//! RBF kernel columns for the SVM's training: k(xᵢ, xⱼ) = exp(−γ‖xᵢ − xⱼ‖²) for one i and
//! every j, stored as f32 as libsvm stores them. The points are held by coordinate and the
//! exponential is a branch-free polynomial, so the compiler vectorises the column loop
//! (libm's `exp` is a scalar call per element, most of a fit's time). Only IEEE add,
//! multiply and integer bit operations: the same bits on every x86-64 and ARM machine,
//! where libm's `exp` may differ in the last bit between its FMA and plain variants.

use std::mem::MaybeUninit;

/// Four joint angles, degrees.
pub type Point = [f64; 4];

/// k(a, b) = exp(−γ‖a − b‖²) in f64 with libm's `exp`: the decision function's kernel.
pub fn rbf(gamma: f64, a: &Point, b: &Point) -> f64 {
    let d: f64 = (0..4).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum();
    (-gamma * d).exp()
}

/// Elements filled per call, so the coordinate slices stay in cache.
const CHUNK: usize = 8192;
/// Kernel values computed side by side: two AVX2 vectors of f64.
const LANES: usize = 8;

/// The training points by coordinate.
pub struct KernelColumns {
    coords: [Vec<f64>; 4],
    gamma: f64,
}

impl KernelColumns {
    pub fn new(x: &[Point], gamma: f64) -> Self {
        KernelColumns {
            coords: std::array::from_fn(|k| x.iter().map(|p| p[k]).collect()),
            gamma,
        }
    }

    /// Column `i`: k(xᵢ, xⱼ) for every j.
    #[cfg(test)]
    pub fn column(&self, i: usize) -> Vec<f32> {
        let len = self.coords[0].len();
        let mut out = Vec::with_capacity(len);
        self.fill_column(i, &mut out.spare_capacity_mut()[..len]);
        // SAFETY: fill_column wrote every one of the first len values.
        unsafe { out.set_len(len) };
        out
    }

    /// Column `i` into `out` (one value per training point), on the calling thread: a
    /// second thread for one column (50 µs at 16 k points) gained nothing measurable.
    pub fn fill_column(&self, i: usize, out: &mut [MaybeUninit<f32>]) {
        let xi = self.coords.each_ref().map(|c| c[i]);
        for (c, chunk) in out.chunks_mut(CHUNK).enumerate() {
            self.fill(c * CHUNK, &xi, chunk);
        }
    }

    /// k(xᵢ, xⱼ) for j from `start` on, into `out`.
    fn fill(&self, start: usize, xi: &[f64; 4], out: &mut [MaybeUninit<f32>]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above. Without FMA the wider
            // registers compute exactly what the baseline path does.
            return unsafe { self.fill_avx2(start, xi, out) };
        }
        self.fill_baseline(start, xi, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn fill_avx2(&self, start: usize, xi: &[f64; 4], out: &mut [MaybeUninit<f32>]) {
        let coords = self.coords.each_ref().map(|v| &v[start..start + out.len()]);
        let done = avx2::fill(coords, xi, -self.gamma, out);
        self.fill_baseline(start + done, xi, &mut out[done..]);
    }

    /// An indexed loop, inlined into each caller, so it is compiled (and vectorised)
    /// with the caller's target features; an iterator chain would call out of them.
    #[inline(always)]
    fn fill_baseline(&self, start: usize, xi: &[f64; 4], out: &mut [MaybeUninit<f32>]) {
        let end = start + out.len();
        let [a, b, c, d] = self.coords.each_ref().map(|v| &v[start..end]);
        let g = -self.gamma;
        let exponent = |k: usize| {
            let (d0, d1, d2, d3) = (a[k] - xi[0], b[k] - xi[1], c[k] - xi[2], d[k] - xi[3]);
            g * (d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3)
        };
        let done = out.len() / LANES * LANES;
        let mut blocks = out.chunks_exact_mut(LANES);
        for (n, block) in blocks.by_ref().enumerate() {
            let mut x = [0.0; LANES];
            for (l, x) in x.iter_mut().enumerate() {
                *x = exponent(n * LANES + l);
            }
            for (o, v) in block.iter_mut().zip(exp_nonpositive_lanes(x)) {
                o.write(v as f32);
            }
        }
        for (k, o) in blocks.into_remainder().iter_mut().enumerate() {
            o.write(exp_nonpositive(exponent(done + k)) as f32);
        }
    }
}

/// eˣ for x ≤ 0 to within 4e-16 relative (below −708, e⁻⁷⁰⁸ ≈ 3e−308, 0 as f32):
/// x = k·ln2 + r with |r| ≤ ln2/2,
/// eʳ by its Taylor polynomial of degree 13, 2ᵏ put into the exponent bits.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    exp_nonpositive_lanes([x])[0]
}

/// `exp_nonpositive` of each of N values, each computed by the same operations in the same
/// order (so to the same bits) — but step by step across the N, so that N/4 independent
/// Horner chains fill the vector units where one chain would wait on each step's latency.
#[inline(always)]
fn exp_nonpositive_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let (mut shifted, mut r) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let x = x[i].max(EXP_FLOOR);
        shifted[i] = x * LOG2_E + ROUND;
        let k = shifted[i] - ROUND;
        r[i] = (x - k * LN2_HI) - k * LN2_LO;
    }
    let mut p = [1.0 / 6_227_020_800.0; N];
    for f in TAYLOR_DIVISORS {
        for (p, r) in p.iter_mut().zip(r) {
            *p = *p * r + 1.0 / f;
        }
    }
    for (p, shifted) in p.iter_mut().zip(shifted) {
        let k_bits = shifted.to_bits().wrapping_sub(ROUND.to_bits());
        *p *= f64::from_bits(k_bits.wrapping_add(1023).wrapping_shl(52));
    }
    p
}

const EXP_FLOOR: f64 = -708.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
// ln 2 split as fdlibm does, so that k·LN2_HI is exact for |k| < 2¹¹.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
// Adding 1.5·2⁵² rounds to an integer, held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// The Horner steps after the leading 1/13!: p ← p·r + 1/f.
const TAYLOR_DIVISORS: [f64; 13] = [
    479_001_600.0,
    39_916_800.0,
    3_628_800.0,
    362_880.0,
    40_320.0,
    5_040.0,
    720.0,
    120.0,
    24.0,
    6.0,
    2.0,
    1.0,
    1.0,
];

/// The column loop written in AVX2 registers. LLVM's vectorisation of the array-lane loop
/// above spilled every Horner step to the stack and built each vector from scalar loads
/// (4.5 ns a kernel value on a 16 k-point fit); this does the baseline's operations, in its
/// order and without fused multiply-adds, on four values a register, two registers at a
/// time — the same bits.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;

    /// Registers of four values each computed side by side: independent Horner chains
    /// enough to hide each step's latency.
    const REGISTERS: usize = 4;
    const BLOCK: usize = 4 * REGISTERS;

    /// k(xᵢ, xⱼ) for the j of `coords` in whole blocks; returns how many it filled.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn fill(
        coords: [&[f64]; 4],
        xi: &[f64; 4],
        minus_gamma: f64,
        out: &mut [MaybeUninit<f32>],
    ) -> usize {
        let blocks = out.len() / BLOCK;
        let xi = xi.map(|v| _mm256_set1_pd(v));
        let g = _mm256_set1_pd(minus_gamma);
        let exponent = |at: usize| {
            let d = |k: usize| {
                // SAFETY: at + 4 ≤ BLOCK·blocks ≤ out.len(), every coordinate slice's length.
                let v = unsafe { _mm256_loadu_pd(coords[k].as_ptr().add(at)) };
                let d = _mm256_sub_pd(v, xi[k]);
                _mm256_mul_pd(d, d)
            };
            let sum = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(d(0), d(1)), d(2)), d(3));
            _mm256_mul_pd(g, sum)
        };
        let out_ptr = out.as_mut_ptr() as *mut f32;
        for b in 0..blocks {
            let x: [__m256d; REGISTERS] = std::array::from_fn(|r| exponent(BLOCK * b + 4 * r));
            for (r, v) in exp_nonpositive_registers(x).into_iter().enumerate() {
                // SAFETY: BLOCK·b + 4·r + 4 ≤ out.len(); `as f32` and cvtpd2ps both round
                // to nearest.
                unsafe { _mm_storeu_ps(out_ptr.add(BLOCK * b + 4 * r), _mm256_cvtpd_ps(v)) };
            }
        }
        BLOCK * blocks
    }

    /// `exp_nonpositive_lanes` of each register, step by step across them.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn exp_nonpositive_registers(x: [__m256d; REGISTERS]) -> [__m256d; REGISTERS] {
        let [floor, log2_e, round, ln2_hi, ln2_lo] =
            [EXP_FLOOR, LOG2_E, ROUND, LN2_HI, LN2_LO].map(|v| _mm256_set1_pd(v));
        let x = x.map(|x| _mm256_max_pd(x, floor));
        let shifted = x.map(|x| _mm256_add_pd(_mm256_mul_pd(x, log2_e), round));
        let r: [__m256d; REGISTERS] = std::array::from_fn(|i| {
            let k = _mm256_sub_pd(shifted[i], round);
            _mm256_sub_pd(
                _mm256_sub_pd(x[i], _mm256_mul_pd(k, ln2_hi)),
                _mm256_mul_pd(k, ln2_lo),
            )
        });
        let mut p = [_mm256_set1_pd(1.0 / 6_227_020_800.0); REGISTERS];
        for f in TAYLOR_DIVISORS {
            let c = _mm256_set1_pd(1.0 / f);
            for (p, r) in p.iter_mut().zip(r) {
                *p = _mm256_add_pd(_mm256_mul_pd(*p, r), c);
            }
        }
        let bias = _mm256_set1_epi64x(ROUND.to_bits() as i64);
        let one = _mm256_set1_epi64x(1023);
        std::array::from_fn(|i| {
            let k = _mm256_sub_epi64(_mm256_castpd_si256(shifted[i]), bias);
            let scale = _mm256_slli_epi64::<52>(_mm256_add_epi64(k, one));
            _mm256_mul_pd(p[i], _mm256_castsi256_pd(scale))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_polynomial_exponential_agrees_with_libm_to_the_last_bits() {
        let mut worst = 0.0f64;
        let mut f32_differs = 0;
        let n = 2_000_000;
        for i in 0..=n {
            let x = -708.0 * (i as f64 / n as f64).powi(3);
            let (want, got) = (x.exp(), exp_nonpositive(x));
            worst = worst.max(((got - want) / want).abs());
            f32_differs += usize::from(got as f32 != want as f32);
        }
        assert!(worst < 4e-16, "largest relative error {worst:e}");
        assert!(f32_differs < 5, "{f32_differs} of {n} differ as f32");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-1e6) as f32, 0.0);
    }

    #[test]
    fn every_path_computes_the_same_bits() {
        // 20,003 points: whole AVX2 blocks, then a remainder for the baseline loop.
        let x = points(20_003);
        let columns = KernelColumns::new(&x, 0.0003);
        for i in [0, 5, 20_002] {
            let xi = columns.coords.each_ref().map(|c| c[i]);
            let mut baseline = vec![MaybeUninit::uninit(); x.len()];
            columns.fill_baseline(0, &xi, &mut baseline);
            // SAFETY: fill_baseline wrote every value.
            let baseline: Vec<u32> = baseline
                .iter()
                .map(|v| unsafe { v.assume_init() }.to_bits())
                .collect();
            let dispatched: Vec<u32> = columns.column(i).iter().map(|v| v.to_bits()).collect();
            assert!(baseline == dispatched, "column {i}");
        }
    }

    fn points(n: usize) -> Vec<Point> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                [
                    t.sin() * 90.0,
                    t.cos() * 60.0,
                    (t * 0.37).sin() * 120.0,
                    t % 140.0,
                ]
            })
            .collect()
    }

    #[test]
    fn a_column_is_the_rbf_kernel_of_each_point() {
        let x = points(20_000);
        let columns = KernelColumns::new(&x, 0.0003);
        for i in [0, 7, 19_999] {
            let column = columns.column(i);
            for (j, v) in column.iter().enumerate() {
                let want = rbf(0.0003, &x[i], &x[j]) as f32;
                assert!(
                    (v - want).abs() <= f32::EPSILON * want,
                    "{i},{j}: {v} vs {want}"
                );
            }
        }
    }
}
