//! Θ_union and the release's labels as bitsets: one bit per Θ_union point per user, so the
//! 42 M labels of a full-scale release take 5 MB and a fold is scored with popcounts. The
//! tables are read batch by batch, only the columns needed.

use crate::ResearchError;
use arrow_array::{BooleanArray, StringArray, UInt32Array};
use release_reader::read::Release;
use release_reader::scan::{batches, column};
use schema::tables::{GRID_ID, IN_UNION, LABEL, USER_ID};
use schema::Table;
use std::collections::HashMap;

/// A fixed-length set of bits, one per Θ_union point.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bits {
    words: Vec<u64>,
    len: usize,
}

impl Bits {
    pub fn new(len: usize) -> Bits {
        Bits {
            words: vec![0; len.div_ceil(64)],
            len,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn set(&mut self, i: usize) {
        self.words[i / 64] |= 1 << (i % 64);
    }

    /// The bits, 64 to a word, bit i in word i / 64 at position i % 64.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub fn get(&self, i: usize) -> bool {
        self.words[i / 64] >> (i % 64) & 1 == 1
    }

    pub fn count(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Bits set in both.
    pub fn count_and(&self, other: &Bits) -> u64 {
        let both = self.words.iter().zip(&other.words);
        both.map(|(a, b)| u64::from((a & b).count_ones())).sum()
    }

    /// The first position whose bit is not set.
    pub fn first_clear(&self) -> Option<usize> {
        (0..self.len).find(|&i| !self.get(i))
    }

    /// Positions whose bit is set, in order.
    pub fn ones(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(k, &w)| {
            let mut w = w;
            std::iter::from_fn(move || {
                (w != 0).then(|| {
                    let bit = w.trailing_zeros() as usize;
                    w &= w - 1;
                    64 * k + bit
                })
            })
        })
    }
}

/// Θ_union: the mesh points inside at least one user's fROM, in grid_id order.
pub struct Union {
    pub grid_ids: Vec<u32>,
    /// Position in `grid_ids` of every mesh grid_id; `NOT_IN_UNION` outside Θ_union.
    position: Vec<u32>,
}

const NOT_IN_UNION: u32 = u32::MAX;

impl Union {
    pub fn read(release: &Release) -> Result<Union, ResearchError> {
        let path = release.checked_path(Table::Grid)?;
        let mut grid_ids = Vec::new();
        let mut position = Vec::new();
        for batch in batches(&path, &[GRID_ID, IN_UNION])? {
            let batch = batch?;
            let ids = column::<UInt32Array>(&path, &batch, GRID_ID)?;
            let inside = column::<BooleanArray>(&path, &batch, IN_UNION)?;
            for (id, inside) in ids.values().iter().zip(inside.iter()) {
                let id = *id as usize;
                if position.len() <= id {
                    position.resize(id + 1, NOT_IN_UNION);
                }
                if inside == Some(true) {
                    position[id] = grid_ids.len() as u32;
                    grid_ids.push(id as u32);
                }
            }
        }
        Ok(Union { grid_ids, position })
    }

    pub fn len(&self) -> usize {
        self.grid_ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.grid_ids.is_empty()
    }

    /// The position of `grid_id` in Θ_union, or `None` outside it.
    pub fn position(&self, grid_id: u64) -> Option<usize> {
        let p = *self.position.get(usize::try_from(grid_id).ok()?)?;
        (p != NOT_IN_UNION).then_some(p as usize)
    }
}

/// Every user's labels over Θ_union, users in the release's takes order.
pub struct LabelBook {
    pub users: Vec<String>,
    pub truth: Vec<Bits>,
    index: HashMap<String, usize>,
}

impl LabelBook {
    pub fn read(release: &Release, union: &Union) -> Result<LabelBook, ResearchError> {
        let path = release.checked_path(Table::Labels)?;
        let mut book = LabelBook {
            users: Vec::new(),
            truth: Vec::new(),
            index: HashMap::new(),
        };
        for batch in batches(&path, &[USER_ID, GRID_ID, LABEL])? {
            let batch = batch?;
            let users = column::<StringArray>(&path, &batch, USER_ID)?;
            let ids = column::<UInt32Array>(&path, &batch, GRID_ID)?;
            let labels = column::<BooleanArray>(&path, &batch, LABEL)?;
            let mut current: Option<(&str, usize)> = None;
            for row in 0..batch.num_rows() {
                let user = users.value(row);
                let u = match current {
                    Some((name, u)) if name == user => u,
                    _ => book.user_or_add(user, union.len()),
                };
                current = Some((user, u));
                let Some(p) = union.position(u64::from(ids.value(row))) else {
                    return Err(ResearchError::refused(
                        &path,
                        format!("grid_id {} is not in Θ_union", ids.value(row)),
                    ));
                };
                if labels.value(row) {
                    book.truth[u].set(p);
                }
            }
        }
        Ok(book)
    }

    fn user_or_add(&mut self, user: &str, points: usize) -> usize {
        if let Some(&u) = self.index.get(user) {
            return u;
        }
        self.index.insert(user.to_string(), self.users.len());
        self.users.push(user.to_string());
        self.truth.push(Bits::new(points));
        self.users.len() - 1
    }

    pub fn user(&self, user_id: &str) -> Option<usize> {
        self.index.get(user_id).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_count_what_is_set_and_what_two_sets_share() {
        let mut a = Bits::new(130);
        let mut b = Bits::new(130);
        for i in [0, 63, 64, 129] {
            a.set(i);
        }
        for i in [63, 100, 129] {
            b.set(i);
        }
        assert_eq!((a.count(), b.count(), a.count_and(&b)), (4, 3, 2));
        assert_eq!(a.ones().collect::<Vec<_>>(), [0, 63, 64, 129]);
        assert!(a.get(64) && !a.get(65));
        assert_eq!(a.first_clear(), Some(1));
    }
}
