//! The one-class SVM against scikit-learn's OneClassSVM (libsvm) on a fixed problem:
//! support vectors, dual coefficients and ρ as scikit-learn 1.9 computed them (RBF,
//! γ 0.0003, ν 0.1), the KKT conditions, Σα = νn, and the cache bound.

use from::svm::{fit, rbf, SvmError, SvmParams};

const X: [[f64; 4]; 60] = [
    [40.03, 86.09, 2.68, 54.56],
    [47.47, 66.10, -17.73, 52.22],
    [33.15, 83.82, -3.56, 92.05],
    [17.74, 44.38, -59.93, 59.43],
    [28.63, 62.62, -33.94, 64.70],
    [15.21, 74.11, 10.89, 70.78],
    [41.50, 106.96, -63.86, 111.18],
    [73.51, 114.36, 25.40, 93.82],
    [27.69, 40.29, -52.38, 83.39],
    [24.49, 56.16, 22.70, 50.28],
    [52.25, 99.41, -25.36, 21.63],
    [48.92, 20.23, 23.37, 103.23],
    [42.64, 66.10, 3.93, 103.83],
    [16.74, 77.08, -46.11, 65.08],
    [39.27, 117.71, 37.47, 88.97],
    [57.38, 100.68, 43.25, 97.35],
    [6.39, 70.18, -1.97, 99.09],
    [28.56, 68.94, -8.22, 102.25],
    [-7.53, 72.49, -4.80, 54.05],
    [7.76, 125.71, -29.25, 123.02],
    [-6.04, 67.16, 32.96, 26.37],
    [34.12, 70.89, -16.29, 100.16],
    [8.31, 90.58, -1.54, 87.29],
    [46.78, 76.38, -23.80, 100.58],
    [43.92, 74.08, -18.78, 135.77],
    [35.33, 46.58, -38.33, 121.96],
    [-22.92, 79.65, 37.71, 29.92],
    [26.53, 66.69, -4.62, 10.90],
    [38.79, 114.98, 28.98, 98.59],
    [42.83, 99.59, 0.40, 34.47],
    [1.75, 79.28, -20.83, 69.57],
    [28.06, 100.05, -9.80, 99.39],
    [15.54, 69.80, -16.81, 12.47],
    [19.78, 111.56, 0.24, -3.85],
    [66.52, 79.84, -11.26, 79.08],
    [19.81, 97.50, -9.00, 71.55],
    [39.19, 41.27, -41.36, 61.40],
    [62.11, 90.40, -24.21, 71.35],
    [25.41, 29.35, 49.62, 39.88],
    [37.21, 18.94, -20.14, 17.03],
    [42.76, 70.87, -31.62, 64.17],
    [41.59, 53.00, 10.12, 35.99],
    [9.37, 84.92, 42.22, 12.48],
    [41.90, 147.34, -43.62, 87.70],
    [73.97, 55.05, -6.26, 67.85],
    [1.32, 61.28, -18.96, 84.23],
    [61.48, 86.16, -52.83, 35.37],
    [42.98, 94.79, 22.05, 46.97],
    [23.96, 74.71, -0.70, 35.03],
    [90.01, 73.82, 2.14, 38.97],
    [59.06, 101.07, -22.57, 76.84],
    [10.02, 95.60, 13.64, 42.60],
    [41.86, 48.99, -16.18, 82.46],
    [54.42, 77.62, -4.29, 81.89],
    [35.28, 81.06, -33.25, 140.88],
    [57.07, 48.37, -36.48, 21.25],
    [38.34, 87.80, 40.07, 101.08],
    [56.68, 54.26, -15.21, 66.87],
    [75.96, 109.16, 8.75, 69.51],
    [23.11, 85.78, -1.01, 19.25],
];

const SUPPORT: [usize; 17] = [
    3, 6, 7, 11, 14, 15, 19, 25, 26, 33, 38, 39, 43, 45, 46, 49, 54,
];
const COEF_TOL_1E3: [f64; 17] = [
    0.4175823913909562,
    0.14057988849139524,
    0.2509668625466296,
    0.5367719962755074,
    0.2400728338883405,
    0.19413352117344482,
    0.36635703860695423,
    0.285463174870232,
    0.5685276220940078,
    0.576129401778783,
    0.4387854780241404,
    0.46067923621704066,
    0.4583171309823813,
    0.04053186911706089,
    0.3252849972955038,
    0.4303578446157895,
    0.2694587126318271,
];
const RHO_TOL_1E3: f64 = 0.8572215308822373;
const COEF_TOL_1E7: [f64; 17] = [
    0.4170275970396706,
    0.14147441518015463,
    0.2513932130837569,
    0.5371586315401816,
    0.24080694120416787,
    0.19292736641656788,
    0.36666486577704754,
    0.28608199993540057,
    0.5678817686223755,
    0.5763554244765958,
    0.4387261378198329,
    0.46110417548676413,
    0.45765758283922514,
    0.0406245941258002,
    0.3248338987928478,
    0.43071900587798795,
    0.2685623817816176,
];
const RHO_TOL_1E7: f64 = 0.8572351799625859;
/// scikit-learn's decision_function on the first five training points (tol 1e-3).
const DECISION: [f64; 5] = [
    0.3240909444445861,
    0.35053033551853163,
    0.2843682877372513,
    0.00032589968328911034,
    0.2705099240320332,
];

fn params(tol: f64) -> SvmParams {
    SvmParams {
        gamma: 0.0003,
        nu: 0.1,
        tol,
        ..SvmParams::default()
    }
}

#[test]
fn support_vectors_coefficients_and_rho_are_scikit_learns_to_the_bit() {
    let m = fit(&X, &params(1e-3)).unwrap();
    assert_eq!(m.support_index, SUPPORT);
    assert_eq!(m.coef, COEF_TOL_1E3);
    assert_eq!(m.rho, RHO_TOL_1E3);
    for (x, want) in X.iter().zip(DECISION) {
        assert!((m.decision(x) - want).abs() < 1e-12);
    }
}

#[test]
fn at_a_tight_tolerance_too_the_solution_is_scikit_learns_to_the_bit() {
    let m = fit(&X, &params(1e-7)).unwrap();
    assert_eq!(m.support_index, SUPPORT);
    assert_eq!(m.coef, COEF_TOL_1E7);
    assert_eq!(m.rho, RHO_TOL_1E7);
}

#[test]
fn the_solution_satisfies_the_kkt_conditions_and_the_equality_constraint() {
    for tol in [1e-3, 1e-6] {
        let m = fit(&X, &params(tol)).unwrap();
        let sum: f64 = m.coef.iter().sum();
        assert!((sum - 0.1 * 60.0).abs() < 1e-9, "Σα = {sum}");
        let mut alpha = vec![0.0; 60];
        for (&i, &a) in m.support_index.iter().zip(&m.coef) {
            alpha[i] = a;
        }
        // Gradient gᵢ = (Qα)ᵢ; at optimum free alphas share g = ρ, alphas at 0 have g ≥ ρ,
        // alphas at 1 have g ≤ ρ — each to within the tolerance.
        for i in 0..60 {
            let g: f64 = (0..60).map(|j| alpha[j] * rbf(0.0003, &X[i], &X[j])).sum();
            let a = alpha[i];
            assert!((0.0..=1.0).contains(&a));
            if a <= 0.0 {
                assert!(g >= m.rho - tol, "i={i} g={g}");
            } else if a >= 1.0 {
                assert!(g <= m.rho + tol, "i={i} g={g}");
            } else {
                assert!((g - m.rho).abs() <= tol, "i={i} g={g}");
            }
        }
    }
}

#[test]
fn the_kernel_cache_stays_within_its_bound() {
    // 60 columns of 60 f32 = 240 bytes each; a 0.001 MiB cache holds 4 of them.
    let p = SvmParams {
        cache_mb: 0.001,
        ..params(1e-3)
    };
    let small = fit(&X, &p).unwrap();
    assert!(small.cache_peak_bytes <= 1048, "{}", small.cache_peak_bytes);
    let large = fit(&X, &params(1e-3)).unwrap();
    assert_eq!(small.support_index, large.support_index);
    for (a, b) in small.coef.iter().zip(&large.coef) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn bad_parameters_are_refused() {
    let refused = |x: &[[f64; 4]], p: SvmParams| fit(x, &p).unwrap_err();
    assert_eq!(refused(&[], params(1e-3)), SvmError::Empty);
    let zero_nu = SvmParams {
        nu: 0.0,
        ..params(1e-3)
    };
    assert_eq!(refused(&X, zero_nu), SvmError::BadNu(0.0));
    let negative_gamma = SvmParams {
        gamma: -1.0,
        ..params(1e-3)
    };
    assert_eq!(refused(&X, negative_gamma), SvmError::BadGamma(-1.0));
    let zero_tol = SvmParams {
        tol: 0.0,
        ..params(1e-3)
    };
    assert_eq!(refused(&X, zero_tol), SvmError::BadTol(0.0));
    let mut x = X.to_vec();
    x[2][1] = f64::NAN;
    assert_eq!(refused(&x, params(1e-3)), SvmError::NotFinite(2));
}
