//! Fuzz-style test of the scene reader (no GPU needed): 20,000 mutations
//! of the example scene and generated scenes from a seeded RNG. Every
//! input must come back as a scene that passes `Scene::validate`, or as a
//! typed error with a short message: no panic, no hang.

use gputess::render::{parse_scene, Scene};
use gputess::Error;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const CASES: usize = 20_000;
const EXAMPLE: &str = include_str!("../examples/scene.json");

/// A value where the reader expects something else, or an extreme number.
fn stray(rng: &mut StdRng) -> &'static str {
    [
        "null",
        "true",
        "\"text\"",
        "{}",
        "[]",
        "[[]]",
        "1e400",
        "-1e308",
        "0",
        "-0",
        "1e-320",
        "NaN",
        "\"#zzzzzz\"",
        "[1, 2]",
        "[0.5, 0.5, 0.5, 2]",
        "-5",
        "4294967296",
    ][rng.random_range(0..17)]
}

/// The example with one byte changed, a range cut out, or a value swapped
/// for a stray one.
fn mutate(rng: &mut StdRng) -> String {
    let mut text = EXAMPLE.as_bytes().to_vec();
    match rng.random_range(0..4) {
        0 => {
            let at = rng.random_range(0..text.len());
            text[at] = b"{}[],:\"0123456789.-e#abz "[rng.random_range(0..25)];
        }
        1 => {
            let a = rng.random_range(0..text.len());
            let b = rng.random_range(a..text.len().min(a + 40));
            text.drain(a..b);
        }
        2 => text.truncate(rng.random_range(0..text.len())),
        _ => {
            // Replace one number or string token with a stray value.
            let starts: Vec<usize> = (1..text.len())
                .filter(|&i| {
                    (text[i].is_ascii_digit() || text[i] == b'"')
                        && matches!(text[i - 1], b' ' | b'[' | b':')
                })
                .collect();
            let at = starts[rng.random_range(0..starts.len())];
            let end = (at + 1..text.len())
                .find(|&i| matches!(text[i], b',' | b']' | b'}'))
                .unwrap_or(text.len());
            text.splice(at..end, stray(rng).bytes());
        }
    }
    String::from_utf8_lossy(&text).into_owned()
}

fn point(rng: &mut StdRng) -> String {
    let coordinate = |rng: &mut StdRng| match rng.random_range(0..20) {
        0 => stray(rng).to_string(),
        1 => format!("{:e}", rng.random_range(-1e300..1e300)),
        _ => format!("{}", rng.random_range(-10.0..10.0)),
    };
    let n = rng.random_range(0..5);
    let coords: Vec<String> = (0..n).map(|_| coordinate(rng)).collect();
    format!("[{}]", coords.join(", "))
}

/// A generated scene of random items with random fields.
fn generated(rng: &mut StdRng) -> String {
    let points = |rng: &mut StdRng| {
        let n = rng.random_range(0..6);
        let list: Vec<String> = (0..n).map(|_| point(rng)).collect();
        format!("[{}]", list.join(", "))
    };
    let mut items = Vec::new();
    for list in ["curves", "polylines", "points", "fills"] {
        if rng.random_bool(0.5) {
            let mut fields = vec![format!("\"points\": {}", points(rng))];
            for field in [
                "color",
                "width",
                "size",
                "weights",
                "closed",
                "cap",
                "join",
                "samples",
                "control_polygon",
            ] {
                if rng.random_bool(0.15) {
                    fields.push(format!("\"{field}\": {}", stray(rng)));
                }
            }
            items.push(format!("\"{list}\": [{{{}}}]", fields.join(", ")));
        }
    }
    if rng.random_bool(0.3) {
        let mode = ["\"3d\"", "\"plot\"", "\"4d\"", "1"][rng.random_range(0..4)];
        items.push(format!(
            "\"view\": {{\"mode\": {mode}, \"x\": {}, \"fov\": {}}}",
            point(rng),
            stray(rng)
        ));
    }
    if rng.random_bool(0.2) {
        items.push(format!(
            "\"surfaces\": [{{\"builtin\": \"teapot\", \"grid\": {}}}]",
            stray(rng)
        ));
    }
    format!("{{{}}}", items.join(", "))
}

#[test]
fn mutated_and_generated_scenes_give_a_scene_or_a_short_error() {
    let mut rng = StdRng::seed_from_u64(0x5ce4e);
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..CASES {
        let text = if case % 2 == 0 {
            mutate(&mut rng)
        } else {
            generated(&mut rng)
        };
        match parse_scene(&text, &base) {
            Ok(scene) => {
                let scene: Scene = scene;
                scene
                    .validate()
                    .unwrap_or_else(|e| panic!("accepted but invalid: {e}\n{text}"));
                accepted += 1;
            }
            Err(e) => {
                let message = e.to_string();
                assert!(
                    !message.is_empty() && message.len() < 600,
                    "{} bytes of message for\n{text}\n{message}",
                    message.len()
                );
                assert!(
                    matches!(
                        e,
                        Error::Json { .. }
                            | Error::InvalidScene { .. }
                            | Error::InvalidPatch { .. }
                            | Error::Io { .. }
                            | Error::Parse { .. }
                    ),
                    "unexpected error kind {e:?}"
                );
                refused += 1;
            }
        }
    }
    // Both outcomes are exercised, or the generator tests nothing.
    assert!(
        accepted > 1000 && refused > 1000,
        "{accepted} accepted, {refused} refused"
    );
}
