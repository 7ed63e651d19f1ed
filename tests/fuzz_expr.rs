//! Fuzz-style test of the expression parser on the stable toolchain:
//! 100,000 generated and mutated expressions from a seeded RNG. Every
//! input must parse or come back as a typed error whose column lies in
//! the text: no panic, no hang. Accepted expressions must print back to
//! the same tree, evaluate (value, gradient, interval) without panicking
//! with their values inside their intervals, and, for a sample of them,
//! generate WGSL that naga validates (or a typed refusal).

use gputess::implicit::{wgsl, Expr, ExprError, ImplicitError, Interval};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const CASES: usize = 100_000;

const ATOMS: [&str; 12] = [
    "x", "y", "z", "pi", "e", "1", "2.5", "0", "1e3", ".5", "1e-300", "7",
];
const UNARY: [&str; 12] = [
    "sin", "cos", "tan", "asin", "acos", "atan", "exp", "ln", "log", "sqrt", "abs", "floor",
];
const BINARY: [&str; 4] = ["atan2", "min", "max", "pow"];
const OPS: [&str; 5] = ["+", "-", "*", "/", "^"];

/// A random well-formed expression of about `depth` levels.
fn expression(rng: &mut StdRng, depth: u32) -> String {
    if depth == 0 || rng.random_bool(0.25) {
        return ATOMS[rng.random_range(0..ATOMS.len())].to_string();
    }
    match rng.random_range(0..5) {
        0 => format!(
            "{}({})",
            UNARY[rng.random_range(0..UNARY.len())],
            expression(rng, depth - 1)
        ),
        1 => format!(
            "{}({}, {})",
            BINARY[rng.random_range(0..BINARY.len())],
            expression(rng, depth - 1),
            expression(rng, depth - 1)
        ),
        2 => format!("-{}", expression(rng, depth - 1)),
        3 => format!("({})", expression(rng, depth - 1)),
        _ => format!(
            "{} {} {}",
            expression(rng, depth - 1),
            OPS[rng.random_range(0..OPS.len())],
            expression(rng, depth - 1)
        ),
    }
}

/// Mutations: delete, duplicate or insert characters (some of them
/// outside ASCII), swap in a stray token.
fn mutate(rng: &mut StdRng, text: &str) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..4) {
        let at = rng.random_range(0..=chars.len());
        match rng.random_range(0..6) {
            0 if at < chars.len() => {
                chars.remove(at);
            }
            1 if at < chars.len() => {
                let c = chars[at];
                chars.insert(at, c);
            }
            2 => {
                let stray = [
                    '(', ')', ',', '^', '$', 'é', '∞', '.', 'E', '_', '\u{0}', ' ',
                ];
                chars.insert(at, stray[rng.random_range(0..stray.len())]);
            }
            3 => {
                for c in "sine(".chars().rev() {
                    chars.insert(at, c);
                }
            }
            4 => chars.truncate(at),
            _ => {
                for c in "1e999".chars().rev() {
                    chars.insert(at, c);
                }
            }
        }
    }
    chars.into_iter().collect()
}

#[test]
fn the_parser_survives_generated_and_mutated_expressions() {
    let mut rng = StdRng::seed_from_u64(0xfeed);
    let (mut accepted, mut refused, mut validated) = (0, 0, 0);
    for case in 0..CASES {
        let depth = rng.random_range(0..7);
        let valid = expression(&mut rng, depth);
        let text = if rng.random_bool(0.6) {
            mutate(&mut rng, &valid)
        } else {
            valid
        };
        match Expr::parse(&text) {
            Err(e) => {
                refused += 1;
                let length = text.chars().count();
                assert!(
                    e.column() <= length + 1,
                    "{text:?}: {e} (column past the end)"
                );
                if !matches!(e, ExprError::Empty | ExprError::TooLarge { .. }) {
                    assert!(e.column() >= 1, "{text:?}: {e}");
                }
                assert!(e.to_string().len() < 300, "{text:?}: {e}");
            }
            Ok(expr) => {
                accepted += 1;
                let again = Expr::parse(&expr.to_string())
                    .unwrap_or_else(|e| panic!("{text:?} prints as {expr}, which fails: {e}"));
                assert_eq!(again, expr, "{text:?}");
                let b = [
                    Interval::new(-1.5, 0.5),
                    Interval::new(0.25, 2.0),
                    Interval::new(-0.5, 0.5),
                ];
                let enclosure = expr.interval(&b);
                let jet = expr.interval_jet(&b);
                assert_eq!(jet.value, enclosure, "{text:?}");
                for k in 0..4 {
                    let s = f64::from(k) / 3.0;
                    let p = [-1.5 + 2.0 * s, 0.25 + 1.75 * s, -0.5 + s];
                    let v = expr.value(p);
                    let (w, _) = expr.jet(p);
                    assert!(v.is_nan() || w.is_nan() || v == w, "{text:?}: {v} vs {w}");
                    assert!(
                        v.is_nan() || enclosure.contains(v),
                        "{text:?} at {p:?}: {v} outside {enclosure:?}"
                    );
                }
                if case % 50 == 0 {
                    match wgsl::function_source(&expr, 3) {
                        Ok(source) => {
                            let module = format!("{source}\n@compute @workgroup_size(1) fn main() {{ let r = implicit_jet(vec3<f32>(0.5, 0.5, 0.5)); }}\n");
                            wgsl::validate(&module).unwrap_or_else(|e| panic!("{text:?}: {e}"));
                            validated += 1;
                        }
                        Err(ImplicitError::NumberOutOfGpuRange { .. }) => {}
                        Err(e) => panic!("{text:?}: {e}"),
                    }
                }
            }
        }
    }
    // Both outcomes are well represented, or the generator is broken.
    assert!(
        accepted > CASES / 5 && refused > CASES / 5,
        "{accepted} accepted, {refused} refused"
    );
    assert!(validated > 100, "{validated}");
}
