//! The compiled form of a model's expressions: a flat program for a small stack machine whose
//! loads are indices (a task parameter, a state or action component, a local), never names.
//! Running one allocates nothing: its locals and its stack live in one array on the Rust
//! stack, sized at compile time.
//!
//! **Evaluation order**, the order of the random draws: a program runs its assignments in
//! file order; an expression is evaluated left to right, depth first (a call's arguments
//! before the call, `uniform(a, b)`'s bounds before its draw); `if c then a else b`
//! evaluates `c` and then only the branch taken; `and`, `or` evaluate both sides.
//!
//! **Functions**: every transcendental comes from `libm` (`pow` for `^`), so the bits are the
//! same on every CPU; `abs` clears the sign bit; `min`/`max` ignore a NaN operand (IEEE
//! minNum, as `f64::min`); `clamp(x, lo, hi)` is `lo` below `lo`, `hi` above `hi`, else `x`
//! (NaN stays NaN, and it never panics); truth values are 1 and 0.
//!
//! **Draws** from the task's stream: `normal()` is [`Rng::normal`] (Box–Muller, two
//! uniforms); `uniform(a, b)` is [`Rng::uniform`] (one uniform, `a + (b − a)·u`);
//! `truncnormal(sd, limit)` is `sd · normal()` redrawn while its magnitude exceeds `limit`
//! (Minigolf's noise), NaN after [`MAX_REDRAWS`] rejected draws so a step always ends.

use crate::rng::Rng;

/// Rejected draws after which `truncnormal` gives NaN (the divergence path records it).
pub const MAX_REDRAWS: usize = 10_000;

/// Most locals plus stack slots a program may use (so its scratch array fits the stack).
pub const MAX_SCRATCH: usize = 4096;

/// A function of one number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn1 {
    Abs,
    Sqrt,
    Exp,
    Ln,
    Sin,
    Cos,
    Tan,
    Tanh,
    Floor,
}

/// A function of two numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn2 {
    Min,
    Max,
    Atan2,
    Pow,
}

/// One instruction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Const(f64),
    Param(u32),
    State(u32),
    Action(u32),
    Local(u32),
    /// Pops into a local.
    Store(u32),
    Neg,
    Not,
    Add,
    Sub,
    Mul,
    Div,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
    F1(Fn1),
    F2(Fn2),
    Clamp,
    Normal,
    Uniform,
    TruncNormal,
    /// Pops a truth value; jumps to the instruction index when it is false.
    JumpIfFalse(u32),
    Jump(u32),
}

/// A compiled program: its instructions and the scratch it needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    pub ops: Vec<Op>,
    /// Locals written by `Store` and read by `Local` (indices below this).
    pub locals: usize,
    /// Deepest stack the program reaches.
    pub stack: usize,
}

/// What a program reads besides its locals.
pub struct Inputs<'a> {
    pub params: &'a [f64],
    pub state: &'a [f64],
    pub action: &'a [f64],
}

fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// `lo` below `lo`, `hi` above `hi`, else `x` (NaN stays NaN; never panics).
pub fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

impl Fn1 {
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Fn1::Abs => x.abs(),
            Fn1::Sqrt => libm::sqrt(x),
            Fn1::Exp => libm::exp(x),
            Fn1::Ln => libm::log(x),
            Fn1::Sin => libm::sin(x),
            Fn1::Cos => libm::cos(x),
            Fn1::Tan => libm::tan(x),
            Fn1::Tanh => libm::tanh(x),
            Fn1::Floor => libm::floor(x),
        }
    }
}

impl Fn2 {
    pub fn apply(self, x: f64, y: f64) -> f64 {
        match self {
            Fn2::Min => x.min(y),
            Fn2::Max => x.max(y),
            Fn2::Atan2 => libm::atan2(x, y),
            Fn2::Pow => libm::pow(x, y),
        }
    }
}

/// `sd · z`, z ~ N(0, 1), redrawn while |sd · z| > limit; NaN after [`MAX_REDRAWS`].
pub fn truncnormal(rng: &mut Rng, sd: f64, limit: f64) -> f64 {
    for _ in 0..MAX_REDRAWS {
        let x = sd * rng.normal();
        if x.abs() <= limit {
            return x;
        }
    }
    f64::NAN
}

impl Program {
    /// Runs the program and hands its locals to `f`. A program that draws needs `rng`
    /// (the checker only lets draws into programs that are given one; without one a draw
    /// gives NaN).
    pub fn run<R>(&self, inputs: &Inputs, rng: Option<&mut Rng>, f: impl FnOnce(&[f64]) -> R) -> R {
        let need = self.locals + self.stack;
        if need <= 32 {
            self.run_in(&mut [0.0; 32], inputs, rng, f)
        } else if need <= 512 {
            self.run_in(&mut [0.0; 512], inputs, rng, f)
        } else {
            self.run_in(&mut [0.0; MAX_SCRATCH], inputs, rng, f)
        }
    }

    fn run_in<R>(
        &self,
        scratch: &mut [f64],
        inputs: &Inputs,
        mut rng: Option<&mut Rng>,
        f: impl FnOnce(&[f64]) -> R,
    ) -> R {
        let (locals, stack) = scratch.split_at_mut(self.locals);
        let mut sp = 0usize;
        let mut pc = 0usize;
        macro_rules! bin {
            (|$a:ident, $b:ident| $e:expr) => {{
                sp -= 1;
                let ($a, $b) = (stack[sp - 1], stack[sp]);
                stack[sp - 1] = $e;
            }};
        }
        while pc < self.ops.len() {
            let op = self.ops[pc];
            pc += 1;
            match op {
                Op::Const(v) => {
                    stack[sp] = v;
                    sp += 1;
                }
                Op::Param(i) => {
                    stack[sp] = inputs.params[i as usize];
                    sp += 1;
                }
                Op::State(i) => {
                    stack[sp] = inputs.state[i as usize];
                    sp += 1;
                }
                Op::Action(i) => {
                    stack[sp] = inputs.action[i as usize];
                    sp += 1;
                }
                Op::Local(i) => {
                    stack[sp] = locals[i as usize];
                    sp += 1;
                }
                Op::Store(i) => {
                    sp -= 1;
                    locals[i as usize] = stack[sp];
                }
                Op::Neg => stack[sp - 1] = -stack[sp - 1],
                Op::Not => stack[sp - 1] = truth(stack[sp - 1] == 0.0),
                Op::Add => bin!(|a, b| a + b),
                Op::Sub => bin!(|a, b| a - b),
                Op::Mul => bin!(|a, b| a * b),
                Op::Div => bin!(|a, b| a / b),
                Op::Lt => bin!(|a, b| truth(a < b)),
                Op::Le => bin!(|a, b| truth(a <= b)),
                Op::Gt => bin!(|a, b| truth(a > b)),
                Op::Ge => bin!(|a, b| truth(a >= b)),
                Op::Eq => bin!(|a, b| truth(a == b)),
                Op::Ne => bin!(|a, b| truth(a != b)),
                Op::And => bin!(|a, b| truth(a != 0.0 && b != 0.0)),
                Op::Or => bin!(|a, b| truth(a != 0.0 || b != 0.0)),
                Op::F1(g) => stack[sp - 1] = g.apply(stack[sp - 1]),
                Op::F2(g) => bin!(|a, b| g.apply(a, b)),
                Op::Clamp => {
                    sp -= 2;
                    stack[sp - 1] = clamp(stack[sp - 1], stack[sp], stack[sp + 1]);
                }
                Op::Normal => {
                    stack[sp] = rng.as_deref_mut().map_or(f64::NAN, Rng::normal);
                    sp += 1;
                }
                Op::Uniform => {
                    bin!(|a, b| rng.as_deref_mut().map_or(f64::NAN, |r| r.uniform(a, b)))
                }
                Op::TruncNormal => bin!(|a, b| rng
                    .as_deref_mut()
                    .map_or(f64::NAN, |r| truncnormal(r, a, b))),
                Op::JumpIfFalse(t) => {
                    sp -= 1;
                    if stack[sp] == 0.0 {
                        pc = t as usize;
                    }
                }
                Op::Jump(t) => pc = t as usize,
            }
        }
        f(locals)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_never_panics_and_keeps_nan() {
        assert_eq!(clamp(5.0, 0.0, 1.0), 1.0);
        assert_eq!(clamp(-5.0, 0.0, 1.0), 0.0);
        assert!(clamp(f64::NAN, 0.0, 1.0).is_nan());
        assert_eq!(clamp(0.5, 1.0, 0.0), 1.0);
    }

    #[test]
    fn an_impossible_truncation_gives_nan_after_bounded_draws() {
        let mut rng = Rng::new(1);
        assert!(truncnormal(&mut rng, 1.0, -1.0).is_nan());
        let mut a = Rng::new(2);
        let mut b = Rng::new(2);
        let x = truncnormal(&mut a, 0.3, 1.0);
        let y = loop {
            let e = 0.3 * b.normal();
            if e.abs() <= 1.0 {
                break e;
            }
        };
        assert_eq!(x.to_bits(), y.to_bits());
    }
}
