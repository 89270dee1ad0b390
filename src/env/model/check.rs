//! The checker and code generator: resolves every name of an expression to an index, checks
//! types (numbers and truth values) and arities, refuses what a section may not read (the
//! state at reset, draws outside reset and step, a local before its assignment), and emits
//! the [`Op`]s of a [`Program`], folding constant subexpressions (the same IEEE operations at
//! compile time, so the same bits).

use std::collections::HashMap;
use std::ops::Range;

use super::eval::{Fn1, Fn2, Op, Program};
use super::syntax::{BinOp, Expr, Node, UnOp};
use super::ModelError;

/// The type of an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    Num,
    Bool,
}

impl Ty {
    fn noun(self) -> &'static str {
        match self {
            Ty::Num => "a number",
            Ty::Bool => "a truth value",
        }
    }
}

/// What a name means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sym {
    Const(f64, Ty),
    Param(u32),
    State(u32),
    Action(u32),
    Obs,
    Local(u32, Ty),
}

/// What an expression of one section may read.
#[derive(Clone, Copy, Debug, Default)]
pub struct Access {
    pub params: bool,
    pub state: bool,
    pub action: bool,
    pub draws: bool,
    /// Where the section is, for messages (`an initial value`, `an action bound`).
    pub section: &'static str,
}

/// Names a step assigns later, for the use-before-assignment and cycle messages: the name,
/// its entry index and the names its expression reads.
pub type Later = HashMap<String, (usize, Vec<String>)>;

/// One function: its name, arity and instruction.
const FUNCTIONS: [(&str, usize, Op); 16] = [
    ("abs", 1, Op::F1(Fn1::Abs)),
    ("sqrt", 1, Op::F1(Fn1::Sqrt)),
    ("exp", 1, Op::F1(Fn1::Exp)),
    ("ln", 1, Op::F1(Fn1::Ln)),
    ("sin", 1, Op::F1(Fn1::Sin)),
    ("cos", 1, Op::F1(Fn1::Cos)),
    ("tan", 1, Op::F1(Fn1::Tan)),
    ("tanh", 1, Op::F1(Fn1::Tanh)),
    ("floor", 1, Op::F1(Fn1::Floor)),
    ("min", 2, Op::F2(Fn2::Min)),
    ("max", 2, Op::F2(Fn2::Max)),
    ("atan2", 2, Op::F2(Fn2::Atan2)),
    ("clamp", 3, Op::Clamp),
    ("normal", 0, Op::Normal),
    ("uniform", 2, Op::Uniform),
    ("truncnormal", 2, Op::TruncNormal),
];

/// Built-in constants: `pi`, `e`, `true`, `false`.
pub const BUILTINS: [(&str, f64, Ty); 4] = [
    ("pi", std::f64::consts::PI, Ty::Num),
    ("e", std::f64::consts::E, Ty::Num),
    ("true", 1.0, Ty::Bool),
    ("false", 0.0, Ty::Bool),
];

/// Every name an expression reads (calls excluded), in order of appearance.
pub fn names_read(node: &Node, out: &mut Vec<String>) {
    match &node.expr {
        Expr::Num(_) => {}
        Expr::Name(n) => out.push(n.clone()),
        Expr::Call(_, _, args) => args.iter().for_each(|a| names_read(a, out)),
        Expr::Unary(_, a) => names_read(a, out),
        Expr::Binary(_, a, b) => {
            names_read(a, out);
            names_read(b, out);
        }
        Expr::If(c, a, b) => {
            names_read(c, out);
            names_read(a, out);
            names_read(b, out);
        }
    }
}

/// The program being emitted, with its stack depth and the first instruction constant
/// folding may rewrite (nothing before a jump target).
#[derive(Default)]
pub struct Emitter {
    pub program: Program,
    depth: usize,
    floor: usize,
}

fn effect(op: &Op) -> isize {
    match op {
        Op::Const(_) | Op::Param(_) | Op::State(_) | Op::Action(_) | Op::Local(_) | Op::Normal => 1,
        Op::Neg | Op::Not | Op::F1(_) | Op::Jump(_) => 0,
        Op::Clamp => -2,
        _ => -1,
    }
}

impl Emitter {
    fn trailing_consts(&self, k: usize) -> Option<Vec<f64>> {
        let ops = &self.program.ops;
        if ops.len() < k || ops.len() - k < self.floor {
            return None;
        }
        ops[ops.len() - k..]
            .iter()
            .map(|op| match op {
                Op::Const(v) => Some(*v),
                _ => None,
            })
            .collect()
    }

    /// Appends `op`, folding it into a constant when its operands are constants and it is
    /// pure.
    pub fn emit(&mut self, op: Op) {
        let d = self.depth as isize + effect(&op);
        self.depth = d.max(0) as usize;
        self.program.stack = self.program.stack.max(self.depth);
        let k = match op {
            Op::Neg | Op::Not | Op::F1(_) => 1,
            Op::Clamp => 3,
            Op::Normal | Op::Uniform | Op::TruncNormal | Op::Store(_) | Op::JumpIfFalse(_) => 0,
            Op::Const(_) | Op::Param(_) | Op::State(_) | Op::Action(_) | Op::Local(_) => 0,
            Op::Jump(_) => 0,
            _ => 2,
        };
        if k > 0 {
            if let Some(c) = self.trailing_consts(k) {
                let v = fold(op, &c);
                let n = self.program.ops.len();
                self.program.ops.truncate(n - k);
                self.program.ops.push(Op::Const(v));
                return;
            }
        }
        self.program.ops.push(op);
    }

    fn here(&self) -> u32 {
        self.program.ops.len() as u32
    }

    fn patch(&mut self, at: usize) {
        let target = self.here();
        match &mut self.program.ops[at] {
            Op::JumpIfFalse(t) | Op::Jump(t) => *t = target,
            _ => {}
        }
        self.floor = target as usize;
    }

    /// A new local slot.
    pub fn local(&mut self) -> u32 {
        self.program.locals += 1;
        (self.program.locals - 1) as u32
    }
}

fn fold(op: Op, c: &[f64]) -> f64 {
    let t = |b: bool| if b { 1.0 } else { 0.0 };
    match op {
        Op::Neg => -c[0],
        Op::Not => t(c[0] == 0.0),
        Op::F1(g) => g.apply(c[0]),
        Op::F2(g) => g.apply(c[0], c[1]),
        Op::Clamp => super::eval::clamp(c[0], c[1], c[2]),
        Op::Add => c[0] + c[1],
        Op::Sub => c[0] - c[1],
        Op::Mul => c[0] * c[1],
        Op::Div => c[0] / c[1],
        Op::Lt => t(c[0] < c[1]),
        Op::Le => t(c[0] <= c[1]),
        Op::Gt => t(c[0] > c[1]),
        Op::Ge => t(c[0] >= c[1]),
        Op::Eq => t(c[0] == c[1]),
        Op::Ne => t(c[0] != c[1]),
        Op::And => t(c[0] != 0.0 && c[1] != 0.0),
        Op::Or => t(c[0] != 0.0 || c[1] != 0.0),
        _ => f64::NAN,
    }
}

fn bin_op(op: BinOp) -> Op {
    match op {
        BinOp::Add => Op::Add,
        BinOp::Sub => Op::Sub,
        BinOp::Mul => Op::Mul,
        BinOp::Div => Op::Div,
        BinOp::Pow => Op::F2(Fn2::Pow),
        BinOp::Lt => Op::Lt,
        BinOp::Le => Op::Le,
        BinOp::Gt => Op::Gt,
        BinOp::Ge => Op::Ge,
        BinOp::Eq => Op::Eq,
        BinOp::Ne => Op::Ne,
        BinOp::And => Op::And,
        BinOp::Or => Op::Or,
    }
}

/// Compiles expressions of one section against a table of names.
pub struct Checker<'a> {
    pub names: &'a HashMap<String, Sym>,
    pub access: Access,
    /// Step entries not yet compiled (empty outside the step).
    pub later: &'a Later,
    /// Where the expression's text starts in the file.
    pub base: usize,
}

impl Checker<'_> {
    fn err<T>(&self, span: &Range<usize>, message: String) -> Result<T, ModelError> {
        Err(ModelError::at(
            self.base + span.start..self.base + span.end,
            message,
        ))
    }

    /// Compiles `node`, checking it has type `want`.
    pub fn expect(&self, node: &Node, want: Ty, out: &mut Emitter) -> Result<(), ModelError> {
        let got = self.compile(node, out)?;
        if got != want {
            return self.err(
                &node.span,
                format!("expected {}, found {}", want.noun(), got.noun()),
            );
        }
        Ok(())
    }

    /// Compiles `node` and returns its type.
    pub fn compile(&self, node: &Node, out: &mut Emitter) -> Result<Ty, ModelError> {
        match &node.expr {
            Expr::Num(v) => {
                out.emit(Op::Const(*v));
                Ok(Ty::Num)
            }
            Expr::Name(n) => self.load(n, &node.span, out),
            Expr::Unary(UnOp::Neg, a) => {
                self.expect(a, Ty::Num, out)?;
                out.emit(Op::Neg);
                Ok(Ty::Num)
            }
            Expr::Unary(UnOp::Not, a) => {
                self.expect(a, Ty::Bool, out)?;
                out.emit(Op::Not);
                Ok(Ty::Bool)
            }
            Expr::Binary(op, a, b) => {
                let operand = if matches!(op, BinOp::And | BinOp::Or) {
                    Ty::Bool
                } else {
                    Ty::Num
                };
                self.expect(a, operand, out)?;
                self.expect(b, operand, out)?;
                out.emit(bin_op(*op));
                Ok(if operand == Ty::Bool || op.is_comparison() {
                    Ty::Bool
                } else {
                    Ty::Num
                })
            }
            Expr::If(c, a, b) => {
                self.expect(c, Ty::Bool, out)?;
                let jump_else = out.here() as usize;
                out.emit(Op::JumpIfFalse(0));
                let before = out.depth;
                let ty = self.compile(a, out)?;
                let jump_end = out.here() as usize;
                out.emit(Op::Jump(0));
                out.patch(jump_else);
                out.depth = before;
                self.expect(b, ty, out)?;
                out.patch(jump_end);
                Ok(ty)
            }
            Expr::Call(f, f_span, args) => {
                let Some(&(_, arity, op)) = FUNCTIONS.iter().find(|(n, _, _)| n == f) else {
                    let known: Vec<&str> = FUNCTIONS.iter().map(|(n, _, _)| *n).collect();
                    return Err(ModelError::at(
                        self.base + f_span.start..self.base + f_span.end,
                        format!("unknown function '{f}'"),
                    )
                    .note(format!("known: {}", known.join(", "))));
                };
                if args.len() != arity {
                    let s = if arity == 1 { "" } else { "s" };
                    return self.err(
                        &node.span,
                        format!("'{f}' takes {arity} argument{s}, got {}", args.len()),
                    );
                }
                if matches!(op, Op::Normal | Op::Uniform | Op::TruncNormal) && !self.access.draws {
                    return self.err(
                        &node.span,
                        format!(
                            "'{f}' draws at random, which {} may not (only initial values and the step draw)",
                            self.access.section
                        ),
                    );
                }
                for a in args {
                    self.expect(a, Ty::Num, out)?;
                }
                out.emit(op);
                Ok(Ty::Num)
            }
        }
    }

    fn load(&self, n: &str, span: &Range<usize>, out: &mut Emitter) -> Result<Ty, ModelError> {
        let section = self.access.section;
        match self.names.get(n) {
            Some(Sym::Const(v, ty)) => {
                out.emit(Op::Const(*v));
                Ok(*ty)
            }
            Some(Sym::Param(i)) if self.access.params => {
                out.emit(Op::Param(*i));
                Ok(Ty::Num)
            }
            Some(Sym::State(i)) if self.access.state => {
                out.emit(Op::State(*i));
                Ok(Ty::Num)
            }
            Some(Sym::Action(i)) if self.access.action => {
                out.emit(Op::Action(*i));
                Ok(Ty::Num)
            }
            Some(Sym::Local(i, ty)) => {
                out.emit(Op::Local(*i));
                Ok(*ty)
            }
            Some(Sym::Obs) => self.err(
                span,
                format!("'{n}' is an observation: {section} reads the state, not observations"),
            ),
            Some(sym) => {
                let what = match sym {
                    Sym::Param(_) => "a task parameter",
                    Sym::State(_) => "a state variable",
                    _ => "an action component",
                };
                self.err(span, format!("{section} cannot read '{n}', {what}"))
            }
            None => match self.later.get(n) {
                Some((j, _)) => match self.cycle(n) {
                    Some(path) => self.err(span, format!("cycle: {}", path.join(" → "))),
                    None => self.err(
                        span,
                        format!("'{n}' is used before it is assigned (step entry {})", j + 1),
                    ),
                },
                None if n.ends_with('\'') => self.err(
                    span,
                    format!(
                        "'{n}': {section} cannot read next values ('{}' is not assigned before it)",
                        n.trim_end_matches('\'')
                    ),
                ),
                None => self.err(span, format!("unknown name '{n}'")),
            },
        }
    }

    /// A path from `start` back to itself through the later entries' reads, when there is
    /// one (the entry being compiled is in `later` too).
    fn cycle(&self, start: &str) -> Option<Vec<String>> {
        let mut path = vec![start.to_string()];
        let mut seen = std::collections::HashSet::new();
        self.walk(start, start, &mut path, &mut seen)
            .then_some(path)
    }

    fn walk(
        &self,
        start: &str,
        at: &str,
        path: &mut Vec<String>,
        seen: &mut std::collections::HashSet<String>,
    ) -> bool {
        let Some((_, reads)) = self.later.get(at) else {
            return false;
        };
        for r in reads {
            if r == start {
                path.push(r.clone());
                return true;
            }
            if seen.insert(r.clone()) {
                path.push(r.clone());
                if self.walk(start, r, path, seen) {
                    return true;
                }
                path.pop();
            }
        }
        false
    }
}
