//! A tripwire on the physics-state readers, for tests that prove a reader works from pixels
//! alone: while a [`PoisonGuard`] lives on a thread, every physics-state reader of `sim`
//! (cube and hand poses, frames, joint positions, fact perception, rendering) panics on that
//! thread, naming what was read.

use std::cell::Cell;

thread_local! {
    static POISONED: Cell<bool> = const { Cell::new(false) };
}

/// Poisons the physics-state readers on this thread until dropped.
pub struct PoisonGuard {
    was: bool,
}

/// Starts poisoning this thread's physics-state readers.
pub fn poison() -> PoisonGuard {
    PoisonGuard { was: POISONED.with(|p| p.replace(true)) }
}

impl Drop for PoisonGuard {
    fn drop(&mut self) {
        let was = self.was;
        POISONED.with(|p| p.set(was));
    }
}

/// Called by each physics-state reader.
#[inline]
pub fn check(reader: &str) {
    if POISONED.with(|p| p.get()) {
        panic!("the physics state was read ({reader}) while poisoned");
    }
}
