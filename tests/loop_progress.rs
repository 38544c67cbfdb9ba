//! The progress bar stays out of non-terminal output and counts steps.

use flatcrypt::closed_loop::output::progress::Progress;

#[test]
fn quiet_bar_is_hidden_but_counts() {
    let p = Progress::new(10, "clear", true);
    assert!(p.is_hidden());
    for _ in 0..3 {
        p.step();
    }
    p.message("halfway");
    assert_eq!(p.position(), 3);
    p.finish();
}

#[test]
fn bar_is_hidden_when_stderr_is_not_a_terminal() {
    use std::io::IsTerminal;
    let p = Progress::new(5, "encrypted", false);
    // Under `cargo test` stderr is captured or piped; either way the bar
    // must follow the terminal check.
    assert_eq!(p.is_hidden(), !std::io::stderr().is_terminal());
}
