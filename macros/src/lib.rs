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
#[proc_macro]
pub fn flat_system(input: TokenStream) -> TokenStream {
    let parsed = syn::parse_macro_input!(input as parse::Input);
    spec::Spec::from_input(parsed)
        .and_then(|spec| spec.expand())
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}
