//! [`Predicate`]: the small language of `where = "..."` vertex selections.
//!
//! ```text
//! expr  := and ("or" and)*
//! and   := atom ("and" atom)*
//! atom  := "(" expr ")" | coord op number | number op coord
//! coord := "x" | "y" | "z"
//! op    := "<" | "<=" | ">" | ">=" | "=="
//! number: a decimal literal with optional sign, fraction and exponent (`-1`, `0.5`, `2e-3`)
//! ```
//!
//! `and` binds tighter than `or`. Comparisons hold within a tolerance `tol` (the scene uses
//! `1e-9 x` the diagonal of the mesh's bounding box, [`TOLERANCE`]), so that a coordinate that should be
//! exactly on a boundary but carries round-off is still selected:
//!
//! * `c <= a` holds when `c <= a + tol`, and `c >= a` when `c >= a - tol`;
//! * `c < a` holds when `c < a - tol` (clearly below), `c > a` when `c > a + tol`; so `<` is the exact
//!   complement of `>=`, and `>` of `<=`;
//! * `c == a` holds when `|c - a| <= tol`.

use nalgebra::Vector3;

/// The relative tolerance of comparisons: `tol = TOLERANCE x` the bounding-box diagonal of the mesh.
pub const TOLERANCE: f64 = 1e-9;

/// A parsed `where` predicate over a vertex position.
#[derive(Clone, Debug, PartialEq)]
pub enum Predicate {
    /// `coord op value`.
    Compare { axis: usize, op: Op, value: f64 },
    /// Both hold.
    And(Box<Predicate>, Box<Predicate>),
    /// Either holds.
    Or(Box<Predicate>, Box<Predicate>),
}

/// A comparison operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
}

/// Why a predicate does not parse: a message and the 0-based byte offset in the predicate text.
#[derive(Clone, Debug, PartialEq)]
pub struct PredicateError {
    pub offset: usize,
    pub message: String,
}

impl Predicate {
    /// Parses `text`.
    ///
    /// # Errors
    /// [`PredicateError`] naming the offset of the first token that does not fit the grammar.
    pub fn parse(text: &str) -> Result<Predicate, PredicateError> {
        let tokens = lex(text)?;
        let mut p = Parser {
            tokens: &tokens,
            pos: 0,
            end: text.len(),
        };
        if tokens.is_empty() {
            return Err(PredicateError {
                offset: 0,
                message: "empty predicate; write a comparison such as `x <= 0.0`".into(),
            });
        }
        let e = p.or()?;
        if let Some(t) = p.peek() {
            return Err(PredicateError {
                offset: t.offset,
                message: format!(
                    "unexpected `{}` after a complete predicate; join comparisons with `and` or `or`",
                    t.text
                ),
            });
        }
        Ok(e)
    }

    /// Whether `p` satisfies the predicate with comparison tolerance `tol` (see the module docs).
    pub fn holds(&self, p: &Vector3<f64>, tol: f64) -> bool {
        match self {
            Predicate::Compare { axis, op, value } => {
                let c = p[*axis];
                match op {
                    Op::Le => c <= value + tol,
                    Op::Ge => c >= value - tol,
                    Op::Lt => c < value - tol,
                    Op::Gt => c > value + tol,
                    Op::Eq => (c - value).abs() <= tol,
                }
            }
            Predicate::And(a, b) => a.holds(p, tol) && b.holds(p, tol),
            Predicate::Or(a, b) => a.holds(p, tol) || b.holds(p, tol),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Coord(usize),
    Op(Op),
    Number(f64),
    And,
    Or,
    Open,
    Close,
}

#[derive(Clone, Debug)]
struct Token<'t> {
    kind: Kind,
    offset: usize,
    text: &'t str,
}

fn lex<'t>(text: &'t str) -> Result<Vec<Token<'t>>, PredicateError> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        let push = |out: &mut Vec<Token<'t>>, kind, end| {
            out.push(Token {
                kind,
                offset: start,
                text: &text[start..end],
            })
        };
        match c {
            b' ' | b'\t' => i += 1,
            b'(' => {
                push(&mut out, Kind::Open, i + 1);
                i += 1
            }
            b')' => {
                push(&mut out, Kind::Close, i + 1);
                i += 1
            }
            b'<' | b'>' | b'=' | b'!' => {
                let two = bytes.get(i + 1) == Some(&b'=');
                let op = match (c, two) {
                    (b'<', false) => Op::Lt,
                    (b'<', true) => Op::Le,
                    (b'>', false) => Op::Gt,
                    (b'>', true) => Op::Ge,
                    (b'=', true) => Op::Eq,
                    _ => {
                        return Err(PredicateError {
                            offset: i,
                            message: format!(
                                "`{}` is not an operator; use <, <=, >, >= or ==",
                                &text[i..i + if two { 2 } else { 1 }]
                            ),
                        });
                    }
                };
                let end = i + if two { 2 } else { 1 };
                push(&mut out, Kind::Op(op), end);
                i = end;
            }
            b'0'..=b'9' | b'.' | b'-' | b'+' => {
                let mut j = i + 1;
                while j < bytes.len() {
                    let d = bytes[j];
                    let exp_sign = (d == b'-' || d == b'+') && matches!(bytes[j - 1], b'e' | b'E');
                    if d.is_ascii_digit() || d == b'.' || d == b'e' || d == b'E' || exp_sign {
                        j += 1;
                    } else {
                        break;
                    }
                }
                let lit = &text[i..j];
                match lit.parse::<f64>() {
                    Ok(v) if v.is_finite() => push(&mut out, Kind::Number(v), j),
                    _ => {
                        return Err(PredicateError {
                            offset: i,
                            message: format!("`{lit}` is not a finite number"),
                        });
                    }
                }
                i = j;
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let mut j = i + 1;
                while j < bytes.len() && (bytes[j].is_ascii_alphanumeric() || bytes[j] == b'_') {
                    j += 1;
                }
                let word = &text[i..j];
                let kind = match word {
                    "x" => Kind::Coord(0),
                    "y" => Kind::Coord(1),
                    "z" => Kind::Coord(2),
                    "and" => Kind::And,
                    "or" => Kind::Or,
                    _ => {
                        let hint = match word {
                            "AND" | "And" | "&&" => "; write `and`",
                            "OR" | "Or" => "; write `or`",
                            "X" | "Y" | "Z" => "; coordinates are lower case",
                            _ => "",
                        };
                        return Err(PredicateError {
                            offset: i,
                            message: format!(
                                "unknown word `{word}`; a predicate uses x, y, z, numbers, \
                                 <, <=, >, >=, ==, and, or and parentheses{hint}"
                            ),
                        });
                    }
                };
                push(&mut out, kind, j);
                i = j;
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('?');
                return Err(PredicateError {
                    offset: i,
                    message: format!(
                        "unexpected character `{ch}`; a predicate uses x, y, z, numbers, <, <=, >, >=, ==, \
                         and, or and parentheses"
                    ),
                });
            }
        }
    }
    Ok(out)
}

struct Parser<'p, 't> {
    tokens: &'p [Token<'t>],
    pos: usize,
    end: usize,
}

impl Parser<'_, '_> {
    fn peek(&self) -> Option<&Token<'_>> {
        self.tokens.get(self.pos)
    }

    fn next(&mut self, expected: &str) -> Result<Token<'_>, PredicateError> {
        let t = self.tokens.get(self.pos).cloned().ok_or(PredicateError {
            offset: self.end,
            message: format!("the predicate ends where {expected} is expected"),
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn or(&mut self) -> Result<Predicate, PredicateError> {
        let mut left = self.and()?;
        while self.peek().is_some_and(|t| t.kind == Kind::Or) {
            self.pos += 1;
            let right = self.and()?;
            left = Predicate::Or(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn and(&mut self) -> Result<Predicate, PredicateError> {
        let mut left = self.atom()?;
        while self.peek().is_some_and(|t| t.kind == Kind::And) {
            self.pos += 1;
            let right = self.atom()?;
            left = Predicate::And(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn atom(&mut self) -> Result<Predicate, PredicateError> {
        let t = self.next("a comparison or `(`")?;
        match t.kind {
            Kind::Open => {
                let e = self.or()?;
                let c = self.next("`)`")?;
                if c.kind != Kind::Close {
                    return Err(PredicateError {
                        offset: c.offset,
                        message: format!("expected `)`, found `{}`", c.text),
                    });
                }
                Ok(e)
            }
            Kind::Coord(axis) => {
                let op = self.op()?;
                let n = self.next("a number")?;
                match n.kind {
                    Kind::Number(value) => Ok(Predicate::Compare { axis, op, value }),
                    _ => Err(PredicateError {
                        offset: n.offset,
                        message: format!(
                            "expected a number after the operator, found `{}` (compare a coordinate with \
                             a number)",
                            n.text
                        ),
                    }),
                }
            }
            Kind::Number(value) => {
                let op = self.op()?;
                let c = self.next("x, y or z")?;
                match c.kind {
                    // `a op c` is `c op' a` with the operator mirrored.
                    Kind::Coord(axis) => Ok(Predicate::Compare {
                        axis,
                        op: match op {
                            Op::Lt => Op::Gt,
                            Op::Le => Op::Ge,
                            Op::Gt => Op::Lt,
                            Op::Ge => Op::Le,
                            Op::Eq => Op::Eq,
                        },
                        value,
                    }),
                    _ => Err(PredicateError {
                        offset: c.offset,
                        message: format!("expected x, y or z, found `{}`", c.text),
                    }),
                }
            }
            _ => Err(PredicateError {
                offset: t.offset,
                message: format!(
                    "expected a comparison such as `x <= 0.0` or `(`, found `{}`",
                    t.text
                ),
            }),
        }
    }

    fn op(&mut self) -> Result<Op, PredicateError> {
        let t = self.next("an operator")?;
        match t.kind {
            Kind::Op(op) => Ok(op),
            _ => Err(PredicateError {
                offset: t.offset,
                message: format!("expected <, <=, >, >= or ==, found `{}`", t.text),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_mirroring() {
        let p = Predicate::parse("x < 0.1 or x > 0.9 and y >= 1").unwrap();
        assert!(matches!(p, Predicate::Or(..)));
        let q = Predicate::parse("0.5 <= x").unwrap();
        assert_eq!(
            q,
            Predicate::Compare {
                axis: 0,
                op: Op::Ge,
                value: 0.5
            }
        );
        assert!(Predicate::parse("(x <= 0").is_err());
        assert_eq!(Predicate::parse("x <= 0 and").unwrap_err().offset, 10);
        assert_eq!(Predicate::parse("x => 0").unwrap_err().offset, 2);
    }
}
