//! The scan for the working set's first variable (libsvm's `Gmax`): among the variables
//! below their upper bound, the last with the largest −∇f. As a scalar loop with a branch
//! per variable it was a quarter of a 16 k-frame fit; here it is branch-free, on AVX2
//! registers where the CPU has them, and exact — only comparisons, so every path picks the
//! same variable.

/// What a variable adds to −∇f in the scan: 0 below its upper bound, −∞ at it (so it can
/// never be the largest).
pub const OPEN: f64 = 0.0;
pub const AT_UPPER: f64 = f64::NEG_INFINITY;

/// The last t with the largest `open[t] − grad[t]`, if any is finite: the variable i of
/// libsvm's working-set selection over these variables, in this order.
pub fn last_largest(grad: &[f64], open: &[f64]) -> Option<usize> {
    assert_eq!(grad.len(), open.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { avx2::last_largest(grad, open) };
    }
    finite(scan(grad, open, 0, Best::NONE))
}

#[derive(Clone, Copy)]
struct Best {
    value: f64,
    at: usize,
}

impl Best {
    const NONE: Best = Best {
        value: f64::NEG_INFINITY,
        at: usize::MAX,
    };
}

/// `best` carried over the variables from `start` on: a later one wins a tie.
fn scan(grad: &[f64], open: &[f64], start: usize, mut best: Best) -> Best {
    for t in start..grad.len() {
        let v = open[t] - grad[t];
        if v >= best.value {
            best = Best { value: v, at: t };
        }
    }
    best
}

fn finite(best: Best) -> Option<usize> {
    (best.value > f64::NEG_INFINITY).then_some(best.at)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;

    /// Eight variables a step in two registers, each lane keeping its own last largest;
    /// the lanes are merged (the largest value, of those the latest variable), then the
    /// variables past the last whole step are scanned.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn last_largest(grad: &[f64], open: &[f64]) -> Option<usize> {
        let steps = grad.len() / 8;
        let mut best = [_mm256_set1_pd(f64::NEG_INFINITY); 2];
        let mut at = [_mm256_set1_epi64x(-1); 2];
        let mut index = [
            _mm256_setr_epi64x(0, 1, 2, 3),
            _mm256_setr_epi64x(4, 5, 6, 7),
        ];
        let eight = _mm256_set1_epi64x(8);
        for s in 0..steps {
            for r in 0..2 {
                let t = 8 * s + 4 * r;
                // SAFETY: t + 4 ≤ 8·steps ≤ the length of both slices.
                let (g, o) = unsafe {
                    (
                        _mm256_loadu_pd(grad.as_ptr().add(t)),
                        _mm256_loadu_pd(open.as_ptr().add(t)),
                    )
                };
                let v = _mm256_sub_pd(o, g);
                let take = _mm256_cmp_pd::<_CMP_GE_OQ>(v, best[r]);
                best[r] = _mm256_blendv_pd(best[r], v, take);
                at[r] = _mm256_castpd_si256(_mm256_blendv_pd(
                    _mm256_castsi256_pd(at[r]),
                    _mm256_castsi256_pd(index[r]),
                    take,
                ));
                index[r] = _mm256_add_epi64(index[r], eight);
            }
        }
        let (mut values, mut ats) = ([0.0; 8], [0i64; 8]);
        for r in 0..2 {
            // SAFETY: each store writes four values into an array of eight, at 0 or 4.
            unsafe {
                _mm256_storeu_pd(values.as_mut_ptr().add(4 * r), best[r]);
                _mm256_storeu_si256(ats.as_mut_ptr().add(4 * r) as *mut __m256i, at[r]);
            }
        }
        let mut merged = Best::NONE;
        for (&value, &at) in values.iter().zip(&ats) {
            let later = at >= 0 && (merged.at == usize::MAX || at as usize > merged.at);
            if value > merged.value || (value == merged.value && later) {
                merged = Best {
                    value,
                    at: at as usize,
                };
            }
        }
        finite(scan(grad, open, 8 * steps, merged))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(grad: &[f64], open: &[f64]) -> Option<usize> {
        finite(scan(grad, open, 0, Best::NONE))
    }

    #[test]
    fn the_last_of_the_largest_below_the_upper_bound_is_chosen_on_every_path() {
        // Few distinct gradients, so that ties are everywhere; some variables at the upper
        // bound, among them the overall largest; every length from 0 to 40.
        for n in 0..40 {
            let grad: Vec<f64> = (0..n).map(|t| -(((t * 7) % 5) as f64)).collect();
            let open: Vec<f64> = (0..n)
                .map(|t| if t % 3 == 1 { AT_UPPER } else { OPEN })
                .collect();
            let want = (0..n)
                .filter(|&t| open[t] == OPEN)
                .max_by(|&a, &b| (-grad[a]).total_cmp(&-grad[b]).then(a.cmp(&b)));
            assert_eq!(last_largest(&grad, &open), want, "n = {n}");
            assert_eq!(scalar(&grad, &open), want, "n = {n}");
        }
    }

    #[test]
    fn none_is_below_its_upper_bound_then_there_is_no_first_variable() {
        let grad = vec![-3.0; 19];
        assert_eq!(last_largest(&grad, &[AT_UPPER; 19]), None);
    }
}
