//! Each user's fROM on the Θ_bound mesh, evaluated once: a bit per mesh point
//! ([`from::grid::inside_on_mesh`]). Θ_union is their OR and a user's labels are its bits
//! gathered at Θ_union, so the release evaluates every model on the mesh once, and a shard
//! can do it for its users before Θ_union is known. The 2.56 M bits of a 40⁴ mesh are
//! 320 KB; held zstd-compressed they are a few KB, so a release holds every user's.

use crate::DatasetsError;
use from::grid::{inside_on_mesh, Mesh};
use from::labels::{or_into, Labelling, UserLabels};
use from::svm::OneClassSvm;
use rayon::prelude::*;
use std::path::Path;

const ZSTD_LEVEL: i32 = 1;

/// One user's inside bits on the mesh, zstd-compressed.
#[derive(Debug, Clone, PartialEq)]
pub struct Membership {
    packed: Vec<u8>,
}

impl Membership {
    pub fn of(model: &OneClassSvm, mesh: &Mesh) -> Membership {
        Membership::of_words(&inside_on_mesh(model, mesh))
    }

    /// Mesh bits, one per point, packed.
    pub fn of_words(words: &[u64]) -> Membership {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let mut packed = zstd::bulk::compress(&bytes, ZSTD_LEVEL)
            .expect("zstd compresses into a buffer it sizes itself");
        // zstd's buffer is sized for incompressible bits (320 KB); the bits take a few KB.
        packed.shrink_to_fit();
        Membership { packed }
    }

    /// A membership as [`Membership::packed`] gave it; checked when its bits are read.
    pub fn from_packed(packed: Vec<u8>) -> Membership {
        Membership { packed }
    }

    pub fn packed(&self) -> &[u8] {
        &self.packed
    }

    /// The bits, one per point of `mesh`; `source` names where they were read from when
    /// they are not whole.
    pub fn bits(&self, mesh: &Mesh, source: &Path) -> Result<Vec<u64>, DatasetsError> {
        let words = mesh.len().div_ceil(64);
        let bytes = zstd::bulk::decompress(&self.packed, words * 8)
            .ok()
            .filter(|b| b.len() == words * 8)
            .ok_or_else(|| {
                DatasetsError::refused(
                    source,
                    format!("a mesh membership is not {words} words of zstd-compressed bits"),
                )
            })?;
        Ok(bytes
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }

    /// The user's labels at the Θ_union points of `labelling`.
    pub fn labels(
        &self,
        labelling: &Labelling,
        source: &Path,
    ) -> Result<UserLabels, DatasetsError> {
        Ok(labelling.user_labels(&self.bits(&labelling.mesh, source)?))
    }
}

/// Every model's membership on `mesh`, on all threads, in model order.
pub fn memberships(models: &[&OneClassSvm], mesh: &Mesh) -> Vec<Membership> {
    models.par_iter().map(|m| Membership::of(m, mesh)).collect()
}

/// Θ_union of `memberships` on `mesh`: the OR of their bits (in any order, the same).
pub fn union(
    mesh: &Mesh,
    memberships: &[Membership],
    source: &Path,
) -> Result<Labelling, DatasetsError> {
    Ok(Labelling::from_any(mesh, &any(mesh, memberships, source)?))
}

/// The OR of `memberships`' bits on `mesh`: the points inside any of them.
pub fn any(
    mesh: &Mesh,
    memberships: &[Membership],
    source: &Path,
) -> Result<Vec<u64>, DatasetsError> {
    let words = mesh.len().div_ceil(64);
    let any = memberships
        .par_iter()
        .try_fold(
            || vec![0u64; words],
            |mut acc, m| {
                or_into(&mut acc, &m.bits(mesh, source)?);
                Ok::<_, DatasetsError>(acc)
            },
        )
        .try_reduce(
            || vec![0u64; words],
            |mut a, b| {
                or_into(&mut a, &b);
                Ok(a)
            },
        )?;
    Ok(any)
}
