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

/// Σ_sv α·K(sv, x) at every mesh point x, in point-id order, handed to `with`. R[(sv, c·s+d)] =
/// E₂[sv,c]·E₃[sv,d] and P[(sv, a·s+b)] = α·E₀[sv,a]·E₁[sv,b]; Rᵀ·P is column-major, so its
/// storage runs with (c, d) fastest: point-id order, read without a transpose. The
/// product (20 MB at 40⁴) is written into a buffer each thread keeps, so evaluating
/// thousands of models does not fault in 20 MB of fresh pages for each.
fn with_kernel_sums<T>(model: &OneClassSvm, mesh: &Mesh, with: impl FnOnce(&[f64]) -> T) -> T {
    thread_local! {
        static SUMS: std::cell::RefCell<DMatrix<f64>> = std::cell::RefCell::new(DMatrix::zeros(0, 0));
    }
    let s = mesh.steps;
    let e: Vec<DMatrix<f64>> = (0..4).map(|d| factors(model, &mesh.axis(d), d)).collect();
    let n = model.support.len();
    let p = DMatrix::from_fn(n, s * s, |sv, ab| {
        model.coef[sv] * e[0][(sv, ab / s)] * e[1][(sv, ab % s)]
    });
    let r = DMatrix::from_fn(n, s * s, |sv, cd| e[2][(sv, cd / s)] * e[3][(sv, cd % s)]);
    SUMS.with(|sums| {
        let mut sums = sums.borrow_mut();
        if sums.shape() != (s * s, s * s) {
            *sums = DMatrix::zeros(s * s, s * s);
        }
        r.transpose().mul_to(&p, &mut *sums);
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
    with_kernel_sums(model, mesh, |sums| {
        let mut bits = vec![0u64; mesh.len().div_ceil(64)];
        for (word, chunk) in bits.iter_mut().zip(sums.chunks(64)) {
            for (k, f) in chunk.iter().enumerate() {
                *word |= u64::from(*f > model.rho) << k;
            }
        }
        bits
    })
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
