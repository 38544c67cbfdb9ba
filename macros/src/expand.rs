//! Code generation: the struct, its `FlatSystem` impl and `self_check`.

use crate::rewrite::{Context, rewrite};
use crate::spec::Spec;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::{Expr, Ident};

fn strs(names: &[Ident]) -> Vec<String> {
    names.iter().map(|n| n.to_string()).collect()
}

/// `let name = src[i].clone();` for each name.
fn bind(names: &[Ident], src: &Ident) -> TokenStream {
    let idx = 0..names.len();
    quote! { #( let #names = #src[#idx].clone(); )* }
}

impl Spec {
    fn params_bind(&self) -> TokenStream {
        let names = self.params.iter().map(|p| &p.name);
        quote! { #( let #names: f64 = self.#names; )* }
    }

    /// Each flat output as a Vec of its derivatives from the stacked `__z`,
    /// plus `vᵢ` from `__v` when `with_input`.
    fn flat_bind(&self, with_input: bool) -> TokenStream {
        let mut out = TokenStream::new();
        let mut start = 0usize;
        for (i, (name, g)) in self.outputs.iter().enumerate() {
            let end = start + g;
            out.extend(quote! { let mut #name = __z[#start..#end].to_vec(); });
            if with_input {
                out.extend(quote! { #name.push(__v[#i].clone()); });
            }
            start = end;
        }
        out
    }

    fn flat_limits(&self, with_input: bool) -> Vec<(String, usize)> {
        self.outputs
            .iter()
            .map(|(n, g)| (n.to_string(), if with_input { *g } else { g - 1 }))
            .collect()
    }

    fn body(&self, e: &Expr, flat: &[(String, usize)], errors: &mut Vec<syn::Error>) -> Expr {
        self.body_in(e, flat, Context::Real, errors)
    }

    fn body_in(
        &self,
        e: &Expr,
        flat: &[(String, usize)],
        context: Context,
        errors: &mut Vec<syn::Error>,
    ) -> Expr {
        let constants: Vec<String> = self.params.iter().map(|p| p.name.to_string()).collect();
        let mut e = e.clone();
        rewrite(&mut e, flat, &constants, context, errors);
        e
    }

    pub fn expand(&self) -> syn::Result<TokenStream> {
        let mut errors = Vec::new();
        let (attrs, vis, ident) = (&self.attrs, &self.vis, &self.ident);
        let name = &self.name;
        let summary = &self.summary;
        let fc = quote!(::flatcrypt);
        let (n, m, p) = (self.states.len(), self.inputs.len(), self.outputs.len());
        let out_names: Vec<Ident> = self.outputs.iter().map(|(n, _)| n.clone()).collect();
        let orders: Vec<usize> = self.outputs.iter().map(|(_, g)| *g).collect();
        let feat_names: Vec<Ident> = self.features.iter().map(|f| f.name.clone()).collect();
        let cloud_names: Vec<Ident> = self.cloud.iter().map(|f| f.name.clone()).collect();
        let (nf, nc) = (feat_names.len(), cloud_names.len());
        let (s_states, s_ext, s_inputs, s_outs, s_fin, s_feat, s_cloud) = (
            strs(&self.states),
            strs(&self.extension),
            strs(&self.inputs),
            strs(&out_names),
            strs(&self.flat_inputs),
            strs(&feat_names),
            strs(&cloud_names),
        );
        let params_bind = self.params_bind();
        let (x_src, u_src, f_src, v_src, w_src) = (
            format_ident!("__x"),
            format_ident!("__u"),
            format_ident!("__f"),
            format_ident!("__v"),
            format_ident!("__w"),
        );
        let bind_x = bind(&self.states, &x_src);
        let bind_u = bind(&self.inputs, &u_src);
        let bind_f = bind(&feat_names, &f_src);
        let bind_v = bind(&self.flat_inputs, &v_src);
        let bind_w = bind(&cloud_names, &w_src);
        let flat_state = self.flat_bind(false);
        let flat_input = self.flat_bind(true);
        let (lim_state, lim_input) = (self.flat_limits(false), self.flat_limits(true));

        let dynamics = self.body(&self.dynamics, &[], &mut errors);
        let flat_map = self.body(&self.flat_map, &[], &mut errors);
        let state_map = self.body(&self.state_map, &lim_state, &mut errors);
        let input_map = self.body(&self.input_map, &lim_input, &mut errors);
        let feat_exprs: Vec<Expr> = self
            .features
            .iter()
            .map(|f| self.body(&f.expr, &[], &mut errors))
            .collect();
        let cloud_exprs: Vec<Expr> = self
            .cloud
            .iter()
            .map(|f| self.body_in(&f.expr, &[], Context::Cloud, &mut errors))
            .collect();
        let guard_conds: Vec<Expr> = self
            .guards
            .iter()
            .map(|g| self.body(&g.cond, &lim_state, &mut errors))
            .collect();
        let guard_reasons = self.guards.iter().map(|g| &g.reason);
        let plant = match &self.plant_input {
            Some(e) => {
                let e = self.body(e, &[], &mut errors);
                quote! { let __out: [f64; #m] = #e; Ok(::std::vec::Vec::from(__out)) }
            }
            None => quote! { Ok(#w_src.to_vec()) },
        };
        let limits = match &self.input_limits {
            Some(e) => {
                let e = self.body(e, &[], &mut errors);
                quote! {
                    fn input_limits(&self) -> ::std::vec::Vec<(f64, f64)> {
                        #params_bind
                        let __l: [(f64, f64); #m] = #e;
                        ::std::vec::Vec::from(__l)
                    }
                }
            }
            None => quote! {},
        };
        let safe = match &self.safe_input {
            Some(e) => {
                let e = self.body(e, &[], &mut errors);
                quote! {
                    fn safe_input(&self, #u_src: &[f64]) -> ::std::vec::Vec<f64> {
                        if #u_src.len() != #m {
                            return #u_src.to_vec();
                        }
                        #params_bind #bind_u
                        let __s: [f64; #m] = #e;
                        ::std::vec::Vec::from(__s)
                    }
                }
            }
            None => quote! {},
        };
        let initial = match &self.initial_state {
            Some(e) => {
                let e = self.body(e, &[], &mut errors);
                quote! {
                    fn default_initial_state(&self) -> ::std::option::Option<::std::vec::Vec<f64>> {
                        #params_bind
                        let __x: [f64; #n] = #e;
                        ::std::option::Option::Some(::std::vec::Vec::from(__x))
                    }
                }
            }
            None => quote! {},
        };
        if let Some(mut first) = errors.pop() {
            for e in errors {
                first.combine(e);
            }
            return Err(first);
        }
        let param_fields = self.params.iter().map(|p| {
            let (a, n) = (&p.attrs, &p.name);
            quote! { #(#a)* pub #n: f64 }
        });
        let param_defaults = self.params.iter().map(|p| {
            let (n, d) = (&p.name, &p.default);
            quote! { #n: #d }
        });
        let allow = quote! { #[allow(unused_variables, unused_mut, unused_parens, clippy::redundant_clone, clippy::clone_on_copy, clippy::needless_borrow)] };
        let len = |what: &str, expected: TokenStream, got: TokenStream| {
            quote! { #fc::flat::check_len(#name, #what, #expected, #got)?; }
        };
        let (len_x, len_u, len_z, len_v, len_f, len_w, len_zs) = (
            len("state x", quote!(#n), quote!(#x_src.len())),
            len("input u", quote!(#m), quote!(#u_src.len())),
            len("Brunovsky state z", quote!(#n), quote!(__z.len())),
            len("flat input v", quote!(#p), quote!(#v_src.len())),
            len("features", quote!(#nf), quote!(#f_src.len())),
            len("cloud outputs", quote!(#nc), quote!(#w_src.len())),
            len("Brunovsky state z", quote!(#n), quote!(__z.len())),
        );
        let self_check_doc = format!(
            " Flatness self-check of `{}` at `points` random smooth flat-output jets (see `flatcrypt::flat::check`).",
            self.name.value()
        );
        Ok(quote! {
            #(#attrs)*
            #[derive(Debug, Clone, Copy, PartialEq)]
            #vis struct #ident { #(#param_fields,)* }

            impl ::std::default::Default for #ident {
                fn default() -> Self { #ident { #(#param_defaults,)* } }
            }

            impl #ident {
                #[doc = #self_check_doc]
                pub fn self_check(&self, points: usize, seed: u64) -> ::std::result::Result<#fc::flat::SelfCheck, #fc::flat::FlatError> {
                    #fc::flat::check::self_check(self, points, seed)
                }
            }

            #allow
            impl #fc::flat::FlatSystem for #ident {
                fn info(&self) -> #fc::flat::SystemInfo {
                    #fc::flat::SystemInfo {
                        name: #name,
                        summary: #summary,
                        states: &[#(#s_states),*],
                        extension: &[#(#s_ext),*],
                        inputs: &[#(#s_inputs),*],
                        flat_outputs: &[#(#s_outs),*],
                        flat_inputs: &[#(#s_fin),*],
                        orders: &[#(#orders),*],
                        features: &[#(#s_feat),*],
                        cloud_outputs: &[#(#s_cloud),*],
                    }
                }

                fn dynamics<R: #fc::flat::jet::Real>(&self, #x_src: &[R], #u_src: &[R]) -> ::std::result::Result<::std::vec::Vec<R>, #fc::flat::FlatError> {
                    use #fc::flat::jet::Real as _;
                    #len_x #len_u #params_bind #bind_x #bind_u
                    let __out: [R; #n] = #dynamics;
                    Ok(::std::vec::Vec::from(__out))
                }

                fn flat_outputs<R: #fc::flat::jet::Real>(&self, #x_src: &[R]) -> ::std::result::Result<::std::vec::Vec<R>, #fc::flat::FlatError> {
                    use #fc::flat::jet::Real as _;
                    #len_x #params_bind #bind_x
                    let __out: [R; #p] = #flat_map;
                    Ok(::std::vec::Vec::from(__out))
                }

                fn singularity(&self, __z: &[f64]) -> ::std::result::Result<(), #fc::flat::FlatError> {
                    #len_zs #params_bind #flat_state
                    #( if #guard_conds { return Err(#fc::flat::FlatError::Singular { system: #name, reason: #guard_reasons }); } )*
                    Ok(())
                }

                fn state_unchecked<R: #fc::flat::jet::Real>(&self, __z: &[R]) -> ::std::result::Result<::std::vec::Vec<R>, #fc::flat::FlatError> {
                    use #fc::flat::jet::Real as _;
                    #len_z
                    #params_bind #flat_state
                    let __out: [R; #n] = #state_map;
                    Ok(::std::vec::Vec::from(__out))
                }

                fn input<R: #fc::flat::jet::Real>(&self, __z: &[R], #v_src: &[R]) -> ::std::result::Result<::std::vec::Vec<R>, #fc::flat::FlatError> {
                    use #fc::flat::jet::Real as _;
                    #len_z #len_v
                    let __values: ::std::vec::Vec<f64> = __z.iter().map(|z| z.value()).collect();
                    self.singularity(&__values)?;
                    #params_bind #flat_input
                    let __out: [R; #m] = #input_map;
                    Ok(::std::vec::Vec::from(__out))
                }

                fn state_features<R: #fc::flat::jet::Real>(&self, #x_src: &[R]) -> ::std::result::Result<::std::vec::Vec<R>, #fc::flat::FlatError> {
                    use #fc::flat::jet::Real as _;
                    #len_x #params_bind #bind_x
                    #( let #feat_names: R = #feat_exprs; )*
                    Ok(vec![#(#feat_names),*])
                }

                fn cloud_input<S: #fc::scalar::Scalar>(&self, #f_src: &[S], #v_src: &[S]) -> ::std::result::Result<::std::vec::Vec<S>, #fc::flat::FlatError> {
                    #len_f #len_v #params_bind #bind_f #bind_v
                    #( let #cloud_names: S = #cloud_exprs; )*
                    Ok(vec![#(#cloud_names),*])
                }

                fn plant_input(&self, #w_src: &[f64]) -> ::std::result::Result<::std::vec::Vec<f64>, #fc::flat::FlatError> {
                    #len_w #params_bind #bind_w
                    #plant
                }

                #limits

                #safe

                #initial
            }
        })
    }
}
