//! Runs one fuzz input under bounds: a time limit (no hang) and a bound on the memory
//! it takes (the process's peak resident set grown while it ran), and says which
//! bound it broke. Shared by the fuzz targets of the compiler (`fuzz_front_end.rs`) and
//! of the runtime's wire (`runtime/tests/fuzz_wire.rs`, which includes this file).
//!
//! Why the peak resident set and not an allocator. The workspace forbids unsafe code
//! and a counting global allocator needs it (or a dependency for that alone); Linux
//! gives the peak resident set of the process (`VmHWM`) and lets the process reset it
//! (writing `5` to `/proc/self/clear_refs`). Reset before the input, read after: the
//! growth is what the input needed beyond what the process already held, an upper
//! bound of its allocations that stayed resident at once. Elsewhere than on Linux the
//! memory bound is not measured (the time bound still is). The inputs of one binary
//! run one at a time ([`bounded`] holds a lock), so no other test's memory is counted.

use std::sync::Mutex;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One input at a time in the whole test binary.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The stack of the thread an input runs on: the default of a test thread, so that
/// too deep a recursion shows here as it would for a user.
const INPUT_STACK: usize = 2 << 20;

/// What running one input took.
#[derive(Clone, Copy, Debug)]
pub struct Took {
    pub time: Duration,
    /// Growth of the peak resident set, bytes (`None` where it is not measured).
    pub memory: Option<u64>,
}

/// `VmHWM` or `VmRSS` of this process, bytes.
fn status_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Resets the peak resident set to the current one; false where it cannot.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Runs `input` on a thread of its own; panics (failing the test) if it panics, runs
/// longer than `time`, or grows the peak resident set by more than `memory` bytes.
/// `what` names the input in the message.
pub fn bounded<T: Send + 'static>(
    what: &str,
    time: Duration,
    memory: u64,
    input: impl FnOnce() -> T + Send + 'static,
) -> (T, Took) {
    let _one = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let measured = reset_peak();
    let before = status_kib("VmRSS").filter(|_| measured);
    let (tx, rx) = mpsc::channel();
    let began = Instant::now();
    let worker = std::thread::Builder::new()
        .stack_size(INPUT_STACK)
        .spawn(move || {
            // The receiver is gone only if the input ran out of time: nothing to tell.
            let _ = tx.send(input());
        })
        .expect("spawn the input's thread");
    let out = match rx.recv_timeout(time) {
        Ok(out) => out,
        Err(mpsc::RecvTimeoutError::Timeout) => {
            panic!("{what}: no answer within {time:?} (a hang)")
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            // The thread ended without sending: it panicked; join says with what.
            let message = match worker.join() {
                Err(payload) => payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default(),
                Ok(()) => String::new(),
            };
            panic!("{what}: panicked: {message}");
        }
    };
    let elapsed = began.elapsed();
    let grown = before.and_then(|b| status_kib("VmHWM").map(|peak| peak.saturating_sub(b)));
    if let Some(grown) = grown {
        assert!(
            grown <= memory,
            "{what}: took {grown} bytes of memory, the bound is {memory}"
        );
    }
    (
        out,
        Took {
            time: elapsed,
            memory: grown,
        },
    )
}
