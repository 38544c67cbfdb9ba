//! Makes the user's expressions type-check over non-`Copy` numbers (jets,
//! ciphertexts) and read like ordinary math:
//! - every plain variable use `x` becomes `x.clone()`, every `z1[k]`
//!   becomes `z1[k].clone()`, and flat-output indices are checked against
//!   the allowed derivative orders at compile time;
//! - a constant on the left of an operator moves to the right, where the
//!   number types take it (`2.0 * x` → `x * 2.0`, `1.0 - x` → `-x + 1.0`,
//!   `k / x` → `x.recip() * k`), and integer literals in arithmetic become
//!   floats (`2 * x` → `x * 2.0`); constants are literals, parameters and
//!   expressions of them;
//! - in the cloud polynomial, anything but `+ − ×`, division by a constant,
//!   parentheses, names and constants is an error at the offending token.

use proc_macro2::Span;
use quote::{quote, quote_spanned};
use syn::spanned::Spanned;
use syn::visit_mut::{self, VisitMut};
use syn::{BinOp, Expr, Lit, Stmt};

/// What an expression is written over.
#[derive(Clone, Copy, PartialEq)]
pub enum Context {
    /// `Real` (f64 or jets): division and smooth functions allowed.
    Real,
    /// `Scalar` (the cloud): a polynomial only.
    Cloud,
}

/// Flat outputs visible in an expression, with the highest index allowed.
pub struct Rewriter<'a> {
    pub flat: &'a [(String, usize)],
    /// Names that hold plain f64 constants (parameters, `let`s of constants).
    pub constants: Vec<String>,
    pub context: Context,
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

fn parse(tokens: proc_macro2::TokenStream) -> Expr {
    syn::parse2(tokens).expect("a rewritten expression parses")
}

impl Rewriter<'_> {
    /// A plain f64 expression: literals, parameters, paths like
    /// `std::f64::consts::PI`, and arithmetic or method calls on those.
    fn is_constant(&self, e: &Expr) -> bool {
        match e {
            Expr::Lit(l) => matches!(l.lit, Lit::Float(_) | Lit::Int(_)),
            Expr::Path(p) => match p.path.get_ident() {
                Some(id) => self.constants.iter().any(|c| id == c),
                None => p.path.segments.len() > 1,
            },
            Expr::Paren(p) => self.is_constant(&p.expr),
            Expr::Group(g) => self.is_constant(&g.expr),
            Expr::Unary(u) => matches!(u.op, syn::UnOp::Neg(_)) && self.is_constant(&u.expr),
            Expr::Binary(b) => self.is_constant(&b.left) && self.is_constant(&b.right),
            Expr::MethodCall(m) => {
                self.is_constant(&m.receiver) && m.args.iter().all(|a| self.is_constant(a))
            }
            _ => false,
        }
    }

    /// `2` → `2.0` where an integer literal is an operand of arithmetic.
    fn float_literal(e: &mut Expr) {
        if let Expr::Lit(syn::ExprLit {
            lit: Lit::Int(i), ..
        }) = e
            && i.suffix().is_empty()
        {
            let f = syn::LitFloat::new(&format!("{}.0", i.base10_digits()), i.span());
            *e = Expr::Lit(syn::ExprLit {
                attrs: Vec::new(),
                lit: Lit::Float(f),
            });
        }
    }

    /// The cloud computes a polynomial: refuse anything else where it is written.
    fn cloud_polynomial(&mut self, e: &Expr) -> bool {
        let refuse = |what: String, span: Span| {
            syn::Error::new(
                span,
                format!(
                    "{what} in `cloud_input`: the cloud computes a polynomial (+, -, * of \
                     features, flat inputs and constants, / by a constant only); compute it \
                     on the plant as a feature instead"
                ),
            )
        };
        let err = match e {
            Expr::MethodCall(m) => Some(refuse(format!("`.{}()`", m.method), m.method.span())),
            Expr::Call(c) => Some(refuse("a function call".into(), c.func.span())),
            Expr::Binary(b) => match b.op {
                BinOp::Add(_) | BinOp::Sub(_) | BinOp::Mul(_) => None,
                BinOp::Div(_) if self.is_constant(&b.right) => None,
                BinOp::Div(_) => Some(refuse("division by a value".into(), b.op.span())),
                op => Some(refuse(format!("`{}`", quote!(#op)), op.span())),
            },
            Expr::Unary(u) if !matches!(u.op, syn::UnOp::Neg(_)) => {
                Some(refuse("this operator".into(), u.span()))
            }
            Expr::Lit(_) | Expr::Path(_) | Expr::Paren(_) | Expr::Group(_) | Expr::Unary(_) => None,
            other => Some(refuse("this expression".into(), other.span())),
        };
        match err {
            Some(e) => {
                self.errors.push(e);
                false
            }
            None => true,
        }
    }

    /// Moves a constant left operand to the right (see the module docs).
    fn constant_right(&mut self, e: &mut Expr) {
        let Expr::Binary(b) = e else { return };
        if !matches!(
            b.op,
            BinOp::Add(_) | BinOp::Sub(_) | BinOp::Mul(_) | BinOp::Div(_)
        ) {
            return;
        }
        let (left_const, right_const) = (self.is_constant(&b.left), self.is_constant(&b.right));
        if left_const {
            Self::float_literal(&mut b.left);
        }
        if right_const {
            Self::float_literal(&mut b.right);
        }
        if self.context == Context::Cloud
            && right_const
            && !left_const
            && matches!(b.op, BinOp::Div(_))
        {
            let (x, c, span) = (&b.left, &b.right, b.op.span());
            *e = parse(quote_spanned!(span=> (#x) * (1.0 / (#c))));
            return;
        }
        if !left_const || right_const {
            return;
        }
        let (c, x, span) = (&b.left, &b.right, b.op.span());
        *e = match b.op {
            BinOp::Add(_) => parse(quote_spanned!(span=> (#x) + (#c))),
            BinOp::Mul(_) => parse(quote_spanned!(span=> (#x) * (#c))),
            BinOp::Sub(_) => parse(quote_spanned!(span=> -(#x) + (#c))),
            _ => parse(quote_spanned!(span=> (#x).recip() * (#c))),
        };
    }
}

impl VisitMut for Rewriter<'_> {
    fn visit_block_mut(&mut self, block: &mut syn::Block) {
        let outer = self.constants.len();
        for stmt in &mut block.stmts {
            if let Stmt::Local(local) = stmt
                && let syn::Pat::Ident(p) = &local.pat
                && let Some(init) = &local.init
                && self.is_constant(&init.expr)
            {
                let name = p.ident.to_string();
                self.visit_stmt_mut(stmt);
                self.constants.push(name);
                continue;
            }
            self.visit_stmt_mut(stmt);
        }
        self.constants.truncate(outer);
    }

    fn visit_expr_mut(&mut self, e: &mut Expr) {
        if self.context == Context::Cloud && !self.cloud_polynomial(e) {
            return;
        }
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
            Expr::Binary(_) => {
                self.constant_right(e);
                visit_mut::visit_expr_mut(self, e);
            }
            _ => visit_mut::visit_expr_mut(self, e),
        }
    }
}

/// Rewrites `expr` in place; errors are collected in `errors`.
pub fn rewrite(
    expr: &mut Expr,
    flat: &[(String, usize)],
    constants: &[String],
    context: Context,
    errors: &mut Vec<syn::Error>,
) {
    let mut r = Rewriter {
        flat,
        constants: constants.to_vec(),
        context,
        errors: Vec::new(),
    };
    r.visit_expr_mut(expr);
    errors.extend(r.errors);
}
