//! Stable particle handles: generational ids that survive reorders, removals and emitters
//! (see [`Particles::handle`](crate::Particles::handle)).

/// A particle's stable identity: unlike its index, which changes when the arrays are
/// reordered by cell or particles before it are removed, a handle keeps naming the same
/// particle until that particle is removed; after that it names none (it is never reused
/// for another particle, until a slot's 32-bit generation wraps around).
///
/// Get one with [`Particles::handle`](crate::Particles::handle), find the particle's current
/// index with [`Particles::index_of`](crate::Particles::index_of).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParticleHandle {
    slot: u32,
    generation: u32,
}

/// Marks a free slot in [`Handles::slots`].
const FREE: u32 = u32::MAX;

/// The handle table: a slot per live particle (and the freed ones, for reuse).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Handles {
    /// The slot of each particle, by particle index.
    id: Vec<u32>,
    /// Per slot: `[generation, particle index]` (index [`FREE`] when the slot is free).
    slots: Vec<[u32; 2]>,
    /// Free slots, reused last-freed first.
    free: Vec<u32>,
}

impl Handles {
    /// A table for `n` particles, slot `i` for particle `i`.
    pub(crate) fn new(n: usize) -> Self {
        let mut h = Self::default();
        h.push_new(n);
        h
    }

    /// Gives the `count` particles just appended (the last ones) a slot each.
    pub(crate) fn push_new(&mut self, count: usize) {
        for _ in 0..count {
            let index = self.id.len() as u32;
            let slot = match self.free.pop() {
                Some(s) => {
                    self.slots[s as usize][1] = index;
                    s
                }
                None => {
                    self.slots.push([0, index]);
                    (self.slots.len() - 1) as u32
                }
            };
            self.id.push(slot);
        }
    }

    /// The handle of particle `index`, if it exists.
    pub(crate) fn handle(&self, index: usize) -> Option<ParticleHandle> {
        let slot = *self.id.get(index)?;
        Some(ParticleHandle {
            slot,
            generation: self.slots[slot as usize][0],
        })
    }

    /// The current index of the particle `h` names, if it is still alive.
    pub(crate) fn index_of(&self, h: ParticleHandle) -> Option<usize> {
        match self.slots.get(h.slot as usize) {
            Some(&[generation, index]) if generation == h.generation && index != FREE => {
                Some(index as usize)
            }
            _ => None,
        }
    }

    /// Follows a reorder: particle `order[k]` moved to `k`.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        let id: Vec<u32> = order.iter().map(|&i| self.id[i as usize]).collect();
        for (k, &slot) in id.iter().enumerate() {
            self.slots[slot as usize][1] = k as u32;
        }
        self.id = id;
    }

    /// Follows a removal keeping the particles with `keep(i)`, in order: the removed ones'
    /// slots are freed (their generation advances, so their handles name nobody).
    pub(crate) fn retain(&mut self, keep: &impl Fn(usize) -> bool) {
        let mut w = 0;
        for r in 0..self.id.len() {
            let slot = self.id[r];
            if keep(r) {
                self.id[w] = slot;
                self.slots[slot as usize][1] = w as u32;
                w += 1;
            } else {
                self.release(slot);
            }
        }
        self.id.truncate(w);
    }

    /// Frees every slot (all particles removed).
    pub(crate) fn clear(&mut self) {
        for slot in std::mem::take(&mut self.id) {
            self.release(slot);
        }
    }

    fn release(&mut self, slot: u32) {
        let s = &mut self.slots[slot as usize];
        s[0] = s[0].wrapping_add(1);
        s[1] = FREE;
        self.free.push(slot);
    }

    /// Heap bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        (self.id.capacity() + self.free.capacity()) * 4 + self.slots.capacity() * 8
    }

    /// The table as `(slot of each particle, generation of each slot, free slots)`, for
    /// saving.
    #[cfg(feature = "serde")]
    pub(crate) fn to_parts(&self) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
        let generations = self.slots.iter().map(|s| s[0]).collect();
        (self.id.clone(), generations, self.free.clone())
    }

    /// The table of [`to_parts`](Self::to_parts), checked: every particle's slot exists
    /// and is its own, the free slots are exactly the others, each once. `None` if not.
    #[cfg(feature = "serde")]
    pub(crate) fn from_parts(id: Vec<u32>, generations: Vec<u32>, free: Vec<u32>) -> Option<Self> {
        let mut slots: Vec<[u32; 2]> = generations.iter().map(|&g| [g, FREE]).collect();
        for (i, &s) in id.iter().enumerate() {
            let slot = slots.get_mut(s as usize)?;
            if slot[1] != FREE {
                return None;
            }
            slot[1] = i as u32;
        }
        let mut seen = vec![false; slots.len()];
        for &s in &free {
            let taken = slots.get(s as usize)?[1] != FREE;
            if taken || std::mem::replace(&mut seen[s as usize], true) {
                return None;
            }
        }
        (id.len() + free.len() == slots.len()).then_some(Self { id, slots, free })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handles_follow_reorders_and_die_with_their_particle() {
        let mut h = Handles::new(4);
        let third = h.handle(2).unwrap();
        h.permute(&[3, 2, 1, 0]);
        assert_eq!(h.index_of(third), Some(1));
        h.retain(&|i| i != 1);
        assert_eq!(h.index_of(third), None);
        // The freed slot is reused with a new generation: the old handle stays dead.
        h.push_new(1);
        let new = h.handle(3).unwrap();
        assert_ne!(new, third);
        assert_eq!(h.index_of(third), None);
        assert_eq!(h.index_of(new), Some(3));
        h.clear();
        assert_eq!(h.index_of(new), None);
        assert_eq!(h.handle(0), None);
    }
}
