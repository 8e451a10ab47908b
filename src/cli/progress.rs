//! The live progress line: redrawn in place on a terminal, a plain log line every few
//! simulated seconds otherwise (so that a log file stays short and readable).

use std::io::Write;
use std::sync::{Mutex, PoisonError};

use crate::mission::Progress;

/// Off a terminal, one log line per this many simulated seconds.
const LOG_EVERY: f64 = 10.0;

pub struct ProgressLine {
    live: bool,
    /// When the last plain line was printed, and whether a live line is on screen.
    state: Mutex<(f64, bool)>,
}

impl ProgressLine {
    pub fn new(live: bool) -> Self {
        ProgressLine {
            live,
            state: Mutex::new((f64::NEG_INFINITY, false)),
        }
    }

    pub fn show(&self, p: &Progress) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let text = describe(p);
        let mut err = std::io::stderr().lock();
        if self.live {
            // Carriage return and "erase line": the line is redrawn in place.
            let _ = write!(err, "\r\x1b[2K{text}");
            let _ = err.flush();
            state.1 = true;
        } else if p.time - state.0 >= LOG_EVERY {
            let _ = writeln!(err, "{text}");
            state.0 = p.time;
        }
    }

    /// Ends the live line so that what follows starts on a line of its own.
    pub fn finish(&self) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        if state.1 {
            eprintln!();
            state.1 = false;
        }
    }
}

/// One progress line: time, distance to the goal, mode and strategy.
pub fn describe(p: &Progress) -> String {
    let strategy = if p.strategy.is_empty() {
        "(choosing)"
    } else {
        &p.strategy
    };
    format!(
        "t = {:6.1} s  goal in {:5.1} m  mode {:5}  strategy {strategy}",
        p.time, p.distance_to_goal, p.mode
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_progress_line_shows_time_distance_mode_and_strategy() {
        let p = Progress {
            time: 12.0,
            distance_to_goal: 7.26,
            mode: "rough".to_string(),
            strategy: "3DPath_reach_goal via 3DMap<-stereo".to_string(),
        };
        assert_eq!(
            describe(&p),
            "t =   12.0 s  goal in   7.3 m  mode rough  strategy 3DPath_reach_goal via 3DMap<-stereo"
        );
        let none = Progress {
            strategy: String::new(),
            ..p
        };
        assert!(describe(&none).ends_with("strategy (choosing)"));
    }
}
