//! What a rank holds, in bytes: its block's arrays by part
//! ([`Dom::block_parts`], summed in [`Dom::block_bytes`]) and the
//! whole-scene items it keeps ([`Dom::scene_bytes`]).

use super::{Dom, Wire};

/// Bytes allocated by a vector (its capacity).
fn b<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

impl<R: Wire> Dom<R> {
    /// Bytes this rank allocated for its block (capacities), by part
    /// ([`crate::BLOCK_PARTS`]): the local state of its own particles and ghosts;
    /// the grid and the contact buffers; the accumulator; the exchange
    /// lists and buffers; the user indices, own flags and cells of the
    /// slots (and the grid's labels of them); the scratch arrays of the
    /// compactions and permutations; the bars and anchors held; this
    /// substep's local constraint lists — everything whose size follows
    /// the block's count.
    pub fn block_parts(&self) -> [usize; crate::BLOCK_PARTS.len()] {
        let halo: usize = (self.refreshes.iter())
            .map(|h| {
                b(&h.peers_out)
                    + b(&h.peers_in)
                    + (h.send.iter().chain(&h.recv)).map(b).sum::<usize>()
                    + (h.sendbuf.iter().chain(&h.recvbuf)).map(b).sum::<usize>()
            })
            .sum();
        let accum = if self.accum_len == usize::MAX {
            0
        } else {
            self.accum_len * (std::mem::size_of::<R::V>() + 4)
        };
        [
            self.state.bytes(),
            self.grid_bytes(),
            accum,
            halo,
            b(&self.user)
                + b(&self.is_own)
                + b(&self.grid_user)
                + b(&self.grid_is_own)
                + b(&self.own_cells)
                + b(&self.kind_runs),
            b(&self.by_user)
                + b(&self.kept)
                + b(&self.scratch_vectors)
                + b(&self.scratch_u32)
                + b(&self.scratch_bools)
                + b(&self.scratch_scalars),
            b(&self.bars) + b(&self.anchors),
            b(&self.local_bars)
                + b(&self.local_anchors)
                + b(&self.local_guides)
                + b(&self.constraint_labels),
        ]
    }

    /// Bytes this rank allocated for its block: the sum of
    /// [`Dom::block_parts`].
    pub fn block_bytes(&self) -> usize {
        self.block_parts().iter().sum()
    }

    /// Bytes this rank holds per item of the whole scene, the same on every
    /// rank: the guides and the colliders (the bars and anchors are
    /// distributed, in [`Dom::block_bytes`]). [`particula_core::host::Host`]
    /// keeps no [`particula_core::Plan`] here, only its settings.
    pub fn scene_bytes(&self) -> usize {
        b(&self.model.bars)
            + b(&self.model.anchors)
            + b(&self.model.guides)
            + b(&self.model.colliders)
    }
}
