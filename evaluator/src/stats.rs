//! The paired tests `compare` reports, as scipy computes them (checked against
//! `scipy.stats.ttest_rel` and `scipy.stats.wilcoxon` to 1e-9 by
//! scripts/interop/compare_vs_scipy.py):
//! - the paired t-test, two-sided, on the differences a − b;
//! - the Wilcoxon signed-rank test, two-sided, scipy's defaults (`zero_method="wilcox"`:
//!   zero differences dropped; no continuity correction; `method="auto"`: the exact null
//!   distribution for n ≤ 50 without ties or zeros, every sign flip enumerated for n ≤ 13
//!   with them, else the normal approximation with the tie correction).

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TTest {
    pub t: f64,
    pub df: f64,
    pub p: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Wilcoxon {
    /// min(W+, W−) over the non-zero differences, as scipy reports it.
    pub statistic: f64,
    pub p: f64,
    /// `exact`, `permutation` or `asymptotic`: how p was computed.
    pub method: &'static str,
}

/// Student's paired t-test of a against b, two-sided. NaN where it is undefined (fewer
/// than two pairs, or every difference the same).
pub fn paired_t(a: &[f64], b: &[f64]) -> TTest {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len() as f64;
    let df = n - 1.0;
    let (mean, sd) = crate::score::mean_sd(&d);
    // mean_sd gives one value an sd of 0; the t statistic of one pair is undefined.
    let t = if d.len() < 2 {
        f64::NAN
    } else {
        mean / (sd / n.sqrt())
    };
    let p = if t.is_nan() {
        f64::NAN
    } else {
        // P(|T| ≥ |t|) = I_{df/(df+t²)}(df/2, 1/2).
        incomplete_beta(df / 2.0, 0.5, df / (df + t * t))
    };
    TTest { t, df, p }
}

pub fn wilcoxon(a: &[f64], b: &[f64]) -> Wilcoxon {
    let all: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let zeros = all.iter().filter(|d| **d == 0.0).count();
    let d: Vec<f64> = all.iter().copied().filter(|d| *d != 0.0).collect();
    let ranks = ranks(&d.iter().map(|x| x.abs()).collect::<Vec<_>>());
    let plus: f64 = d
        .iter()
        .zip(&ranks)
        .filter(|(x, _)| **x > 0.0)
        .map(|(_, r)| r)
        .sum::<f64>()
        // An empty f64 sum is −0; W is printed and serialised, and scipy says 0.
        + 0.0;
    let n = d.len();
    let total = n as f64 * (n as f64 + 1.0) / 2.0;
    let statistic = plus.min(total - plus);
    let ties = has_ties(&ranks);
    let (p, method) = if all.len() > 50 || ((ties || zeros > 0) && all.len() > 13) {
        (asymptotic(plus, n, &ranks), "asymptotic")
    } else if ties || zeros > 0 {
        (sign_flips(&d, &ranks, plus), "permutation")
    } else {
        (exact(plus, n), "exact")
    };
    Wilcoxon {
        statistic,
        p,
        method,
    }
}

/// Average ranks (1-based) of `x`, ties sharing the mean of their places.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
    let mut out = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]] == x[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            out[k] = rank;
        }
        i = j + 1;
    }
    out
}

fn has_ties(ranks: &[f64]) -> bool {
    ranks.iter().any(|r| r.fract() != 0.0) || {
        let mut sorted = ranks.to_vec();
        sorted.sort_by(f64::total_cmp);
        sorted.windows(2).any(|w| w[0] == w[1])
    }
}

/// Two-sided p of W+ = `plus` under the exact null (every sign of n distinct ranks).
fn exact(plus: f64, n: usize) -> f64 {
    // counts[w]: sign assignments of ranks 1..=n with W+ = w.
    let max = n * (n + 1) / 2;
    let mut counts = vec![0.0f64; max + 1];
    counts[0] = 1.0;
    for rank in 1..=n {
        for w in (rank..=max).rev() {
            counts[w] += counts[w - rank];
        }
    }
    let all = 2f64.powi(n as i32);
    let w = plus.round() as usize;
    let cdf: f64 = counts[..=w].iter().sum::<f64>() / all;
    let sf: f64 = counts[w..].iter().sum::<f64>() / all;
    (2.0 * cdf.min(sf)).min(1.0)
}

/// Two-sided p by every sign flip of the (tied) ranks, as scipy's permutation test
/// enumerates them for n ≤ 13.
fn sign_flips(d: &[f64], ranks: &[f64], plus: f64) -> f64 {
    let n = d.len();
    let flips = 1u64 << n;
    // scipy compares with a relative tolerance of 100 ε, so that ties count as equal.
    let tolerance = 100.0 * f64::EPSILON * plus.abs();
    let (mut le, mut ge) = (0u64, 0u64);
    for mask in 0..flips {
        let w: f64 = (0..n)
            .filter(|k| mask >> k & 1 == 1)
            .map(|k| ranks[k])
            .sum();
        le += u64::from(w <= plus + tolerance);
        ge += u64::from(w >= plus - tolerance);
    }
    (2.0 * le.min(ge) as f64 / flips as f64).min(1.0)
}

/// Two-sided p from the normal approximation, variance corrected for ties.
fn asymptotic(plus: f64, n: usize, ranks: &[f64]) -> f64 {
    let n = n as f64;
    let mean = n * (n + 1.0) / 4.0;
    let mut var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0;
    let mut sorted = ranks.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut i = 0;
    while i < sorted.len() {
        let j = sorted[i..].iter().take_while(|r| **r == sorted[i]).count();
        let t = j as f64;
        var -= (t * t * t - t) / 48.0;
        i += j;
    }
    let z = (plus - mean) / var.sqrt();
    erfc(z.abs() / std::f64::consts::SQRT_2)
}

/// The regularized incomplete beta function I_x(a, b) (Lentz's continued fraction,
/// Numerical Recipes 6.4).
pub fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, 1.0 - x) / b
    }
}

fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 / not_tiny(1.0 - qab * x / qap);
    let mut h = d;
    for m in 1..10_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        h *= lentz(
            &mut c,
            &mut d,
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            1.0,
        );
        let step = lentz(
            &mut c,
            &mut d,
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
            1.0,
        );
        h *= step;
        if (step - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// One step of Lentz's method for the continued fraction's next term a / (b + …): updates
/// its running C and D and returns the factor its value is multiplied by.
fn lentz(c: &mut f64, d: &mut f64, a: f64, b: f64) -> f64 {
    *d = 1.0 / not_tiny(b + a * *d);
    *c = not_tiny(b + a / *c);
    *d * *c
}

/// Keeps a denominator of Lentz's method off zero.
fn not_tiny(x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    if x.abs() < TINY {
        TINY
    } else {
        x
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9: about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = G[0];
    for (i, g) in G.iter().enumerate().skip(1) {
        sum += g / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// erfc(x) = Γ(1/2, x²)/√π for x ≥ 0 (series or continued fraction of the incomplete
/// gamma function).
fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    let (a, z) = (0.5, x * x);
    let ln_front = -z + a * z.ln() - ln_gamma(a);
    if z < a + 1.0 {
        // P(a, z) by its series; erfc = 1 − P.
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= z / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-17 {
                break;
            }
        }
        1.0 - sum * ln_front.exp()
    } else {
        // Q(a, z) by Lentz's continued fraction.
        let mut b = z + 1.0 - a;
        let mut c = 1.0 / 1e-300;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            b += 2.0;
            let step = lentz(&mut c, &mut d, -(i as f64) * (i as f64 - a), b);
            h *= step;
            if (step - 1.0).abs() < 1e-16 {
                break;
            }
        }
        ln_front.exp() * h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values from scipy 1.17 (scipy.stats.ttest_rel / wilcoxon).
    const A: [f64; 12] = [
        0.1, 0.4, 0.35, 0.8, 0.55, 0.2, 0.9, 0.45, 0.6, 0.3, 0.7, 0.65,
    ];
    const B: [f64; 12] = [0.2, 0.3, 0.5, 0.6, 0.5, 0.41, 0.7, 0.5, 0.7, 0.1, 0.5, 0.6];

    #[test]
    fn the_t_distribution_tail_is_the_incomplete_beta_function() {
        // P(|T| ≥ 2.228138851986) with 10 df is 0.05 (the textbook critical value).
        let p = incomplete_beta(5.0, 0.5, 10.0 / (10.0 + 2.228_138_851_986_f64.powi(2)));
        assert!((p - 0.05).abs() < 1e-10, "{p}");
        assert!((erfc(1.959_963_984_540_054 / std::f64::consts::SQRT_2) - 0.05).abs() < 1e-14);
    }

    #[test]
    fn exact_wilcoxon_counts_every_sign_assignment() {
        // n = 3, W+ = 0: one assignment of eight, two-sided 0.25.
        assert_eq!(exact(0.0, 3), 0.25);
        let w = wilcoxon(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]);
        assert_eq!((w.statistic, w.p, w.method), (0.0, 0.25, "exact"));
        assert!(w.statistic.is_sign_positive(), "W prints as 0, not -0");
    }

    #[test]
    fn more_than_fifty_pairs_take_the_normal_approximation_with_ties_corrected() {
        // scipy: a = sin(i), b = cos(i) / 2 for i in 0..60, and both rounded to 0.1 (ties, zeros).
        let a: Vec<f64> = (0..60).map(|i| f64::from(i).sin()).collect();
        let b: Vec<f64> = (0..60).map(|i| f64::from(i).cos() * 0.5).collect();
        let w = wilcoxon(&a, &b);
        assert_eq!((w.statistic, w.method), (878.0, "asymptotic"));
        assert!((w.p - 0.785_330_378_913_267_6).abs() < 1e-12, "{w:?}");
        let t = paired_t(&a, &b);
        assert!((t.t - 0.257_698_927_723_863_7).abs() < 1e-12, "{t:?}");
        assert!((t.p - 0.797_535_994_916_709_8).abs() < 1e-12, "{t:?}");
        let round =
            |x: &Vec<f64>| -> Vec<f64> { x.iter().map(|v| (v * 10.0).round() / 10.0).collect() };
        let w = wilcoxon(&round(&a), &round(&b));
        assert_eq!(w.statistic, 849.0);
        assert!((w.p - 0.785_351_076_912_986_8).abs() < 1e-12, "{w:?}");
    }

    #[test]
    fn ranks_share_their_places_when_tied() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }

    #[test]
    fn both_tests_give_scipys_numbers() {
        let t = paired_t(&A, &B);
        assert_eq!(t.df, 11.0);
        assert!((t.t - 0.744_673_839_325_805_9).abs() < 1e-12, "{t:?}");
        assert!((t.p - 0.472_079_078_780_746_2).abs() < 1e-12, "{t:?}");
        let w = wilcoxon(&A, &B);
        assert_eq!(w.statistic, 29.0);
        assert!((w.p - 0.457_031_25).abs() < 1e-12, "{w:?}");
    }
}
