//! Functions from text: a small expression language for f(x, y) and
//! f(x, y, z), parsed once into an [`Expr`] tree.
//!
//! Grammar (usual precedence; `^` binds tightest and groups to the right,
//! so `-x^2` is `-(x^2)` and `2^3^2` is `2^9`):
//!
//! ```text
//! sum     := product (('+' | '-') product)*
//! product := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?
//! primary := number | 'x' | 'y' | 'z' | 'pi' | 'e'
//!          | name '(' sum (',' sum)* ')' | '(' sum ')'
//! ```
//!
//! A number written directly against a name or `(` multiplies it (`2x`,
//! `2pi`, `3(x + 1)`); elsewhere multiplication needs its `*`.
//!
//! Functions: `sin cos tan asin acos atan exp ln log sqrt abs floor` of one
//! argument (`ln` is the natural logarithm, `log` the base-10 one) and
//! `atan2(y, x) min max pow` of two.
//!
//! ```
//! use gputess::implicit::Expr;
//! let f = Expr::parse("x^2 + y^2 - 36")?;
//! assert_eq!(f.value([6.0, 0.0, 0.0]), 0.0);
//! let (value, gradient) = f.jet([3.0, 4.0, 0.0]);
//! assert_eq!((value, gradient), (-11.0, [6.0, 8.0, 0.0]));
//!
//! let error = Expr::parse("x^2 + y^^2").unwrap_err();
//! assert_eq!(error.column(), 9); // the second `^`
//! # Ok::<(), gputess::implicit::ExprError>(())
//! ```

use std::fmt;

/// Deepest nesting the parser accepts (parentheses, unary signs, calls and
/// right-nested powers all count): a bound on its recursion, so that a
/// hostile input cannot overflow the stack.
pub const MAX_NESTING: usize = 200;

/// Most nodes in one expression: the generated kernel evaluates every node
/// (with its gradient) in straight-line code, which must stay small enough
/// for a shader compiler.
pub const MAX_NODES: usize = 4096;

/// A variable of an implicit function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// The first coordinate.
    X,
    /// The second coordinate.
    Y,
    /// The third coordinate (3D functions only).
    Z,
}

impl Var {
    /// 0, 1, 2 for x, y, z.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A function of one argument (or unary minus).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unary {
    /// `-a`.
    Neg,
    /// `sin a`.
    Sin,
    /// `cos a`.
    Cos,
    /// `tan a` (undefined at odd multiples of pi/2).
    Tan,
    /// `asin a`, on [-1, 1].
    Asin,
    /// `acos a`, on [-1, 1].
    Acos,
    /// `atan a`.
    Atan,
    /// `e^a`.
    Exp,
    /// Natural logarithm, on a > 0.
    Ln,
    /// Base-10 logarithm, on a > 0.
    Log,
    /// Square root, on a >= 0.
    Sqrt,
    /// `|a|`.
    Abs,
    /// The largest integer <= a.
    Floor,
}

/// An operator or function of two arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Binary {
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a * b`.
    Mul,
    /// `a / b` (undefined where b = 0).
    Div,
    /// `a ^ b` or `pow(a, b)`: repeated multiplication for an integer
    /// constant exponent (any a), `exp(b ln a)` otherwise (a > 0, or a = 0
    /// with b > 0).
    Pow,
    /// `atan2(a, b)`: the angle of the point (b, a), in (-pi, pi].
    Atan2,
    /// `min(a, b)`.
    Min,
    /// `max(a, b)`.
    Max,
}

/// A parsed expression: a tree of numbers, variables and operations.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A constant (numbers, `pi`, `e`).
    Number(f64),
    /// `x`, `y` or `z`.
    Var(Var),
    /// A function of one argument.
    Unary(Unary, Box<Expr>),
    /// An operator or a function of two arguments.
    Binary(Binary, Box<Expr>, Box<Expr>),
}

/// What is wrong with an expression's text, with the 1-based column (in
/// characters) where it was found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ExprError {
    /// A character that starts no token.
    #[error("column {column}: unexpected character `{found}`")]
    UnexpectedChar {
        /// 1-based column.
        column: usize,
        /// The character.
        found: char,
    },
    /// A token where something else was expected.
    #[error("column {column}: expected {expected}, found {found}")]
    Expected {
        /// 1-based column of the token found.
        column: usize,
        /// What the grammar allows here.
        expected: String,
        /// The token found (or "the end").
        found: String,
    },
    /// A name that is neither a variable, a constant nor a function.
    #[error("column {column}: unknown name `{name}`{}", suggestion.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default())]
    UnknownName {
        /// 1-based column.
        column: usize,
        /// The name.
        name: String,
        /// The closest known name, if any is close.
        suggestion: Option<String>,
    },
    /// A function called with the wrong number of arguments.
    #[error("column {column}: `{name}` takes {expected} argument{}, found {found}", if *expected == 1 { "" } else { "s" })]
    Arity {
        /// 1-based column of the function's name.
        column: usize,
        /// The function.
        name: String,
        /// Arguments it takes.
        expected: usize,
        /// Arguments given.
        found: usize,
    },
    /// A number that is not finite in f64 (e.g. `1e999`).
    #[error("column {column}: the number `{text}` is not finite")]
    NonFiniteNumber {
        /// 1-based column.
        column: usize,
        /// The number's text.
        text: String,
    },
    /// Nesting deeper than [`MAX_NESTING`].
    #[error("column {column}: nested more than {max} levels deep")]
    TooDeep {
        /// 1-based column where the limit was passed.
        column: usize,
        /// The limit.
        max: usize,
    },
    /// More nodes than [`MAX_NODES`].
    #[error("the expression has {nodes} operations and operands; at most {max} are supported")]
    TooLarge {
        /// Nodes in the expression.
        nodes: usize,
        /// The limit.
        max: usize,
    },
    /// A variable the function does not have (`z` in a 2D function).
    #[error("column {column}: `{name}` is not a variable of a function of {variables}")]
    VariableNotAllowed {
        /// 1-based column of its first use.
        column: usize,
        /// The variable.
        name: String,
        /// The variables allowed, e.g. `(x, y)`.
        variables: &'static str,
    },
    /// An empty expression.
    #[error("the expression is empty")]
    Empty,
}

impl ExprError {
    /// The 1-based column of the problem (0 for problems of the whole
    /// expression: empty, too large).
    pub fn column(&self) -> usize {
        match self {
            ExprError::UnexpectedChar { column, .. }
            | ExprError::Expected { column, .. }
            | ExprError::UnknownName { column, .. }
            | ExprError::Arity { column, .. }
            | ExprError::NonFiniteNumber { column, .. }
            | ExprError::TooDeep { column, .. }
            | ExprError::VariableNotAllowed { column, .. } => *column,
            ExprError::TooLarge { .. } | ExprError::Empty => 0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Op(char),
    End,
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Token::Number(v) => write!(f, "the number {v:?}"),
            Token::Name(n) => write!(f, "`{n}`"),
            Token::Op(c) => write!(f, "`{c}`"),
            Token::End => write!(f, "the end"),
        }
    }
}

/// Tokens with their 1-based columns.
fn tokenize(text: &str) -> Result<Vec<(Token, usize)>, ExprError> {
    let chars: Vec<char> = text.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let column = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            // An exponent only when digits follow it: `2e` is 2 times e.
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let literal: String = chars[start..i].iter().collect();
            let value: f64 = literal.parse().map_err(|_| ExprError::Expected {
                column,
                expected: "a number".into(),
                found: format!("`{literal}`"),
            })?;
            if !value.is_finite() {
                return Err(ExprError::NonFiniteNumber {
                    column,
                    text: literal,
                });
            }
            tokens.push((Token::Number(value), column));
            // A number written against a name or `(` multiplies it: `2x`,
            // `2pi`, `3(x + 1)`.
            if chars
                .get(i)
                .is_some_and(|c| c.is_alphabetic() || *c == '_' || *c == '(')
            {
                tokens.push((Token::Op('*'), i + 1));
            }
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            tokens.push((Token::Name(chars[start..i].iter().collect()), column));
        } else if "+-*/^(),".contains(c) {
            tokens.push((Token::Op(c), column));
            i += 1;
        } else {
            return Err(ExprError::UnexpectedChar { column, found: c });
        }
    }
    tokens.push((Token::End, chars.len() + 1));
    Ok(tokens)
}

const FUNCTIONS_1: [(&str, Unary); 12] = [
    ("sin", Unary::Sin),
    ("cos", Unary::Cos),
    ("tan", Unary::Tan),
    ("asin", Unary::Asin),
    ("acos", Unary::Acos),
    ("atan", Unary::Atan),
    ("exp", Unary::Exp),
    ("ln", Unary::Ln),
    ("log", Unary::Log),
    ("sqrt", Unary::Sqrt),
    ("abs", Unary::Abs),
    ("floor", Unary::Floor),
];

const FUNCTIONS_2: [(&str, Binary); 4] = [
    ("atan2", Binary::Atan2),
    ("min", Binary::Min),
    ("max", Binary::Max),
    ("pow", Binary::Pow),
];

/// Every name the language knows, for suggestions.
fn known_names() -> impl Iterator<Item = &'static str> {
    ["x", "y", "z", "pi", "e"]
        .into_iter()
        .chain(FUNCTIONS_1.iter().map(|(n, _)| *n))
        .chain(FUNCTIONS_2.iter().map(|(n, _)| *n))
}

/// Edit distance (insertions, deletions, substitutions).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

/// The known name closest to `name`, if within a third of its length
/// (at least one edit).
fn suggest(name: &str) -> Option<String> {
    let lower = name.to_lowercase();
    let best = known_names().min_by_key(|k| (edit_distance(&lower, k), k.len()))?;
    let distance = edit_distance(&lower, best);
    (distance <= (name.chars().count() / 3).max(1)).then(|| best.to_string())
}

struct Parser {
    tokens: Vec<(Token, usize)>,
    at: usize,
    depth: usize,
}

impl Parser {
    fn peek(&self) -> &Token {
        &self.tokens[self.at].0
    }

    fn column(&self) -> usize {
        self.tokens[self.at].1
    }

    fn expected(&self, what: &str) -> ExprError {
        ExprError::Expected {
            column: self.column(),
            expected: what.into(),
            found: self.peek().to_string(),
        }
    }

    fn descend(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(ExprError::TooDeep {
                column: self.column(),
                max: MAX_NESTING,
            });
        }
        Ok(())
    }

    fn sum(&mut self) -> Result<Expr, ExprError> {
        let mut left = self.product()?;
        while let Token::Op(c @ ('+' | '-')) = *self.peek() {
            self.at += 1;
            let right = self.product()?;
            let op = if c == '+' { Binary::Add } else { Binary::Sub };
            left = Expr::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn product(&mut self) -> Result<Expr, ExprError> {
        let mut left = self.unary()?;
        while let Token::Op(c @ ('*' | '/')) = *self.peek() {
            self.at += 1;
            let right = self.unary()?;
            let op = if c == '*' { Binary::Mul } else { Binary::Div };
            left = Expr::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Expr, ExprError> {
        self.descend()?;
        let result = match *self.peek() {
            Token::Op('-') => {
                self.at += 1;
                self.unary().map(|e| match e {
                    Expr::Number(v) => Expr::Number(-v),
                    e => Expr::Unary(Unary::Neg, Box::new(e)),
                })
            }
            Token::Op('+') => {
                self.at += 1;
                self.unary()
            }
            _ => self.power(),
        };
        self.depth -= 1;
        result
    }

    fn power(&mut self) -> Result<Expr, ExprError> {
        let base = self.primary()?;
        if *self.peek() == Token::Op('^') {
            self.at += 1;
            let exponent = self.unary()?;
            return Ok(Expr::Binary(
                Binary::Pow,
                Box::new(base),
                Box::new(exponent),
            ));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<Expr, ExprError> {
        const OPERAND: &str = "a number, a name, `(` or `-`";
        let column = self.column();
        match self.peek().clone() {
            Token::Number(v) => {
                self.at += 1;
                Ok(Expr::Number(v))
            }
            Token::Op('(') => {
                // The nesting is counted where every level passes, in
                // `unary`: once per visible level.
                self.at += 1;
                let inner = self.sum()?;
                if *self.peek() != Token::Op(')') {
                    return Err(self.expected("`)` or an operator"));
                }
                self.at += 1;
                Ok(inner)
            }
            Token::Name(name) => {
                self.at += 1;
                match name.as_str() {
                    "x" => return Ok(Expr::Var(Var::X)),
                    "y" => return Ok(Expr::Var(Var::Y)),
                    "z" => return Ok(Expr::Var(Var::Z)),
                    "pi" => return Ok(Expr::Number(std::f64::consts::PI)),
                    "e" => return Ok(Expr::Number(std::f64::consts::E)),
                    _ => {}
                }
                let one = FUNCTIONS_1.iter().find(|(n, _)| *n == name);
                let two = FUNCTIONS_2.iter().find(|(n, _)| *n == name);
                if one.is_none() && two.is_none() {
                    return Err(ExprError::UnknownName {
                        column,
                        suggestion: suggest(&name),
                        name,
                    });
                }
                if *self.peek() != Token::Op('(') {
                    return Err(self.expected(&format!("`(` after the function `{name}`")));
                }
                self.at += 1;
                let mut args = vec![self.sum()?];
                while *self.peek() == Token::Op(',') {
                    self.at += 1;
                    args.push(self.sum()?);
                }
                if *self.peek() != Token::Op(')') {
                    return Err(self.expected("`,`, `)` or an operator"));
                }
                self.at += 1;
                let expected = if one.is_some() { 1 } else { 2 };
                if args.len() != expected {
                    return Err(ExprError::Arity {
                        column,
                        name,
                        expected,
                        found: args.len(),
                    });
                }
                let mut args = args.into_iter().map(Box::new);
                let (a, b) = (args.next(), args.next());
                Ok(match (one, two, a, b) {
                    (Some((_, op)), _, Some(a), _) => Expr::Unary(*op, a),
                    (_, Some((_, op)), Some(a), Some(b)) => Expr::Binary(*op, a, b),
                    _ => unreachable!("argument count checked above"),
                })
            }
            _ => Err(self.expected(OPERAND)),
        }
    }
}

impl Expr {
    /// Parses `text` (see the module's grammar). Errors name the column.
    pub fn parse(text: &str) -> Result<Expr, ExprError> {
        let tokens = tokenize(text)?;
        if tokens.len() == 1 {
            return Err(ExprError::Empty);
        }
        let mut parser = Parser {
            tokens,
            at: 0,
            depth: 0,
        };
        let expr = parser.sum()?;
        if *parser.peek() != Token::End {
            let what = if matches!(parser.peek(), Token::Op(')')) {
                "an operator (this `)` closes nothing)"
            } else {
                "an operator or the end"
            };
            return Err(parser.expected(what));
        }
        let nodes = expr.node_count();
        if nodes > MAX_NODES {
            return Err(ExprError::TooLarge {
                nodes,
                max: MAX_NODES,
            });
        }
        Ok(expr)
    }

    /// Parses a function of (x, y): `z` is refused, with its column.
    pub fn parse_2d(text: &str) -> Result<Expr, ExprError> {
        let expr = Expr::parse(text)?;
        if expr.uses(Var::Z) {
            let column = first_column_of(text, "z").unwrap_or(0);
            return Err(ExprError::VariableNotAllowed {
                column,
                name: "z".into(),
                variables: "(x, y)",
            });
        }
        Ok(expr)
    }

    /// Nodes in the tree.
    pub fn node_count(&self) -> usize {
        match self {
            Expr::Number(_) | Expr::Var(_) => 1,
            Expr::Unary(_, a) => 1 + a.node_count(),
            Expr::Binary(_, a, b) => 1 + a.node_count() + b.node_count(),
        }
    }

    /// Whether `var` occurs.
    pub fn uses(&self, var: Var) -> bool {
        match self {
            Expr::Number(_) => false,
            Expr::Var(v) => *v == var,
            Expr::Unary(_, a) => a.uses(var),
            Expr::Binary(_, a, b) => a.uses(var) || b.uses(var),
        }
    }

    /// The value at `p` = (x, y, z) in f64; NaN outside the domain
    /// (`sqrt(-1)`, `ln 0`, `1/0`, ...) and where it overflows.
    pub fn value(&self, p: [f64; 3]) -> f64 {
        // An undefined operand makes the whole undefined, even where IEEE
        // functions would forget it (1^NaN = 1, min(NaN, 2) = 2).
        let v = match self {
            Expr::Number(v) => *v,
            Expr::Var(v) => p[v.index()],
            Expr::Unary(op, a) => unary_value(*op, a.value(p)),
            Expr::Binary(op, a, b) => {
                let u = a.value(p);
                if u.is_nan() {
                    return f64::NAN;
                }
                match (op, integer_exponent(b)) {
                    (Binary::Pow, Some(n)) => u.powi(n),
                    _ => {
                        let w = b.value(p);
                        if w.is_nan() {
                            return f64::NAN;
                        }
                        binary_value(*op, u, w)
                    }
                }
            }
        };
        if v.is_finite() {
            v
        } else {
            f64::NAN
        }
    }

    /// The value and gradient (d/dx, d/dy, d/dz) at `p`, by forward
    /// differentiation; NaN where [`Expr::value`] is, and where the
    /// function is not differentiable in a way no one-sided choice fixes
    /// (`sqrt` at 0). Kinks take one side: `abs'(0) = 0`, `min` and `max`
    /// follow their first argument on ties, `floor' = 0`.
    pub fn jet(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let (v, g) = self.jet_raw(p);
        if v.is_finite() && g.iter().all(|c| c.is_finite()) {
            (v, g)
        } else {
            (f64::NAN, [f64::NAN; 3])
        }
    }

    fn jet_raw(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let scale = |g: [f64; 3], s: f64| g.map(|c| c * s);
        let combine = |a: [f64; 3], sa: f64, b: [f64; 3], sb: f64| {
            [
                a[0] * sa + b[0] * sb,
                a[1] * sa + b[1] * sb,
                a[2] * sa + b[2] * sb,
            ]
        };
        match self {
            Expr::Number(v) => (*v, [0.0; 3]),
            Expr::Var(v) => {
                let mut g = [0.0; 3];
                g[v.index()] = 1.0;
                (p[v.index()], g)
            }
            Expr::Unary(op, a) => {
                let (u, du) = a.jet_raw(p);
                if !u.is_finite() {
                    return (f64::NAN, [f64::NAN; 3]);
                }
                let v = unary_value(*op, u);
                let d = match op {
                    Unary::Neg => -1.0,
                    Unary::Sin => u.cos(),
                    Unary::Cos => -u.sin(),
                    Unary::Tan => 1.0 + v * v,
                    Unary::Asin => 1.0 / (1.0 - u * u).sqrt(),
                    Unary::Acos => -1.0 / (1.0 - u * u).sqrt(),
                    Unary::Atan => 1.0 / (1.0 + u * u),
                    Unary::Exp => v,
                    Unary::Ln => 1.0 / u,
                    Unary::Log => 1.0 / (u * std::f64::consts::LN_10),
                    Unary::Sqrt => 0.5 / v,
                    Unary::Abs => {
                        if u > 0.0 {
                            1.0
                        } else if u < 0.0 {
                            -1.0
                        } else {
                            0.0
                        }
                    }
                    Unary::Floor => 0.0,
                };
                (v, scale(du, d))
            }
            Expr::Binary(op, a, b) => {
                let (u, du) = a.jet_raw(p);
                // As in `value`: an undefined (or overflowed) operand stays
                // undefined.
                if !u.is_finite() {
                    return (f64::NAN, [f64::NAN; 3]);
                }
                if let (Binary::Pow, Some(n)) = (op, integer_exponent(b)) {
                    let d = if n == 0 {
                        0.0
                    } else {
                        f64::from(n) * u.powi(n - 1)
                    };
                    return (u.powi(n), scale(du, d));
                }
                let (w, dw) = b.jet_raw(p);
                if !w.is_finite() {
                    return (f64::NAN, [f64::NAN; 3]);
                }
                let v = binary_value(*op, u, w);
                let g = match op {
                    Binary::Add => combine(du, 1.0, dw, 1.0),
                    Binary::Sub => combine(du, 1.0, dw, -1.0),
                    Binary::Mul => combine(du, w, dw, u),
                    Binary::Div => combine(du, 1.0 / w, dw, -u / (w * w)),
                    Binary::Pow => {
                        let v = real_pow(u, w);
                        // d(u^w) = w u^(w-1) du + ln(u) u^w dw; at u = 0
                        // (w > 0) the second term's limit is 0.
                        let log_term = if u > 0.0 { u.ln() * v } else { 0.0 };
                        return (v, combine(du, w * real_pow(u, w - 1.0), dw, log_term));
                    }
                    Binary::Atan2 => {
                        let r2 = u * u + w * w;
                        combine(du, w / r2, dw, -u / r2)
                    }
                    Binary::Min => {
                        if u <= w {
                            du
                        } else {
                            dw
                        }
                    }
                    Binary::Max => {
                        if u >= w {
                            du
                        } else {
                            dw
                        }
                    }
                };
                (v, g)
            }
        }
    }
}

/// The exponent of `a ^ n` when `n` is an integer constant of modest size
/// (evaluated by repeated multiplication, so that negative bases work).
pub(crate) fn integer_exponent(exponent: &Expr) -> Option<i32> {
    match exponent {
        Expr::Number(v) if v.fract() == 0.0 && v.abs() <= 64.0 => Some(*v as i32),
        _ => None,
    }
}

/// `a^b` for a real exponent: defined for a > 0, and a = 0 with b > 0.
pub(crate) fn real_pow(a: f64, b: f64) -> f64 {
    if a > 0.0 || (a == 0.0 && b > 0.0) {
        a.powf(b)
    } else {
        f64::NAN
    }
}

pub(crate) fn unary_value(op: Unary, a: f64) -> f64 {
    match op {
        Unary::Neg => -a,
        Unary::Sin => a.sin(),
        Unary::Cos => a.cos(),
        Unary::Tan => a.tan(),
        Unary::Asin => a.asin(),
        Unary::Acos => a.acos(),
        Unary::Atan => a.atan(),
        Unary::Exp => a.exp(),
        Unary::Ln => {
            if a > 0.0 {
                a.ln()
            } else {
                f64::NAN
            }
        }
        Unary::Log => {
            if a > 0.0 {
                a.log10()
            } else {
                f64::NAN
            }
        }
        Unary::Sqrt => a.sqrt(),
        Unary::Abs => a.abs(),
        Unary::Floor => a.floor(),
    }
}

pub(crate) fn binary_value(op: Binary, a: f64, b: f64) -> f64 {
    match op {
        Binary::Add => a + b,
        Binary::Sub => a - b,
        Binary::Mul => a * b,
        Binary::Div => {
            if b == 0.0 {
                f64::NAN
            } else {
                a / b
            }
        }
        Binary::Pow => real_pow(a, b),
        Binary::Atan2 => {
            if a == 0.0 && b == 0.0 {
                f64::NAN
            } else {
                a.atan2(b)
            }
        }
        Binary::Min => a.min(b),
        Binary::Max => a.max(b),
    }
}

/// The 1-based column of the first token `name` in `text`.
fn first_column_of(text: &str, name: &str) -> Option<usize> {
    tokenize(text).ok()?.into_iter().find_map(|(t, c)| match t {
        Token::Name(n) if n == name => Some(c),
        _ => None,
    })
}

impl fmt::Display for Expr {
    /// Fully parenthesised text that parses back to the same tree.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expr::Number(v) if v.is_sign_negative() => write!(f, "({v:?})"),
            Expr::Number(v) => write!(f, "{v:?}"),
            Expr::Var(Var::X) => write!(f, "x"),
            Expr::Var(Var::Y) => write!(f, "y"),
            Expr::Var(Var::Z) => write!(f, "z"),
            Expr::Unary(Unary::Neg, a) => write!(f, "(-{a})"),
            Expr::Unary(op, a) => {
                let name = FUNCTIONS_1
                    .iter()
                    .find(|(_, o)| o == op)
                    .map_or("?", |(n, _)| *n);
                write!(f, "{name}({a})")
            }
            Expr::Binary(op, a, b) => {
                let infix = match op {
                    Binary::Add => Some('+'),
                    Binary::Sub => Some('-'),
                    Binary::Mul => Some('*'),
                    Binary::Div => Some('/'),
                    Binary::Pow => Some('^'),
                    _ => None,
                };
                match infix {
                    Some(c) => write!(f, "({a} {c} {b})"),
                    None => {
                        let name = FUNCTIONS_2
                            .iter()
                            .find(|(_, o)| o == op)
                            .map_or("?", |(n, _)| *n);
                        write!(f, "{name}({a}, {b})")
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_associativity() {
        let at = |text: &str, x: f64, y: f64| Expr::parse(text).unwrap().value([x, y, 0.0]);
        assert_eq!(at("-x^2", 3.0, 0.0), -9.0);
        assert_eq!(at("2^3^2", 0.0, 0.0), 512.0);
        assert_eq!(at("2^-1", 0.0, 0.0), 0.5);
        assert_eq!(at("1 - 2 - 3", 0.0, 0.0), -4.0);
        assert_eq!(at("12 / 3 / 2", 0.0, 0.0), 2.0);
        assert_eq!(at("1 + 2 * 3", 0.0, 0.0), 7.0);
        assert_eq!(at("(x + y) * 2", 1.0, 2.0), 6.0);
        assert_eq!(at("atan2(y, x)", -1.0, 0.0), std::f64::consts::PI);
        assert_eq!(at("min(x, y) + max(x, y)", 4.0, -1.0), 3.0);
        assert_eq!(
            at("pow(x, 2) + 2e", 3.0, 0.0),
            9.0 + 2.0 * std::f64::consts::E
        );
        assert_eq!(at("1.5e2 + .5", 0.0, 0.0), 150.5);
        assert_eq!(at("log(1000) + ln(e)", 0.0, 0.0), 4.0);
        assert_eq!(at("floor(-0.5) + abs(-2)", 0.0, 0.0), 1.0);
        assert_eq!(at("(-2)^3", 0.0, 0.0), -8.0);
        assert!(at("(-2)^0.5", 0.0, 0.0).is_nan());
        assert!(at("sqrt(x)", -1.0, 0.0).is_nan());
        assert!(at("1 / x", 0.0, 0.0).is_nan());
        assert!(at("exp(x)", 1000.0, 0.0).is_nan());
    }

    #[test]
    fn display_round_trips() {
        for text in [
            "x^2 + y^2 - 36",
            "-x^-2 * sin(y) / (1 - cos(x + y))",
            "atan2(y, x - 1) + min(x, -3) - max(abs(y), floor(x)) + pow(x, 0.5)",
            "tan(asin(x / 9) + acos(y / 9)) - exp(ln(2)) * log(10) + sqrt(3) - 2^3^2",
        ] {
            let e = Expr::parse(text).unwrap();
            let again = Expr::parse(&e.to_string()).unwrap();
            assert_eq!(e, again, "{text} -> {e}");
        }
    }

    #[test]
    fn errors_name_the_column() {
        let error = Expr::parse("x^2 + y^^2").unwrap_err();
        assert_eq!(error.column(), 9, "{error}");
        assert!(error.to_string().contains("expected a number"), "{error}");
        let e = Expr::parse("x^2 + sine(y)").unwrap_err();
        assert_eq!(
            e,
            ExprError::UnknownName {
                column: 7,
                name: "sine".into(),
                suggestion: Some("sin".into())
            }
        );
        assert!(e.to_string().contains("did you mean `sin`"), "{e}");
        let e = Expr::parse("sqrtt(x) + qqqqqqq").unwrap_err();
        assert_eq!(e.column(), 1);
        let e = Expr::parse("qqqqqqq").unwrap_err();
        assert!(
            matches!(
                e,
                ExprError::UnknownName {
                    suggestion: None,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            Expr::parse("(x + 1"),
            Err(ExprError::Expected { column: 7, .. })
        ));
        assert!(matches!(
            Expr::parse("x + 1)"),
            Err(ExprError::Expected { column: 6, .. })
        ));
        assert!(matches!(
            Expr::parse("x $ 1"),
            Err(ExprError::UnexpectedChar {
                column: 3,
                found: '$'
            })
        ));
        assert!(matches!(
            Expr::parse("atan2(x)"),
            Err(ExprError::Arity {
                expected: 2,
                found: 1,
                ..
            })
        ));
        assert!(matches!(
            Expr::parse("sin(x, y)"),
            Err(ExprError::Arity {
                expected: 1,
                found: 2,
                ..
            })
        ));
        assert!(matches!(
            Expr::parse("sin x"),
            Err(ExprError::Expected { column: 5, .. })
        ));
        assert!(matches!(
            Expr::parse("1e999"),
            Err(ExprError::NonFiniteNumber { .. })
        ));
        assert!(matches!(Expr::parse("  "), Err(ExprError::Empty)));
        assert!(matches!(
            Expr::parse("x y"),
            Err(ExprError::Expected { column: 3, .. })
        ));
        assert!(matches!(
            Expr::parse_2d("x + y + z"),
            Err(ExprError::VariableNotAllowed { column: 9, .. })
        ));
    }

    #[test]
    fn limits_are_typed_errors() {
        let deep = format!("{}x{}", "(".repeat(100_000), ")".repeat(100_000));
        assert!(matches!(Expr::parse(&deep), Err(ExprError::TooDeep { .. })));
        let signs = format!("{}x", "-".repeat(100_000));
        assert!(matches!(
            Expr::parse(&signs),
            Err(ExprError::TooDeep { .. })
        ));
        let powers = vec!["x"; 100_000].join("^");
        assert!(matches!(
            Expr::parse(&powers),
            Err(ExprError::TooDeep { .. })
        ));
        let long = vec!["x"; MAX_NODES].join(" + ");
        assert!(matches!(
            Expr::parse(&long),
            Err(ExprError::TooLarge { .. })
        ));
        let fits = vec!["x"; MAX_NODES / 2].join(" + ");
        assert!(Expr::parse(&fits).is_ok());
    }

    /// Forward differentiation against central differences on a function
    /// that uses every operation.
    #[test]
    fn gradient_matches_differences() {
        let f = Expr::parse(
            "sin(x) * cos(y) + tan(x / 3) + asin(y / 4) - acos(x / 5) + atan(x * y) + exp(y / 2) \
             + ln(x + 3) + log(y + 3) + sqrt(x * x + 1) + abs(x - y) + atan2(y, x + 4) \
             + min(x, y) * max(x, 2 * y) + pow(x + 3, y) + x^3 / (y^2 + 1) + floor(x) * 0",
        )
        .unwrap();
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let p = [next() * 1.9, next() * 1.9, 0.0];
            let (v, g) = f.jet(p);
            assert_eq!(v, f.value(p));
            for axis in 0..2 {
                let h = 1e-6;
                let (mut a, mut b) = (p, p);
                a[axis] += h;
                b[axis] -= h;
                let numeric = (f.value(a) - f.value(b)) / (2.0 * h);
                // Central differences err by h^2 f'''/6 plus rounding
                // 2 u |f| / h: both far below 1e-5 here, unless a kink
                // (abs, min, max, floor) lies within h of p.
                let kink = (p[0] - p[1]).abs() < 2.0 * h
                    || (p[0] - 2.0 * p[1]).abs() < 2.0 * h
                    || p[0].fract().abs() < 2.0 * h;
                if !kink {
                    assert!(
                        (g[axis] - numeric).abs() < 1e-5 * (1.0 + numeric.abs()),
                        "{p:?} {axis}: {} vs {numeric}",
                        g[axis]
                    );
                }
            }
        }
    }
}
