//! What the fuzz targets share: the edits that mutate a corpus input ([`Edit`], on
//! bytes and on rough tokens, which fit a spec as well as a JSON message), and
//! [`bounded`], which runs one input under a time limit (no hang) and a bound on the
//! memory it takes (the process's peak resident set grown while it ran). Used by the
//! fuzz targets of the compiler (`fuzz_front_end.rs`) and of the runtime's wire
//! (`runtime/tests/fuzz_wire.rs`, which includes this file).
//!
//! Why the peak resident set and not an allocator. The workspace forbids unsafe code
//! and a counting global allocator needs it (or a dependency for that alone); Linux
//! gives the peak resident set of the process (`VmHWM`) and lets the process reset it
//! (writing `5` to `/proc/self/clear_refs`). Reset before the input, read after: the
//! growth is what the input needed beyond what the process already held, an upper
//! bound of its allocations that stayed resident at once. Elsewhere than on Linux the
//! memory bound is not measured (the time bound still is). The inputs of one binary
//! run one at a time ([`bounded`] holds a lock), so no other test's memory is counted.

use proptest::prelude::*;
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

/// The tokens of a text, roughly as the lexer sees them: runs of word characters, runs
/// of spaces, and each other character alone. Byte ranges.
pub fn tokens(text: &[u8]) -> Vec<(usize, usize)> {
    let class = |b: u8| {
        if b.is_ascii_alphanumeric() || b == b'_' || b >= 0x80 {
            0
        } else if b.is_ascii_whitespace() {
            1
        } else {
            2
        }
    };
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=text.len() {
        let boundary =
            i == text.len() || class(text[i]) != class(text[i - 1]) || class(text[i]) == 2;
        if boundary {
            out.push((start, i));
            start = i;
        }
    }
    out
}

/// One edit. Positions are fractions, so that one strategy fits every file.
#[derive(Clone, Debug)]
pub enum Edit {
    /// Flips bit `bit` of one byte.
    FlipBit {
        at: f64,
        bit: u8,
    },
    /// Inserts a piece of another spec of the corpus.
    Splice {
        at: f64,
        from: f64,
        len: usize,
    },
    DeleteToken {
        at: f64,
    },
    DuplicateToken {
        at: f64,
    },
    SwapTokens {
        a: f64,
        b: f64,
    },
    /// Replaces a token with one taken from another spec.
    ReplaceToken {
        at: f64,
        with: f64,
    },
}

pub fn edit() -> impl Strategy<Value = Edit> {
    let at = || 0.0..1.0f64;
    prop_oneof![
        (at(), 0u8..8).prop_map(|(at, bit)| Edit::FlipBit { at, bit }),
        (at(), at(), 1..200usize).prop_map(|(at, from, len)| Edit::Splice { at, from, len }),
        at().prop_map(|at| Edit::DeleteToken { at }),
        at().prop_map(|at| Edit::DuplicateToken { at }),
        (at(), at()).prop_map(|(a, b)| Edit::SwapTokens { a, b }),
        (at(), at()).prop_map(|(at, with)| Edit::ReplaceToken { at, with }),
    ]
}

fn index(len: usize, at: f64) -> usize {
    ((len as f64 * at) as usize).min(len.saturating_sub(1))
}

/// Applies `edit` to `text`; `other` is another spec, the source of splices.
pub fn apply(text: &mut Vec<u8>, edit: &Edit, other: &[u8]) {
    if text.is_empty() {
        text.extend_from_slice(&other[..other.len().min(64)]);
        return;
    }
    let toks = tokens(text);
    let tok = |at: f64| toks[index(toks.len(), at)];
    match edit {
        Edit::FlipBit { at, bit } => {
            let i = index(text.len(), *at);
            text[i] ^= 1 << bit;
        }
        Edit::Splice { at, from, len } => {
            let start = index(other.len(), *from);
            let piece = other[start..(start + len).min(other.len())].to_vec();
            let i = index(text.len(), *at);
            text.splice(i..i, piece);
        }
        Edit::DeleteToken { at } => {
            let (s, e) = tok(*at);
            text.drain(s..e);
        }
        Edit::DuplicateToken { at } => {
            let (s, e) = tok(*at);
            let copy = text[s..e].to_vec();
            text.splice(e..e, copy);
        }
        Edit::SwapTokens { a, b } => {
            let (first, second) = {
                let (x, y) = (tok(*a), tok(*b));
                if x.0 <= y.0 { (x, y) } else { (y, x) }
            };
            if first.1 <= second.0 {
                let a_text = text[first.0..first.1].to_vec();
                let b_text = text[second.0..second.1].to_vec();
                text.splice(second.0..second.1, a_text);
                text.splice(first.0..first.1, b_text);
            }
        }
        Edit::ReplaceToken { at, with } => {
            let (s, e) = tok(*at);
            let others = tokens(other);
            if !others.is_empty() {
                let (os, oe) = others[index(others.len(), *with)];
                text.splice(s..e, other[os..oe].to_vec());
            }
        }
    }
}
