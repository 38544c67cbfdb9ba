//! Random polynomial circuits for property tests: an expression tree over a
//! few inputs, evaluated generically with any [`Scalar`] (f64, `Fixed`,
//! `Bound`, and later `Cipher`), with its multiplicative depth computed
//! independently of any scalar so tests can check `Bound::depth` against it.

use flatcrypt::scalar::Scalar;
use proptest::prelude::*;

/// Number of distinct inputs a generated circuit may read.
pub const INPUTS: usize = 3;

/// A polynomial expression tree.
#[derive(Debug, Clone)]
pub enum Circuit {
    /// Input `i` (< [`INPUTS`]).
    Input(usize),
    /// a + b
    Add(Box<Circuit>, Box<Circuit>),
    /// a − b
    Sub(Box<Circuit>, Box<Circuit>),
    /// a · b
    Mul(Box<Circuit>, Box<Circuit>),
    /// −a
    Neg(Box<Circuit>),
    /// a + c
    AddConst(Box<Circuit>, f64),
    /// a − c
    SubConst(Box<Circuit>, f64),
    /// a · c
    MulConst(Box<Circuit>, f64),
    /// Σ aᵢ·bᵢ through `Scalar::dot`
    Dot(Vec<(Circuit, Circuit)>),
    /// Σ cᵢ·bᵢ through `Scalar::dot_const`
    DotConst(Vec<(f64, Circuit)>),
}

impl Circuit {
    /// The value of the tree on `inputs` (which must hold [`INPUTS`] values).
    pub fn eval<S: Scalar>(&self, inputs: &[S]) -> S {
        match self {
            Circuit::Input(i) => inputs[*i].clone(),
            Circuit::Add(a, b) => a.eval(inputs) + b.eval(inputs),
            Circuit::Sub(a, b) => a.eval(inputs) - &b.eval(inputs),
            Circuit::Mul(a, b) => a.eval(inputs) * &b.eval(inputs),
            Circuit::Neg(a) => -a.eval(inputs),
            Circuit::AddConst(a, c) => a.eval(inputs) + *c,
            Circuit::SubConst(a, c) => a.eval(inputs) - *c,
            Circuit::MulConst(a, c) => a.eval(inputs) * *c,
            Circuit::Dot(pairs) => {
                let xs: Vec<S> = pairs.iter().map(|p| p.0.eval(inputs)).collect();
                let ys: Vec<S> = pairs.iter().map(|p| p.1.eval(inputs)).collect();
                S::dot(
                    &xs.iter().collect::<Vec<_>>(),
                    &ys.iter().collect::<Vec<_>>(),
                )
            }
            Circuit::DotConst(terms) => {
                let cs: Vec<f64> = terms.iter().map(|t| t.0).collect();
                let ys: Vec<S> = terms.iter().map(|t| t.1.eval(inputs)).collect();
                S::dot_const(&cs, &ys.iter().collect::<Vec<_>>())
            }
        }
    }

    /// Rescales on the longest path: products of values count one; constant
    /// products count one unless the constant is an exact small integer
    /// (`exact_integer`, the engine's rule), which multiplies without rescale.
    ///
    /// `leveled` says whether values carry levels (CKKS): there a sum of
    /// constant products over operands at different depths multiplies term
    /// by term, while fixed point rescales the whole sum once.
    pub fn depth(&self, exact_integer: &dyn Fn(f64) -> bool, leveled: bool) -> usize {
        let d = |c: &Circuit| c.depth(exact_integer, leveled);
        match self {
            Circuit::Input(_) => 0,
            Circuit::Add(a, b) | Circuit::Sub(a, b) => d(a).max(d(b)),
            Circuit::Mul(a, b) => d(a).max(d(b)) + 1,
            Circuit::Neg(a) | Circuit::AddConst(a, _) | Circuit::SubConst(a, _) => d(a),
            Circuit::MulConst(a, c) => d(a) + usize::from(!exact_integer(*c)),
            Circuit::Dot(pairs) => pairs.iter().map(|(a, b)| d(a).max(d(b))).max().unwrap_or(0) + 1,
            // Operands at one level are rescaled once if any constant is not
            // an exact integer; operands at different levels are multiplied
            // one by one. Both give the longest term path.
            Circuit::DotConst(terms) if leveled => terms
                .iter()
                .map(|(c, t)| d(t) + usize::from(!exact_integer(*c)))
                .max()
                .unwrap_or(0),
            Circuit::DotConst(terms) => {
                let all_exact = terms.iter().all(|t| exact_integer(t.0));
                terms.iter().map(|t| d(&t.1)).max().unwrap_or(0) + usize::from(!all_exact)
            }
        }
    }
}

/// Constants: small integers (the exact path) half of the time, else reals
/// in [−2, 2].
pub fn constant() -> impl Strategy<Value = f64> {
    prop_oneof![(-3i32..=3).prop_map(f64::from), -2.0f64..2.0]
}

/// Input values in [−1, 1].
pub fn inputs() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.0f64..=1.0, INPUTS)
}

/// Trees of at most `levels` nested operations (so multiplicative depth ≤ `levels`).
pub fn circuit(levels: u32) -> impl Strategy<Value = Circuit> {
    let leaf = (0..INPUTS).prop_map(Circuit::Input);
    leaf.prop_recursive(levels, 48, 3, |inner| {
        let b = || inner.clone().prop_map(Box::new);
        prop_oneof![
            (b(), b()).prop_map(|(x, y)| Circuit::Add(x, y)),
            (b(), b()).prop_map(|(x, y)| Circuit::Sub(x, y)),
            (b(), b()).prop_map(|(x, y)| Circuit::Mul(x, y)),
            b().prop_map(Circuit::Neg),
            (b(), constant()).prop_map(|(x, c)| Circuit::AddConst(x, c)),
            (b(), constant()).prop_map(|(x, c)| Circuit::SubConst(x, c)),
            (b(), constant()).prop_map(|(x, c)| Circuit::MulConst(x, c)),
            proptest::collection::vec((inner.clone(), inner.clone()), 1..=3).prop_map(Circuit::Dot),
            proptest::collection::vec((constant(), inner.clone()), 1..=3)
                .prop_map(Circuit::DotConst),
        ]
    })
}
