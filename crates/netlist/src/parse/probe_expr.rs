//! Probe expressions: sums, differences, products and quotients of probes and constants
//! (`v(2)+0.2`, `v(a)-v(b)`, `v(out)*i(vin)`, `2*v(x)`, with unary minus and parentheses) and
//! one-argument functions of them (`abs(v(1))`, `int(v(1))`, `nint(v(1)+6)`: [`ProbeFn`]), as
//! ngspice's and Xyce's `.print`/`.plot` and `--probe` take them. Parsed to a postfix program over the
//! leaf probes; the output layer (`setup`) evaluates it per output row. Syntax only.

use super::probe::{parse_simple, ProbeWhat};
use crate::error::ProbeError;
use crate::lex::number_prefix;
use crate::limits::{MAX_EXPR_DEPTH, MAX_EXPR_NODES};

/// One operation of a probe expression's postfix program.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ExprOp {
    /// Push the value of a (simple) probe.
    Probe(ProbeWhat),
    /// Push a constant (its `f64::to_bits`, so the program is `Eq`).
    Num(u64),
    /// Negate the top.
    Neg,
    /// Pop two, push their sum.
    Add,
    /// Pop two, push their difference (below minus top).
    Sub,
    /// Pop two, push their product.
    Mul,
    /// Pop two, push their quotient (below over top).
    Div,
    /// Replace the top by a function of it.
    Call(ProbeFn),
}

/// A one-argument function in a probe expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbeFn {
    /// `abs`
    Abs,
    /// `sqrt`
    Sqrt,
    /// `exp`
    Exp,
    /// `ln` (also `log`, as in ngspice)
    Ln,
    /// `log10`
    Log10,
    /// `sin`
    Sin,
    /// `cos`
    Cos,
    /// `tan`
    Tan,
    /// `atan`
    Atan,
    /// `floor`
    Floor,
    /// `ceil`
    Ceil,
    /// `int`: the integer part, towards zero
    Int,
    /// `nint`: the nearest integer, halves to even (ngspice's and C's `nearbyint`)
    Nint,
    /// `sgn`: -1, 0 or 1
    Sgn,
}

impl ProbeFn {
    /// The function named `name` (lower case), if it is one.
    pub fn from_name(name: &str) -> Option<ProbeFn> {
        Some(match name {
            "abs" => ProbeFn::Abs,
            "sqrt" => ProbeFn::Sqrt,
            "exp" => ProbeFn::Exp,
            "ln" | "log" => ProbeFn::Ln,
            "log10" => ProbeFn::Log10,
            "sin" => ProbeFn::Sin,
            "cos" => ProbeFn::Cos,
            "tan" => ProbeFn::Tan,
            "atan" => ProbeFn::Atan,
            "floor" => ProbeFn::Floor,
            "ceil" => ProbeFn::Ceil,
            "int" => ProbeFn::Int,
            "nint" => ProbeFn::Nint,
            "sgn" | "sign" => ProbeFn::Sgn,
            _ => return None,
        })
    }

    /// Its value at `x`.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            ProbeFn::Abs => x.abs(),
            ProbeFn::Sqrt => x.sqrt(),
            ProbeFn::Exp => x.exp(),
            ProbeFn::Ln => x.ln(),
            ProbeFn::Log10 => x.log10(),
            ProbeFn::Sin => x.sin(),
            ProbeFn::Cos => x.cos(),
            ProbeFn::Tan => x.tan(),
            ProbeFn::Atan => x.atan(),
            ProbeFn::Floor => x.floor(),
            ProbeFn::Ceil => x.ceil(),
            ProbeFn::Int => x.trunc(),
            ProbeFn::Nint => x.round_ties_even(),
            ProbeFn::Sgn => emt_core::behav::sgn(x),
        }
    }
}

/// A probe expression as a postfix program (at least one probe among its leaves).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProbeExpr {
    /// The program.
    pub ops: Vec<ExprOp>,
}

impl ProbeExpr {
    /// The leaf probes in program order.
    pub fn leaves(&self) -> impl Iterator<Item = &ProbeWhat> {
        self.ops.iter().filter_map(|o| match o {
            ExprOp::Probe(w) => Some(w),
            _ => None,
        })
    }

    /// The deepest evaluation stack the program needs.
    pub fn depth(&self) -> usize {
        let (mut d, mut max) = (0usize, 0usize);
        for o in &self.ops {
            match o {
                ExprOp::Probe(_) | ExprOp::Num(_) => d += 1,
                ExprOp::Neg | ExprOp::Call(_) => {}
                _ => d = d.saturating_sub(1),
            }
            max = max.max(d);
        }
        max
    }
}

/// Parse `s` (whitespace removed, lower-cased) as a probe expression.
pub(super) fn parse_expr(s: &str, text: &str) -> Result<ProbeExpr, ProbeError> {
    let mut p = P {
        s: s.as_bytes(),
        src: s,
        i: 0,
        ops: Vec::new(),
        text,
    };
    p.sum(0)?;
    if p.i != p.s.len() || !p.ops.iter().any(|o| matches!(o, ExprOp::Probe(_))) {
        return Err(p.bad());
    }
    Ok(ProbeExpr { ops: p.ops })
}

struct P<'a> {
    s: &'a [u8],
    src: &'a str,
    i: usize,
    ops: Vec<ExprOp>,
    text: &'a str,
}

impl P<'_> {
    fn bad(&self) -> ProbeError {
        ProbeError::Syntax {
            text: self.text.to_string(),
        }
    }

    fn push(&mut self, o: ExprOp) -> Result<(), ProbeError> {
        if self.ops.len() >= MAX_EXPR_NODES {
            return Err(self.bad());
        }
        self.ops.push(o);
        Ok(())
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    /// sum := product (('+' | '-') product)*
    fn sum(&mut self, depth: usize) -> Result<(), ProbeError> {
        if depth > MAX_EXPR_DEPTH {
            return Err(self.bad());
        }
        self.product(depth)?;
        while let Some(c @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            self.product(depth)?;
            self.push(if c == b'+' { ExprOp::Add } else { ExprOp::Sub })?;
        }
        Ok(())
    }

    /// product := unary (('*' | '/') unary)*
    fn product(&mut self, depth: usize) -> Result<(), ProbeError> {
        self.unary(depth)?;
        while let Some(c @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            self.unary(depth)?;
            self.push(if c == b'*' { ExprOp::Mul } else { ExprOp::Div })?;
        }
        Ok(())
    }

    /// unary := ('-' | '+') unary | number | probe | function '(' sum ')' | '(' sum ')'
    fn unary(&mut self, depth: usize) -> Result<(), ProbeError> {
        if depth > MAX_EXPR_DEPTH {
            return Err(self.bad());
        }
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                self.unary(depth + 1)?;
                self.push(ExprOp::Neg)
            }
            Some(b'+') => {
                self.i += 1;
                self.unary(depth + 1)
            }
            Some(b'(') => {
                self.i += 1;
                self.sum(depth + 1)?;
                if self.peek() != Some(b')') {
                    return Err(self.bad());
                }
                self.i += 1;
                Ok(())
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => {
                let rest = &self.src[self.i..];
                let (v, after) = number_prefix(rest).ok_or_else(|| self.bad())?;
                self.i += rest.len() - after.len();
                self.push(ExprOp::Num(v.to_bits()))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let name_len = self.src[self.i..]
                    .find(|c: char| !c.is_ascii_alphanumeric())
                    .unwrap_or(self.src.len() - self.i);
                let name = &self.src[self.i..self.i + name_len];
                if let Some(f) = ProbeFn::from_name(name) {
                    if self.s.get(self.i + name_len) == Some(&b'(') {
                        self.i += name_len + 1;
                        self.sum(depth + 1)?;
                        if self.peek() != Some(b')') {
                            return Err(self.bad());
                        }
                        self.i += 1;
                        return self.push(ExprOp::Call(f));
                    }
                }
                let open = self.src[self.i..].find('(').ok_or_else(|| self.bad())?;
                let close = self.src[self.i..].find(')').ok_or_else(|| self.bad())?;
                if close < open {
                    return Err(self.bad());
                }
                let leaf = &self.src[self.i..self.i + close + 1];
                let w = parse_simple(leaf).map_err(|_| self.bad())?;
                self.i += close + 1;
                self.push(ExprOp::Probe(w))
            }
            _ => Err(self.bad()),
        }
    }
}
