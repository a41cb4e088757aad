//! User functions (`.func name(a, b) {body}`, as ngspice): a call `name(x, y)` in any later
//! expression (`.param`, element values, B sources, `.meas PARAM=`) is replaced while it is
//! parsed by the function's body with its parameters replaced by the argument expressions.
//! Bodies are stored expanded (a function may call the ones defined before it), so no recursion
//! is possible; the expansion's size is bounded by `MAX_EXPR_NODES` before it is built.

use crate::expr::Expr;
use crate::limits::{MAX_EXPR_DEPTH, MAX_EXPR_NODES};
use std::collections::HashMap;

/// One user function.
#[derive(Clone, Debug)]
pub(crate) struct UserFunc {
    /// Parameter names (lower-cased).
    pub params: Vec<String>,
    /// The body, its calls expanded.
    pub body: Expr,
}

/// The user functions known so far, by lower-cased name.
#[derive(Clone, Debug, Default)]
pub(crate) struct Funcs {
    map: HashMap<String, UserFunc>,
}

/// Nodes of `e`.
pub(crate) fn size(e: &Expr) -> usize {
    1 + match e {
        Expr::Num(_) | Expr::Var(..) | Expr::Volt(..) | Expr::Curr(..) => 0,
        Expr::Neg(a) | Expr::Not(a) => size(a),
        Expr::Bin(_, a, b) => size(a) + size(b),
        Expr::Call(_, args) => args.iter().map(size).sum(),
        Expr::Cond(c, a, b) => size(c) + size(a) + size(b),
    }
}

/// Nesting depth of `e`.
fn depth(e: &Expr) -> usize {
    1 + match e {
        Expr::Num(_) | Expr::Var(..) | Expr::Volt(..) | Expr::Curr(..) => 0,
        Expr::Neg(a) | Expr::Not(a) => depth(a),
        Expr::Bin(_, a, b) => depth(a).max(depth(b)),
        Expr::Call(_, args) => args.iter().map(depth).max().unwrap_or(0),
        Expr::Cond(c, a, b) => depth(c).max(depth(a)).max(depth(b)),
    }
}

/// Occurrences of variable `n` in `e`.
fn uses(e: &Expr, n: &str) -> usize {
    match e {
        Expr::Var(v, _) => usize::from(v == n),
        Expr::Num(_) | Expr::Volt(..) | Expr::Curr(..) => 0,
        Expr::Neg(a) | Expr::Not(a) => uses(a, n),
        Expr::Bin(_, a, b) => uses(a, n) + uses(b, n),
        Expr::Call(_, args) => args.iter().map(|a| uses(a, n)).sum(),
        Expr::Cond(c, a, b) => uses(c, n) + uses(a, n) + uses(b, n),
    }
}

/// `e` with the variables of `params` replaced by `args`, and every other position (a
/// parameter's, a probe's) moved to `at`, the call's offset.
fn subst(e: &Expr, params: &[String], args: &[Expr], at: usize) -> Expr {
    let b = |x: &Expr| Box::new(subst(x, params, args, at));
    match e {
        Expr::Num(v) => Expr::Num(*v),
        Expr::Var(n, _) => match params.iter().position(|p| p == n) {
            Some(k) => args[k].clone(),
            None => Expr::Var(n.clone(), at),
        },
        Expr::Neg(a) => Expr::Neg(b(a)),
        Expr::Not(a) => Expr::Not(b(a)),
        Expr::Bin(op, x, y) => Expr::Bin(*op, b(x), b(y)),
        Expr::Call(f, xs) => {
            Expr::Call(*f, xs.iter().map(|x| subst(x, params, args, at)).collect())
        }
        Expr::Cond(c, x, y) => Expr::Cond(b(c), b(x), b(y)),
        Expr::Volt(p, q, _) => Expr::Volt(p.clone(), q.clone(), at),
        Expr::Curr(n, _) => Expr::Curr(n.clone(), at),
    }
}

impl Funcs {
    /// Define (or redefine) `name`.
    pub(crate) fn define(&mut self, name: String, f: UserFunc) {
        self.map.insert(name, f);
    }

    /// Whether `name` is a user function.
    pub(crate) fn get(&self, name: &str) -> Option<&UserFunc> {
        self.map.get(name)
    }

    /// The call of `name` with `args` at offset `at`, expanded; `Err` with the message for a
    /// wrong number of arguments or an expansion beyond `MAX_EXPR_NODES`; `None` when `name`
    /// is no user function.
    pub(crate) fn call(
        &self,
        name: &str,
        args: &[Expr],
        at: usize,
    ) -> Option<Result<Expr, String>> {
        let f = self.map.get(name)?;
        if args.len() != f.params.len() {
            return Some(Err(format!(
                "`{name}` (a `.func`) takes {} argument(s), got {}",
                f.params.len(),
                args.len()
            )));
        }
        let mut n = size(&f.body);
        for (p, a) in f.params.iter().zip(args) {
            n = n.saturating_add(uses(&f.body, p).saturating_mul(size(a)));
        }
        if n > MAX_EXPR_NODES {
            return Some(Err(format!(
                "the call of `{name}` (a `.func`) expands to more than limit MAX_EXPR_NODES = \
                 {MAX_EXPR_NODES} nodes"
            )));
        }
        let e = subst(&f.body, &f.params, args, at);
        if depth(&e) > MAX_EXPR_DEPTH {
            return Some(Err(format!(
                "the call of `{name}` (a `.func`) nests deeper than limit MAX_EXPR_DEPTH = \
                 {MAX_EXPR_DEPTH}"
            )));
        }
        Some(Ok(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::{parse, parse_with};

    #[test]
    fn calls_expand_into_the_body_with_the_arguments() {
        let mut fs = Funcs::default();
        let body = parse("2*a*sqrt(b*c*d)").unwrap();
        let params = ["a", "b", "c", "d"].map(String::from).to_vec();
        fs.define("icap".into(), UserFunc { params, body });
        let e = parse_with("max(icap(1,2,3,4)) + k", &fs).unwrap();
        let v = e
            .eval(&mut |n, _| {
                assert_eq!(n, "k");
                Ok(0.5)
            })
            .unwrap();
        assert_eq!(v, 2.0 * 1.0 * (2.0f64 * 3.0 * 4.0).sqrt() + 0.5);
        // a function calling an earlier one; a parameter named like a global
        let sq = parse_with("icap(x, x, 1, 1) / 2", &fs).unwrap();
        fs.define(
            "half".into(),
            UserFunc {
                params: vec!["x".into()],
                body: sq,
            },
        );
        let e = parse_with("half(3)", &fs).unwrap();
        // icap(3, 3, 1, 1) / 2 = 2 * 3 * sqrt(3) / 2
        let want = 2.0 * 3.0 * (3.0f64 * 1.0 * 1.0).sqrt() / 2.0;
        assert_eq!(e.eval(&mut |_, _| unreachable!()).unwrap(), want);
        let bad = parse_with("icap(1, 2)", &fs).unwrap_err();
        assert!(
            bad.message.contains("takes 4 argument(s), got 2"),
            "{}",
            bad.message
        );
        assert!(
            parse("icap(1,2,3,4)").is_err(),
            "unknown without the definition"
        );
    }

    #[test]
    fn an_exponential_expansion_is_refused() {
        let mut fs = Funcs::default();
        fs.define(
            "f0".into(),
            UserFunc {
                params: vec!["x".into()],
                body: parse("x+x").unwrap(),
            },
        );
        for k in 1..40 {
            let body = parse_with(&format!("f{}(x)+f{}(x)", k - 1, k - 1), &fs);
            let Ok(body) = body else {
                let e = body.unwrap_err();
                assert!(e.message.contains("MAX_EXPR_NODES"), "{}", e.message);
                return;
            };
            fs.define(
                format!("f{k}"),
                UserFunc {
                    params: vec!["x".into()],
                    body,
                },
            );
        }
        panic!("never refused");
    }
}
