//! Frame rows written straight into the take's tracks. A batch of blocks is parsed in
//! parallel, each block into its own share of every track's spare capacity: a block has
//! at most as many rows as lines, so a share of its line count holds them, row k at slot
//! k. Once every block of the batch is read, the rows are closed up in file order (only a
//! block with blank lines leaves a gap to close) and the tracks' lengths set. No row
//! passes through a buffer of its own on the way, and the tracks' fresh pages are first
//! touched by the threads that parse, not by one that appends.

use super::{Channel, ChannelKind, Header, Target};
use crate::{FileError, Location, Take};
use std::mem::MaybeUninit;
use std::path::Path;

/// Where one channel's values go.
enum Track<'t> {
    Quaternions(&'t mut Vec<[f64; 4]>),
    Points(&'t mut Vec<[f64; 3]>),
    Unused,
}

/// The take's per-frame vectors, one for each channel in the header's order.
pub(super) struct Tracks<'t> {
    frames: &'t mut Vec<i64>,
    times: &'t mut Vec<f64>,
    channels: Vec<Track<'t>>,
}

/// One block's share of the tracks, and how many of its rows are written.
pub(super) struct BlockRows<'t> {
    rows: usize,
    frames: &'t mut [MaybeUninit<i64>],
    times: &'t mut [MaybeUninit<f64>],
    channels: Vec<Slots<'t>>,
}

enum Slots<'t> {
    Quaternions(&'t mut [MaybeUninit<[f64; 4]>]),
    Points(&'t mut [MaybeUninit<[f64; 3]>]),
    Unused,
}

impl<'t> Tracks<'t> {
    /// The tracks `channels` write to. Two columns may name one track (`Bone` `B` and
    /// `Bone` `B:B` are one bone); the second is refused, naming its column.
    pub(super) fn of(
        path: &Path,
        header: &Header,
        take: &'t mut Take,
        channels: &[Channel],
    ) -> Result<Tracks<'t>, FileError> {
        let bones = take.bones.len();
        let rigid = take.bones.iter_mut().chain(take.rigid_bodies.iter_mut());
        let (mut rotations, mut rigid_positions): (Vec<_>, Vec<_>) = rigid
            .map(|t| (Some(&mut t.rotation), Some(&mut t.position)))
            .unzip();
        let mut markers: Vec<_> = take
            .markers
            .iter_mut()
            .map(|m| Some(&mut m.position))
            .collect();
        let tracks = channels.iter().map(|c| {
            let rigid = match c.target {
                Target::Bone(i) => Some(i),
                Target::RigidBody(i) => Some(bones + i),
                _ => None,
            };
            let track = match (&c.kind, rigid, &c.target) {
                (ChannelKind::Rotation, Some(i), _) => rotations[i].take().map(Track::Quaternions),
                (ChannelKind::Position, Some(i), _) => rigid_positions[i].take().map(Track::Points),
                (ChannelKind::Position, None, Target::Marker(i)) => {
                    markers[*i].take().map(Track::Points)
                }
                _ => Some(Track::Unused),
            };
            track.ok_or_else(|| {
                FileError::invalid(
                    path,
                    Location::cell(header.type_line, header.describe(c.first)),
                    "this column names the same track as an earlier one (a name with and \
                     without its asset prefix?); rename one of them and export again",
                )
            })
        });
        Ok(Tracks {
            channels: tracks.collect::<Result<_, _>>()?,
            frames: &mut take.frames,
            times: &mut take.times,
        })
    }

    /// Each block's share, for blocks of `lines` lines.
    pub(super) fn shares(&mut self, lines: &[usize]) -> Vec<BlockRows<'_>> {
        let frames = spare_shares(self.frames, lines);
        let times = spare_shares(self.times, lines);
        let mut blocks: Vec<BlockRows> = frames
            .into_iter()
            .zip(times)
            .map(|(frames, times)| BlockRows {
                rows: 0,
                frames,
                times,
                channels: Vec::with_capacity(self.channels.len()),
            })
            .collect();
        for track in &mut self.channels {
            let slots: Vec<Slots> = match track {
                Track::Quaternions(v) => spare_shares(v, lines)
                    .into_iter()
                    .map(Slots::Quaternions)
                    .collect(),
                Track::Points(v) => spare_shares(v, lines)
                    .into_iter()
                    .map(Slots::Points)
                    .collect(),
                Track::Unused => lines.iter().map(|_| Slots::Unused).collect(),
            };
            for (block, slots) in blocks.iter_mut().zip(slots) {
                block.channels.push(slots);
            }
        }
        blocks
    }

    /// The rows of blocks of `lines` lines, of which `rows` were written, made part of the
    /// tracks in block order.
    pub(super) fn commit(&mut self, lines: &[usize], rows: &[usize]) {
        commit(self.frames, lines, rows);
        commit(self.times, lines, rows);
        for track in &mut self.channels {
            match track {
                Track::Quaternions(v) => commit(v, lines, rows),
                Track::Points(v) => commit(v, lines, rows),
                Track::Unused => {}
            }
        }
    }
}

impl BlockRows<'_> {
    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    /// Writes the next row: `value(c)` is channel c's value (a quaternion, or a point in
    /// its first three), asked of every channel in order, even one whose values are not
    /// kept. The row counts only if every channel gave one; `false` leaves it unwritten.
    #[inline(always)]
    pub(super) fn push_row(
        &mut self,
        frame: i64,
        time: f64,
        mut value: impl FnMut(usize) -> Option<[f64; 4]>,
    ) -> bool {
        let k = self.rows;
        for (c, slots) in self.channels.iter_mut().enumerate() {
            let Some(v) = value(c) else {
                return false;
            };
            match slots {
                Slots::Quaternions(s) => s[k] = MaybeUninit::new(v),
                Slots::Points(s) => s[k] = MaybeUninit::new([v[0], v[1], v[2]]),
                Slots::Unused => {}
            }
        }
        self.frames[k] = MaybeUninit::new(frame);
        self.times[k] = MaybeUninit::new(time);
        self.rows += 1;
        true
    }
}

/// `v`'s spare capacity, after room is made, cut into consecutive shares of `sizes`.
fn spare_shares<'v, T>(v: &'v mut Vec<T>, sizes: &[usize]) -> Vec<&'v mut [MaybeUninit<T>]> {
    let total = sizes.iter().sum();
    v.reserve(total);
    let mut rest = &mut v.spare_capacity_mut()[..total];
    sizes
        .iter()
        .map(|&n| {
            let (share, tail) = std::mem::take(&mut rest).split_at_mut(n);
            rest = tail;
            share
        })
        .collect()
}

/// The first `rows[i]` slots of each share (of `sizes[i]`) of `v`'s spare capacity,
/// moved down to follow each other, then counted in `v`'s length.
fn commit<T: Copy>(v: &mut Vec<T>, sizes: &[usize], rows: &[usize]) {
    let spare = v.spare_capacity_mut();
    let (mut from, mut to) = (0, 0);
    for (&size, &written) in sizes.iter().zip(rows) {
        if from != to {
            spare.copy_within(from..from + written, to);
        }
        from += size;
        to += written;
    }
    // SAFETY: `spare_shares` cut these shares from the spare capacity, in order, and the
    // block of share i wrote its first rows[i] slots (`BlockRows::push_row` counts a row
    // only once its frame, time and every channel's value are written; a batch with a
    // failed block is never committed). Moved down in order, they are the first `to`.
    unsafe { v.set_len(v.len() + to) };
}
