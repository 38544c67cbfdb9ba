//! Procedural macros of flatcrypt: `flat_system!` (see `docs/flat-systems.md`).

mod expand;
mod parse;
mod rewrite;
mod spec;

use proc_macro::TokenStream;

/// Builds a differentially flat system from a compact description: the
/// struct (its `f64` parameters with defaults), its `flatcrypt::flat::FlatSystem`
/// impl and a `self_check` method. Every mistake is a compile error at the
/// offending token. See `docs/flat-systems.md` for the syntax.
///
/// Expressions read like ordinary math: `x.sin()`, `x.sqrt()`, `2.0 * x`,
/// `1.0 - x`, `g / x` (constants on the left are moved to the right), and
/// the cloud polynomial refuses anything but `+ - *` at the offending token.
///
/// Extension states: list under `extension` the controller integrators the
/// plant holds (the one Ψ divides by first) and every state a feature needs
/// that Φ computes from flat-output derivatives the measured observer start
/// ẑ(0) = (y(0), 0, …) leaves at exactly 0 for a sample or more (with
/// Euler, ż of a chain of order ≥ 3): the plant then uses its own value
/// instead of atan2(noise, noise). `flatcrypt::flat::check::conditioning`
/// finds the ones you missed before a run.
#[proc_macro]
pub fn flat_system(input: TokenStream) -> TokenStream {
    let parsed = syn::parse_macro_input!(input as parse::Input);
    spec::Spec::from_input(parsed)
        .and_then(|spec| spec.expand())
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}
