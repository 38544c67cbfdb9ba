//! Validation: turns the parsed fields into a checked specification, with a
//! spanned compile error for every mistake (missing/duplicate field, order 0,
//! wrong number of entries, unknown extension state, ...).

use crate::parse::{Field, Guard, Input, KEYS, Named, Param};
use proc_macro2::Span;
use syn::spanned::Spanned;
use syn::{Attribute, Expr, Ident, LitStr, Stmt, Visibility};

/// A checked `flat_system!`.
pub struct Spec {
    pub attrs: Vec<Attribute>,
    pub vis: Visibility,
    pub ident: Ident,
    pub params: Vec<Param>,
    pub name: LitStr,
    pub summary: LitStr,
    pub states: Vec<Ident>,
    pub extension: Vec<Ident>,
    pub inputs: Vec<Ident>,
    pub outputs: Vec<(Ident, usize)>,
    pub flat_inputs: Vec<Ident>,
    pub dynamics: Expr,
    pub flat_map: Expr,
    pub state_map: Expr,
    pub input_map: Expr,
    pub features: Vec<Named>,
    pub cloud: Vec<Named>,
    pub plant_input: Option<Expr>,
    pub input_limits: Option<Expr>,
    pub safe_input: Option<Expr>,
    pub initial_state: Option<Expr>,
    pub guards: Vec<Guard>,
}

/// Number of entries of `[a, b]` or `{ ...; [a, b] }`.
fn map_len(e: &Expr) -> syn::Result<usize> {
    match e {
        Expr::Array(a) => Ok(a.elems.len()),
        Expr::Block(b) => match b.block.stmts.last() {
            Some(Stmt::Expr(Expr::Array(a), None)) => Ok(a.elems.len()),
            _ => Err(syn::Error::new(
                e.span(),
                "a block map must end in an array `[e1, e2, ...]`",
            )),
        },
        _ => Err(syn::Error::new(
            e.span(),
            "expected `[e1, e2, ...]` or `{ let ...; [e1, e2, ...] }`",
        )),
    }
}

fn expect_len(what: &str, e: &Expr, want: usize, of: &str) -> syn::Result<()> {
    let got = map_len(e)?;
    if got == want {
        Ok(())
    } else {
        Err(syn::Error::new(
            e.span(),
            format!(
                "{what} has {got} entries but there {} {want} {of}",
                if want == 1 { "is" } else { "are" }
            ),
        ))
    }
}

fn no_duplicates<'a>(names: impl IntoIterator<Item = &'a Ident>) -> syn::Result<()> {
    let mut seen: Vec<&Ident> = Vec::new();
    for n in names {
        if seen.contains(&n) {
            return Err(syn::Error::new(
                n.span(),
                format!("the name `{n}` is used twice"),
            ));
        }
        seen.push(n);
    }
    Ok(())
}

impl Spec {
    pub fn from_input(input: Input) -> syn::Result<Spec> {
        let mut slots: Vec<Option<Field>> = KEYS.iter().map(|_| None).collect();
        for (key, field) in input.fields {
            let i = KEYS
                .iter()
                .position(|(k, _, _)| key == k)
                .expect("parse accepted only known keys");
            if slots[i].is_some() {
                return Err(syn::Error::new(
                    key.span(),
                    format!("field `{key}` is given twice"),
                ));
            }
            slots[i] = Some(field);
        }
        let span = input.ident.span();
        let mut take = |key: &str| -> Option<Field> {
            slots[KEYS.iter().position(|(k, _, _)| *k == key)?].take()
        };
        let missing = |key: &str| {
            let (_, _, what) = KEYS.iter().find(|(k, _, _)| *k == key).expect("known key");
            syn::Error::new(
                span,
                format!("flat_system! is missing the field `{key}` ({what})"),
            )
        };
        macro_rules! get {
            ($key:literal, $variant:ident) => {
                match take($key) {
                    Some(Field::$variant(x)) => Some(x),
                    _ => None,
                }
            };
        }
        let names = |p: Option<syn::punctuated::Punctuated<Ident, syn::Token![,]>>| -> Vec<Ident> {
            p.map(|p| p.into_iter().collect()).unwrap_or_default()
        };

        let name = get!("name", Str).ok_or_else(|| missing("name"))?;
        let summary = get!("summary", Str).unwrap_or_else(|| LitStr::new("", Span::call_site()));
        let states = names(Some(
            get!("states", Names).ok_or_else(|| missing("states"))?,
        ));
        let extension = names(get!("extension", Names));
        let inputs = names(Some(
            get!("inputs", Names).ok_or_else(|| missing("inputs"))?,
        ));
        let outputs_raw = get!("flat_outputs", Outputs).ok_or_else(|| missing("flat_outputs"))?;
        let flat_inputs = names(Some(
            get!("flat_inputs", Names).ok_or_else(|| missing("flat_inputs"))?,
        ));
        let dynamics = get!("dynamics", Map).ok_or_else(|| missing("dynamics"))?;
        let flat_map = get!("flat_map", Map).ok_or_else(|| missing("flat_map"))?;
        let state_map = get!("state_map", Map).ok_or_else(|| missing("state_map"))?;
        let input_map = get!("input_map", Map).ok_or_else(|| missing("input_map"))?;
        let features: Vec<Named> = get!("features", NamedList)
            .ok_or_else(|| missing("features"))?
            .into_iter()
            .collect();
        let cloud: Vec<Named> = get!("cloud_input", NamedList)
            .ok_or_else(|| missing("cloud_input"))?
            .into_iter()
            .collect();
        let plant_input = get!("plant_input", Map);
        let input_limits = get!("input_limits", Map);
        let safe_input = get!("safe_input", Map);
        let initial_state = get!("initial_state", Map);
        let guards = get!("singular", Guards)
            .map(|g| g.into_iter().collect())
            .unwrap_or_default();

        let mut outputs = Vec::new();
        for o in outputs_raw {
            let order: usize = o.order.base10_parse()?;
            if order == 0 {
                return Err(syn::Error::new(
                    o.order.span(),
                    format!(
                        "flat output `{}` has order 0; orders are >= 1 (the length of its chain of integrators)",
                        o.name
                    ),
                ));
            }
            outputs.push((o.name, order));
        }
        if outputs.is_empty() {
            return Err(syn::Error::new(
                span,
                "a flat system needs at least one flat output",
            ));
        }
        no_duplicates(states.iter().chain(&inputs))?;
        no_duplicates(
            outputs
                .iter()
                .map(|(n, _)| n)
                .chain(&flat_inputs)
                .chain(input.params.iter().map(|p| &p.name)),
        )?;
        no_duplicates(features.iter().map(|f| &f.name))?;
        no_duplicates(cloud.iter().map(|f| &f.name))?;
        if let Some(e) = extension.iter().find(|e| !states.contains(e)) {
            return Err(syn::Error::new(
                e.span(),
                format!("extension state `{e}` is not among the states"),
            ));
        }
        if flat_inputs.len() != outputs.len() {
            let at = flat_inputs.first().map(|f| f.span()).unwrap_or(span);
            return Err(syn::Error::new(
                at,
                format!(
                    "{} flat inputs for {} flat outputs: give one per flat output",
                    flat_inputs.len(),
                    outputs.len()
                ),
            ));
        }
        let dim: usize = outputs.iter().map(|(_, g)| g).sum();
        if dim != states.len() {
            return Err(syn::Error::new(
                outputs[0].0.span(),
                format!(
                    "the orders add up to {dim} but there are {} states: the Brunovsky state must have the state's dimension (add a dynamic extension? list its states under `extension`, the one Ψ divides by first, with every state a feature needs that Φ computes from derivatives the measured observer start leaves at 0; see docs/flat-systems.md, \"Extension states\")",
                    states.len()
                ),
            ));
        }
        expect_len("dynamics", &dynamics, states.len(), "states")?;
        expect_len("flat_map", &flat_map, outputs.len(), "flat outputs")?;
        expect_len("state_map", &state_map, states.len(), "states")?;
        expect_len("input_map", &input_map, inputs.len(), "inputs")?;
        if let Some(l) = &input_limits {
            expect_len("input_limits", l, inputs.len(), "inputs")?;
        }
        if let Some(s) = &safe_input {
            expect_len("safe_input", s, inputs.len(), "inputs")?;
        }
        if let Some(x) = &initial_state {
            expect_len("initial_state", x, states.len(), "states")?;
        }
        match &plant_input {
            Some(p) => expect_len("plant_input", p, inputs.len(), "inputs")?,
            None if cloud.len() != inputs.len() => {
                let at = cloud.first().map(|c| c.name.span()).unwrap_or(span);
                return Err(syn::Error::new(
                    at,
                    format!(
                        "cloud_input has {} entries but there are {} inputs (or add `plant_input`)",
                        cloud.len(),
                        inputs.len()
                    ),
                ));
            }
            None => {}
        }
        Ok(Spec {
            attrs: input.attrs,
            vis: input.vis,
            ident: input.ident,
            params: input.params,
            name,
            summary,
            states,
            extension,
            inputs,
            outputs,
            flat_inputs,
            dynamics,
            flat_map,
            state_map,
            input_map,
            features,
            cloud,
            plant_input,
            input_limits,
            safe_input,
            initial_state,
            guards,
        })
    }
}
