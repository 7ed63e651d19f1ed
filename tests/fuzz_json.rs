//! Fuzz-style test of the JSON batch reader on the stable toolchain:
//! 100,000 generated and mutated documents from a seeded RNG. Every input
//! must come back as a batch or a typed error with a short message: no
//! panic, no hang, no garbage. Accepted batches are evaluated (under a
//! small output cap) and their JSON output must parse back strictly.

use gputess::{cpu, io, Error, EvalOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const CASES: usize = 100_000;

/// A random JSON number, mostly ordinary, sometimes extreme or malformed
/// for the format (huge exponents, negative zero, fractions where counts
/// go).
fn number(rng: &mut StdRng) -> String {
    match rng.random_range(0..200) {
        0 => "1e400".into(),
        1 => "-0".into(),
        2 => "1e-320".into(),
        3 => "4294967296".into(),
        4 => "0.5".into(),
        5 => "300000".into(),
        6..=9 => format!("{:e}", rng.random_range(-1e300..1e300)),
        10..=40 => format!("{}", rng.random_range(-5..40)),
        _ => format!("{}", rng.random_range(-10.0..10.0)),
    }
}

/// A sample count: mostly small, sometimes 0, negative, fractional or
/// large enough to cross the output cap.
fn count(rng: &mut StdRng) -> String {
    match rng.random_range(0..40) {
        0 => "0".into(),
        1 => "-3".into(),
        2 => "2.5".into(),
        3..=5 => "300000".into(),
        6 => number(rng),
        _ => format!("{}", rng.random_range(1..20)),
    }
}

fn array(rng: &mut StdRng, len: usize, item: &mut dyn FnMut(&mut StdRng) -> String) -> String {
    let items: Vec<String> = (0..len).map(|_| item(rng)).collect();
    format!("[{}]", items.join(", "))
}

/// Any JSON value, shallow: where the reader expects something else.
fn stray(rng: &mut StdRng) -> String {
    match rng.random_range(0..6) {
        0 => "null".into(),
        1 => "true".into(),
        2 => "\"text\"".into(),
        3 => "{}".into(),
        4 => "[]".into(),
        _ => number(rng),
    }
}

fn curve(rng: &mut StdRng) -> String {
    let points = if rng.random_bool(0.97) {
        rng.random_range(1..8)
    } else {
        0
    };
    let dimension = if rng.random_bool(0.9) {
        rng.random_range(1..=4)
    } else {
        rng.random_range(0..6)
    };
    let mut fields = Vec::new();
    if rng.random_bool(0.95) {
        let value = if rng.random_bool(0.05) {
            stray(rng)
        } else {
            array(rng, points, &mut |rng| {
                let d = if rng.random_bool(0.01) {
                    rng.random_range(0..6)
                } else {
                    dimension
                };
                array(rng, d, &mut number)
            })
        };
        fields.push(format!("\"points\": {value}"));
    }
    if rng.random_bool(0.3) {
        let n = if rng.random_bool(0.9) {
            points
        } else {
            rng.random_range(0..8)
        };
        let weight = |rng: &mut StdRng| match rng.random_range(0..50) {
            0 => number(rng),
            _ => format!("{}", rng.random_range(0.01..100.0)),
        };
        fields.push(format!("\"weights\": {}", array(rng, n, &mut { weight })));
    }
    match rng.random_range(0..5) {
        0 => {
            let n = rng.random_range(0..6);
            fields.push(format!(
                "\"params\": {}",
                array(rng, n, &mut |rng| format!(
                    "{}",
                    rng.random_range(-0.02..1.02)
                ))
            ));
        }
        1 => fields.push(format!("\"samples\": {}", count(rng))),
        2 if rng.random_bool(0.1) => fields.push(format!("\"samples\": {}", stray(rng))),
        _ => {}
    }
    if rng.random_bool(0.02) {
        fields.push("\"colour\": 1".into());
    }
    if rng.random_bool(0.02) && !fields.is_empty() {
        let again = fields[0].clone();
        fields.push(again);
    }
    // Fields in any order.
    for k in (1..fields.len()).rev() {
        fields.swap(k, rng.random_range(0..=k));
    }
    format!("{{{}}}", fields.join(", "))
}

fn document(rng: &mut StdRng) -> String {
    let curves = rng.random_range(0..5);
    let mut fields = vec![format!("\"curves\": {}", array(rng, curves, &mut curve))];
    if rng.random_bool(0.7) {
        fields.push(format!("\"samples\": {}", count(rng)));
    }
    if rng.random_bool(0.5) {
        fields.reverse();
    }
    format!("{{{}}}", fields.join(", "))
}

/// One to three byte-level mutations: deletions, insertions of JSON's
/// structural characters (or any byte), duplicated spans, truncation.
fn mutate(rng: &mut StdRng, text: &str) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..=3) {
        if bytes.is_empty() {
            break;
        }
        let at = rng.random_range(0..bytes.len());
        match rng.random_range(0..5) {
            0 => {
                let end = (at + rng.random_range(1..8)).min(bytes.len());
                bytes.drain(at..end);
            }
            1 => {
                const STRUCTURAL: &[u8] = b"[]{},:\"0123456789.-eE \n";
                let b = STRUCTURAL[rng.random_range(0..STRUCTURAL.len())];
                bytes.insert(at, b);
            }
            2 => bytes.insert(at, rng.random()),
            3 => {
                let end = (at + rng.random_range(1..16)).min(bytes.len());
                let span = bytes[at..end].to_vec();
                bytes.splice(at..at, span);
            }
            _ => bytes.truncate(at),
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn the_json_reader_survives_100k_generated_and_mutated_documents() {
    let mut rng = StdRng::seed_from_u64(0xf022);
    let options = EvalOptions::new()
        .with_derivatives(true)
        .with_max_output_bytes(1 << 20);
    let (mut accepted, mut refused, mut capped) = (0usize, 0usize, 0usize);
    let start = std::time::Instant::now();
    for case in 0..CASES {
        let valid = document(&mut rng);
        let input = if case % 2 == 0 {
            valid
        } else {
            mutate(&mut rng, &valid)
        };
        let parsed = io::parse_batch(&input, None);
        // The streaming reader (what `gputess eval FILE` uses) agrees.
        let streamed = io::parse_batch_reader(input.as_bytes(), None);
        match (&parsed, &streamed) {
            (Ok(a), Ok(b)) => assert_eq!(a, b, "case {case}: text and stream differ\n{input}"),
            // serde_json's two readers can place an error a character
            // apart (the stream reads one ahead); the messages agree.
            (Err(Error::Json { message: a, .. }), Err(Error::Json { message: b, .. })) => {
                assert_eq!(a, b, "case {case}: text and stream differ\n{input}")
            }
            (Err(a), Err(b)) => assert_eq!(a, b, "case {case}: text and stream differ\n{input}"),
            _ => panic!("case {case}: text gave {parsed:?}, stream {streamed:?}\n{input}"),
        }
        match parsed {
            Ok(parsed) => {
                accepted += 1;
                let batch = parsed.batch;
                match cpu::evaluate(&batch, &options) {
                    Ok(result) => {
                        assert_eq!(result.positions().len(), batch.total_scalars());
                        let mut json = Vec::new();
                        io::write_json(&result, &mut json).expect("finite results print");
                        let back: serde_json::Value =
                            serde_json::from_slice(&json).expect("output is strict JSON");
                        assert_eq!(back["curves"].as_array().map(Vec::len), Some(batch.len()));
                    }
                    Err(Error::OutputTooLarge { .. }) => capped += 1,
                    Err(Error::InvalidCurve { .. }) => {}
                    Err(e) => panic!("case {case}: evaluation failed untyped: {e:?}\n{input}"),
                }
            }
            Err(e) => {
                refused += 1;
                let message = e.to_string();
                assert!(
                    matches!(e, Error::Json { .. } | Error::InvalidCurve { .. }),
                    "case {case}: unexpected error kind {e:?}\n{input}"
                );
                assert!(
                    !message.is_empty() && message.len() < 400,
                    "case {case}: message of {} characters: {message}",
                    message.len()
                );
            }
        }
    }
    let elapsed = start.elapsed();
    eprintln!(
        "{CASES} documents in {:.2} s: {accepted} accepted ({capped} over the 1 MiB output cap), {refused} refused with typed errors",
        elapsed.as_secs_f64()
    );
    // The generator must reach both outcomes in earnest.
    assert!(
        accepted > CASES / 5 && refused > CASES / 4 && capped > 100,
        "{accepted} accepted, {refused} refused, {capped} capped"
    );
}
