//! The expression language's syntax: a lexer and a hand-written Pratt parser into a tree
//! whose every node carries its byte span in the expression text.
//!
//! Precedence, loosest first: `if c then a else b`; `or`; `and`; `not`; the comparisons
//! `< <= > >= == !=` (not chainable); `+ -`; `* /`; unary `-`; `^` (right-associative, so
//! `-x^2` is `-(x^2)` and `2^3^2` is `2^(3^2)`); calls `f(a, b)`, names, numbers and
//! parentheses. Binary operators of one level associate to the left, as Rust's do, so a
//! model written like its Rust twin evaluates in the same order. A name may end in `'`: the
//! next value of a state variable.

use std::ops::Range;

/// Deepest nesting of an expression (parentheses, operators, calls): deeper is refused, so
/// the parser's recursion and the evaluator's stack stay bounded.
pub const MAX_DEPTH: usize = 200;

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinOp {
    /// Whether the operator compares two numbers into a truth value.
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
        )
    }
}

/// A unary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

/// An expression node.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Name(String),
    Call(String, Range<usize>, Vec<Node>),
    Unary(UnOp, Box<Node>),
    Binary(BinOp, Box<Node>, Box<Node>),
    If(Box<Node>, Box<Node>, Box<Node>),
}

/// An expression with its byte span in the text it was parsed from.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub expr: Expr,
    pub span: Range<usize>,
}

/// A syntax error: what, and where in the expression text.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub message: String,
    pub span: Range<usize>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(&'static str),
    End,
}

const OPS: [&str; 15] = [
    "<=", ">=", "==", "!=", "<", ">", "+", "-", "*", "/", "^", "(", ")", ",", "=",
];

/// Splits `text` into tokens with their spans.
fn lex(text: &str) -> Result<Vec<(Tok, Range<usize>)>, SyntaxError> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < bytes.len() && bytes[j].is_ascii_digit() {
                    i = j;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let lit = &text[start..i];
            // Rust's float parsing rounds correctly, as the compiler does a literal.
            let v: f64 = lit.parse().map_err(|_| SyntaxError {
                message: format!("'{lit}' is not a number"),
                span: start..i,
            })?;
            out.push((Tok::Num(v), start..i));
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            if i < bytes.len() && bytes[i] == b'\'' {
                i += 1;
            }
            out.push((Tok::Ident(text[start..i].to_string()), start..i));
        } else if let Some(op) = OPS.iter().find(|op| text[i..].starts_with(**op)) {
            out.push((Tok::Op(op), i..i + op.len()));
            i += op.len();
        } else {
            let ch = text[i..].chars().next().unwrap_or('?');
            return Err(SyntaxError {
                message: format!("unexpected character '{ch}'"),
                span: i..i + ch.len_utf8(),
            });
        }
    }
    out.push((Tok::End, text.len()..text.len()));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, Range<usize>)>,
    pos: usize,
    depth: usize,
}

/// Binding power of an infix operator (left, right), `None` when the token is not one.
fn infix(tok: &Tok) -> Option<(BinOp, u8, u8)> {
    let (op, l, r) = match tok {
        Tok::Ident(k) if k == "or" => (BinOp::Or, 3, 4),
        Tok::Ident(k) if k == "and" => (BinOp::And, 5, 6),
        Tok::Op("<") => (BinOp::Lt, 9, 10),
        Tok::Op("<=") => (BinOp::Le, 9, 10),
        Tok::Op(">") => (BinOp::Gt, 9, 10),
        Tok::Op(">=") => (BinOp::Ge, 9, 10),
        Tok::Op("==") => (BinOp::Eq, 9, 10),
        Tok::Op("!=") => (BinOp::Ne, 9, 10),
        Tok::Op("+") => (BinOp::Add, 11, 12),
        Tok::Op("-") => (BinOp::Sub, 11, 12),
        Tok::Op("*") => (BinOp::Mul, 13, 14),
        Tok::Op("/") => (BinOp::Div, 13, 14),
        Tok::Op("^") => (BinOp::Pow, 18, 17),
        _ => return None,
    };
    Some((op, l, r))
}

/// Prefix binding powers: `not` binds looser than a comparison, `-` tighter than `*`.
const NOT_BP: u8 = 7;
const NEG_BP: u8 = 15;

const KEYWORDS: [&str; 6] = ["if", "then", "else", "and", "or", "not"];

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].0
    }

    fn span(&self) -> Range<usize> {
        self.toks[self.pos].1.clone()
    }

    fn bump(&mut self) -> (Tok, Range<usize>) {
        let t = self.toks[self.pos].clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    fn error<T>(&self, message: String) -> Result<T, SyntaxError> {
        Err(SyntaxError {
            message,
            span: self.span(),
        })
    }

    fn describe(tok: &Tok) -> String {
        match tok {
            Tok::Num(v) => format!("the number {v}"),
            Tok::Ident(n) => format!("'{n}'"),
            Tok::Op(o) => format!("'{o}'"),
            Tok::End => "the end of the expression".to_string(),
        }
    }

    fn expect_keyword(&mut self, kw: &str) -> Result<(), SyntaxError> {
        match self.peek() {
            Tok::Ident(k) if k == kw => {
                self.bump();
                Ok(())
            }
            t => self.error(format!("expected '{kw}', found {}", Self::describe(t))),
        }
    }

    fn expect_op(&mut self, op: &str) -> Result<(), SyntaxError> {
        match self.peek() {
            Tok::Op(o) if *o == op => {
                self.bump();
                Ok(())
            }
            t => self.error(format!("expected '{op}', found {}", Self::describe(t))),
        }
    }

    fn expr(&mut self, min_bp: u8) -> Result<Node, SyntaxError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.error(format!(
                "the expression is nested more than {MAX_DEPTH} deep"
            ));
        }
        let mut lhs = self.prefix()?;
        while let Some((op, l_bp, r_bp)) = infix(self.peek()) {
            if l_bp < min_bp {
                break;
            }
            let op_span = self.bump().1;
            let rhs = self.expr(r_bp)?;
            if op.is_comparison() {
                if let Some((next, _, _)) = infix(self.peek()) {
                    if next.is_comparison() {
                        return self.error(
                            "comparisons do not chain: write `a < b and b < c`".to_string(),
                        );
                    }
                }
            }
            let span = lhs.span.start.min(op_span.start)..rhs.span.end;
            lhs = Node {
                expr: Expr::Binary(op, Box::new(lhs), Box::new(rhs)),
                span,
            };
        }
        self.depth -= 1;
        Ok(lhs)
    }

    fn prefix(&mut self) -> Result<Node, SyntaxError> {
        let (tok, span) = self.bump();
        match tok {
            Tok::Num(v) => Ok(Node {
                expr: Expr::Num(v),
                span,
            }),
            Tok::Op("-") => self.unary(UnOp::Neg, NEG_BP, span),
            Tok::Ident(k) if k == "not" => self.unary(UnOp::Not, NOT_BP, span),
            Tok::Ident(k) if k == "if" => {
                let cond = self.expr(0)?;
                self.expect_keyword("then")?;
                let then = self.expr(0)?;
                self.expect_keyword("else")?;
                let other = self.expr(0)?;
                let whole = span.start..other.span.end;
                Ok(Node {
                    expr: Expr::If(Box::new(cond), Box::new(then), Box::new(other)),
                    span: whole,
                })
            }
            Tok::Ident(k) if KEYWORDS.contains(&k.as_str()) => Err(SyntaxError {
                message: format!("'{k}' cannot start an expression"),
                span,
            }),
            Tok::Ident(name) => {
                if !matches!(self.peek(), Tok::Op("(")) {
                    return Ok(Node {
                        expr: Expr::Name(name),
                        span,
                    });
                }
                self.bump();
                let mut args = Vec::new();
                if !matches!(self.peek(), Tok::Op(")")) {
                    loop {
                        args.push(self.expr(0)?);
                        if matches!(self.peek(), Tok::Op(",")) {
                            self.bump();
                        } else {
                            break;
                        }
                    }
                }
                let end = self.span().end;
                self.expect_op(")")?;
                Ok(Node {
                    expr: Expr::Call(name, span.clone(), args),
                    span: span.start..end,
                })
            }
            Tok::Op("(") => {
                let inner = self.expr(0)?;
                let end = self.span().end;
                self.expect_op(")")?;
                Ok(Node {
                    expr: inner.expr,
                    span: span.start..end,
                })
            }
            t => Err(SyntaxError {
                message: format!("expected an expression, found {}", Self::describe(&t)),
                span,
            }),
        }
    }

    fn unary(&mut self, op: UnOp, bp: u8, span: Range<usize>) -> Result<Node, SyntaxError> {
        let operand = self.expr(bp)?;
        let whole = span.start..operand.span.end;
        Ok(Node {
            expr: Expr::Unary(op, Box::new(operand)),
            span: whole,
        })
    }

    fn finish(&mut self) -> Result<(), SyntaxError> {
        match self.peek() {
            Tok::End => Ok(()),
            t => self.error(format!(
                "unexpected {} after the expression",
                Self::describe(t)
            )),
        }
    }
}

/// Parses one expression.
pub fn parse_expr(text: &str) -> Result<Node, SyntaxError> {
    let mut p = Parser {
        toks: lex(text)?,
        pos: 0,
        depth: 0,
    };
    let node = p.expr(0)?;
    p.finish()?;
    Ok(node)
}

/// Parses `name = expression`: the name, its span and the expression (spans in `text`).
pub fn parse_assignment(text: &str) -> Result<(String, Range<usize>, Node), SyntaxError> {
    let toks = lex(text)?;
    let (name, span) = match (&toks[0], toks.get(1)) {
        ((Tok::Ident(n), s), Some((Tok::Op("="), _))) if !KEYWORDS.contains(&n.as_str()) => {
            (n.clone(), s.clone())
        }
        ((_, s), _) => {
            return Err(SyntaxError {
                message: "expected `name = expression`".to_string(),
                span: s.clone(),
            })
        }
    };
    let mut p = Parser {
        toks,
        pos: 2,
        depth: 0,
    };
    let node = p.expr(0)?;
    p.finish()?;
    Ok((name, span, node))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tree as a fully parenthesised string.
    fn show(n: &Node) -> String {
        match &n.expr {
            Expr::Num(v) => format!("{v}"),
            Expr::Name(s) => s.clone(),
            Expr::Call(f, _, args) => {
                let a: Vec<String> = args.iter().map(show).collect();
                format!("{f}({})", a.join(", "))
            }
            Expr::Unary(UnOp::Neg, e) => format!("(-{})", show(e)),
            Expr::Unary(UnOp::Not, e) => format!("(not {})", show(e)),
            Expr::Binary(op, a, b) => format!("({} {op:?} {})", show(a), show(b)),
            Expr::If(c, t, e) => format!("(if {} then {} else {})", show(c), show(t), show(e)),
        }
    }

    fn p(text: &str) -> String {
        show(&parse_expr(text).unwrap())
    }

    #[test]
    fn operators_bind_by_precedence_and_associate_left_except_power() {
        assert_eq!(p("1 + 2 * 3"), "(1 Add (2 Mul 3))");
        assert_eq!(p("a - b - c"), "((a Sub b) Sub c)");
        assert_eq!(p("a / b * c"), "((a Div b) Mul c)");
        assert_eq!(p("2 ^ 3 ^ 2"), "(2 Pow (3 Pow 2))");
        assert_eq!(p("-x ^ 2"), "(-(x Pow 2))");
        assert_eq!(p("-a * b"), "((-a) Mul b)");
        assert_eq!(p("a + b < c * d"), "((a Add b) Lt (c Mul d))");
        assert_eq!(
            p("not a < b and c >= d or e"),
            "(((not (a Lt b)) And (c Ge d)) Or e)"
        );
        assert_eq!(
            p("if a < 0 then -1 else b + 1"),
            "(if (a Lt 0) then (-1) else (b Add 1))"
        );
        assert_eq!(p("(a + b) * c"), "((a Add b) Mul c)");
        assert_eq!(p("atan2(y, x - 1) + f()"), "(atan2(y, (x Sub 1)) Add f())");
        assert_eq!(
            p("x' + 1e-5 + .5 + 2.5E+3"),
            "(((x' Add 0.00001) Add 0.5) Add 2500)"
        );
    }

    #[test]
    fn syntax_errors_point_at_the_offending_token() {
        let cases = [
            ("a +", 3..3, "expected an expression"),
            ("a < b < c", 6..7, "do not chain"),
            ("(a + b", 6..6, "expected ')'"),
            ("a $ b", 2..3, "unexpected character '$'"),
            ("if a then b", 11..11, "expected 'else'"),
            ("a b", 2..3, "unexpected 'b'"),
            ("then", 0..4, "cannot start"),
        ];
        for (text, span, needle) in cases {
            let e = parse_expr(text).unwrap_err();
            assert!(e.message.contains(needle), "{text}: {}", e.message);
            assert_eq!(e.span, span, "{text}: {}", e.message);
        }
    }

    #[test]
    fn deep_nesting_is_refused_without_recursing_further() {
        let deep = format!("{}x{}", "(".repeat(10_000), ")".repeat(10_000));
        let e = parse_expr(&deep).unwrap_err();
        assert!(e.message.contains("nested more than"), "{}", e.message);
        let ok = format!(
            "{}x{}",
            "(".repeat(MAX_DEPTH - 2),
            ")".repeat(MAX_DEPTH - 2)
        );
        assert!(parse_expr(&ok).is_ok());
        let minus = format!("{}x", "-".repeat(10_000));
        assert!(parse_expr(&minus).is_err());
    }

    #[test]
    fn an_assignment_names_its_target() {
        let (name, span, e) = parse_assignment("x' = x + tau * x_dot").unwrap();
        assert_eq!((name.as_str(), span), ("x'", 0..2));
        assert_eq!(show(&e), "(x Add (tau Mul x_dot))");
        assert!(parse_assignment("1 = x").is_err());
        assert!(parse_assignment("x + 1").is_err());
    }
}
