//! SIGINT/SIGTERM for the programs that run a loop (`simulate`, `plant`):
//! the first signal ends the loop after its current sample, so what ran is
//! written (trajectory, figures, report); a second one exits at once.

/// Installs the handler (once per process).
pub fn on_signal_finish_the_run() -> Result<(), ctrlc::Error> {
    ctrlc::set_handler(|| {
        if crate::closed_loop::run::stop_requested() {
            eprintln!("second signal: exiting without writing the report");
            std::process::exit(130);
        }
        eprintln!("signal: finishing the current sample, then writing what ran");
        crate::closed_loop::run::request_stop();
    })
}
