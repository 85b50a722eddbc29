//! Θ_bound, Θ_union and the labels (docs/design.md §7): the mesh spans every user's kept frames;
//! Θ_union is the set of mesh points inside at least one user's fROM; every user gets a
//! label at every Θ_union point. Users are evaluated in parallel; the result does not
//! depend on the thread count.

use crate::grid::{inside_on_mesh, Mesh};
use crate::svm::{OneClassSvm, Point};
use rayon::prelude::*;

/// Per-DOF min/max over all users' frames, meshed with `steps` points per DOF.
pub fn theta_bound<'a>(
    frames: impl IntoIterator<Item = &'a [Point]>,
    steps: usize,
) -> Option<Mesh> {
    let mut min = [f64::INFINITY; 4];
    let mut max = [f64::NEG_INFINITY; 4];
    for f in frames.into_iter().flatten() {
        for d in 0..4 {
            min[d] = min[d].min(f[d]);
            max[d] = max[d].max(f[d]);
        }
    }
    min[0].is_finite().then_some(Mesh { min, max, steps })
}

/// Θ_union: the mesh points inside at least one user's fROM. A user's labels over it are
/// computed when asked for ([`Labelling::user_labels`]), so a release holds the union and
/// a few users' labels at a time, never users × Θ_union.
#[derive(Debug, Clone, PartialEq)]
pub struct Labelling {
    pub mesh: Mesh,
    /// Mesh point ids inside at least one user's fROM, ascending.
    pub union: Vec<u32>,
}

/// One user's labels at the Θ_union points, in union order, one bit each.
#[derive(Debug, Clone, PartialEq)]
pub struct UserLabels {
    bits: Vec<u64>,
    len: usize,
}

impl UserLabels {
    fn collect(labels: impl ExactSizeIterator<Item = bool>) -> UserLabels {
        let len = labels.len();
        let mut bits = vec![0u64; len.div_ceil(64)];
        for (k, inside) in labels.enumerate() {
            bits[k / 64] |= u64::from(inside) << (k % 64);
        }
        UserLabels { bits, len }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The label at the `k`-th Θ_union point.
    pub fn get(&self, k: usize) -> bool {
        k < self.len && self.bits[k / 64] >> (k % 64) & 1 == 1
    }

    pub fn iter(&self) -> impl ExactSizeIterator<Item = bool> + '_ {
        (0..self.len).map(|k| self.get(k))
    }

    /// The labels as 64 to a word, the `k`-th in bit `k % 64` of word `k / 64` (Arrow's
    /// boolean layout); the bits past `len` are 0.
    pub fn words(&self) -> &[u64] {
        &self.bits
    }
}

impl Labelling {
    /// Θ_union of `models` over `mesh`. Each model is evaluated once and only the union of
    /// their insides is kept; OR does not depend on the order, so neither does the result
    /// on the thread count.
    pub fn new(models: &[OneClassSvm], mesh: &Mesh) -> Labelling {
        let words = mesh.len().div_ceil(64);
        let or = |mut acc: Vec<u64>, bits: Vec<u64>| {
            acc.iter_mut().zip(bits).for_each(|(a, b)| *a |= b);
            acc
        };
        let any = models
            .par_iter()
            .map(|m| inside_on_mesh(m, mesh))
            .reduce(|| vec![0u64; words], or);
        let union = (0..mesh.len())
            .filter(|&i| any[i / 64] >> (i % 64) & 1 == 1)
            .map(|i| i as u32)
            .collect();
        Labelling {
            mesh: mesh.clone(),
            union,
        }
    }

    /// Whether mesh point `id` is in Θ_union.
    pub fn contains(&self, id: u32) -> bool {
        self.union.binary_search(&id).is_ok()
    }

    /// `model`'s labels at the Θ_union points (the model evaluated on the mesh again).
    pub fn user_labels(&self, model: &OneClassSvm) -> UserLabels {
        let bits = inside_on_mesh(model, &self.mesh);
        UserLabels::collect(
            self.union
                .iter()
                .map(|&i| bits[i as usize / 64] >> (i % 64) & 1 == 1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::svm::{fit, SvmParams};

    fn user(shift: f64, n: usize) -> Vec<Point> {
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64 * std::f64::consts::TAU;
                [
                    shift + 30.0 * t.cos(),
                    70.0 + 40.0 * t.sin(),
                    10.0 * (3.0 * t).sin(),
                    60.0 + 30.0 * (2.0 * t).cos(),
                ]
            })
            .collect()
    }

    #[test]
    fn the_union_is_every_point_inside_some_user_and_labels_follow_each_model() {
        let users = [user(0.0, 120), user(60.0, 90), user(20.0, 150)];
        let params = SvmParams {
            nu: 0.1,
            ..SvmParams::default()
        };
        let models: Vec<OneClassSvm> = users.iter().map(|u| fit(u, &params).unwrap()).collect();
        let mesh = theta_bound(users.iter().map(Vec::as_slice), 6).unwrap();
        assert_eq!(mesh.min[0], -30.0);
        assert_eq!(mesh.max[0], 90.0);
        let l = Labelling::new(&models, &mesh);
        let labels: Vec<UserLabels> = models.iter().map(|m| l.user_labels(m)).collect();
        for id in 0..mesh.len() {
            let inside: Vec<bool> = models
                .iter()
                .map(|m| m.decision(&mesh.point(id)) > 0.0)
                .collect();
            let k = l.union.binary_search(&(id as u32));
            assert_eq!(k.is_ok(), inside.iter().any(|&b| b), "point {id}");
            if let Ok(k) = k {
                for (u, &want) in inside.iter().enumerate() {
                    assert_eq!(labels[u].get(k), want);
                }
            }
        }
        assert!(!l.union.is_empty() && l.union.len() < mesh.len());
        let one_thread = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(one_thread.install(|| Labelling::new(&models, &mesh)), l);
    }
}
