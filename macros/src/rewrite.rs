//! Makes the user's expressions type-check over non-`Copy` numbers (jets,
//! ciphertexts): every plain variable use `x` becomes `x.clone()`, every
//! `z1[k]` becomes `z1[k].clone()`, and flat-output indices are checked
//! against the allowed derivative orders at compile time.

use proc_macro2::Span;
use quote::quote_spanned;
use syn::spanned::Spanned;
use syn::visit_mut::{self, VisitMut};
use syn::{Expr, Lit};

/// Flat outputs visible in an expression, with the highest index allowed.
pub struct Rewriter<'a> {
    pub flat: &'a [(String, usize)],
    pub errors: Vec<syn::Error>,
}

fn single_ident(e: &Expr) -> Option<&syn::Ident> {
    match e {
        Expr::Path(p) if p.qself.is_none() && p.attrs.is_empty() => p.path.get_ident(),
        _ => None,
    }
}

fn wrap_clone(e: &mut Expr, span: Span) {
    let inner = e.clone();
    *e =
        syn::parse2(quote_spanned!(span=> (#inner).clone())).expect("a parenthesized clone parses");
}

impl VisitMut for Rewriter<'_> {
    fn visit_expr_mut(&mut self, e: &mut Expr) {
        match e {
            Expr::Index(ix) => {
                if let Some(base) = single_ident(&ix.expr) {
                    if let Some((_, max)) = self.flat.iter().find(|(n, _)| base == n) {
                        match &*ix.index {
                            Expr::Lit(syn::ExprLit { lit: Lit::Int(k), .. }) => match k.base10_parse::<usize>() {
                                Ok(k_val) if k_val <= *max => {}
                                _ => self.errors.push(syn::Error::new(
                                    k.span(),
                                    format!("`{base}[{k}]`: only derivatives 0..={max} of `{base}` are available here"),
                                )),
                            },
                            other => self.errors.push(syn::Error::new(
                                other.span(),
                                format!("index the flat output `{base}` with an integer literal (the derivative order)"),
                            )),
                        }
                    }
                    let span = ix.span();
                    wrap_clone(e, span);
                    return;
                }
                visit_mut::visit_expr_mut(self, e);
            }
            Expr::Path(_) => {
                if let Some(id) = single_ident(e) {
                    if self.flat.iter().any(|(n, _)| id == n) {
                        self.errors.push(syn::Error::new(
                            id.span(),
                            format!("`{id}` is the list of derivatives of a flat output: write `{id}[0]`, `{id}[1]`, ..."),
                        ));
                        return;
                    }
                    let span = id.span();
                    wrap_clone(e, span);
                }
            }
            Expr::Call(call) => {
                for arg in call.args.iter_mut() {
                    self.visit_expr_mut(arg);
                }
            }
            _ => visit_mut::visit_expr_mut(self, e),
        }
    }
}

/// Rewrites `expr` in place; errors are collected in `errors`.
pub fn rewrite(expr: &mut Expr, flat: &[(String, usize)], errors: &mut Vec<syn::Error>) {
    let mut r = Rewriter {
        flat,
        errors: Vec::new(),
    };
    r.visit_expr_mut(expr);
    errors.extend(r.errors);
}
