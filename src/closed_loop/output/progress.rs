//! A progress bar for long simulations (an encrypted run can take minutes).
//!
//! Drawn on stderr only when stderr is a terminal and the user did not ask
//! for quiet output, so logs, CI output and piped JSON stay clean.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Progress over a known number of samples.
#[derive(Debug, Clone)]
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar over `total` steps labelled `label`; hidden when `quiet` or
    /// when stderr is not a terminal.
    pub fn new(total: u64, label: &str, quiet: bool) -> Progress {
        let visible = !quiet && std::io::stderr().is_terminal();
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let template = "{prefix:>10} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta} {msg}";
        let style = ProgressStyle::with_template(template)
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        let bar = ProgressBar::with_draw_target(Some(total), target)
            .with_style(style)
            .with_prefix(label.to_string());
        Progress { bar }
    }

    /// Count one finished step.
    pub fn step(&self) {
        self.bar.inc(1);
    }

    /// Show a short status next to the bar (e.g. the current mode).
    pub fn message(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }

    /// Steps counted so far.
    pub fn position(&self) -> u64 {
        self.bar.position()
    }

    /// Whether nothing is drawn.
    pub fn is_hidden(&self) -> bool {
        self.bar.is_hidden()
    }

    /// Leave the bar in its final state.
    pub fn finish(&self) {
        self.bar.finish();
    }
}
