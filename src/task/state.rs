//! A state: a packed bitset over the task's facts.

use super::FactId;

#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct State {
    words: Vec<u64>,
}

impl State {
    pub fn empty(num_facts: usize) -> Self {
        State { words: vec![0; num_facts.div_ceil(64)] }
    }

    pub fn from_facts(num_facts: usize, facts: &[FactId]) -> Self {
        let mut s = State::empty(num_facts);
        for &f in facts {
            s.set(f, true);
        }
        s
    }

    #[inline]
    pub fn get(&self, f: FactId) -> bool {
        let i = f as usize;
        self.words[i / 64] >> (i % 64) & 1 == 1
    }

    #[inline]
    pub fn set(&mut self, f: FactId, value: bool) {
        let i = f as usize;
        if value {
            self.words[i / 64] |= 1 << (i % 64);
        } else {
            self.words[i / 64] &= !(1 << (i % 64));
        }
    }

    /// The packed words (for hashing into a state registry).
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub fn from_words(words: Vec<u64>) -> Self {
        State { words }
    }

    /// The facts that are true, ascending.
    pub fn facts(&self) -> impl Iterator<Item = FactId> + '_ {
        self.words.iter().enumerate().flat_map(|(wi, &w)| {
            let mut w = w;
            std::iter::from_fn(move || {
                if w == 0 {
                    return None;
                }
                let b = w.trailing_zeros();
                w &= w - 1;
                Some((wi * 64) as FactId + b)
            })
        })
    }
}
