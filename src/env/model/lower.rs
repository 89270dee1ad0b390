//! From a model file's text to a compiled [`Model`]: every section declared, checked and
//! compiled, the first problem returned with its place in the file.

use std::collections::HashMap;
use std::ops::Range;

use toml::Spanned;

use super::check::{names_read, Access, Checker, Emitter, Later, Sym, Ty, BUILTINS};
use super::eval::{Inputs, Op, Program, MAX_SCRATCH};
use super::file::{content_start, count, number, ModelFile};
use super::syntax::{parse_assignment, parse_expr, Node, SyntaxError};
use super::{Model, ModelError, ModelParam, MAX_ACTION_DIM, MAX_NAMES, MAX_TEXT};
use crate::env::params::{Bound, Interval};

const KEYWORDS: [&str; 6] = ["if", "then", "else", "and", "or", "not"];

/// Compiles a model from its text.
pub fn compile(text: &str) -> Result<Model, ModelError> {
    if text.len() > MAX_TEXT {
        return Err(ModelError::at(
            0..0,
            format!(
                "the model is {} bytes; a model file may be at most {MAX_TEXT} bytes",
                text.len()
            ),
        ));
    }
    let file: ModelFile = toml::from_str(text).map_err(|e| {
        ModelError::at(e.span().unwrap_or(0..0), e.message().trim_end().to_string())
    })?;
    Lowering {
        text,
        names: BUILTINS
            .iter()
            .map(|(n, v, t)| (n.to_string(), Sym::Const(*v, *t)))
            .collect(),
    }
    .lower(file)
}

struct Lowering<'t> {
    text: &'t str,
    names: HashMap<String, Sym>,
}

fn syntax(base: usize) -> impl Fn(SyntaxError) -> ModelError {
    move |e| ModelError::at(base + e.span.start..base + e.span.end, e.message)
}

impl Lowering<'_> {
    fn declare(&mut self, name: &Spanned<String>, sym: Sym) -> Result<(), ModelError> {
        let n = name.get_ref();
        let ok = n
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok || KEYWORDS.contains(&n.as_str()) {
            return Err(ModelError::at(
                name.span(),
                format!("'{n}' is not a name (letters, digits and _, not a keyword)"),
            ));
        }
        if self.names.insert(n.clone(), sym).is_some() {
            return Err(ModelError::at(
                name.span(),
                format!("'{n}' is declared twice (or is a built-in constant)"),
            ));
        }
        Ok(())
    }

    fn checker<'a>(&'a self, access: Access, later: &'a Later, base: usize) -> Checker<'a> {
        Checker {
            names: &self.names,
            access,
            later,
            base,
        }
    }

    /// Parses and compiles a string expression into `out`, checking its type.
    fn expr(
        &self,
        s: &Spanned<String>,
        access: Access,
        want: Ty,
        out: &mut Emitter,
    ) -> Result<(), ModelError> {
        let base = content_start(self.text, &s.span());
        let node = parse_expr(s.get_ref()).map_err(syntax(base))?;
        self.checker(access, &Later::new(), base)
            .expect(&node, want, out)
    }

    /// A number, or a string expression compiled into `out`.
    fn value(
        &self,
        v: &Spanned<toml::Value>,
        access: Access,
        out: &mut Emitter,
    ) -> Result<(), ModelError> {
        match v.get_ref() {
            toml::Value::String(s) => {
                self.expr(&Spanned::new(v.span(), s.clone()), access, Ty::Num, out)
            }
            _ => {
                out.emit(Op::Const(number(v, access.section)?));
                Ok(())
            }
        }
    }

    /// The value of a constant expression (text at `base`).
    fn constant(
        &self,
        node: &Node,
        base: usize,
        what: &'static str,
    ) -> Result<(f64, Ty), ModelError> {
        let mut out = Emitter::default();
        let access = Access {
            section: what,
            ..Access::default()
        };
        let ty = self
            .checker(access, &Later::new(), base)
            .compile(node, &mut out)?;
        let slot = out.local();
        out.emit(Op::Store(slot));
        let inputs = Inputs {
            params: &[],
            state: &[],
            action: &[],
        };
        Ok((out.program.run(&inputs, None, |l| l[0]), ty))
    }

    fn lower(mut self, file: ModelFile) -> Result<Model, ModelError> {
        let states = file.states.get_ref();
        let action = file.action.get_ref();
        let declared = file.constants.len()
            + file.params.len()
            + states.len()
            + file.observations.len()
            + file.step.assign.len();
        if declared > MAX_NAMES {
            return Err(ModelError::at(
                0..0,
                format!("the model declares {declared} names; at most {MAX_NAMES} are allowed"),
            ));
        }
        let horizon = count(&file.horizon, "horizon", 1, 1_000_000)?;
        let gamma = number(&file.gamma, "gamma")?;
        if !(gamma > 0.0 && gamma <= 1.0) {
            return Err(ModelError::at(file.gamma.span(), "gamma must be in (0, 1]"));
        }
        for c in &file.constants {
            let base = content_start(self.text, &c.span());
            let (name, span, node) = parse_assignment(c.get_ref()).map_err(syntax(base))?;
            let (v, ty) = self.constant(&node, base, "a constant")?;
            let name = Spanned::new(base + span.start..base + span.end, name);
            self.declare(&name, Sym::Const(v, ty))?;
        }
        let mut params = Vec::new();
        for (i, p) in file.params.iter().enumerate() {
            let param = ModelParam {
                name: p.name.get_ref().clone(),
                default: number(&p.default, "a default")?,
                allowed: self.allowed(&p.allowed)?,
                why: p.why.clone(),
            };
            if !param.as_param().allows(param.default) {
                return Err(ModelError::at(
                    p.default.span(),
                    format!(
                        "the default {} is not allowed: {}",
                        param.default,
                        param.as_param().rule()
                    ),
                ));
            }
            self.declare(&p.name, Sym::Param(i as u32))?;
            params.push(param);
        }
        if states.is_empty() {
            return Err(ModelError::at(
                file.states.span(),
                "a model needs a state variable",
            ));
        }
        for (i, s) in states.iter().enumerate() {
            self.declare(&s.name, Sym::State(i as u32))?;
        }
        let dim = count(&action.dim, "action.dim", 1, MAX_ACTION_DIM as i64)?;
        let action_names: Vec<Spanned<String>> = match &action.names {
            Some(names) if names.get_ref().len() != dim => {
                return Err(ModelError::at(
                    names.span(),
                    format!(
                        "action.names has {} entries but action.dim is {dim}",
                        names.get_ref().len()
                    ),
                ))
            }
            Some(names) => names.get_ref().clone(),
            None if dim == 1 => vec![Spanned::new(0..0, "a".to_string())],
            None => (1..=dim)
                .map(|i| Spanned::new(0..0, format!("a{i}")))
                .collect(),
        };
        for (i, n) in action_names.iter().enumerate() {
            self.declare(n, Sym::Action(i as u32))?;
        }
        for (which, b) in [("low", &action.low), ("high", &action.high)] {
            if b.get_ref().len() != dim {
                return Err(ModelError::at(
                    b.span(),
                    format!(
                        "action.{which} has {} entries but action.dim is {dim}",
                        b.get_ref().len()
                    ),
                ));
            }
        }
        for o in &file.observations {
            self.declare(&o.name, Sym::Obs)?;
        }

        // Programs.
        let mut init = Emitter::default();
        let slots: Vec<u32> = states.iter().map(|_| init.local()).collect();
        let at_reset = Access {
            params: true,
            draws: true,
            section: "an initial value",
            ..Access::default()
        };
        for (s, slot) in states.iter().zip(&slots) {
            self.expr(&s.init, at_reset, Ty::Num, &mut init)?;
            init.emit(Op::Store(*slot));
        }
        let mut bounds = Emitter::default();
        let slots: Vec<u32> = (0..2 * dim).map(|_| bounds.local()).collect();
        let for_bounds = Access {
            params: true,
            section: "an action bound",
            ..Access::default()
        };
        for i in 0..dim {
            self.value(&action.low.get_ref()[i], for_bounds, &mut bounds)?;
            bounds.emit(Op::Store(slots[2 * i]));
            self.value(&action.high.get_ref()[i], for_bounds, &mut bounds)?;
            bounds.emit(Op::Store(slots[2 * i + 1]));
        }
        let (observe, obs_names, obs_scale) = self.observations(&file)?;
        let (step, next, reward, done) = self.step(&file)?;
        let observing = observe.iter();
        for p in [&init.program, &bounds.program, &step]
            .into_iter()
            .chain(observing)
        {
            if p.locals + p.stack > MAX_SCRATCH {
                return Err(ModelError::at(
                    file.step.assign.first().map_or(0..0, |s| s.span()),
                    "the model needs more scratch than a step may use",
                ));
            }
        }
        Ok(Model {
            name: file.name.get_ref().clone(),
            source: self.text.to_string(),
            description: file.description.clone(),
            horizon,
            gamma,
            params,
            state_names: states.iter().map(|s| s.name.get_ref().clone()).collect(),
            obs_names,
            obs_scale,
            action_names: action_names.iter().map(|n| n.get_ref().clone()).collect(),
            init: init.program,
            bounds: bounds.program,
            observe,
            step,
            next,
            reward,
            done,
        })
    }

    #[allow(clippy::type_complexity)]
    fn observations(
        &self,
        file: &ModelFile,
    ) -> Result<(Option<Program>, Vec<String>, Vec<f64>), ModelError> {
        let scale_of = |v: &Spanned<toml::Value>| -> Result<f64, ModelError> {
            let s = number(v, "a scale")?;
            if s.is_finite() && s > 0.0 {
                Ok(s)
            } else {
                Err(ModelError::at(v.span(), "a scale must be finite and > 0"))
            }
        };
        let states = file.states.get_ref();
        if file.observations.is_empty() {
            let mut scales = Vec::new();
            for s in states {
                let Some(v) = &s.scale else {
                    return Err(ModelError::at(
                        s.name.span(),
                        format!(
                            "state '{}' needs a scale: the observations are the state",
                            s.name.get_ref()
                        ),
                    ));
                };
                scales.push(scale_of(v)?);
            }
            let names = states.iter().map(|s| s.name.get_ref().clone()).collect();
            return Ok((None, names, scales));
        }
        let access = Access {
            params: true,
            state: true,
            section: "an observation",
            ..Access::default()
        };
        let mut out = Emitter::default();
        let slots: Vec<u32> = file.observations.iter().map(|_| out.local()).collect();
        let mut scales = Vec::new();
        for (o, slot) in file.observations.iter().zip(slots) {
            self.expr(&o.value, access, Ty::Num, &mut out)?;
            out.emit(Op::Store(slot));
            scales.push(scale_of(&o.scale)?);
        }
        let names = file
            .observations
            .iter()
            .map(|o| o.name.get_ref().clone())
            .collect();
        Ok((Some(out.program), names, scales))
    }

    #[allow(clippy::type_complexity)]
    fn step(
        &mut self,
        file: &ModelFile,
    ) -> Result<(Program, Vec<Option<u32>>, u32, u32), ModelError> {
        let states = file.states.get_ref();
        let mut entries = Vec::new();
        let mut later = Later::new();
        for (k, s) in file.step.assign.iter().enumerate() {
            let base = content_start(self.text, &s.span());
            let (target, span, node) = parse_assignment(s.get_ref()).map_err(syntax(base))?;
            let span = base + span.start..base + span.end;
            self.check_target(&target, &span, &later)?;
            let mut reads = Vec::new();
            names_read(&node, &mut reads);
            later.insert(target.clone(), (k, reads));
            entries.push((target, span, node, base));
        }
        let mut out = Emitter::default();
        let access = Access {
            params: true,
            state: true,
            action: true,
            draws: true,
            section: "the step",
        };
        for (target, _, node, base) in &entries {
            let ty = self
                .checker(access, &later, *base)
                .compile(node, &mut out)?;
            if target.ends_with('\'') && ty != Ty::Num {
                return Err(ModelError::at(
                    base + node.span.start..base + node.span.end,
                    format!(
                        "{target} is a state's next value: expected a number, found a truth value"
                    ),
                ));
            }
            let slot = out.local();
            out.emit(Op::Store(slot));
            later.remove(target);
            self.names.insert(target.clone(), Sym::Local(slot, ty));
        }
        let reward = out.local();
        self.expr(&file.step.reward, access, Ty::Num, &mut out)?;
        out.emit(Op::Store(reward));
        let done = out.local();
        self.expr(&file.step.done, access, Ty::Bool, &mut out)?;
        out.emit(Op::Store(done));
        let next = states
            .iter()
            .map(
                |s| match self.names.get(&format!("{}'", s.name.get_ref())) {
                    Some(Sym::Local(slot, _)) => Some(*slot),
                    _ => None,
                },
            )
            .collect();
        Ok((out.program, next, reward, done))
    }

    /// What a step entry may assign: a new intermediate, or a state's next value, once.
    fn check_target(
        &self,
        target: &str,
        span: &Range<usize>,
        later: &Later,
    ) -> Result<(), ModelError> {
        if later.contains_key(target) {
            return Err(ModelError::at(
                span.clone(),
                format!("'{target}' is assigned twice"),
            ));
        }
        if let Some(base) = target.strip_suffix('\'') {
            return match self.names.get(base) {
                Some(Sym::State(_)) => Ok(()),
                _ => Err(ModelError::at(
                    span.clone(),
                    format!("'{target}': '{base}' is not a state variable"),
                )),
            };
        }
        let what = match self.names.get(target) {
            None => return Ok(()),
            Some(Sym::Param(_)) => "a task parameter",
            Some(Sym::State(_)) => {
                return Err(ModelError::at(
                    span.clone(),
                    format!("cannot assign to state variable '{target}': write {target}' = … for its next value"),
                ))
            }
            Some(Sym::Obs) => "an observation (an expression of the state)",
            Some(Sym::Action(_)) => "an action component",
            Some(_) => "a constant",
        };
        Err(ModelError::at(
            span.clone(),
            format!("cannot assign to '{target}', {what}"),
        ))
    }

    /// The union of intervals a parameter allows (`finite` when none are written).
    fn allowed(&self, entries: &[Spanned<String>]) -> Result<Vec<Interval>, ModelError> {
        let mut out: Vec<Interval> = Vec::new();
        for e in entries {
            let base = content_start(self.text, &e.span());
            let iv = self.interval(e.get_ref(), base)?;
            let ok = match out.last() {
                None => true,
                Some(prev) => match (prev.hi, iv.lo) {
                    (Bound::Open(b), Bound::Open(c) | Bound::Closed(c)) => c >= b,
                    (Bound::Closed(b), Bound::Open(c)) => c >= b,
                    (Bound::Closed(b), Bound::Closed(c)) => c > b,
                    _ => false,
                },
            };
            if !ok {
                return Err(ModelError::at(
                    e.span(),
                    "allowed intervals must be disjoint and in increasing order",
                ));
            }
            out.push(iv);
        }
        if out.is_empty() {
            out.push(Interval {
                lo: Bound::Unbounded,
                hi: Bound::Unbounded,
            });
        }
        Ok(out)
    }

    fn interval(&self, text: &str, base: usize) -> Result<Interval, ModelError> {
        let lead = text.len() - text.trim_start().len();
        let t = text.trim();
        let end_at = |s: &str, off: usize| -> Result<f64, ModelError> {
            let node = parse_expr(s).map_err(syntax(base + off))?;
            let (v, ty) = self.constant(&node, base + off, "an allowed-values bound")?;
            if ty != Ty::Num || v.is_nan() {
                return Err(ModelError::at(
                    base + off..base + off + s.len(),
                    "expected a number",
                ));
            }
            Ok(v)
        };
        if t == "finite" {
            return Ok(Interval {
                lo: Bound::Unbounded,
                hi: Bound::Unbounded,
            });
        }
        for (op, lower, open) in [
            (">=", true, false),
            ("≥", true, false),
            ("<=", false, false),
            ("≤", false, false),
            (">", true, true),
            ("<", false, true),
        ] {
            if let Some(rest) = t.strip_prefix(op) {
                let v = end_at(rest, lead + op.len())?;
                let b = if open {
                    Bound::Open(v)
                } else {
                    Bound::Closed(v)
                };
                let u = Bound::Unbounded;
                return Ok(if lower {
                    Interval { lo: b, hi: u }
                } else {
                    Interval { lo: u, hi: b }
                });
            }
        }
        let first = t.chars().next().unwrap_or(' ');
        let last = t.chars().last().unwrap_or(' ');
        let comma = t.find(',');
        if let (true, true, Some(comma)) = ("[(".contains(first), "])".contains(last), comma) {
            let a = end_at(&t[1..comma], lead + 1)?;
            let b = end_at(&t[comma + 1..t.len() - 1], lead + comma + 1)?;
            let lo = if first == '[' {
                Bound::Closed(a)
            } else {
                Bound::Open(a)
            };
            let hi = if last == ']' {
                Bound::Closed(b)
            } else {
                Bound::Open(b)
            };
            let empty = a > b || (a == b && (first == '(' || last == ')'));
            if empty {
                return Err(ModelError::at(
                    base..base + text.len(),
                    "the interval is empty",
                ));
            }
            return Ok(Interval { lo, hi });
        }
        Err(ModelError::at(
            base..base + text.len(),
            format!("'{t}' is not an interval"),
        )
        .note("write `> a`, `>= a`, `< b`, `<= b`, `[a, b]`, `(a, b)`, `[a, b)`, `(a, b]` or `finite`"))
    }
}
