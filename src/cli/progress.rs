//! A progress bar with rate and ETA on stderr; plain lines when stderr is not a terminal.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Progress of a long job counted in `unit`s.
pub struct Progress {
    unit: &'static str,
    started: Instant,
    last_draw: Option<Instant>,
    last_plain_percent: i64,
    terminal: bool,
}

/// Formats a count compactly: 4096, 1.2e6.
pub fn compact(x: f64) -> String {
    if x < 1e4 {
        format!("{x:.0}")
    } else {
        format!("{x:.2e}")
    }
}

fn duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".to_owned();
    }
    let s = seconds.round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

impl Progress {
    /// A new bar counting `unit`s.
    pub fn new(unit: &'static str) -> Self {
        Self {
            unit,
            started: Instant::now(),
            last_draw: None,
            last_plain_percent: -1,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// Reports `done` of `total`.
    pub fn update(&mut self, done: u64, total: u64) {
        let now = Instant::now();
        let elapsed = now.duration_since(self.started).as_secs_f64();
        let fraction = if total == 0 {
            1.0
        } else {
            done as f64 / total as f64
        };
        let rate = if elapsed > 0.0 {
            done as f64 / elapsed
        } else {
            0.0
        };
        let eta = if rate > 0.0 {
            total.saturating_sub(done) as f64 / rate
        } else {
            f64::INFINITY
        };
        let line = format!(
            "{:5.1}%  {}/{} {}  {} {}/s  elapsed {}  ETA {}",
            fraction * 100.0,
            compact(done as f64),
            compact(total as f64),
            self.unit,
            compact(rate),
            self.unit,
            duration(elapsed),
            if done >= total {
                "0s".to_owned()
            } else {
                duration(eta)
            }
        );
        if self.terminal {
            let due = self
                .last_draw
                .is_none_or(|t| now.duration_since(t) >= Duration::from_millis(100));
            if due || done >= total {
                let width = 30;
                let filled = ((fraction * width as f64) as usize).min(width);
                note_inline!(
                    "\r[{}{}] {line}  ",
                    "#".repeat(filled),
                    ".".repeat(width - filled)
                );
                let _ = std::io::stderr().flush();
                self.last_draw = Some(now);
            }
        } else {
            let percent = (fraction * 10.0).floor() as i64 * 10;
            if percent > self.last_plain_percent {
                note!("progress {line}");
                self.last_plain_percent = percent;
            }
        }
    }

    /// Ends the bar's line.
    pub fn finish(&self) {
        if self.terminal && self.last_draw.is_some() {
            note!();
        }
    }
}
