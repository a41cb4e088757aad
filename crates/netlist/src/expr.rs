//! `{expression}` values: parsing to a small tree and evaluation through a caller-given name lookup.
//! Knows no scopes or statements (the elaborator resolves names).

use crate::func::Funcs;
use crate::lex::number_prefix;
use crate::limits::{MAX_EXPR_DEPTH, MAX_EXPR_NODES};

/// Built-in constants and their values: a name that is no parameter in scope (a parameter of that
/// name wins, as in ngspice, with a warning where it is defined).
pub(crate) const CONSTANTS: &[(&str, f64)] = &[("pi", std::f64::consts::PI)];

/// The value of the built-in constant `name`, if it is one.
pub(crate) fn constant(name: &str) -> Option<f64> {
    CONSTANTS.iter().find(|c| c.0 == name).map(|c| c.1)
}

/// A parsed expression.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Expr {
    /// A number.
    Num(f64),
    /// A parameter (lower-cased name) and its byte offset in the expression text.
    Var(String, usize),
    /// Unary minus.
    Neg(Box<Expr>),
    /// Logical not `!` (1 if the operand is zero, else 0).
    Not(Box<Expr>),
    /// A binary operation.
    Bin(Op, Box<Expr>, Box<Expr>),
    /// A function call.
    Call(Func, Vec<Expr>),
    /// `c ? a : b` or `if(c, a, b)`: `a` when `c` is non-zero, else `b`.
    Cond(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `v(n)` or `v(n, m)` (lower-cased node names) at byte offset: a node voltage, only in a
    /// B source's expression.
    Volt(String, Option<String>, usize),
    /// `i(name)` at byte offset: a source's current, only in a B source's expression.
    Curr(String, usize),
}

impl Expr {
    /// Whether the expression reads the circuit (`v(...)` or `i(...)` anywhere in it).
    pub(crate) fn reads_circuit(&self) -> bool {
        match self {
            Expr::Volt(..) | Expr::Curr(..) => true,
            Expr::Num(_) | Expr::Var(..) => false,
            Expr::Neg(a) | Expr::Not(a) => a.reads_circuit(),
            Expr::Bin(_, a, b) => a.reads_circuit() || b.reads_circuit(),
            Expr::Call(_, args) => args.iter().any(Expr::reads_circuit),
            Expr::Cond(c, a, b) => c.reads_circuit() || a.reads_circuit() || b.reads_circuit(),
        }
    }
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Op {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^` (also `**`)
    Pow,
    /// `==` (1 if equal, else 0; as ngspice)
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `&&` (1 if both are non-zero)
    And,
    /// `||` (1 if either is non-zero)
    Or,
}

/// Built-in functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Func {
    /// square root
    Sqrt,
    /// sine (radians)
    Sin,
    /// cosine (radians)
    Cos,
    /// e^x
    Exp,
    /// natural logarithm
    Log,
    /// absolute value
    Abs,
    /// smaller of two
    Min,
    /// larger of two
    Max,
    /// tangent (radians)
    Tan,
    /// sign (-1, 0, 1)
    Sgn,
    /// `pow(x, y)`: in a B source `|x|^y` as ngspice; in a `.param` `x^y`
    Pow,
    /// `pwr(x, y)`: `sgn(x) |x|^y`
    Pwr,
    /// `ddt(x)`: the time derivative (B sources only)
    Ddt,
    /// `limit(x, lo, hi)`: `x` clamped to `[lo, hi]` (PSpice's, LTspice's and Xyce's; ngspice 39
    /// evaluates it in a B source as 0, which the B source's compile says in a warning)
    Limit,
    /// A one-argument function of ngspice's B sources beyond the above (`atan`, `sinh`,
    /// `log10`, `floor`, `nint`, `u`, ...): its instruction, evaluated by `emt_core::behav`.
    Fn1(Fn1),
}

/// The further one-argument functions of ngspice's B-source parser (`inpptree.c`): each name
/// and the `emt_core::behav` instruction that computes it (`Func::Fn1` holds the index).
const FN1: &[(&str, emt_core::behav::Op)] = {
    use emt_core::behav::Op;
    &[
        ("asin", Op::Asin),
        ("acos", Op::Acos),
        ("atan", Op::Atan),
        ("sinh", Op::Sinh),
        ("cosh", Op::Cosh),
        ("tanh", Op::Tanh),
        ("asinh", Op::Asinh),
        ("acosh", Op::Acosh),
        ("atanh", Op::Atanh),
        ("log10", Op::Log10),
        ("floor", Op::Floor),
        ("ceil", Op::Ceil),
        ("nint", Op::Nint),
        ("u", Op::Step),
        ("uramp", Op::Uramp),
    ]
};

/// A function of [`FN1`] (its index).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Fn1(u8);

impl Fn1 {
    /// The `emt_core::behav` instruction.
    pub(crate) fn op(self) -> emt_core::behav::Op {
        FN1[self.0 as usize].1
    }

    /// Its value at `x` (the same arithmetic as in a B source).
    pub(crate) fn value(self, x: f64) -> f64 {
        emt_core::behav::Expr::new(vec![emt_core::behav::Op::Input(0), self.op()], 1)
            .expect("a unary program")
            .eval(&[x])
    }

    fn from_name(s: &str) -> Option<Fn1> {
        FN1.iter().position(|(n, _)| *n == s).map(|k| Fn1(k as u8))
    }
}

impl Func {
    fn from_name(s: &str) -> Option<(Func, usize)> {
        Some(match s {
            "sqrt" => (Func::Sqrt, 1),
            "sin" => (Func::Sin, 1),
            "cos" => (Func::Cos, 1),
            "exp" => (Func::Exp, 1),
            "log" | "ln" => (Func::Log, 1),
            "abs" => (Func::Abs, 1),
            "min" => (Func::Min, 2),
            "max" => (Func::Max, 2),
            "tan" => (Func::Tan, 1),
            "sgn" | "sign" => (Func::Sgn, 1),
            "pow" => (Func::Pow, 2),
            "pwr" => (Func::Pwr, 2),
            "ddt" => (Func::Ddt, 1),
            "limit" => (Func::Limit, 3),
            _ => return Fn1::from_name(s).map(|f| (Func::Fn1(f), 1)),
        })
    }
}

/// Whether `name` is a built-in function.
pub(crate) fn builtin(name: &str) -> bool {
    Func::from_name(name).is_some()
}

/// A parse error: message and byte offset in the expression text.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ExprError {
    /// What is wrong, naming the offending token.
    pub message: String,
    /// Byte offset in the expression text.
    pub offset: usize,
}

/// The expression parser's cursor.
struct P<'a> {
    /// The expression text.
    s: &'a str,
    /// Byte offset of the next character.
    i: usize,
    /// Current nesting of `unary` calls (parentheses, calls, unary operators), at most
    /// [`MAX_EXPR_DEPTH`].
    depth: usize,
    /// Operands and unary operators read so far, at most [`MAX_EXPR_NODES`].
    nodes: usize,
    /// The user functions (`.func`) a call may name.
    funcs: &'a Funcs,
}

impl<'a> P<'a> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s.as_bytes()[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.as_bytes().get(self.i).copied()
    }
    fn err<T>(&self, msg: impl Into<String>) -> Result<T, ExprError> {
        Err(ExprError {
            message: msg.into(),
            offset: self.i,
        })
    }
    fn token_here(&self) -> String {
        let rest = &self.s[self.i..];
        let n = rest.find(char::is_whitespace).unwrap_or(rest.len());
        // at least the first character, whole (a Unicode space such as U+0085 is several bytes)
        let n = if n == 0 {
            rest.chars().next().map_or(0, char::len_utf8)
        } else {
            n
        };
        let tok = &rest[..n];
        // an invisible character (control, Unicode space) is named by its code point
        if tok.chars().any(|c| c.is_control() || c.is_whitespace()) {
            tok.escape_debug().to_string()
        } else {
            tok.to_string()
        }
    }

    // expr := and ('||' and)*
    fn expr(&mut self) -> Result<Expr, ExprError> {
        let c = self.or()?;
        if self.peek() != Some(b'?') {
            return Ok(c);
        }
        self.i += 1;
        let a = self.expr()?;
        if self.peek() != Some(b':') {
            return self.err("missing `:` of `? :`");
        }
        self.i += 1;
        let b = self.expr()?;
        Ok(Expr::Cond(Box::new(c), Box::new(a), Box::new(b)))
    }
    fn or(&mut self) -> Result<Expr, ExprError> {
        let mut lhs = self.and()?;
        while self.peek() == Some(b'|') && self.s.as_bytes().get(self.i + 1) == Some(&b'|') {
            self.i += 2;
            let rhs = self.and()?;
            lhs = Expr::Bin(Op::Or, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }
    // and := cmp ('&&' cmp)*
    fn and(&mut self) -> Result<Expr, ExprError> {
        let mut lhs = self.cmp()?;
        while self.peek() == Some(b'&') && self.s.as_bytes().get(self.i + 1) == Some(&b'&') {
            self.i += 2;
            let rhs = self.cmp()?;
            lhs = Expr::Bin(Op::And, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }
    // cmp := sum (('=='|'!='|'<'|'<='|'>'|'>=') sum)*
    fn cmp(&mut self) -> Result<Expr, ExprError> {
        let mut lhs = self.sum()?;
        loop {
            let next = self.s.as_bytes().get(self.i + 1).copied();
            let (op, len) = match (self.peek(), next) {
                (Some(b'='), Some(b'=')) => (Op::Eq, 2),
                (Some(b'!'), Some(b'=')) => (Op::Ne, 2),
                (Some(b'<'), Some(b'=')) => (Op::Le, 2),
                (Some(b'>'), Some(b'=')) => (Op::Ge, 2),
                (Some(b'<'), _) => (Op::Lt, 1),
                (Some(b'>'), _) => (Op::Gt, 1),
                _ => return Ok(lhs),
            };
            self.i += len;
            let rhs = self.sum()?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }
    // sum := term (('+'|'-') term)*
    fn sum(&mut self) -> Result<Expr, ExprError> {
        let mut lhs = self.term()?;
        loop {
            let op = match self.peek() {
                Some(b'+') => Op::Add,
                Some(b'-') => Op::Sub,
                _ => return Ok(lhs),
            };
            self.i += 1;
            let rhs = self.term()?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }
    // term := unary (('*'|'/') unary)*
    fn term(&mut self) -> Result<Expr, ExprError> {
        let mut lhs = self.unary()?;
        loop {
            let op = match self.peek() {
                Some(b'*') if self.s.as_bytes().get(self.i + 1) != Some(&b'*') => Op::Mul,
                Some(b'/') => Op::Div,
                _ => return Ok(lhs),
            };
            self.i += 1;
            let rhs = self.unary()?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
    }
    // unary := ('-'|'+'|'!') unary | power
    fn unary(&mut self) -> Result<Expr, ExprError> {
        // every recursion of the grammar passes here: bound its depth and the tree's size
        if self.depth >= MAX_EXPR_DEPTH {
            return self.err(format!(
                "expression nested deeper than limit MAX_EXPR_DEPTH = {MAX_EXPR_DEPTH}"
            ));
        }
        self.nodes += 1;
        if self.nodes > MAX_EXPR_NODES {
            return self.err(format!(
                "expression longer than limit MAX_EXPR_NODES = {MAX_EXPR_NODES} operands"
            ));
        }
        self.depth += 1;
        let r = self.unary_inner();
        self.depth -= 1;
        r
    }
    fn unary_inner(&mut self) -> Result<Expr, ExprError> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                Ok(Expr::Neg(Box::new(self.unary()?)))
            }
            Some(b'+') => {
                self.i += 1;
                self.unary()
            }
            Some(b'!') if self.s.as_bytes().get(self.i + 1) != Some(&b'=') => {
                self.i += 1;
                Ok(Expr::Not(Box::new(self.unary()?)))
            }
            _ => self.power(),
        }
    }
    // power := atom ('^' unary)?   (right associative)
    fn power(&mut self) -> Result<Expr, ExprError> {
        let base = self.atom()?;
        let b = self.s.as_bytes();
        match self.peek() {
            Some(b'^') => self.i += 1,
            Some(b'*') if b.get(self.i + 1) == Some(&b'*') => self.i += 2,
            _ => return Ok(base),
        }
        let exp = self.unary()?;
        Ok(Expr::Bin(Op::Pow, Box::new(base), Box::new(exp)))
    }
    fn atom(&mut self) -> Result<Expr, ExprError> {
        let c = match self.peek() {
            Some(c) => c,
            None => return self.err("expression ends where a value is expected"),
        };
        if c == b'(' || c == b'{' {
            // `{N}` inside an expression (`V = i(vs1)*{N}`): ngspice's parameter substitution,
            // a group as `(N)` is
            let close = if c == b'(' { b')' } else { b'}' };
            self.i += 1;
            let e = self.expr()?;
            if self.peek() != Some(close) {
                return self.err(format!("missing `{}`", close as char));
            }
            self.i += 1;
            return Ok(e);
        }
        if c.is_ascii_digit() || c == b'.' {
            let rest = &self.s[self.i..];
            return match number_prefix(rest) {
                Some((v, tail)) => {
                    self.i += rest.len() - tail.len();
                    Ok(Expr::Num(v))
                }
                None => self.err(format!("bad number `{}`", self.token_here())),
            };
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            let start = self.i;
            let b = self.s.as_bytes();
            while self.i < b.len()
                && (b[self.i].is_ascii_alphanumeric() || b[self.i] == b'_' || b[self.i] == b'.')
            {
                self.i += 1;
            }
            let name = self.s[start..self.i].to_ascii_lowercase();
            if self.peek() == Some(b'(') && (name == "v" || name == "i") {
                return self.probe_call(&name, start);
            }
            if self.peek() == Some(b'(') && name == "if" {
                let mut args = self.call_args()?;
                if args.len() != 3 {
                    self.i = start;
                    return self.err(format!("`if` takes 3 argument(s), got {}", args.len()));
                }
                let b = Box::new(args.pop().expect("3"));
                let a = Box::new(args.pop().expect("2"));
                let c = Box::new(args.pop().expect("1"));
                return Ok(Expr::Cond(c, a, b));
            }
            if self.peek() == Some(b'(') && self.funcs.get(&name).is_some() {
                let args = self.call_args()?;
                return match self.funcs.call(&name, &args, start) {
                    Some(Ok(e)) => {
                        self.nodes += crate::func::size(&e);
                        if self.nodes > MAX_EXPR_NODES {
                            self.i = start;
                            return self.err(format!(
                                "expression longer than limit MAX_EXPR_NODES = {MAX_EXPR_NODES} \
                                 operands (with its `.func` calls expanded)"
                            ));
                        }
                        Ok(e)
                    }
                    Some(Err(m)) => {
                        self.i = start;
                        self.err(m)
                    }
                    None => unreachable!("checked above"),
                };
            }
            if self.peek() == Some(b'(') {
                let Some((f, arity)) = Func::from_name(&name) else {
                    self.i = start;
                    return self.err(format!("unknown function `{name}`"));
                };
                let mut args = self.call_args()?;
                if matches!(f, Func::Min | Func::Max) && args.len() == 1 {
                    // ngspice's `max(x)` / `min(x)` of one value: the value
                    return Ok(args.pop().expect("one"));
                }
                if args.len() != arity {
                    self.i = start;
                    return self.err(format!(
                        "`{name}` takes {arity} argument(s), got {}",
                        args.len()
                    ));
                }
                return Ok(Expr::Call(f, args));
            }
            return Ok(Expr::Var(name, start));
        }
        self.err(format!("unexpected `{}`", self.token_here()))
    }
    /// A function's arguments after its name: `(`, expressions separated by `,`, `)`.
    fn call_args(&mut self) -> Result<Vec<Expr>, ExprError> {
        self.i += 1; // `(`
        let mut args = vec![self.expr()?];
        while self.peek() == Some(b',') {
            self.i += 1;
            args.push(self.expr()?);
        }
        if self.peek() != Some(b')') {
            return self.err("missing `)` after function arguments");
        }
        self.i += 1;
        Ok(args)
    }

    /// `v(n)`, `v(n, m)`, `i(name)` after the name (at `start`): names up to `,` or `)`.
    fn probe_call(&mut self, what: &str, start: usize) -> Result<Expr, ExprError> {
        self.i += 1; // `(`
        let mut names = Vec::new();
        loop {
            self.ws();
            let b = self.s.as_bytes();
            let from = self.i;
            while self.i < b.len()
                && !matches!(b[self.i], b',' | b')')
                && !b[self.i].is_ascii_whitespace()
            {
                self.i += 1;
            }
            if self.i == from {
                return self.err(format!("`{what}(...)` needs a name here"));
            }
            names.push(self.s[from..self.i].to_ascii_lowercase());
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b')') => {
                    self.i += 1;
                    break;
                }
                _ => return self.err(format!("missing `)` of `{what}(...)`")),
            }
        }
        let max = if what == "v" { 2 } else { 1 };
        if names.len() > max {
            self.i = start;
            return self.err(format!(
                "`{what}(...)` takes at most {max} name(s), got {}",
                names.len()
            ));
        }
        let mut it = names.into_iter();
        let first = it.next().expect("one name");
        Ok(if what == "v" {
            Expr::Volt(first, it.next(), start)
        } else {
            Expr::Curr(first, start)
        })
    }
}

/// Parse an expression (no user functions).
pub(crate) fn parse(s: &str) -> Result<Expr, ExprError> {
    parse_with(s, &Funcs::default())
}

/// Parse an expression whose calls may name the user functions `funcs`.
pub(crate) fn parse_with(s: &str, funcs: &Funcs) -> Result<Expr, ExprError> {
    let mut p = P {
        s,
        i: 0,
        depth: 0,
        nodes: 0,
        funcs,
    };
    let e = p.expr()?;
    if p.peek().is_some() {
        return p.err(format!("unexpected `{}`", p.token_here()));
    }
    Ok(e)
}

/// 1.0 for true, 0.0 for false (the value of a comparison, as in ngspice).
fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

impl Expr {
    /// Evaluate with `lookup` giving parameter values (`Err` carries a message for an unknown or
    /// invalid parameter and the variable's byte offset).
    pub fn eval(
        &self,
        lookup: &mut dyn FnMut(&str, usize) -> Result<f64, ExprError>,
    ) -> Result<f64, ExprError> {
        Ok(match self {
            Expr::Num(v) => *v,
            Expr::Var(n, off) => lookup(n, *off)?,
            Expr::Neg(e) => -e.eval(lookup)?,
            Expr::Not(e) => truth(e.eval(lookup)? == 0.0),
            Expr::Bin(op, a, b) => {
                let (a, b) = (a.eval(lookup)?, b.eval(lookup)?);
                match op {
                    Op::Eq => truth(a == b),
                    Op::Ne => truth(a != b),
                    Op::Lt => truth(a < b),
                    Op::Le => truth(a <= b),
                    Op::Gt => truth(a > b),
                    Op::Ge => truth(a >= b),
                    Op::And => truth(a != 0.0 && b != 0.0),
                    Op::Or => truth(a != 0.0 || b != 0.0),
                    Op::Add => a + b,
                    Op::Sub => a - b,
                    Op::Mul => a * b,
                    Op::Div => a / b,
                    Op::Pow => a.powf(b),
                }
            }
            Expr::Call(f, args) => {
                let x = args[0].eval(lookup)?;
                match f {
                    Func::Sqrt => x.sqrt(),
                    Func::Sin => x.sin(),
                    Func::Cos => x.cos(),
                    Func::Exp => x.exp(),
                    Func::Log => x.ln(),
                    Func::Abs => x.abs(),
                    Func::Min => x.min(args[1].eval(lookup)?),
                    Func::Max => x.max(args[1].eval(lookup)?),
                    Func::Tan => x.tan(),
                    Func::Sgn => emt_core::behav::sgn(x),
                    Func::Pow => x.powf(args[1].eval(lookup)?),
                    Func::Pwr => x.signum() * x.abs().powf(args[1].eval(lookup)?),
                    Func::Limit => x.max(args[1].eval(lookup)?).min(args[2].eval(lookup)?),
                    Func::Fn1(f) => f.value(x),
                    Func::Ddt => {
                        return Err(ExprError {
                            message: "`ddt(...)` is allowed only in a B source's expression".into(),
                            offset: 0,
                        })
                    }
                }
            }
            Expr::Cond(c, a, b) => {
                if c.eval(lookup)? != 0.0 {
                    a.eval(lookup)?
                } else {
                    b.eval(lookup)?
                }
            }
            Expr::Volt(_, _, off) | Expr::Curr(_, off) => {
                return Err(ExprError {
                    message: "`v(...)` and `i(...)` are allowed only in a B source's expression"
                        .into(),
                    offset: *off,
                })
            }
        })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_unicode_space_in_an_expression_is_an_error_not_a_panic() {
        // fuzz crash (netlist target, 2026-12-13): U+0085 is whitespace to Rust but not to the
        // tokenizer, and the error message sliced it in half
        for s in ["ll\u{85}el", "a + \u{85}", "\u{2003}", "1 \u{85}"] {
            let e = super::parse(s).expect_err(s);
            assert!(e.message.contains("`\\u{"), "{s}: {}", e.message);
        }
    }

    use super::*;

    fn ev(s: &str) -> f64 {
        let e = parse(s).unwrap_or_else(|e| panic!("{s}: {e:?}"));
        e.eval(&mut |n, off| match n {
            "a" => Ok(2.0),
            "b_2" => Ok(3.0),
            _ if constant(n).is_some() => Ok(constant(n).unwrap_or_default()),
            _ => Err(ExprError {
                message: format!("unknown `{n}`"),
                offset: off,
            }),
        })
        .unwrap()
    }

    #[test]
    fn arithmetic_precedence() {
        assert_eq!(ev("1+2*3"), 7.0);
        assert_eq!(ev("(1+2)*3"), 9.0);
        assert_eq!(ev("2^3^2"), 512.0);
        assert_eq!(ev("-2^2"), -4.0);
        assert_eq!(ev("2**3"), 8.0);
        assert_eq!(ev("10/4/5"), 0.5);
        assert_eq!(ev("1-2-3"), -4.0);
        assert_eq!(ev("--a"), 2.0);
        assert_eq!(ev("a*b_2 + 1k"), 1006.0);
        assert_eq!(ev("11k*2"), 22000.0);
        assert_eq!(ev("1e-3*a"), 2e-3);
        assert_eq!(ev("2*-a"), -4.0);
        // `{...}` inside an expression is a group, as ngspice's substitution makes it
        assert_eq!(ev("{1+2}*3"), 9.0);
        assert_eq!(ev("a*{b_2}"), 6.0);
        assert!(parse("{1+2)").unwrap_err().message.contains('}'));
    }

    #[test]
    fn functions() {
        assert_eq!(ev("sqrt(16)"), 4.0);
        assert_eq!(ev("max(a, b_2)"), 3.0);
        assert_eq!(ev("min(a,b_2)"), 2.0);
        assert_eq!(ev("abs(-3)"), 3.0);
        assert!((ev("sin(pi/2)") - 1.0).abs() < 1e-15);
        assert!((ev("cos(pi)") + 1.0).abs() < 1e-15);
        assert!((ev("log(exp(2))") - 2.0).abs() < 1e-15);
        assert!((ev("2*PI") - std::f64::consts::TAU).abs() < 1e-15);
    }

    #[test]
    fn comparisons_and_logic() {
        assert_eq!(ev("a == 2"), 1.0);
        assert_eq!(ev("a != 2"), 0.0);
        assert_eq!(ev("a < b_2"), 1.0);
        assert_eq!(ev("a <= 2"), 1.0);
        assert_eq!(ev("a > 2"), 0.0);
        assert_eq!(ev("a >= 3"), 0.0);
        // arithmetic binds tighter than comparison, comparison tighter than && and ||
        assert_eq!(ev("a + 1 == b_2"), 1.0);
        assert_eq!(ev("a == 2 && b_2 == 3"), 1.0);
        assert_eq!(ev("a == 1 || b_2 == 3 && a == 2"), 1.0);
        assert_eq!(ev("(a == 1 || b_2 == 3) && a == 0"), 0.0);
        assert_eq!(ev("!(a == 2)"), 0.0);
        assert_eq!(ev("!0"), 1.0);
        assert_eq!(ev("2*(a > 1)"), 2.0);
        assert!(parse("a = 2").is_err());
        assert!(parse("a & 2").is_err());
    }

    #[test]
    fn errors_point_at_offender() {
        let e = parse("1 + * 2").unwrap_err();
        assert_eq!(e.offset, 4);
        let e = parse("foo(1)").unwrap_err();
        assert!(e.message.contains("foo"));
        let e = parse("max(1, 2, 3)").unwrap_err();
        assert!(e.message.contains("2 argument"));
        // one value: that value (ngspice's `max(x)`)
        assert_eq!(parse("max(1)").unwrap(), Expr::Num(1.0));
        let e = parse("sqrt(1, 2)").unwrap_err();
        assert!(e.message.contains("1 argument"));
        let e = parse("(1+2").unwrap_err();
        assert!(e.message.contains(")"));
        let e = parse("1 2").unwrap_err();
        assert_eq!(e.offset, 2);
        let e = parse("").unwrap_err();
        assert!(e.message.contains("value"));
        let e = parse("a+zz").unwrap();
        let r = e.eval(&mut |n, off| {
            if n == "a" {
                Ok(1.0)
            } else {
                Err(ExprError {
                    message: n.into(),
                    offset: off,
                })
            }
        });
        assert_eq!(r.unwrap_err().offset, 2);
    }
}
