//! `flat_system!` compile errors point at the mistake (trybuild). The cases
//! use the macro crate alone, so trybuild builds only syn and quote.

#[test]
fn flat_system_errors_are_spanned_compile_errors() {
    let t = trybuild::TestCases::new();
    for case in [
        "missing_field",
        "zero_order",
        "wrong_count",
        "wrong_names",
        "derivative_too_high",
        "unknown_field",
        "orders_do_not_add_up",
        "cloud_not_polynomial",
        "cloud_division",
    ] {
        t.compile_fail(format!("tests/errors/{case}.rs"));
    }
}
