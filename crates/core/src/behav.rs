//! Behavioural expressions (SPICE `B` sources): a flat postfix program over numbered inputs,
//! evaluated with its partial derivatives by forward-mode dual numbers into caller-given buffers
//! (no allocation). The netlist compiles its parsed `{...}` text into an [`Expr`]; the Newton
//! iteration of the step (`sim/newton.rs`) evaluates it. Functions and operators mean what they
//! mean in ngspice's B source: `^`, `**` and `pow(x, y)` are `|x|^y`, `pwr(x, y)` is
//! `sgn(x) |x|^y`, comparisons and logic give 1 or 0, `if(c, a, b)` and `c ? a : b` select.
//! `ddt(x)` ([`Op::Ddt`]) is the backward difference of `x` over the step being solved,
//! `(x - x_prev) / h`, with the partials `(1 / h) dx/d(input)`; `x_prev` is the argument's
//! value at the previous accepted point, kept per occurrence by the caller ([`DdtIo`]); at DC
//! (no step) it is 0 with zero partials.

use thiserror::Error;

/// One instruction of an [`Expr`] program (a stack machine: operands are popped, the result pushed).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Op {
    /// Push a constant.
    Const(f64),
    /// Push input `k`.
    Input(u32),
    /// `-a`
    Neg,
    /// `!a` (1 if `a` is 0, else 0)
    Not,
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `|a|^b` (ngspice's `^`, `**`, `pow`)
    Pow,
    /// `sgn(a) |a|^b` (ngspice's `pwr`)
    Pwr,
    /// `a < b`
    Lt,
    /// `a <= b`
    Le,
    /// `a > b`
    Gt,
    /// `a >= b`
    Ge,
    /// `a == b`
    Eq,
    /// `a != b`
    Ne,
    /// `a && b`
    And,
    /// `a || b`
    Or,
    /// `sin a`
    Sin,
    /// `cos a`
    Cos,
    /// `tan a`
    Tan,
    /// `exp a`
    Exp,
    /// natural logarithm (ngspice's `ln` and `log`)
    Ln,
    /// `sqrt a`
    Sqrt,
    /// `|a|`
    Abs,
    /// sign of `a` (-1, 0, 1)
    Sgn,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
    /// `c ? a : b` (pops `c`, `a`, `b` pushed in that order)
    Select,
    /// `asin a`
    Asin,
    /// `acos a`
    Acos,
    /// `atan a`
    Atan,
    /// `sinh a`
    Sinh,
    /// `cosh a`
    Cosh,
    /// `tanh a`
    Tanh,
    /// `asinh a`
    Asinh,
    /// `acosh a`
    Acosh,
    /// `atanh a`
    Atanh,
    /// base-10 logarithm (ngspice's `log10`; 0 gives -1e99 as for `ln`)
    Log10,
    /// `floor a` (zero partials)
    Floor,
    /// `ceil a` (zero partials)
    Ceil,
    /// nearest integer, halves to even (ngspice's `nint`, C's `nearbyint`; zero partials)
    Nint,
    /// unit step: 0 below 0, 1/2 at 0, 1 above (ngspice's `u`; zero partials)
    Step,
    /// `a` above 0, else 0 (ngspice's `uramp`)
    Uramp,
    /// `ddt(a)`, occurrence `k` of the expression (its own past value): see [`DdtIo`].
    Ddt(u32),
}

/// The time-derivative state of an expression's `ddt()` occurrences for one evaluation:
/// `prev[k]` the argument of occurrence `k` at the previous accepted point, `arg[k]` receives
/// its argument at this evaluation (skipped when `arg` is shorter), `inv_h` is `1 / h` of the
/// step solved, 0 at DC (every `ddt` is then 0 with zero partials).
#[derive(Debug)]
pub struct DdtIo<'a> {
    /// Arguments at the previous accepted point.
    pub prev: &'a [f64],
    /// This evaluation's arguments (out).
    pub arg: &'a mut [f64],
    /// `1 / h`, 1/s; 0 at DC.
    pub inv_h: f64,
}

impl DdtIo<'_> {
    /// The DC evaluation: every `ddt` is 0, no argument recorded.
    pub fn dc() -> DdtIo<'static> {
        DdtIo {
            prev: &[],
            arg: &mut [],
            inv_h: 0.0,
        }
    }
}

impl Op {
    /// Operands popped.
    fn arity(self) -> usize {
        match self {
            Op::Const(_) | Op::Input(_) => 0,
            Op::Neg
            | Op::Not
            | Op::Sin
            | Op::Cos
            | Op::Tan
            | Op::Exp
            | Op::Ln
            | Op::Sqrt
            | Op::Abs
            | Op::Sgn
            | Op::Asin
            | Op::Acos
            | Op::Atan
            | Op::Sinh
            | Op::Cosh
            | Op::Tanh
            | Op::Asinh
            | Op::Acosh
            | Op::Atanh
            | Op::Log10
            | Op::Floor
            | Op::Ceil
            | Op::Nint
            | Op::Step
            | Op::Uramp
            | Op::Ddt(_) => 1,
            Op::Select => 3,
            _ => 2,
        }
    }
}

/// A malformed program.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum BehavError {
    /// An instruction pops more operands than the stack holds, or the program does not leave
    /// exactly one value.
    #[error("behavioural expression program is not a single well-formed postfix expression")]
    Malformed,
    /// An input index at or beyond the number of inputs.
    #[error("behavioural expression reads input {index} of {inputs}")]
    Input {
        /// The index.
        index: u32,
        /// The number of inputs.
        inputs: usize,
    },
}

/// A compiled expression over `inputs` numbered values.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    ops: Vec<Op>,
    inputs: usize,
    depth: usize,
    ddts: usize,
}

fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// `a * x + b * y` skipping a zero partial (so that `0 * inf` stays 0, e.g. `d|x|^y / dy` at 0).
#[inline]
fn lin(a: f64, x: f64, b: f64, y: f64) -> f64 {
    let mut g = 0.0;
    if x != 0.0 {
        g += a * x;
    }
    if y != 0.0 {
        g += b * y;
    }
    g
}

impl Expr {
    /// The program `ops` over `inputs` inputs, checked.
    pub fn new(ops: Vec<Op>, inputs: usize) -> Result<Expr, BehavError> {
        let mut d = 0usize;
        let mut depth = 0usize;
        let mut ddts = 0usize;
        for op in &ops {
            if let Op::Ddt(k) = op {
                ddts = ddts.max(*k as usize + 1);
            }
            if let Op::Input(k) = op {
                if *k as usize >= inputs {
                    return Err(BehavError::Input { index: *k, inputs });
                }
            }
            let a = op.arity();
            if d < a {
                return Err(BehavError::Malformed);
            }
            d = d - a + 1;
            depth = depth.max(d);
        }
        if d != 1 {
            return Err(BehavError::Malformed);
        }
        Ok(Expr {
            ops,
            inputs,
            depth,
            ddts,
        })
    }

    /// Number of `ddt()` occurrences (one more than the largest [`Op::Ddt`] index).
    pub fn ddts(&self) -> usize {
        self.ddts
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Whether input `k` is read.
    pub fn reads(&self, k: usize) -> bool {
        self.ops.contains(&Op::Input(k as u32))
    }

    /// Stack length [`Expr::eval_grad`] needs.
    pub fn stack_len(&self) -> usize {
        self.depth * (self.inputs + 1)
    }

    /// The value at inputs `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        let mut st = vec![0.0; self.stack_len()];
        let mut g = vec![0.0; self.inputs];
        self.eval_grad(x, &mut st, &mut g)
    }

    /// The value at inputs `x` with its partial derivatives into `grad` (`inputs` long);
    /// `stack` at least [`Expr::stack_len`] long; every `ddt` at DC (0). Allocates nothing.
    pub fn eval_grad(&self, x: &[f64], stack: &mut [f64], grad: &mut [f64]) -> f64 {
        self.eval_grad_ddt(x, stack, grad, &mut DdtIo::dc())
    }

    /// [`Expr::eval_grad`] with the `ddt()` state `dd` (`prev` at least [`Expr::ddts`] long
    /// unless `inv_h` is 0). Allocates nothing.
    pub fn eval_grad_ddt(
        &self,
        x: &[f64],
        stack: &mut [f64],
        grad: &mut [f64],
        dd: &mut DdtIo,
    ) -> f64 {
        let w = self.inputs + 1;
        let mut sp = 0usize; // slots in use
        for op in &self.ops {
            let a = op.arity();
            let base = (sp - a) * w;
            match *op {
                Op::Const(c) => {
                    let s = &mut stack[base..base + w];
                    s.fill(0.0);
                    s[0] = c;
                }
                Op::Input(k) => {
                    let s = &mut stack[base..base + w];
                    s.fill(0.0);
                    s[0] = x[k as usize];
                    s[1 + k as usize] = 1.0;
                }
                _ if a == 1 => {
                    let s = &mut stack[base..base + w];
                    let v = s[0];
                    let (f, d) = match *op {
                        Op::Neg => (-v, -1.0),
                        Op::Not => (truth(v == 0.0), 0.0),
                        Op::Sin => (v.sin(), v.cos()),
                        Op::Cos => (v.cos(), -v.sin()),
                        Op::Tan => {
                            let t = v.tan();
                            (t, 1.0 + t * t)
                        }
                        Op::Exp => {
                            let e = v.exp();
                            (e, e)
                        }
                        // ngspice's `PTlog`: ln 0 is -1e99, finite
                        Op::Ln if v == 0.0 => (-1e99, 1.0 / v),
                        Op::Ln => (v.ln(), 1.0 / v),
                        Op::Log10 if v == 0.0 => (-1e99, 1.0 / v),
                        Op::Log10 => (v.log10(), std::f64::consts::LOG10_E / v),
                        Op::Asin => (v.asin(), 1.0 / (1.0 - v * v).sqrt()),
                        Op::Acos => (v.acos(), -1.0 / (1.0 - v * v).sqrt()),
                        Op::Atan => (v.atan(), 1.0 / (1.0 + v * v)),
                        Op::Sinh => (v.sinh(), v.cosh()),
                        Op::Cosh => (v.cosh(), v.sinh()),
                        Op::Tanh => {
                            let t = v.tanh();
                            (t, 1.0 - t * t)
                        }
                        Op::Asinh => (v.asinh(), 1.0 / (v * v + 1.0).sqrt()),
                        Op::Acosh => (v.acosh(), 1.0 / (v * v - 1.0).sqrt()),
                        Op::Atanh => (v.atanh(), 1.0 / (1.0 - v * v)),
                        Op::Floor => (v.floor(), 0.0),
                        Op::Ceil => (v.ceil(), 0.0),
                        Op::Nint => (v.round_ties_even(), 0.0),
                        Op::Step => (
                            if v > 0.0 {
                                1.0
                            } else if v < 0.0 {
                                0.0
                            } else {
                                0.5
                            },
                            0.0,
                        ),
                        Op::Uramp => (v.max(0.0), truth(v > 0.0)),
                        Op::Sqrt => {
                            let r = v.sqrt();
                            (r, 0.5 / r)
                        }
                        Op::Abs => (v.abs(), if v < 0.0 { -1.0 } else { 1.0 }),
                        Op::Sgn => (sgn(v), 0.0),
                        Op::Ddt(k) => {
                            let k = k as usize;
                            if let Some(a) = dd.arg.get_mut(k) {
                                *a = v;
                            }
                            if dd.inv_h == 0.0 {
                                s.fill(0.0);
                                sp = sp - a + 1;
                                continue;
                            }
                            ((v - dd.prev[k]) * dd.inv_h, dd.inv_h)
                        }
                        _ => unreachable!("unary"),
                    };
                    // an infinite slope (`sqrt` or `ln` at 0, `asin` at 1) is linearised as flat:
                    // the value stays exact, the Newton iteration moves on from it
                    let d = if d.is_finite() { d } else { 0.0 };
                    s[0] = f;
                    for g in &mut s[1..] {
                        *g = if *g != 0.0 { *g * d } else { 0.0 };
                    }
                }
                Op::Select => {
                    let (c, rest) = stack[base..base + 3 * w].split_at_mut(w);
                    let (ta, tb) = rest.split_at_mut(w);
                    let src: &[f64] = if c[0] != 0.0 { ta } else { tb };
                    c.copy_from_slice(src);
                }
                _ => {
                    let (l, r) = stack[base..base + 2 * w].split_at_mut(w);
                    let (u, v) = (l[0], r[0]);
                    // value and partials d/du, d/dv
                    let (f, du, dv) = match *op {
                        Op::Add => (u + v, 1.0, 1.0),
                        Op::Sub => (u - v, 1.0, -1.0),
                        Op::Mul => (u * v, v, u),
                        Op::Div => (u / v, 1.0 / v, -u / (v * v)),
                        Op::Pow | Op::Pwr => {
                            let au = u.abs();
                            let p = au.powf(v);
                            let s = if *op == Op::Pwr { sgn(u) } else { 1.0 };
                            // d/du: v |u|^(v-1) sgn(u) (times s); at u = 0 only v >= 1 is finite
                            let dpu = if au == 0.0 {
                                if v > 1.0 {
                                    0.0
                                } else if v == 1.0 {
                                    1.0
                                } else {
                                    f64::INFINITY
                                }
                            } else {
                                v * p / au * sgn(u)
                            };
                            (s * p, s * dpu, s * p * au.ln())
                        }
                        Op::Min => {
                            if u <= v {
                                (u, 1.0, 0.0)
                            } else {
                                (v, 0.0, 1.0)
                            }
                        }
                        Op::Max => {
                            if u >= v {
                                (u, 1.0, 0.0)
                            } else {
                                (v, 0.0, 1.0)
                            }
                        }
                        Op::Lt => (truth(u < v), 0.0, 0.0),
                        Op::Le => (truth(u <= v), 0.0, 0.0),
                        Op::Gt => (truth(u > v), 0.0, 0.0),
                        Op::Ge => (truth(u >= v), 0.0, 0.0),
                        Op::Eq => (truth(u == v), 0.0, 0.0),
                        Op::Ne => (truth(u != v), 0.0, 0.0),
                        Op::And => (truth(u != 0.0 && v != 0.0), 0.0, 0.0),
                        Op::Or => (truth(u != 0.0 || v != 0.0), 0.0, 0.0),
                        _ => unreachable!("binary"),
                    };
                    l[0] = f;
                    for k in 1..w {
                        l[k] = lin(du, l[k], dv, r[k]);
                    }
                }
            }
            sp = sp - a + 1;
        }
        grad.copy_from_slice(&stack[1..w]);
        stack[0]
    }
}

/// -1, 0 or 1 (ngspice's `sgn`; 0 for NaN).
pub fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prog(ops: Vec<Op>, n: usize) -> Expr {
        Expr::new(ops, n).unwrap()
    }

    /// Central differences against the dual-number partials.
    fn check_grad(e: &Expr, x: &[f64]) {
        let mut st = vec![0.0; e.stack_len()];
        let mut g = vec![0.0; e.inputs()];
        e.eval_grad(x, &mut st, &mut g);
        for k in 0..x.len() {
            let h = 1e-6 * x[k].abs().max(1.0);
            let mut xp = x.to_vec();
            let mut xm = x.to_vec();
            xp[k] += h;
            xm[k] -= h;
            let fd = (e.eval(&xp) - e.eval(&xm)) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() <= 1e-6 * fd.abs().max(1.0),
                "input {k}: {fd} vs {}",
                g[k]
            );
        }
    }

    #[test]
    fn values_and_partials() {
        use Op::*;
        // 1e-14 * (exp(x0 / 0.02585) - 1)
        let d = prog(
            vec![
                Const(1e-14),
                Input(0),
                Const(0.02585),
                Div,
                Exp,
                Const(1.0),
                Sub,
                Mul,
            ],
            1,
        );
        let v = d.eval(&[0.6]);
        assert!((v - 1e-14 * ((0.6f64 / 0.02585).exp() - 1.0)).abs() < 1e-20);
        check_grad(&d, &[0.6]);
        // x0 * x1 / 1000 + sin(x0) * pow(x1, 2.5) - pwr(x0, 3)
        let m = prog(
            vec![
                Input(0),
                Input(1),
                Mul,
                Const(1000.0),
                Div,
                Input(0),
                Sin,
                Input(1),
                Const(2.5),
                Pow,
                Mul,
                Add,
                Input(0),
                Const(3.0),
                Pwr,
                Sub,
            ],
            2,
        );
        check_grad(&m, &[0.3, -1.7]);
        check_grad(&m, &[-2.0, 4.0]);
        assert_eq!(prog(vec![Const(-2.0), Const(3.0), Pow], 0).eval(&[]), 8.0);
        assert_eq!(prog(vec![Const(-2.0), Const(3.0), Pwr], 0).eval(&[]), -8.0);
        // x0 > 1 ? 2 x0 : min(x0, 0.5)
        let s = prog(
            vec![
                Input(0),
                Const(1.0),
                Gt,
                Const(2.0),
                Input(0),
                Mul,
                Input(0),
                Const(0.5),
                Min,
                Select,
            ],
            1,
        );
        assert_eq!(s.eval(&[3.0]), 6.0);
        assert_eq!(s.eval(&[0.2]), 0.2);
        assert_eq!(s.eval(&[0.7]), 0.5);
        check_grad(&s, &[3.0]);
        check_grad(&s, &[0.2]);
        // |x|^2 at 0: finite partials
        let p = prog(vec![Input(0), Const(2.0), Pow], 1);
        let mut st = vec![0.0; p.stack_len()];
        let mut g = [9.0];
        assert_eq!(p.eval_grad(&[0.0], &mut st, &mut g), 0.0);
        assert_eq!(g[0], 0.0);
    }

    #[test]
    fn inverse_hyperbolic_rounding_functions_as_ngspice() {
        use Op::*;
        let one = |op: Op, x: f64| prog(vec![Input(0), op], 1).eval(&[x]);
        // values of libm's functions, partials against central differences inside each domain
        for (op, x, want) in [
            (Atan, 0.7, 0.7f64.atan()),
            (Asin, 0.3, 0.3f64.asin()),
            (Acos, -0.4, (-0.4f64).acos()),
            (Sinh, 1.2, 1.2f64.sinh()),
            (Cosh, -0.8, (-0.8f64).cosh()),
            (Tanh, 0.5, 0.5f64.tanh()),
            (Asinh, -2.0, (-2.0f64).asinh()),
            (Acosh, 3.0, 3.0f64.acosh()),
            (Atanh, 0.25, 0.25f64.atanh()),
            (Log10, 250.0, 250f64.log10()),
            (Uramp, 1.5, 1.5),
        ] {
            assert_eq!(one(op, x), want, "{op:?}({x})");
            check_grad(&prog(vec![Input(0), op], 1), &[x]);
        }
        // rounding: nint halves to even (C's nearbyint, ngspice's PTnint), zero partials
        assert_eq!(one(Nint, 2.5), 2.0);
        assert_eq!(one(Nint, 3.5), 4.0);
        assert_eq!(one(Nint, -0.6), -1.0);
        assert_eq!(one(Floor, -1.5), -2.0);
        assert_eq!(one(Ceil, -1.5), -1.0);
        assert_eq!(
            (one(Step, -1.0), one(Step, 0.0), one(Step, 2.0)),
            (0.0, 0.5, 1.0)
        );
        assert_eq!(one(Uramp, -1.0), 0.0);
        // ngspice's PTlog: ln 0 and log10 0 are -1e99, not -inf
        assert_eq!(one(Ln, 0.0), -1e99);
        assert_eq!(one(Log10, 0.0), -1e99);
        // an infinite slope is linearised flat, the value exact (sqrt at 0 in a DC start from 0 V)
        let r = prog(vec![Input(0), Sqrt, Const(2.0), Mul], 1);
        let mut st = vec![0.0; r.stack_len()];
        let mut g = vec![7.0];
        assert_eq!(r.eval_grad(&[0.0], &mut st, &mut g), 0.0);
        assert_eq!(g, [0.0]);
        assert_eq!(r.eval_grad(&[4.0], &mut st, &mut g), 4.0);
        assert_eq!(g, [0.5]);
    }

    #[test]
    fn ddt_is_the_backward_difference_with_its_partials_and_zero_at_dc() {
        use Op::*;
        // 3 * ddt(x0 * x1) + ddt(time)
        let e = prog(
            vec![
                Const(3.0),
                Input(1),
                Input(2),
                Mul,
                Ddt(0),
                Mul,
                Input(0),
                Ddt(1),
                Add,
            ],
            3,
        );
        assert_eq!(e.ddts(), 2);
        let mut st = vec![0.0; e.stack_len()];
        let mut g = vec![0.0; 3];
        let mut arg = [0.0; 2];
        let x = [2e-3, 1.5, -4.0];
        let mut dd = DdtIo {
            prev: &[-5.0, 1e-3],
            arg: &mut arg,
            inv_h: 1e3,
        };
        let v = e.eval_grad_ddt(&x, &mut st, &mut g, &mut dd);
        assert_eq!(v, 3.0 * (-6.0 + 5.0) * 1e3 + (2e-3 - 1e-3) * 1e3);
        assert_eq!(arg, [-6.0, 2e-3]);
        assert_eq!(g, [1e3, 3.0 * -4.0 * 1e3, 3.0 * 1.5 * 1e3]);
        // at DC: 0 with zero partials, whatever the inputs
        assert_eq!(e.eval_grad(&x, &mut st, &mut g), 0.0);
        assert_eq!(g, [0.0; 3]);
    }

    #[test]
    fn malformed_programs_are_refused() {
        assert_eq!(Expr::new(vec![Op::Add], 0), Err(BehavError::Malformed));
        assert_eq!(
            Expr::new(vec![Op::Const(1.0), Op::Const(2.0)], 0),
            Err(BehavError::Malformed)
        );
        assert_eq!(
            Expr::new(vec![Op::Input(2)], 2),
            Err(BehavError::Input {
                index: 2,
                inputs: 2
            })
        );
    }
}
