//! The `gputess` binary: the eval contract, its outputs and its errors.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

mod common;

fn gputess(args: &[&str], stdin: Option<&str>) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_gputess"));
    command
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command.stdin(if stdin.is_some() {
        Stdio::piped()
    } else {
        Stdio::null()
    });
    let mut child = command.spawn().expect("gputess runs");
    if let Some(text) = stdin {
        use std::io::Write;
        child
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
    }
    child.wait_with_output().unwrap()
}

/// Runs a command that must succeed and parses its standard output as JSON.
fn json_output(args: &[&str], stdin: Option<&str>) -> serde_json::Value {
    let out = gputess(args, stdin);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on standard output")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gputess-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const EXAMPLE: &str = include_str!("../examples/curves.json");

fn points_of(json: &serde_json::Value, curve: usize, key: &str) -> Vec<Vec<f64>> {
    json["curves"][curve][key]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            p.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn cpu_eval_writes_the_documented_json() {
    let json = json_output(
        &["eval", "-", "--backend", "cpu", "--derivatives"],
        Some(EXAMPLE),
    );
    assert_eq!(json["curves"].as_array().unwrap().len(), 3);
    let cubic = points_of(&json, 0, "points");
    assert_eq!(cubic.len(), 16);
    assert_eq!(cubic[0], [0.0, 0.0]);
    assert_eq!(cubic[15], [4.0, 0.0]);
    assert_eq!(points_of(&json, 0, "derivatives")[0], [3.0, 6.0]);
    assert_eq!(
        points_of(&json, 2, "points"),
        [[0.0; 3], [0.25; 3], [0.5; 3]]
    );
    for p in points_of(&json, 1, "points") {
        assert!(((p[0] * p[0] + p[1] * p[1]).sqrt() - 1.0).abs() < 1e-15);
    }
}

#[test]
fn samples_flag_and_methods() {
    let json = json_output(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "--samples",
            "5",
            "--method",
            "bernstein",
        ],
        Some(EXAMPLE),
    );
    assert_eq!(points_of(&json, 0, "points").len(), 5);
    assert_eq!(
        points_of(&json, 2, "points").len(),
        3,
        "explicit params are kept"
    );
    assert!(json["curves"][0].get("derivatives").is_none());
}

#[test]
fn gpu_eval_matches_the_cpu() {
    if common::engine().is_none() {
        return;
    }
    let cpu = json_output(&["eval", "-", "--backend", "cpu"], Some(EXAMPLE));
    let gpu = json_output(&["eval", "-", "--backend", "gpu"], Some(EXAMPLE));
    for curve in 0..3 {
        for (c, g) in points_of(&cpu, curve, "points")
            .iter()
            .zip(points_of(&gpu, curve, "points"))
        {
            for (a, b) in c.iter().zip(&g) {
                assert!((a - b).abs() < 1e-5, "curve {curve}: {a} vs {b}");
                // GPU numbers are the shortest decimals of f32 values.
                let shortest: f64 = (*b as f32).to_string().parse().unwrap();
                assert_eq!(shortest, *b);
            }
        }
    }
}

#[test]
fn npy_output_has_the_batch_shape() {
    let dir = temp_dir("npy");
    let input = dir.join("in.json");
    std::fs::write(&input, r#"{"samples": 8, "curves": [{"points": [[0, 0, 0], [1, 2, 3]]}, {"points": [[1, 1, 1], [0, 0, 0], [2, 2, 2]]}]}"#).unwrap();
    let output = dir.join("out.npy");
    let out = gputess(
        &[
            "eval",
            input.to_str().unwrap(),
            "-o",
            output.to_str().unwrap(),
            "--backend",
            "cpu",
            "--derivatives",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&output).unwrap();
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(
        header.contains("'shape': (2, 8, 3)") && header.contains("'<f8'"),
        "{header}"
    );
    assert_eq!(bytes.len(), 10 + header_len + 2 * 8 * 3 * 8);
    assert!(dir.join("out.derivatives.npy").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ragged_npy_is_refused_and_writes_nothing() {
    let dir = temp_dir("ragged");
    let output = dir.join("out.npy");
    let out = gputess(
        &[
            "eval",
            "-",
            "-o",
            output.to_str().unwrap(),
            "--backend",
            "cpu",
        ],
        Some(EXAMPLE),
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("curve 1 has 16 samples of dimension 2") || stderr.contains("curve 2"),
        "{stderr}"
    );
    assert!(!output.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_names_the_curve_and_writes_nothing() {
    let dir = temp_dir("bad");
    let output = dir.join("out.json");
    let cases = [
        (
            r#"{"curves": [{"points": [[0, 0]], "samples": 2}, {"points": [[0, 0], [1]], "samples": 2}]}"#,
            "curve 1: point 1 has 1 coordinates but point 0 has 2",
        ),
        (
            r#"{"curves": [{"points": [[0], [1]], "weights": [1, 0], "samples": 2}]}"#,
            "curve 0: weight 1 is 0",
        ),
        (
            r#"{"curves": [{"points": [[0], [1]], "params": [0.5, -0.1]}]}"#,
            "curve 0: parameter 1 is -0.1",
        ),
        (
            r#"{"curves": [{"points": [[0], [1]], "samples": 0}]}"#,
            "curve 0: asks for 0 samples",
        ),
        (
            r#"{"curves": [{"points": [], "samples": 3}]}"#,
            "curve 0: has no control points",
        ),
        (
            r#"{"curves": [{"points": [[1, 2, 3, 4, 5]], "samples": 3}]}"#,
            "curve 0: has dimension 5",
        ),
        (
            "{\"curves\": [\n{\"points\": [[0, 0]] \"samples\": 2}]}",
            "malformed JSON at line 2, column",
        ),
    ];
    for (input, message) in cases {
        let out = gputess(
            &[
                "eval",
                "-",
                "-o",
                output.to_str().unwrap(),
                "--backend",
                "cpu",
            ],
            Some(input),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{input}: {stderr}");
        assert!(
            stderr.contains(message),
            "{input}: expected '{message}' in '{stderr}'"
        );
        assert!(!output.exists(), "{input}: partial output");
    }
    let missing = gputess(
        &[
            "eval",
            dir.join("missing.json").to_str().unwrap(),
            "--backend",
            "cpu",
        ],
        None,
    );
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("missing.json"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn degree_over_the_gpu_limit_is_refused_by_index() {
    if common::engine().is_none() {
        return;
    }
    let points: Vec<String> = (0..34).map(|i| format!("[{i}]")).collect();
    let input = format!(
        r#"{{"curves": [{{"points": [[0], [1]], "samples": 2}}, {{"points": [{}], "samples": 2}}]}}"#,
        points.join(", ")
    );
    let out = gputess(&["eval", "-", "--backend", "gpu"], Some(&input));
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("curve 1: has degree 33, over the limit of 32 for the GPU kernels"),
        "{stderr}"
    );
    assert!(out.stdout.is_empty());
}
