//! `.meas`/`.measure` lines in ngspice's syntax: `.meas tran NAME
//! MAX|MIN|PP|AVG|RMS|INTEG|MAX_AT|MIN_AT probe [FROM=] [TO=]`, `FIND probe AT=t`, `FIND probe
//! WHEN probe=val [TD=] [FROM=] [TO=] [RISE|FALL|CROSS=n|LAST]`, `WHEN probe=val ...` (also
//! `probe=probe`: their difference crossing 0), `TRIG probe VAL=v ... | AT=t  TARG ...`,
//! `PARAM='expr'`; a probe may be ngspice's `par('expression')` of probes. Other analyses (`ac`, `dc`, `op`, ...) are warned about and ignored. Checks syntax
//! only: whether the probes exist is the elaborator's.

use super::{parse_probe, MeasSyn, Parser, ProbeSyn};
use crate::diag::Span;
use crate::lex::{self, Line, TokKind, Token};
use emt_analysis::meas::{Cond, Edge, Kind, Nth, Stat, Trig};

/// ngspice measurement types emt does not evaluate (named in the error).
const UNSUPPORTED: &[&str] = &[
    "deriv",
    "derivative",
    "err",
    "err1",
    "err2",
    "err3",
    "avg_at",
];

/// A cursor over a `.meas` line's tokens.
struct Cur<'l> {
    line: &'l Line,
    k: usize,
}

impl<'l> Cur<'l> {
    fn peek(&self) -> Option<&'l Token> {
        self.line.tokens.get(self.k)
    }
    fn peek_at(&self, d: usize) -> Option<&'l Token> {
        self.line.tokens.get(self.k + d)
    }
    /// The span of the current token, or of the line's end.
    fn here(&self) -> Span {
        self.peek().map_or_else(
            || {
                self.line
                    .tokens
                    .last()
                    .map_or(self.line.span.clone(), |t| t.span.clone())
            },
            |t| t.span.clone(),
        )
    }
    /// Whether the next tokens are `word =`.
    fn at_key(&self) -> bool {
        self.peek().is_some_and(|t| t.kind == TokKind::Word)
            && self.peek_at(1).map(|t| t.kind) == Some(TokKind::Eq)
    }
}

/// An error of a `.meas` line: where and what.
type Fail = (Span, String);

impl Parser<'_> {
    /// A `.meas` line: `None` when ignored (another analysis) or wrong (reported).
    pub(super) fn meas(&mut self, line: &Line) -> Option<MeasSyn> {
        let toks = &line.tokens;
        let Some(an) = toks.get(1) else {
            self.diags.error(
                &line.span,
                "`.meas` needs an analysis (tran), a name and a measurement",
            );
            return None;
        };
        if !an.is_word("tran") {
            self.diags.warning(
                &an.span,
                format!(
                    "`.meas {}` is ignored: emt runs transient analyses only (`.meas tran`)",
                    an.text
                ),
            );
            return None;
        }
        let mut c = Cur { line, k: 2 };
        match self.meas_body(&mut c) {
            Ok(m) => Some(m),
            Err((span, msg)) => {
                self.diags.error(&span, msg);
                None
            }
        }
    }

    fn meas_body(&mut self, c: &mut Cur<'_>) -> Result<MeasSyn, Fail> {
        let name = match c.peek() {
            Some(t)
                if t.kind == TokKind::Word && c.peek_at(1).map(|x| x.kind) != Some(TokKind::Eq) =>
            {
                Self::name(t)
            }
            _ => return Err((c.here(), "`.meas tran` needs a result name".into())),
        };
        c.k += 1;
        let Some(kw) = c.peek() else {
            return Err((c.here(), format!("`.meas tran {}` needs a measurement (MAX, MIN, PP, AVG, RMS, INTEG, MAX_AT, MIN_AT, FIND, WHEN, TRIG, PARAM)", name.name)));
        };
        let lower = kw.lower();
        let stat = match lower.as_str() {
            "max" => Some(Stat::Max),
            "min" => Some(Stat::Min),
            "pp" => Some(Stat::Pp),
            "avg" => Some(Stat::Avg),
            "rms" => Some(Stat::Rms),
            "integ" | "integral" => Some(Stat::Integ),
            "max_at" => Some(Stat::MaxAt),
            "min_at" => Some(Stat::MinAt),
            _ => None,
        };
        let kind = if let Some(stat) = stat {
            c.k += 1;
            let signal = probe(c)?;
            let o = options(c, &["from", "to"])?;
            MeasKindSyn::Kind(Kind::Stat {
                stat,
                signal,
                from: o.from,
                to: o.to,
            })
        } else if lower == "find" {
            c.k += 1;
            let signal = probe(c)?;
            if c.peek().is_some_and(|t| t.is_word("when")) {
                c.k += 1;
                MeasKindSyn::Kind(Kind::FindWhen {
                    signal,
                    when: condition(c)?,
                })
            } else if c.peek().is_some_and(|t| t.is_word("at")) && c.at_key() {
                let o = options(c, &["at"])?;
                MeasKindSyn::Kind(Kind::FindAt {
                    signal,
                    at: o.at.unwrap_or(0.0),
                })
            } else {
                return Err((
                    c.here(),
                    "`FIND probe` needs `AT=time` or `WHEN probe=value`".into(),
                ));
            }
        } else if lower == "when" {
            c.k += 1;
            MeasKindSyn::Kind(Kind::When(condition(c)?))
        } else if lower == "trig" {
            c.k += 1;
            let trig = trigger(c)?;
            if !c.peek().is_some_and(|t| t.is_word("targ")) {
                return Err((c.here(), "`TRIG ...` needs a `TARG ...`".into()));
            }
            c.k += 1;
            let targ = trigger(c)?;
            MeasKindSyn::Kind(Kind::TrigTarg { trig, targ })
        } else if lower == "param" && c.peek_at(1).is_some_and(|t| t.kind != TokKind::Eq) {
            // `PARAM expr` without `=`: ngspice runs the deck and prints this result as failed
            let why = "`PARAM` without `=` (write `PARAM='expression'`); ngspice reports it as \
                       failed too";
            self.diags.warning(
                &kw.span,
                format!("`.meas {}`: {why}: the run goes on without it", name.name),
            );
            c.k = c.line.tokens.len();
            MeasKindSyn::Failed(why.to_string())
        } else if lower == "param" {
            let t = c.peek_at(1).filter(|t| t.kind == TokKind::Eq);
            let e = c.peek_at(2).filter(|_| t.is_some());
            match e {
                Some(e) if e.kind == TokKind::Expr || e.kind == TokKind::Word => {
                    let expr = crate::expr::parse_with(&e.text, &self.funcs).map_err(|m| {
                        (
                            e.span.clone(),
                            format!("`PARAM=` expression: {}", m.message),
                        )
                    })?;
                    c.k += 3;
                    MeasKindSyn::Param(expr)
                }
                _ => return Err((c.here(), "expected `PARAM='expression'`".into())),
            }
        } else if UNSUPPORTED.contains(&lower.as_str()) {
            return Err((
                kw.span.clone(),
                format!(
                    "measurement type `{}` is not supported by emt (MAX, MIN, PP, AVG, RMS, INTEG, \
                     MAX_AT, MIN_AT, FIND, WHEN, TRIG/TARG and PARAM are)",
                    kw.text
                ),
            ));
        } else {
            return Err((
                kw.span.clone(),
                format!(
                    "unknown measurement type `{}` (MAX, MIN, PP, AVG, RMS, INTEG, MAX_AT, MIN_AT, \
                     FIND, WHEN, TRIG/TARG and PARAM are supported)",
                    kw.text
                ),
            ));
        };
        if let Some(t) = c.peek() {
            return Err((
                t.span.clone(),
                format!("unexpected `{}` in `.meas`", t.text),
            ));
        }
        Ok(MeasSyn {
            name,
            span: c.line.span.clone(),
            kind,
        })
    }
}

/// What a `.meas` line computes, as written.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per `.meas` line
pub(crate) enum MeasKindSyn {
    /// A measurement of probes.
    Kind(Kind<ProbeSyn>),
    /// `PARAM='expr'` of earlier results.
    Param(crate::expr::Expr),
    /// A measurement that ngspice accepts and reports as failed (the reason).
    Failed(String),
}

/// A probe `v(a)`, `v(a,b)`, `i(x)` at the cursor, or ngspice's `par('expression')` of probes
/// (a probe expression, `v(2)*v(1)`).
fn probe(c: &mut Cur<'_>) -> Result<ProbeSyn, Fail> {
    let toks = &c.line.tokens;
    if let (Some(t), Some(lp), Some(e), Some(rp)) =
        (c.peek(), c.peek_at(1), c.peek_at(2), c.peek_at(3))
    {
        if t.is_word("par")
            && lp.kind == TokKind::LParen
            && e.kind == TokKind::Expr
            && rp.kind == TokKind::RParen
        {
            let what = parse_probe(&e.text).map_err(|er| (e.span.clone(), er.to_string()))?;
            c.k += 4;
            return Ok(ProbeSyn {
                label: format!("par({})", e.text.to_ascii_lowercase()),
                what,
                span: t.span.clone(),
            });
        }
    }
    let Some(t) = c.peek() else {
        return Err((
            c.here(),
            "expected a probe v(node), v(n1,n2) or i(element)".into(),
        ));
    };
    if t.kind != TokKind::Word || c.peek_at(1).map(|x| x.kind) != Some(TokKind::LParen) {
        return Err((
            t.span.clone(),
            format!(
                "expected a probe v(node), v(n1,n2) or i(element), found `{}`",
                t.text
            ),
        ));
    }
    let close = (c.k + 2..toks.len())
        .find(|&j| toks[j].kind == TokKind::RParen)
        .ok_or_else(|| (t.span.clone(), format!("probe `{}(` has no `)`", t.text)))?;
    let text = c.line.text[t.range.0..toks[close].range.1].to_string();
    let what = parse_probe(&text).map_err(|e| (t.span.clone(), e.to_string()))?;
    c.k = close + 1;
    Ok(ProbeSyn {
        label: text
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect::<String>()
            .to_ascii_lowercase(),
        what,
        span: t.span.clone(),
    })
}

/// `key=value` options read by [`options`].
#[derive(Default)]
struct Opts {
    from: f64,
    to: Option<f64>,
    td: f64,
    at: Option<f64>,
    val: Option<f64>,
    edge: Option<(Edge, Nth)>,
}

/// `key=value` options (keys among `allowed`) until a token that is not `key=`.
fn options(c: &mut Cur<'_>, allowed: &[&str]) -> Result<Opts, Fail> {
    let mut o = Opts::default();
    while c.at_key() {
        let key = c.peek().map(Token::lower).unwrap_or_default();
        if !allowed.contains(&key.as_str()) {
            break;
        }
        let kt = c.peek().cloned();
        let Some(vt) = c.peek_at(2) else {
            return Err((c.here(), format!("`{key}=` has no value")));
        };
        c.k += 3;
        let edge = match key.as_str() {
            "rise" => Some(Edge::Rise),
            "fall" => Some(Edge::Fall),
            "cross" => Some(Edge::Cross),
            _ => None,
        };
        if let Some(e) = edge {
            let nth = if vt.is_word("last") {
                Nth::Last
            } else {
                match lex::parse_number(&vt.text) {
                    Some(n)
                        if vt.kind == TokKind::Word && n >= 1.0 && n.fract() == 0.0 && n < 1e9 =>
                    {
                        Nth::N(n as u32)
                    }
                    _ => {
                        return Err((
                            vt.span.clone(),
                            format!(
                                "`{key}=` takes a count 1, 2, ... or LAST, not `{}`",
                                vt.text
                            ),
                        ))
                    }
                }
            };
            if o.edge.is_some() {
                let at = kt.map_or(vt.span.clone(), |t| t.span);
                return Err((at, "only one of RISE=, FALL=, CROSS= may be given".into()));
            }
            o.edge = Some((e, nth));
            continue;
        }
        let v = match lex::parse_number(&vt.text) {
            Some(v) if vt.kind == TokKind::Word && v.is_finite() => v,
            _ => {
                return Err((
                    vt.span.clone(),
                    format!(
                        "`{key}=` needs a number, found `{}` (expressions are not supported in \
                         `.meas`)",
                        vt.text
                    ),
                ))
            }
        };
        match key.as_str() {
            "from" => o.from = v,
            "to" => o.to = Some(v),
            "td" => o.td = v,
            "at" => o.at = Some(v),
            _ => o.val = Some(v),
        }
    }
    if let (Some(to), true) = (o.to, o.to < Some(o.from.max(o.td))) {
        return Err((
            c.here(),
            format!("TO={to} is before FROM={}", o.from.max(o.td)),
        ));
    }
    Ok(o)
}

/// `probe=value [TD=] [FROM=] [TO=] [RISE|FALL|CROSS=n|LAST]`.
fn condition(c: &mut Cur<'_>) -> Result<Cond<ProbeSyn>, Fail> {
    let signal = probe(c)?;
    if c.peek().map(|t| t.kind) != Some(TokKind::Eq) {
        return Err((c.here(), format!("expected `{}=value`", signal.label)));
    }
    let Some(vt) = c.peek_at(1) else {
        return Err((c.here(), "`=` has no value".into()));
    };
    if vt.kind == TokKind::Word && c.peek_at(2).map(|t| t.kind) == Some(TokKind::LParen) {
        // `probe1=probe2`: where their difference crosses 0 (as ngspice)
        c.k += 1;
        let other = probe(c)?;
        let text = format!("({})-({})", signal.label, other.label);
        let what = parse_probe(&text).map_err(|e| (other.span.clone(), e.to_string()))?;
        let o = options(c, &["td", "from", "to", "rise", "fall", "cross"])?;
        let (edge, nth) = o.edge.unwrap_or((Edge::Cross, Nth::N(1)));
        return Ok(Cond {
            signal: ProbeSyn {
                label: format!("{}={}", signal.label, other.label),
                what,
                span: signal.span,
            },
            val: 0.0,
            edge,
            nth,
            from: o.from.max(o.td),
            to: o.to,
        });
    }
    let val = match lex::parse_number(&vt.text) {
        Some(v) if vt.kind == TokKind::Word && v.is_finite() => v,
        _ => {
            return Err((
                vt.span.clone(),
                format!(
                    "`{}=` needs a number, found `{}` (a probe or an expression is not supported)",
                    signal.label, vt.text
                ),
            ))
        }
    };
    c.k += 2;
    let o = options(c, &["td", "from", "to", "rise", "fall", "cross"])?;
    let (edge, nth) = o.edge.unwrap_or((Edge::Cross, Nth::N(1)));
    Ok(Cond {
        signal,
        val,
        edge,
        nth,
        from: o.from.max(o.td),
        to: o.to,
    })
}

/// `probe VAL=v [TD=] [RISE|FALL|CROSS=n|LAST]` or `AT=t`.
fn trigger(c: &mut Cur<'_>) -> Result<Trig<ProbeSyn>, Fail> {
    if c.peek().is_some_and(|t| t.is_word("at")) && c.at_key() {
        let o = options(c, &["at"])?;
        return Ok(Trig::At(o.at.unwrap_or(0.0)));
    }
    let signal = probe(c)?;
    let o = options(c, &["val", "td", "rise", "fall", "cross"])?;
    let Some(val) = o.val else {
        return Err((c.here(), format!("`{}` needs `VAL=value`", signal.label)));
    };
    let (edge, nth) = o.edge.unwrap_or((Edge::Cross, Nth::N(1)));
    Ok(Trig::When(Cond {
        signal,
        val,
        edge,
        nth,
        from: o.td,
        to: None,
    }))
}
