//! A counting global allocator for test binaries and the fuzzer: it counts allocations,
//! the largest single one and the peak of live bytes.
//!
//! For the fuzzer it also owns the "never allocate what a header merely claims" check: every allocation is
//! counted, and one larger than [`SINGLE_LIMIT`] or a live total above [`TOTAL_LIMIT`] is
//! recorded as an over-allocation for the input being read. Such an allocation is still
//! served when it is below [`HARD_LIMIT`], so that the run can go on and report it; above
//! that it is refused, after [`set_refusal_hook`]'s hook has saved the input, and the
//! process aborts (Rust's stable allocation-failure handling). What counts as a crash is
//! decided by the harness (relief-fuzz's `targets`); this module only counts. The limits are far
//! above anything a test binary allocates, so tests use it to measure alone.
//!
//! Declare it in a binary with `#[global_allocator] static A: CountingAlloc = CountingAlloc;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A single allocation above this is an over-allocation (512 MiB).
pub const SINGLE_LIMIT: usize = 512 << 20;
/// Live bytes above this are an over-allocation (1 GiB).
pub const TOTAL_LIMIT: usize = 1 << 30;
/// Allocations above this are refused, which aborts the process (4 GiB).
pub const HARD_LIMIT: usize = 4 << 30;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static LARGEST: AtomicUsize = AtomicUsize::new(0);
static COUNT: AtomicUsize = AtomicUsize::new(0);
static HOOK: std::sync::OnceLock<fn(usize)> = std::sync::OnceLock::new();

thread_local! {
    /// Set while the refusal hook runs on this thread: its own allocations pass unchecked.
    static IN_HOOK: Cell<bool> = const { Cell::new(false) };
}

/// The counting allocator (wraps [`System`]).
pub struct CountingAlloc;

/// What was allocated since the last [`reset`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Usage {
    /// The largest single allocation, in bytes.
    pub largest: usize,
    /// The most bytes live at once.
    pub peak: usize,
    /// How many allocations and reallocations were asked for.
    pub count: usize,
}

impl Usage {
    /// Whether this breaks [`SINGLE_LIMIT`] or [`TOTAL_LIMIT`].
    pub fn over(&self) -> bool {
        self.largest > SINGLE_LIMIT || self.peak > TOTAL_LIMIT
    }
}

/// Start counting the allocations, the largest one and the peak afresh (the peak starts at
/// what is live now).
pub fn reset() {
    LARGEST.store(0, Ordering::Relaxed);
    COUNT.store(0, Ordering::Relaxed);
    PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
}

/// What was allocated since the last [`reset`].
pub fn usage() -> Usage {
    Usage {
        largest: LARGEST.load(Ordering::Relaxed),
        peak: PEAK.load(Ordering::Relaxed),
        count: COUNT.load(Ordering::Relaxed),
    }
}

/// A function called (once per refusal, with the size asked for) before an allocation
/// above [`HARD_LIMIT`] is refused and the process aborts: the harness saves the input.
pub fn set_refusal_hook(hook: fn(usize)) {
    let _ = HOOK.set(hook);
}

fn count(size: usize) -> bool {
    if IN_HOOK.with(Cell::get) {
        return true;
    }
    LARGEST.fetch_max(size, Ordering::Relaxed);
    COUNT.fetch_add(1, Ordering::Relaxed);
    let live = LIVE.fetch_add(size, Ordering::Relaxed) + size;
    PEAK.fetch_max(live, Ordering::Relaxed);
    if size > HARD_LIMIT || live > HARD_LIMIT {
        LIVE.fetch_sub(size, Ordering::Relaxed);
        if let Some(hook) = HOOK.get() {
            IN_HOOK.with(|h| h.set(true));
            hook(size);
            IN_HOOK.with(|h| h.set(false));
        }
        return false;
    }
    true
}

fn uncount(size: usize) {
    if !IN_HOOK.with(Cell::get) {
        LIVE.fetch_sub(size, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded to `System` with the same layout; the counters are
// atomics and the hook's own allocations are not counted (nor refused).
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !count(layout.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if p.is_null() {
            uncount(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !count(layout.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(layout) };
        if p.is_null() {
            uncount(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        uncount(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let old = layout.size();
        if new_size <= old && !IN_HOOK.with(Cell::get) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        if new_size > old && !count(new_size - old) {
            return std::ptr::null_mut();
        }
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            if new_size > old {
                uncount(new_size - old);
            }
        } else if new_size < old {
            uncount(old - new_size);
        }
        p
    }
}
