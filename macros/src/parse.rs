//! The syntax of `flat_system!`: a struct header, then `key: value,` fields.

use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Ident, LitInt, LitStr, Token, Visibility, braced, bracketed};

/// `name: f64 = default` in the struct header.
pub struct Param {
    pub attrs: Vec<Attribute>,
    pub name: Ident,
    pub default: Expr,
}

/// `z1: 2`.
pub struct FlatOutput {
    pub name: Ident,
    pub order: LitInt,
}

/// `name = expr`.
pub struct Named {
    pub name: Ident,
    pub expr: Expr,
}

/// `condition => "why"`.
pub struct Guard {
    pub cond: Expr,
    pub reason: LitStr,
}

/// Everything the user wrote, before validation.
pub struct Input {
    pub attrs: Vec<Attribute>,
    pub vis: Visibility,
    pub ident: Ident,
    pub params: Vec<Param>,
    pub fields: Vec<(Ident, Field)>,
}

/// One `key: value` field.
pub enum Field {
    Str(LitStr),
    Names(Punctuated<Ident, Token![,]>),
    Outputs(Punctuated<FlatOutput, Token![,]>),
    Map(Expr),
    NamedList(Punctuated<Named, Token![,]>),
    Guards(Punctuated<Guard, Token![,]>),
}

/// The keys, what each expects, and a one-line meaning (for error messages).
pub const KEYS: &[(&str, Kind, &str)] = &[
    ("name", Kind::Str, "registry name, a string"),
    ("summary", Kind::Str, "one-line description, a string"),
    ("states", Kind::Names, "state names [x, y, ...]"),
    ("extension", Kind::Names, "dynamic-extension states [v]"),
    ("inputs", Kind::Names, "input names [a, omega]"),
    (
        "flat_outputs",
        Kind::Outputs,
        "flat outputs with orders [z1: 2, z2: 2]",
    ),
    ("flat_inputs", Kind::Names, "flat input names [v1, v2]"),
    ("dynamics", Kind::Map, "f(x, u): [expr per state]"),
    ("flat_map", Kind::Map, "h(x): [expr per flat output]"),
    ("state_map", Kind::Map, "Φ: [expr per state] over z1[0..γ]"),
    ("input_map", Kind::Map, "Ψ: [expr per input] over z1[0..=γ]"),
    (
        "features",
        Kind::NamedList,
        "plant-side features [c = theta.cos(), ...] over states",
    ),
    (
        "cloud_input",
        Kind::NamedList,
        "cloud polynomial [a = c * v1 + ..., ...] over features and flat inputs",
    ),
    (
        "plant_input",
        Kind::Map,
        "input from the cloud outputs (optional)",
    ),
    (
        "safe_input",
        Kind::Map,
        "the input when no command arrives in time [expr per input] over the held inputs (optional; default: hold them)",
    ),
    (
        "initial_state",
        Kind::Map,
        "the plant's default initial state [expr per state] (optional)",
    ),
    (
        "input_limits",
        Kind::Map,
        "(low, high) per input: a decrypted command outside is saturated (optional)",
    ),
    (
        "singular",
        Kind::Guards,
        "[condition => \"reason\", ...] over z1[0..γ] (optional)",
    ),
];

#[derive(Clone, Copy, PartialEq)]
pub enum Kind {
    Str,
    Names,
    Outputs,
    Map,
    NamedList,
    Guards,
}

impl Parse for FlatOutput {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        input.parse::<Token![:]>()?;
        Ok(FlatOutput {
            name,
            order: input.parse()?,
        })
    }
}

impl Parse for Named {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let name = input.parse()?;
        input.parse::<Token![=]>()?;
        Ok(Named {
            name,
            expr: input.parse()?,
        })
    }
}

impl Parse for Guard {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let cond = input.parse()?;
        input.parse::<Token![=>]>()?;
        Ok(Guard {
            cond,
            reason: input.parse()?,
        })
    }
}

impl Parse for Param {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let ty: Ident = input.parse()?;
        if ty != "f64" {
            return Err(syn::Error::new(
                ty.span(),
                "parameters are plain constants: write `name: f64 = value`",
            ));
        }
        input.parse::<Token![=]>()?;
        Ok(Param {
            attrs,
            name,
            default: input.parse()?,
        })
    }
}

/// The inside of `[ ... ]`.
fn list<'a>(input: ParseStream<'a>) -> syn::Result<syn::parse::ParseBuffer<'a>> {
    let content;
    bracketed!(content in input);
    Ok(content)
}

impl Parse for Input {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis = input.parse()?;
        input.parse::<Token![struct]>()?;
        let ident: Ident = input.parse()?;
        let mut params = Vec::new();
        if input.peek(Token![;]) {
            input.parse::<Token![;]>()?;
        } else {
            let body;
            braced!(body in input);
            params = Punctuated::<Param, Token![,]>::parse_terminated(&body)?
                .into_iter()
                .collect();
        }
        let mut fields = Vec::new();
        while !input.is_empty() {
            let key: Ident = input.parse()?;
            let Some((_, kind, _)) = KEYS.iter().find(|(k, _, _)| key == k) else {
                let known: Vec<&str> = KEYS.iter().map(|(k, _, _)| *k).collect();
                return Err(syn::Error::new(
                    key.span(),
                    format!(
                        "unknown field `{key}`; expected one of: {}",
                        known.join(", ")
                    ),
                ));
            };
            input.parse::<Token![:]>()?;
            let field = match kind {
                Kind::Str => Field::Str(input.parse()?),
                Kind::Names => Field::Names(Punctuated::parse_terminated(&list(input)?)?),
                Kind::Outputs => Field::Outputs(Punctuated::parse_terminated(&list(input)?)?),
                Kind::Map => Field::Map(input.parse()?),
                Kind::NamedList => Field::NamedList(Punctuated::parse_terminated(&list(input)?)?),
                Kind::Guards => Field::Guards(Punctuated::parse_terminated(&list(input)?)?),
            };
            fields.push((key, field));
            if !input.is_empty() {
                input.parse::<Token![,]>()?;
            }
        }
        Ok(Input {
            attrs,
            vis,
            ident,
            params,
            fields,
        })
    }
}
