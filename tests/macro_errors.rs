//! `flat_system!` compile errors point at the mistake (trybuild).

#[test]
fn flat_system_errors_are_spanned_compile_errors() {
    let t = trybuild::TestCases::new();
    t.pass("tests/trybuild/pass_minimal.rs");
    for case in [
        "missing_field",
        "zero_order",
        "wrong_count",
        "wrong_names",
        "derivative_too_high",
        "unknown_field",
        "orders_do_not_add_up",
    ] {
        t.compile_fail(format!("tests/trybuild/{case}.rs"));
    }
}
