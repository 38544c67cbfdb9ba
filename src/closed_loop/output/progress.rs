//! A progress bar for long simulations (an encrypted run can take minutes).
//!
//! Drawn on stderr only when stderr is a terminal and the user did not ask
//! for quiet output, so logs, CI output and piped JSON stay clean. The bar
//! needs the `cli` feature (indicatif); without it `Progress` only counts,
//! so library users do not pull a terminal crate in.

#[cfg(feature = "cli")]
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
#[cfg(feature = "cli")]
use std::io::IsTerminal;
#[cfg(not(feature = "cli"))]
use std::sync::{Arc, atomic::AtomicU64, atomic::Ordering};

/// Progress over a known number of samples.
#[derive(Debug, Clone)]
pub struct Progress {
    #[cfg(feature = "cli")]
    bar: ProgressBar,
    #[cfg(not(feature = "cli"))]
    done: Arc<AtomicU64>,
}

impl Progress {
    /// A bar over `total` steps labelled `label`; hidden when `quiet`, when
    /// stderr is not a terminal, or without the `cli` feature.
    #[cfg(feature = "cli")]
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
        // An endless run (`usize::MAX` samples) has no length to show.
        let len = (total < usize::MAX as u64).then_some(total);
        let bar = ProgressBar::with_draw_target(len, target)
            .with_style(style)
            .with_prefix(label.to_string());
        Progress { bar }
    }

    /// A counter standing in for the bar (built without the `cli` feature).
    #[cfg(not(feature = "cli"))]
    pub fn new(_total: u64, _label: &str, _quiet: bool) -> Progress {
        Progress {
            done: Arc::new(AtomicU64::new(0)),
        }
    }

    /// Count one finished step.
    pub fn step(&self) {
        #[cfg(feature = "cli")]
        self.bar.inc(1);
        #[cfg(not(feature = "cli"))]
        self.done.fetch_add(1, Ordering::Relaxed);
    }

    /// Show a short status next to the bar (e.g. the current mode).
    pub fn message(&self, msg: impl Into<String>) {
        #[cfg(feature = "cli")]
        self.bar.set_message(msg.into());
        #[cfg(not(feature = "cli"))]
        let _ = msg;
    }

    /// Steps counted so far.
    pub fn position(&self) -> u64 {
        #[cfg(feature = "cli")]
        return self.bar.position();
        #[cfg(not(feature = "cli"))]
        return self.done.load(Ordering::Relaxed);
    }

    /// Whether nothing is drawn.
    pub fn is_hidden(&self) -> bool {
        #[cfg(feature = "cli")]
        return self.bar.is_hidden();
        #[cfg(not(feature = "cli"))]
        return true;
    }

    /// Leave the bar in its final state.
    pub fn finish(&self) {
        #[cfg(feature = "cli")]
        self.bar.finish();
    }
}
