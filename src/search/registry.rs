//! A state registry: packed states interned in one contiguous arena, found again through an
//! open-addressing hash index of state ids. Millions of states fit: a state costs its words
//! plus about two `u32` slots of index.

/// Dense id of a registered state (registration order).
pub type StateId = u32;

const EMPTY: u32 = u32::MAX;

/// Interns packed states (`&[u64]` of a fixed length) and hands out dense ids.
#[derive(Clone, Debug)]
pub struct StateRegistry {
    words: usize,
    arena: Vec<u64>,
    table: Vec<u32>,
    len: usize,
}

#[inline]
fn hash_words(words: &[u64]) -> u64 {
    let mut h: u64 = 0x243f_6a88_85a3_08d3;
    for &w in words {
        h = (h.rotate_left(5) ^ w).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    // fmix64 finaliser: spread the high bits into the low ones used by the mask.
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h
}

impl StateRegistry {
    /// A registry for states of `words` packed words each.
    pub fn new(words: usize) -> Self {
        StateRegistry { words, arena: Vec::new(), table: vec![EMPTY; 1024], len: 0 }
    }

    /// Number of registered states.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The packed words of state `id`.
    #[inline]
    pub fn get(&self, id: StateId) -> &[u64] {
        let start = id as usize * self.words;
        &self.arena[start..start + self.words]
    }

    /// The id of `state` and whether it was new.
    pub fn insert(&mut self, state: &[u64]) -> (StateId, bool) {
        debug_assert_eq!(state.len(), self.words);
        if (self.len + 1) * 2 > self.table.len() {
            self.grow();
        }
        let mask = self.table.len() - 1;
        let mut slot = hash_words(state) as usize & mask;
        loop {
            let id = self.table[slot];
            if id == EMPTY {
                let id = self.len as StateId;
                self.table[slot] = id;
                self.arena.extend_from_slice(state);
                self.len += 1;
                return (id, true);
            }
            if self.get(id) == state {
                return (id, false);
            }
            slot = (slot + 1) & mask;
        }
    }

    /// The id of `state` if registered.
    pub fn find(&self, state: &[u64]) -> Option<StateId> {
        let mask = self.table.len() - 1;
        let mut slot = hash_words(state) as usize & mask;
        loop {
            let id = self.table[slot];
            if id == EMPTY {
                return None;
            }
            if self.get(id) == state {
                return Some(id);
            }
            slot = (slot + 1) & mask;
        }
    }

    fn grow(&mut self) {
        let size = self.table.len() * 2;
        let mask = size - 1;
        let mut table = vec![EMPTY; size];
        for id in 0..self.len as StateId {
            let mut slot = hash_words(self.get(id)) as usize & mask;
            while table[slot] != EMPTY {
                slot = (slot + 1) & mask;
            }
            table[slot] = id;
        }
        self.table = table;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interns_and_finds_many_states() {
        let mut reg = StateRegistry::new(2);
        for i in 0..5000u64 {
            let (id, new) = reg.insert(&[i, i * 7]);
            assert!(new);
            assert_eq!(id as u64, i);
        }
        for i in 0..5000u64 {
            assert_eq!(reg.insert(&[i, i * 7]), (i as u32, false));
            assert_eq!(reg.get(i as u32), &[i, i * 7]);
        }
        assert_eq!(reg.find(&[1, 1]), None);
        assert_eq!(reg.len(), 5000);
    }

    #[test]
    fn zero_word_states_are_one_state() {
        let mut reg = StateRegistry::new(0);
        assert_eq!(reg.insert(&[]), (0, true));
        assert_eq!(reg.insert(&[]), (0, false));
    }
}
