//! Θ_bound, Θ_union and the labels (docs/design.md §7): the mesh spans every user's kept frames;
//! Θ_union is the set of mesh points inside at least one user's fROM; every user gets a
//! label at every Θ_union point. Each user's fROM is evaluated on the mesh once
//! ([`crate::grid::inside_on_mesh`]); Θ_union is the OR of those bits and a user's labels
//! are its bits gathered at Θ_union, so neither depends on the order users come in.

use crate::grid::Mesh;
use crate::svm::Point;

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
/// gathered from its mesh bits when asked for ([`Labelling::user_labels`]), so a release
/// holds the union and a few users' labels at a time, never users × Θ_union.
#[derive(Debug, Clone, PartialEq)]
pub struct Labelling {
    pub mesh: Mesh,
    /// Mesh point ids inside at least one user's fROM, ascending.
    pub union: Vec<u32>,
    /// The same as a bit per mesh point (bit `i % 64` of word `i / 64`).
    mask: Vec<u64>,
}

/// One user's labels at the Θ_union points, in union order, one bit each.
#[derive(Debug, Clone, PartialEq)]
pub struct UserLabels {
    bits: Vec<u64>,
    len: usize,
}

impl UserLabels {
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

    /// How many of the labels are `true`.
    pub fn count_inside(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The labels as 64 to a word, the `k`-th in bit `k % 64` of word `k / 64` (Arrow's
    /// boolean layout); the bits past `len` are 0.
    pub fn words(&self) -> &[u64] {
        &self.bits
    }
}

impl Labelling {
    /// Θ_union over `mesh` from every user's inside bits on it ([`crate::grid::inside_on_mesh`]),
    /// OR-ed together (`any`).
    pub fn from_any(mesh: &Mesh, any: &[u64]) -> Labelling {
        let mut mask = vec![0u64; mesh.len().div_ceil(64)];
        mask.iter_mut().zip(any).for_each(|(m, a)| *m = *a);
        if !mesh.len().is_multiple_of(64) {
            if let Some(last) = mask.last_mut() {
                *last &= (1u64 << (mesh.len() % 64)) - 1;
            }
        }
        let union = (0..mesh.len())
            .filter(|&i| mask[i / 64] >> (i % 64) & 1 == 1)
            .map(|i| i as u32)
            .collect();
        Labelling {
            mesh: mesh.clone(),
            union,
            mask,
        }
    }

    /// Whether mesh point `id` is in Θ_union.
    pub fn contains(&self, id: u32) -> bool {
        let i = id as usize;
        self.mask
            .get(i / 64)
            .is_some_and(|w| w >> (i % 64) & 1 == 1)
    }

    /// A user's labels at the Θ_union points: its inside bits on the mesh
    /// ([`crate::grid::inside_on_mesh`]) gathered at Θ_union, in union order, a word of
    /// the mesh at a time.
    pub fn user_labels(&self, inside: &[u64]) -> UserLabels {
        let len = self.union.len();
        let mut bits = vec![0u64; len.div_ceil(64) + 1];
        let mut at = 0usize;
        for (w, &mask) in self.mask.iter().enumerate() {
            if mask == 0 {
                continue;
            }
            let packed = extract(inside.get(w).copied().unwrap_or(0), mask);
            let (word, shift) = (at / 64, at % 64);
            bits[word] |= packed << shift;
            if shift > 0 {
                bits[word + 1] |= packed >> (64 - shift);
            }
            at += mask.count_ones() as usize;
        }
        bits.truncate(len.div_ceil(64));
        UserLabels { bits, len }
    }
}

/// The bits of `value` where `mask` has a 1, packed into the low bits in order (BMI2's
/// PEXT, where the processor has it).
fn extract(value: u64, mask: u64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("bmi2") {
            // SAFETY: the processor has BMI2, checked above.
            return unsafe { pext(value, mask) };
        }
    }
    extract_bit_by_bit(value, mask)
}

/// [`extract`] one set bit of `mask` at a time.
fn extract_bit_by_bit(value: u64, mask: u64) -> u64 {
    let (mut out, mut m, mut k) = (0u64, mask, 0);
    while m != 0 {
        let low = m.trailing_zeros();
        out |= (value >> low & 1) << k;
        m &= m - 1;
        k += 1;
    }
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "bmi2")]
unsafe fn pext(value: u64, mask: u64) -> u64 {
    std::arch::x86_64::_pext_u64(value, mask)
}

/// Bits OR-ed into `acc`, word by word.
pub fn or_into(acc: &mut [u64], bits: &[u64]) {
    acc.iter_mut().zip(bits).for_each(|(a, b)| *a |= b);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::inside_on_mesh;
    use crate::svm::{fit, OneClassSvm, SvmParams};

    #[test]
    fn extracting_bits_packs_the_masked_ones_in_order() {
        let cases = [
            (0b1011_0110u64, 0b1111_0000u64, 0b1011u64),
            (u64::MAX, 0x8000_0000_0000_0001, 0b11),
            (0x5555_5555_5555_5555, u64::MAX, 0x5555_5555_5555_5555),
            (0b0100, 0b0110, 0b10),
        ];
        for (value, mask, want) in cases {
            assert_eq!(extract(value, mask), want, "{value:#x} {mask:#x}");
            assert_eq!(
                extract_bit_by_bit(value, mask),
                want,
                "{value:#x} {mask:#x}"
            );
        }
    }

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
        let inside: Vec<Vec<u64>> = models.iter().map(|m| inside_on_mesh(m, &mesh)).collect();
        let mut any = vec![0u64; mesh.len().div_ceil(64)];
        inside.iter().for_each(|bits| or_into(&mut any, bits));
        let l = Labelling::from_any(&mesh, &any);
        let labels: Vec<UserLabels> = inside.iter().map(|bits| l.user_labels(bits)).collect();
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
        for (u, user) in labels.iter().enumerate() {
            let inside = (0..mesh.len())
                .filter(|&id| models[u].decision(&mesh.point(id)) > 0.0)
                .count();
            assert_eq!(user.count_inside(), inside, "user {u}");
        }
    }
}
