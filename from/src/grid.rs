//! The joint grid: a mesh of `steps` points per DOF between per-DOF bounds, and every
//! model's decision value at every mesh point. The RBF kernel is separable on a mesh —
//! exp(−γ Σ_d (x_d − s_d)²) = Π_d exp(−γ (x_d − s_d)²) — so the decision over the whole
//! mesh is one matrix product of per-DOF tables, not steps⁴ × n_SV kernel evaluations.

use crate::svm::{OneClassSvm, Point};
use nalgebra::DMatrix;

/// A regular mesh over four DOFs. Point ids run with the last DOF fastest:
/// id = ((i₀·s + i₁)·s + i₂)·s + i₃.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub min: Point,
    pub max: Point,
    pub steps: usize,
}

impl Mesh {
    /// The `steps` values of DOF `d`, from min to max inclusive.
    pub fn axis(&self, d: usize) -> Vec<f64> {
        let (lo, hi, s) = (self.min[d], self.max[d], self.steps);
        if s == 1 {
            return vec![lo];
        }
        (0..s)
            .map(|k| lo + (hi - lo) * k as f64 / (s - 1) as f64)
            .collect()
    }

    pub fn len(&self) -> usize {
        self.steps.pow(4)
    }

    pub fn is_empty(&self) -> bool {
        self.steps == 0
    }

    pub fn point(&self, id: usize) -> Point {
        let s = self.steps;
        let idx = [id / (s * s * s), id / (s * s) % s, id / s % s, id % s];
        std::array::from_fn(|d| {
            let (lo, hi) = (self.min[d], self.max[d]);
            if s == 1 {
                lo
            } else {
                lo + (hi - lo) * idx[d] as f64 / (s - 1) as f64
            }
        })
    }
}

/// Per-DOF kernel factors exp(−γ (axis_d[k] − sv_d)²) as an n_SV × steps matrix.
fn factors(model: &OneClassSvm, axis: &[f64], d: usize) -> DMatrix<f64> {
    DMatrix::from_fn(model.support.len(), axis.len(), |s, k| {
        let diff = axis[k] - model.support[s][d];
        (-model.gamma * diff * diff).exp()
    })
}

/// The two factors of the mesh's kernel sums: Rᵀ (s² × n_SV) and P (n_SV × s²), with
/// R[(sv, c·s+d)] = E₂[sv,c]·E₃[sv,d] and P[(sv, a·s+b)] = α·E₀[sv,a]·E₁[sv,b], so that
/// Σ_sv α·K(sv, x) over the mesh is Rᵀ·P. Rᵀ·P is column-major, so its storage runs with
/// (c, d) fastest: point-id order, column (a, b) the s² points id = (a·s+b)·s² + (c·s+d).
fn kernel_factors(model: &OneClassSvm, mesh: &Mesh) -> (DMatrix<f64>, DMatrix<f64>) {
    let s = mesh.steps;
    let e: Vec<DMatrix<f64>> = (0..4).map(|d| factors(model, &mesh.axis(d), d)).collect();
    let n = model.support.len();
    let p = DMatrix::from_fn(n, s * s, |sv, ab| {
        model.coef[sv] * e[0][(sv, ab / s)] * e[1][(sv, ab % s)]
    });
    let rt = DMatrix::from_fn(s * s, n, |cd, sv| e[2][(sv, cd / s)] * e[3][(sv, cd % s)]);
    (rt, p)
}

/// Σ_sv α·K(sv, x) at every mesh point x, in point-id order, handed to `with`. The product
/// (20 MB at 40⁴) is written into a buffer each thread keeps, so evaluating thousands of
/// models does not fault in 20 MB of fresh pages for each.
fn with_kernel_sums<T>(model: &OneClassSvm, mesh: &Mesh, with: impl FnOnce(&[f64]) -> T) -> T {
    thread_local! {
        static SUMS: std::cell::RefCell<DMatrix<f64>> = std::cell::RefCell::new(DMatrix::zeros(0, 0));
    }
    let s = mesh.steps;
    let (rt, p) = kernel_factors(model, mesh);
    SUMS.with(|sums| {
        let mut sums = sums.borrow_mut();
        if sums.shape() != (s * s, s * s) {
            *sums = DMatrix::zeros(s * s, s * s);
        }
        rt.mul_to(&p, &mut *sums);
        with(sums.as_slice())
    })
}

/// Decision values at every mesh point, in point-id order.
pub fn decision_on_mesh(model: &OneClassSvm, mesh: &Mesh) -> Vec<f64> {
    with_kernel_sums(model, mesh, |sums| {
        sums.iter().map(|f| f - model.rho).collect()
    })
}

/// One bit per mesh point, in point-id order: whether the decision value is positive
/// (Σ α·K > ρ, which for finite doubles is Σ α·K − ρ > 0).
pub fn inside_on_mesh(model: &OneClassSvm, mesh: &Mesh) -> Vec<u64> {
    thread_local! {
        static BLOCK: std::cell::RefCell<DMatrix<f64>> = std::cell::RefCell::new(DMatrix::zeros(0, 0));
    }
    let s2 = mesh.steps * mesh.steps;
    let (rt, p) = kernel_factors(model, mesh);
    let columns = block_columns(s2);
    let mut bits = vec![0u64; mesh.len().div_ceil(64)];
    BLOCK.with(|block| {
        let mut block = block.borrow_mut();
        for first in (0..s2).step_by(columns) {
            let width = columns.min(s2 - first);
            if block.shape() != (s2, width) {
                *block = DMatrix::zeros(s2, width);
            }
            rt.mul_to(&p.columns(first, width), &mut *block);
            // The block's points are ids first·s² … (first + width)·s² − 1, and first·s²
            // is a multiple of 64 (block_columns), so they fill whole words from there.
            let word = first * s2 / 64;
            for (w, chunk) in bits[word..].iter_mut().zip(block.as_slice().chunks(64)) {
                *w = above(chunk, model.rho);
            }
        }
    });
    bits
}

/// How many columns (a, b) of the kernel sums are computed at a time: about 32 (a block of
/// s² × 32 doubles, 410 KB at 40⁴, stays in cache while it is compared with ρ, where the
/// whole 20 MB product went out to memory and back), and a multiple of 64 / gcd(s², 64) so
/// that every block starts on a word of the bits.
fn block_columns(s2: usize) -> usize {
    let gcd = (s2 | 64).trailing_zeros().min(6);
    let unit = 64 >> gcd;
    unit * (32 / unit).max(1)
}

/// Bit k set where `values[k] > threshold`, for up to 64 values. Eight at a time, each
/// byte with constant shifts: compiled to packed compares, not a variable shift per value
/// (that loop was an eighth of a release's CPU).
fn above(values: &[f64], threshold: f64) -> u64 {
    let mut word = 0u64;
    let mut eights = values.chunks_exact(8);
    for (k, eight) in eights.by_ref().enumerate() {
        let mut byte = 0u8;
        for (j, v) in eight.iter().enumerate() {
            byte |= u8::from(*v > threshold) << j;
        }
        word |= u64::from(byte) << (8 * k);
    }
    let done = values.len() - eights.remainder().len();
    for (j, v) in eights.remainder().iter().enumerate() {
        word |= u64::from(*v > threshold) << (done + j);
    }
    word
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::svm::{fit, SvmParams};

    fn cloud(n: usize, seed: u64) -> Vec<Point> {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                [
                    next() * 120.0 - 20.0,
                    next() * 150.0,
                    next() * 120.0 - 60.0,
                    next() * 140.0,
                ]
            })
            .collect()
    }

    #[test]
    fn separable_evaluation_equals_naive_evaluation() {
        for (seed, steps) in [(1, 3), (2, 4), (3, 5), (4, 1)] {
            let x = cloud(80, seed);
            let model = fit(
                &x,
                &SvmParams {
                    nu: 0.2,
                    ..SvmParams::default()
                },
            )
            .unwrap();
            let mesh = Mesh {
                min: [-30.0, 0.0, -70.0, 0.0],
                max: [110.0, 160.0, 70.0, 150.0],
                steps,
            };
            let fast = decision_on_mesh(&model, &mesh);
            assert_eq!(fast.len(), mesh.len());
            let inside = inside_on_mesh(&model, &mesh);
            for (id, f) in fast.iter().enumerate() {
                assert_eq!(
                    inside[id / 64] >> (id % 64) & 1 == 1,
                    *f > 0.0,
                    "point {id}"
                );
            }
            for (id, f) in fast.iter().enumerate() {
                let naive = model.decision(&mesh.point(id));
                assert!(
                    (f - naive).abs() < 1e-9,
                    "steps {steps} id {id}: {f} vs {naive}"
                );
            }
        }
    }

    #[test]
    fn mesh_ids_run_with_the_last_dof_fastest() {
        let mesh = Mesh {
            min: [0.0; 4],
            max: [3.0, 30.0, 300.0, 3000.0],
            steps: 4,
        };
        assert_eq!(mesh.point(0), [0.0; 4]);
        assert_eq!(mesh.point(1), [0.0, 0.0, 0.0, 1000.0]);
        assert_eq!(mesh.point(4), [0.0, 0.0, 100.0, 0.0]);
        assert_eq!(mesh.point(255), [3.0, 30.0, 300.0, 3000.0]);
        assert_eq!(mesh.axis(1), [0.0, 10.0, 20.0, 30.0]);
    }
}
