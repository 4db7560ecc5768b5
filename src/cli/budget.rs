//! Whole-run limits of `cogent plan`: `--time-limit` and `--memory-limit` bound parsing,
//! grounding, search and validation together, and an overrun exits with code 12 naming the
//! phase that ran out.
//!
//! The planner stops cooperatively at the deadline (grounding and search check it while they
//! enumerate); a watchdog thread ends the run shortly after the deadline whatever it is doing.
//! Memory is the heap in use, counted by [`CountingAlloc`] (the binary's global allocator): an
//! allocation that would pass the limit ends the run at once, before it is made, with a message
//! written without allocating.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::planner::Phase;

/// Heap bytes in use (only counted when [`CountingAlloc`] is the global allocator).
static IN_USE: AtomicUsize = AtomicUsize::new(0);
/// Heap limit in bytes (`usize::MAX`: none).
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);
/// The limit as given, in MB, for the message.
static LIMIT_MB: AtomicUsize = AtomicUsize::new(0);
/// The phase now running (a [`Phase`] as `u8`).
static PHASE: AtomicU8 = AtomicU8::new(0);
/// Whether the run prints JSON (an overrun then also prints a JSON object on stdout).
static JSON: AtomicBool = AtomicBool::new(false);
/// Set by the first allocation through [`CountingAlloc`].
static COUNTING: AtomicBool = AtomicBool::new(false);

const PHASES: [Phase; 4] = [Phase::Parse, Phase::Ground, Phase::Search, Phase::Validate];

/// The system allocator, counting the heap in use and enforcing `--memory-limit`.
pub struct CountingAlloc;

impl CountingAlloc {
    /// Counts `size` more bytes; ends the run when that passes the limit.
    fn charge(size: usize) {
        let now = IN_USE.fetch_add(size, Ordering::Relaxed).saturating_add(size);
        if now > LIMIT.load(Ordering::Relaxed) {
            out_of_memory();
        }
    }
}

// SAFETY: every call is forwarded unchanged to `System`; the bookkeeping only reads and writes
// atomics, and the overrun path writes to fd 2 (and 1) and calls `_exit` without allocating.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !COUNTING.load(Ordering::Relaxed) {
            COUNTING.store(true, Ordering::Relaxed);
        }
        Self::charge(layout.size());
        // SAFETY: same layout contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::charge(layout.size());
        // SAFETY: same layout contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout` (all our allocations are).
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            Self::charge(new_size - layout.size());
        }
        // SAFETY: forwarded with the caller's guarantees.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            if new_size > layout.size() {
                IN_USE.fetch_sub(new_size - layout.size(), Ordering::Relaxed);
            }
        } else if new_size < layout.size() {
            IN_USE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        p
    }
}

/// Records the phase now running (named when a limit runs out).
pub fn enter(phase: Phase) {
    PHASE.store(phase as u8, Ordering::Relaxed);
}

fn phase() -> Phase {
    PHASES.get(PHASE.load(Ordering::Relaxed) as usize).copied().unwrap_or(Phase::Parse)
}

/// Whether heap use is being counted (the binary installs [`CountingAlloc`]).
pub fn counting() -> bool {
    COUNTING.load(Ordering::Relaxed)
}

/// Heap bytes in use now.
pub fn heap_in_use() -> usize {
    IN_USE.load(Ordering::Relaxed)
}

/// Sets the heap limit, in MB above what is in use now (the program itself).
pub fn limit_memory(mb: u64) {
    let bytes = usize::try_from(mb.saturating_mul(1 << 20)).unwrap_or(usize::MAX);
    LIMIT_MB.store(usize::try_from(mb).unwrap_or(usize::MAX), Ordering::Relaxed);
    LIMIT.store(heap_in_use().saturating_add(bytes), Ordering::Relaxed);
}

/// Whether an overrun also prints a JSON object on stdout.
pub fn set_json(json: bool) {
    JSON.store(json, Ordering::Relaxed);
}

/// The JSON object printed on an overrun.
fn overrun_json(limit: &str, phase: Phase) -> String {
    serde_json::json!({ "status": "limit", "limit": limit, "phase": phase.as_str() }).to_string()
}

/// Starts the watchdog: `grace` after `deadline` it ends the run with exit code 12, naming the
/// phase. The planner itself stops at the deadline, so the watchdog only fires when a phase
/// does not check it.
pub fn watch_deadline(deadline: Instant, seconds: f64, grace: Duration) {
    std::thread::spawn(move || {
        let end = deadline + grace;
        loop {
            let now = Instant::now();
            if now >= end {
                break;
            }
            std::thread::sleep(end - now);
        }
        let phase = phase();
        if JSON.load(Ordering::Relaxed) {
            println!("{}", overrun_json("time", phase));
        }
        eprintln!("error: the time limit of {seconds} s ran out while {}", phase.doing());
        std::process::exit(super::exit::LIMIT);
    });
}

/// Ends the run for an allocation past the memory limit, without allocating.
fn out_of_memory() -> ! {
    LIMIT.store(usize::MAX, Ordering::Relaxed);
    let phase = phase();
    let mut buf = [0u8; 256];
    let mut len = 0;
    let mut put = |bytes: &[u8]| {
        for &b in bytes {
            if len < buf.len() {
                buf[len] = b;
                len += 1;
            }
        }
    };
    if JSON.load(Ordering::Relaxed) {
        put(b"{\"status\":\"limit\",\"limit\":\"memory\",\"phase\":\"");
        put(phase.as_str().as_bytes());
        put(b"\"}\n");
        // SAFETY: writing an initialised stack buffer to stdout.
        unsafe { libc::write(1, buf.as_ptr().cast(), len) };
        len = 0;
    }
    let mut put = |bytes: &[u8]| {
        for &b in bytes {
            if len < buf.len() {
                buf[len] = b;
                len += 1;
            }
        }
    };
    put(b"error: the memory limit of ");
    let mut digits = [0u8; 20];
    let mut n = LIMIT_MB.load(Ordering::Relaxed);
    let mut k = digits.len();
    loop {
        k -= 1;
        digits[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 || k == 0 {
            break;
        }
    }
    put(&digits[k..]);
    put(b" MB ran out while ");
    put(phase.doing().as_bytes());
    put(b"\n");
    // SAFETY: writing an initialised stack buffer to stderr, then ending the process at once
    // (no destructors, no allocation).
    unsafe {
        libc::write(2, buf.as_ptr().cast(), len);
        libc::_exit(super::exit::LIMIT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrun_json_names_the_phase() {
        let v: serde_json::Value =
            serde_json::from_str(&overrun_json("time", Phase::Ground)).unwrap();
        assert_eq!(v["status"], "limit");
        assert_eq!(v["limit"], "time");
        assert_eq!(v["phase"], "ground");
    }
}
