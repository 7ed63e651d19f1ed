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
        // A command refused on its arguments exits without reading.
        match child.stdin.take().unwrap().write_all(text.as_bytes()) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
            other => other.unwrap(),
        }
    }
    child.wait_with_output().unwrap()
}

/// Fails with the command's standard error unless it succeeded.
fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs a command that must succeed and parses its standard output as JSON.
fn json_output(args: &[&str], stdin: Option<&str>) -> serde_json::Value {
    let out = gputess(args, stdin);
    assert_success(&out);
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
    // f64 from the GPU's f64 kernels, where the device has SHADER_F64.
    let args = ["eval", "-", "--backend", "gpu", "--precision", "f64"];
    if !common::engine().is_some_and(gputess::gpu::Engine::has_f64) {
        refused(&args, Some(EXAMPLE), "needs SHADER_F64");
        return;
    }
    let reference = json_output(&["eval", "-", "--backend", "cpu-reference"], Some(EXAMPLE));
    let gpu_f64 = json_output(&args, Some(EXAMPLE));
    for curve in 0..3 {
        let got = points_of(&gpu_f64, curve, "points");
        let expected = points_of(&reference, curve, "points");
        assert_eq!(got.len(), expected.len());
        for (g, e) in got.iter().flatten().zip(expected.iter().flatten()) {
            // Coordinates within 100, degrees within 4: gamma_{3n+6} in f64
            // times 1e3 covers the rounding of both.
            assert!(
                (g - e).abs() <= 1e-12 * (1.0 + e.abs()),
                "curve {curve}: {g} vs {e}"
            );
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
    assert_success(&out);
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
        stderr.contains("curve 2 differs from curve 0 (16 samples of dimension 2)"),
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
            r#"{"samples": 0, "curves": [{"points": [[0], [1]]}]}"#,
            "malformed JSON at line 1, column 14: the top-level `samples` is 0; it must be from 1",
        ),
        (
            r#"{"samples": -1, "curves": [{"points": [[0], [1]]}]}"#,
            "the top-level `samples` is -1",
        ),
        (
            r#"{"curves": [{"points": [[0], [1]], "params": []}]}"#,
            "curve 0: has an empty list of parameters",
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

/// Runs a command that must fail with status 1 and a message containing
/// `message`, writing nothing to standard output; returns the message.
/// Runs a command that must be refused as a usage error (exit status 2)
/// whose message contains `message`, with nothing on standard output.
fn usage_refused(args: &[&str], stdin: Option<&str>, message: &str) {
    let out = gputess(args, stdin);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(message),
        "{args:?}: expected '{message}' in '{stderr}'"
    );
    assert!(out.stdout.is_empty(), "{args:?}: output on failure");
}

fn refused(args: &[&str], stdin: Option<&str>, message: &str) -> String {
    let out = gputess(args, stdin);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(
        stderr.contains(message),
        "{args:?}: expected '{message}' in '{stderr}'"
    );
    assert!(out.stdout.is_empty(), "{args:?}: output on failure");
    stderr
}

#[test]
fn results_past_the_output_type_are_errors_not_numbers() {
    let input = r#"{"samples": 3, "curves": [{"points": [[1e308], [-1e308]]}]}"#;
    refused(
        &["eval", "-", "--backend", "cpu", "--derivatives"],
        Some(input),
        "curve 0: sample 0 (t = 0.0): the derivative overflows f64",
    );
    // The positions themselves are representable and come out exactly.
    let json = json_output(&["eval", "-", "--backend", "cpu"], Some(input));
    assert_eq!(points_of(&json, 0, "points"), [[1e308], [0.0], [-1e308]]);
    if common::engine().is_some() {
        refused(
            &["eval", "-", "--backend", "gpu"],
            Some(input),
            "curve 0: point 0 has coordinate 1e308, which rounds to infinity in f32, the output type of the GPU's f32 kernels; use f64 output",
        );
        // As the message says, f64 output takes it on the GPU too.
        if common::engine().is_some_and(|engine| engine.has_f64()) {
            let json = json_output(
                &["eval", "-", "--backend", "gpu", "--precision", "f64"],
                Some(input),
            );
            assert_eq!(points_of(&json, 0, "points"), [[1e308], [0.0], [-1e308]]);
        }
        let input = r#"{"samples": 3, "curves": [{"points": [[3e38], [-3e38]]}]}"#;
        refused(
            &["eval", "-", "--backend", "gpu", "--derivatives"],
            Some(input),
            "curve 0: sample 0 (t = 0.0): the derivative overflows f32",
        );
    }
}

#[test]
fn extreme_weights_and_coordinates_evaluate_exactly_where_the_maths_is_exact() {
    // Weights of 1e300 times coordinates of 1e10 overflow a naive
    // homogeneous product; the line from 1e10 to 3e10 has its midpoint
    // at 2e10 exactly (all three values are sums of powers of two scaled
    // alike).
    let input = r#"{"curves": [{"points": [[1e10], [3e10]], "weights": [1e300, 1e300], "params": [0, 0.5, 1]}]}"#;
    let json = json_output(&["eval", "-", "--backend", "cpu"], Some(input));
    assert_eq!(points_of(&json, 0, "points"), [[1e10], [2e10], [3e10]]);
    if common::engine().is_none() {
        return;
    }
    // f32 results print as the shortest decimal of the f32 value.
    let json = json_output(&["eval", "-", "--backend", "gpu"], Some(input));
    let single: Vec<f32> = points_of(&json, 0, "points")
        .iter()
        .map(|p| p[0] as f32)
        .collect();
    assert_eq!(single, [1e10f32, 2e10, 3e10]);
    // Degree 32, rational, every coordinate and weight 2^50: the
    // Bernstein sum's binomials times w x reach 2^129 unscaled. Every
    // point is the same, so R = N / W = 2^50 exactly at every t.
    let big = 2f64.powi(50);
    let points: Vec<String> = (0..33).map(|_| format!("[{big}, {big}]")).collect();
    let weights: Vec<String> = (0..33).map(|_| big.to_string()).collect();
    let input = format!(
        r#"{{"samples": 9, "curves": [{{"points": [{}], "weights": [{}]}}]}}"#,
        points.join(", "),
        weights.join(", ")
    );
    for method in ["bernstein", "de-casteljau"] {
        let json = json_output(
            &[
                "eval",
                "-",
                "--backend",
                "gpu",
                "--method",
                method,
                "--derivatives",
            ],
            Some(&input),
        );
        let as_f32 = |key| -> Vec<Vec<f32>> {
            points_of(&json, 0, key)
                .iter()
                .map(|p| p.iter().map(|&x| x as f32).collect())
                .collect()
        };
        assert_eq!(as_f32("points"), vec![vec![big as f32; 2]; 9], "{method}");
        assert_eq!(as_f32("derivatives"), vec![vec![0.0; 2]; 9], "{method}");
    }
}

#[test]
fn an_oversized_output_is_refused_before_anything_is_allocated() {
    let huge = r#"{"samples": 4294967295, "curves": [{"points": [[0], [1]]}]}"#;
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(huge),
        "curve 0: the output reaches 34359738360 bytes",
    );
    if common::engine().is_some() {
        refused(
            &["eval", "-", "--backend", "gpu"],
            Some(huge),
            "curve 0: the output reaches 17179869180 bytes",
        );
    }
    // The example's curves output 256, 256 and 72 bytes of f64.
    refused(
        &["eval", "-", "--backend", "cpu", "--max-output", "300"],
        Some(EXAMPLE),
        "curve 1: the output reaches 512 bytes at this curve, over the cap of 300 bytes",
    );
    let json = json_output(
        &["eval", "-", "--backend", "cpu", "--max-output", "1K"],
        Some(EXAMPLE),
    );
    assert_eq!(json["curves"].as_array().unwrap().len(), 3);
    let bad = gputess(&["eval", "-", "--max-output", "12Q"], Some(EXAMPLE));
    assert_eq!(bad.status.code(), Some(2), "argument errors exit with 2");
}

/// Under an address-space limit of 1.2 GB, outputs of 1.6 GB are refused
/// with a message (exit 1), by the default cap (which reads the limit) or,
/// with the cap lifted, by the failed allocation: never an abort (134).
#[test]
fn an_address_space_limit_gives_a_message_not_an_abort() {
    let dir = temp_dir("rlimit");
    let input = dir.join("big.json");
    std::fs::write(
        &input,
        r#"{"samples": 100000000, "curves": [{"points": [[0, 0], [1, 1]]}]}"#,
    )
    .unwrap();
    let run = |extra: &str| {
        let script = format!(
            "ulimit -v 1200000 && exec '{}' eval '{}' --backend cpu --derivatives -o '{}' {extra}",
            env!("CARGO_BIN_EXE_gputess"),
            input.display(),
            dir.join("out.json").display()
        );
        let out = Command::new("bash").args(["-c", &script]).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (status, stderr) = run("");
    assert_eq!(status, Some(1), "{stderr}");
    assert!(
        stderr.contains("curve 0: the output reaches 3200000000 bytes"),
        "{stderr}"
    );
    let (status, stderr) = run("--max-output 100G");
    assert_eq!(status, Some(1), "{stderr}");
    assert!(
        stderr.contains("more than this host can allocate"),
        "{stderr}"
    );
    assert!(!dir.join("out.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn npy_with_derivatives_writes_both_files_or_neither() {
    let dir = temp_dir("both");
    let output = dir.join("d.npy");
    // A directory where the derivatives file should go makes its write fail.
    std::fs::create_dir_all(dir.join("d.derivatives.npy")).unwrap();
    let input = r#"{"samples": 4, "curves": [{"points": [[0, 0], [1, 1]]}]}"#;
    let args = [
        "eval",
        "-",
        "--backend",
        "cpu",
        "--derivatives",
        "-o",
        output.to_str().unwrap(),
    ];
    refused(&args, Some(input), "d.derivatives.npy");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(
        left,
        ["d.derivatives.npy"],
        "only the blocking directory remains"
    );
    std::fs::remove_dir_all(dir.join("d.derivatives.npy")).unwrap();
    let ok = gputess(&args, Some(input));
    assert!(ok.status.success());
    assert!(output.exists() && dir.join("d.derivatives.npy").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `bench --rows` times the rows named (trimmed; prefixes ending in `*`)
/// and the floors, and says which selected rows measured nothing.
#[test]
fn bench_rows_selects_its_rows() {
    let args = [
        "bench",
        "--curves",
        "300",
        "--rounds",
        "1",
        "--json",
        "--cpu-rounds",
        "0",
        "--rows",
        " cpu-f64-into, cpu-f32-rational* ,cpu-reference",
    ];
    let out = gputess(&args, None);
    assert_success(&out);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ids: Vec<&str> = json["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .filter(|id| *id != "floor")
        .collect();
    assert_eq!(
        ids,
        [
            "cpu-write-floor",
            "cpu-f64-into",
            "cpu-f32-rational",
            "cpu-f32-rational-into"
        ]
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--rows cpu-reference measured nothing"),
        "{stderr}"
    );
}

/// Unusable arguments are the parser's to refuse: exit status 2.
#[test]
fn unusable_arguments_exit_with_2() {
    for args in [
        &["bench", "--curves", "0"][..],
        &["bench", "--samples", "0"],
        &["bench", "--rounds", "0"],
        &["bench", "--degree", "33"],
        &["bench", "--rows", "nope"],
        &["bench", "--rows", "cpu-f32,"],
        &["bench", "--rows", "cpu-f32", "--teapot", "4"],
        &["eval", "-", "--samples", "0"],
        &["eval", "-", "--max-output", "12Q"],
        // Options that do not go together, or with this kind of input,
        // are usage errors too, though found after parsing.
        &["eval", "-", "--weights", "w.npy"],
        &["eval", "-", "--chunk-curves", "5"],
        &["eval", "-", "--curvature", "-o", "c.npy"],
        &["arclength", "-", "--accuracy", "0"],
        &["arclength", "-", "--accuracy", "1"],
        &["arclength", "-", "--accuracy", "nan"],
        &["flatten", "-", "--tolerance", "0"],
        &["flatten", "-", "--tolerance", "inf"],
        &["bench", "--render", "0"],
        &["bench", "--render", "20000"],
        &["bench", "--render", "64x16385"],
        &[
            "eval",
            "-",
            "--curvature",
            "--backend",
            "gpu",
            "--precision",
            "f64",
        ],
        &[
            "implicit",
            "classify",
            "x - y",
            "--random",
            "10",
            "--bounds",
            "-1,-1,1,1",
            "--summary",
            "-o",
            "x.npy",
        ],
    ] {
        let out = gputess(args, Some(EXAMPLE));
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    let render = gputess(&["bench", "--render", "20000"], None);
    assert!(
        String::from_utf8_lossy(&render.stderr)
            .contains("image sides are whole numbers of pixels from 1 to 16384"),
        "{}",
        String::from_utf8_lossy(&render.stderr)
    );
    let file = temp_dir("gallery-file").join("not-a-folder");
    std::fs::write(&file, "").unwrap();
    let gallery = gputess(&["gallery", "-o", file.to_str().unwrap()], None);
    assert_eq!(gallery.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&gallery.stderr).contains("exists and is not a folder"));
    let ok = gputess(
        &["eval", "-", "--backend", "cpu", "--max-output", "1KiB"],
        Some(EXAMPLE),
    );
    assert!(ok.status.success());
}

/// The bench's batch is allocated fallibly: too little memory is a
/// message (exit 1), not an abort; so are output buffers past memory,
/// refused before they are filled.
#[test]
fn bench_under_an_address_space_limit_gives_a_message() {
    let out = gputess(
        &[
            "bench",
            "--curves",
            "1",
            "--degree",
            "32",
            "--samples",
            "4294967295",
        ],
        None,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("GB of output buffers"), "{stderr}");
    let script = format!(
        "ulimit -v 1500000 && exec '{}' bench --curves 20000000 --samples 1 --rounds 1 --cpu-rounds 0",
        env!("CARGO_BIN_EXE_gputess")
    );
    let out = Command::new("bash").args(["-c", &script]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("memory"), "{stderr}");
}

#[test]
fn curves_at_the_very_top_of_the_range_evaluate() {
    // A constant curve at f64::MAX: Bernstein's sum can round just past
    // it, and the convex hull brings it back.
    let max = f64::MAX;
    let input = format!(
        r#"{{"samples": 7, "curves": [{{"points": [[{max:?}], [{max:?}], [{max:?}], [{max:?}]]}}]}}"#
    );
    for method in ["bernstein", "de-casteljau"] {
        let json = json_output(
            &["eval", "-", "--backend", "cpu", "--method", method],
            Some(&input),
        );
        for p in points_of(&json, 0, "points") {
            assert!((p[0] - max).abs() <= 1e-15 * max, "{method}: {p:?}");
        }
    }
    // Weights spanning more than 2^960 are refused by name on the CPU.
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(
            r#"{"samples": 2, "curves": [{"points": [[0], [1], [2]], "weights": [1e-300, 1e300, 1e-300]}]}"#,
        ),
        "curve 0: has weights from 1e-300 to 1e300, a ratio over the limit of 2^960",
    );
    if common::engine().is_none() {
        return;
    }
    let top = f32::MAX as f64;
    let input = format!(
        r#"{{"samples": 5, "curves": [{{"points": [[{top:?}], [{top:?}], [{top:?}]], "weights": [1, 3, 1]}},
            {{"points": [[3.4028235e38], [0.0]], "params": [0, 1]}}]}}"#
    );
    let json = json_output(&["eval", "-", "--backend", "gpu"], Some(&input));
    let as_f32: Vec<f32> = points_of(&json, 0, "points")
        .iter()
        .map(|p| p[0] as f32)
        .collect();
    // Within rounding of f32::MAX, and finite: no overflow at the edge.
    assert_eq!(as_f32.len(), 5);
    for x in as_f32 {
        assert!(
            x.is_finite() && f64::from(f32::MAX - x) <= 1e-6 * top,
            "{x:e}"
        );
    }
    // 3.4028235e38 (f32::MAX as the GPU prints it) reads back in.
    let second = points_of(&json, 1, "points");
    assert_eq!(second[0][0] as f32, f32::MAX);
    assert_eq!(second[1][0], 0.0);
}

#[test]
fn a_ragged_npy_batch_is_refused_before_it_is_evaluated() {
    // Evaluated, the second curve would cross the output cap first.
    let input = r#"{"curves": [{"points": [[0], [1]], "samples": 2}, {"points": [[0], [1]], "samples": 4294967295}]}"#;
    let dir = temp_dir("ragged-early");
    let output = dir.join("x.npy");
    refused(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "-o",
            output.to_str().unwrap(),
        ],
        Some(input),
        "curve 1 differs from curve 0 (2 samples of dimension 1)",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn messages_say_what_is_wrong_in_few_words() {
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(r#"{"curves": [{"points": [[0], [1]], "samples": 4294967296}]}"#),
        "curve 0: asks for 4294967296 samples; the count must be from 1 to 4294967295",
    );
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(r#"{"curves": [{"points": [[0], [1]], "samples": 2.5}]}"#),
        "`samples` must be a whole number from 1 to 4294967295, not 2.5",
    );
    let json = json_output(
        &["eval", "-", "--backend", "cpu"],
        Some(r#"{"samples": 3.0, "curves": [{"points": [[0], [1]]}]}"#),
    );
    assert_eq!(points_of(&json, 0, "points").len(), 3);
    let dir = temp_dir("messages");
    let stderr = refused(
        &["eval", dir.to_str().unwrap(), "--backend", "cpu"],
        None,
        dir.to_str().unwrap(),
    );
    assert!(!stderr.contains("malformed JSON"), "{stderr}");
    // Control characters from the input are escaped, not sent to the terminal.
    let stderr = refused(
        &["eval", "-", "--backend", "cpu"],
        Some("{\"curves\": [], \"\\u001b[31mred\": 1}"),
        "unknown field",
    );
    assert!(!stderr.contains('\u{1b}'), "{stderr:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Outputs go through a temporary file renamed into place, except where
/// the path is not a regular file: a device is written, not replaced; a
/// symbolic link's target is replaced, not the link; a user's own
/// `.partial` file is left alone.
#[test]
fn output_paths_that_are_not_plain_files_are_respected() {
    let ok = gputess(
        &["eval", "-", "--backend", "cpu", "-o", "/dev/null"],
        Some(EXAMPLE),
    );
    assert_success(&ok);
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    let dir = temp_dir("paths");
    let target = dir.join("target.json");
    let link = dir.join("link.json");
    std::fs::write(&target, "old").unwrap();
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let keep = dir.join("target.json.partial");
    std::fs::write(&keep, "mine").unwrap();
    let ok = gputess(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "-o",
            link.to_str().unwrap(),
        ],
        Some(EXAMPLE),
    );
    assert_success(&ok);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&target).unwrap()).unwrap();
    assert_eq!(written["curves"].as_array().unwrap().len(), 3);
    assert_eq!(std::fs::read(&keep).unwrap(), b"mine");
    // A link to a file not made yet (relative to the link's folder): the
    // file is made there, and the link stays.
    let dangling = dir.join("dangling.json");
    std::os::unix::fs::symlink("made.json", &dangling).unwrap();
    assert_success(&gputess(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "-o",
            dangling.to_str().unwrap(),
        ],
        Some(EXAMPLE),
    ));
    assert!(std::fs::symlink_metadata(&dangling)
        .unwrap()
        .file_type()
        .is_symlink());
    let made: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("made.json")).unwrap()).unwrap();
    assert_eq!(made["curves"].as_array().unwrap().len(), 3);
    // A loop of links is refused, and stays a loop.
    let (first, second) = (dir.join("loop1.json"), dir.join("loop2.json"));
    std::os::unix::fs::symlink("loop2.json", &first).unwrap();
    std::os::unix::fs::symlink("loop1.json", &second).unwrap();
    let refused = gputess(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "-o",
            first.to_str().unwrap(),
        ],
        Some(EXAMPLE),
    );
    assert!(!refused.status.success());
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("too many levels of symbolic links"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    assert!(std::fs::symlink_metadata(&first)
        .unwrap()
        .file_type()
        .is_symlink());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tessellate_writes_the_teapot_as_obj_by_default() {
    let dir = temp_dir("teapot");
    let output = dir.join("teapot.obj");
    let mut backends = vec!["cpu"];
    if common::engine().is_some() {
        backends.push("gpu");
    }
    for backend in backends {
        let out = gputess(
            &[
                "tessellate",
                "--grid",
                "4x3",
                "--backend",
                backend,
                "-o",
                output.to_str().unwrap(),
            ],
            None,
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{backend}: {stderr}");
        // 32 patches of 5 x 4 vertices and 4 x 3 x 2 triangles.
        assert!(
            stderr.contains("32 patches on a 4x3 grid: 640 vertices, 768 triangles"),
            "{backend}: {stderr}"
        );
        let text = std::fs::read_to_string(&output).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("o ")).count(), 32);
        assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 640);
        assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), 768);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tessellate_refuses_bad_input_by_line_and_patch() {
    // A file's errors name the file, BPT or JSON.
    let dir = temp_dir("tessellate_bad_files");
    for (name, text, message) in [
        ("short.bpt", "1\n1 1\n0 0 0\n", "short.bpt: BPT line 4"),
        (
            "comma.json",
            r#"{"patches": [{"points": [[[0, 0, 0]]],}]}"#,
            "comma.json: malformed JSON at line 1, column 39: patches[0]: trailing comma",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        refused(
            &["tessellate", path.to_str().unwrap(), "-o", "-"],
            None,
            message,
        );
    }
    // Standard input is JSON when it starts with `{`.
    refused(
        &["tessellate", "-", "-o", "-"],
        Some(r#"{"patches": [{"points": [[[0, 0, 0], [1, "z", 0]]]}]}"#),
        r#"patches[0].points[0][1][1]: invalid type: string "z""#,
    );
    let out = gputess(
        &[
            "tessellate",
            "-",
            "--grid",
            "2",
            "--backend",
            "cpu",
            "-o",
            "-",
        ],
        Some(r#" {"patches": [{"points": [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 1]]]}]}"#),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let obj = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("v ")).count(),
        9,
        "{obj}"
    );
    refused(
        &["tessellate", "-", "-o", "-"],
        Some("1\n1 1\n0 0 0\n1 0 0\n0 1\n"),
        "BPT line 5: expected point 2 of patch 0 (x y z) (3 numbers), found 2 fields",
    );
    refused(
        &["tessellate", "-", "-o", "-"],
        Some("1\n0 0\n0 inf 0\n"),
        "patch 0: point 0 of row 0: coordinate 1 is not finite (inf)",
    );
    refused(
        &[
            "tessellate",
            "--grid",
            "100000",
            "--max-output",
            "1G",
            "--backend",
            "cpu",
        ],
        None,
        "patch 0: the mesh reaches",
    );
    for name in ["teapot.stl", "teapot", ".obj"] {
        let out = gputess(&["tessellate", "-o", name, "--backend", "cpu"], None);
        assert_eq!(out.status.code(), Some(2), "-o {name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(
                "meshes are written as Wavefront OBJ (*.obj), binary glTF (*.glb) or JSON (*.json)"
            ),
            "{stderr}"
        );
    }
    for grid in ["0", "3x0", "x", "-2"] {
        let out = gputess(&["tessellate", "--grid", grid], None);
        assert_eq!(out.status.code(), Some(2), "--grid {grid}");
    }
    for tolerance in ["0", "-1", "nan", "inf", "x"] {
        let out = gputess(&["tessellate", "--tolerance", tolerance], None);
        assert_eq!(out.status.code(), Some(2), "--tolerance {tolerance}");
    }
    let out = gputess(&["tessellate", "--tolerance", "0.1", "--grid", "4"], None);
    assert_eq!(out.status.code(), Some(2));
    refused(
        &["tessellate", "--tolerance", "1e-12", "--backend", "cpu"],
        None,
        "patch 0: needs",
    );
    // JSON patches: the message names the patch, and nothing is written.
    let dir = temp_dir("bad-json-patches");
    let input = dir.join("patches.json");
    let output = dir.join("mesh.glb");
    std::fs::write(
        &input,
        r#"{"patches": [{"points": [[[0, 0, 0], [1, 0, 0]]]}, {"points": [[[0, 0, 0], [1, 0]]]}]}"#,
    )
    .unwrap();
    refused(
        &[
            "tessellate",
            input.to_str().unwrap(),
            "-o",
            output.to_str().unwrap(),
        ],
        None,
        "patch 1: point 1 of row 0 has 2 coordinates; patch points are [x, y, z]",
    );
    assert!(!output.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--tolerance` on both backends, JSON patches in, glTF and JSON out.
#[test]
fn tessellate_to_a_tolerance_into_glb_and_json() {
    let dir = temp_dir("tolerance");
    let input = dir.join("patches.json");
    // The teapot's first patch, as JSON rows.
    let patch = &gputess::io::parse_bpt(include_str!("../data/teapot.bpt")).unwrap()[0];
    let rows: Vec<Vec<[f64; 3]>> = (0..4)
        .map(|j| (0..4).map(|i| patch.point(i, j)).collect())
        .collect();
    std::fs::write(
        &input,
        serde_json::json!({"patches": [{"points": rows}]}).to_string(),
    )
    .unwrap();
    // The GPU counts its vertices' f32 error against the tolerance.
    let mut backends = vec![(
        "cpu",
        gputess::surface::adaptive_rates(std::slice::from_ref(patch), 0.001).unwrap(),
    )];
    if let Some(engine) = common::engine() {
        let rates = engine
            .adaptive_rates(std::slice::from_ref(patch), 0.001)
            .unwrap();
        backends.push(("gpu", rates));
    }
    for (backend, rates) in backends {
        let (vertices, triangles) = (rates[0].vertices(), rates[0].triangles());
        for name in ["mesh.glb", "mesh.json"] {
            let output = dir.join(name);
            let out = gputess(
                &[
                    "tessellate",
                    input.to_str().unwrap(),
                    "--tolerance",
                    "0.001",
                    "--backend",
                    backend,
                    "-o",
                    output.to_str().unwrap(),
                ],
                None,
            );
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{backend}: {stderr}");
            let summary = format!(
                "1 patches to a tolerance of 0.001: {vertices} vertices, {triangles} triangles"
            );
            assert!(stderr.contains(&summary), "{backend}: {stderr}");
            let bytes = std::fs::read(&output).unwrap();
            if name.ends_with("glb") {
                let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
                let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
                let reader = primitive.reader(|_| gltf.blob.as_deref());
                assert_eq!(reader.read_positions().unwrap().count() as u64, vertices);
                assert_eq!(
                    reader.read_indices().unwrap().into_u32().count() as u64,
                    3 * triangles
                );
            } else {
                let value: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                assert_eq!(
                    value["positions"].as_array().unwrap().len() as u64,
                    vertices
                );
                assert_eq!(
                    value["indices"].as_array().unwrap().len() as u64,
                    3 * triangles
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tessellate_writes_to_devices() {
    let out = gputess(
        &[
            "tessellate",
            "--grid",
            "2",
            "--backend",
            "cpu",
            "-o",
            "/dev/null",
        ],
        None,
    );
    assert_success(&out);
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
}

/// A reader that stops early (`gputess ... | head`) ends the command
/// silently, as it ends `cat` (by SIGPIPE): no panic from a print, no
/// error message about the pipe, on the CPU and on the GPU (whose driver
/// may handle SIGPIPE itself). The read end closes before the command has
/// started up, so its first write meets it. A full disk is an error, not a
/// panic.
#[test]
fn a_closed_output_pipe_ends_commands_silently() {
    use std::os::unix::process::ExitStatusExt;
    // SIGPIPE's number on Linux.
    const SIGPIPE: i32 = 13;
    let curve = r#"{"curves": [{"points": [[0, 0], [1, 2], [3, 1]]}], "samples": 20000}"#;
    let dir = temp_dir("closed-pipe");
    let input = dir.join("curve.json");
    std::fs::write(&input, curve).unwrap();
    let input = input.to_str().unwrap();
    let commands: [&[&str]; 7] = [
        &["eval", input, "--backend", "cpu"],
        &["eval", input, "--backend", "gpu", "-o", "-"],
        &["tessellate", "--grid", "8", "--backend", "cpu", "-o", "-"],
        &["tessellate", "--grid", "8", "--backend", "gpu", "-o", "-"],
        &["implicit", "x^2 + y^2 - 1", "--bounds", "-2,-2,2,2"],
        &["info"],
        &[
            "bench",
            "--curves",
            "100",
            "--samples",
            "8",
            "--rounds",
            "1",
            "--cpu-rounds",
            "0",
        ],
    ];
    for args in commands {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gputess"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("gputess runs");
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.signal(),
            Some(SIGPIPE),
            "{args:?}: {:?}, stderr {stderr}",
            out.status
        );
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
    for args in [&["info"][..], &["eval", input, "--backend", "gpu"]] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_gputess"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("gputess: error: -: No space left on device"),
            "{args:?}: {stderr}"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

/// An existing output keeps its permissions; a read-only one is not
/// replaced.
#[test]
fn outputs_keep_their_permissions_and_read_only_files_stay() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("permissions");
    let private = dir.join("private.obj");
    std::fs::write(&private, "old").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    let out = gputess(
        &[
            "tessellate",
            "--grid",
            "1",
            "--backend",
            "cpu",
            "-o",
            private.to_str().unwrap(),
        ],
        None,
    );
    assert_success(&out);
    let meta = std::fs::metadata(&private).unwrap();
    assert_eq!(meta.permissions().mode() & 0o777, 0o600);
    assert!(std::fs::read_to_string(&private)
        .unwrap()
        .starts_with("# gputess"));
    let locked = dir.join("locked.obj");
    std::fs::write(&locked, "old").unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o444)).unwrap();
    refused(
        &[
            "tessellate",
            "--grid",
            "1",
            "--backend",
            "cpu",
            "-o",
            locked.to_str().unwrap(),
        ],
        None,
        "the file is read-only; not replaced",
    );
    assert_eq!(std::fs::read_to_string(&locked).unwrap(), "old");
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o644)).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

fn png_size(path: &std::path::Path) -> (u32, u32) {
    let image = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (image.width(), image.height())
}

#[test]
fn no_arguments_render_the_teapot_and_say_where_it_went() {
    if common::engine().is_none() {
        return;
    }
    let dir = temp_dir("default-job");
    let out = Command::new(env!("CARGO_BIN_EXE_gputess"))
        .current_dir(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_success(&out);
    assert!(
        stdout.starts_with("wrote teapot.png (1024x1024"),
        "{stdout}"
    );
    assert_eq!(png_size(&dir.join("teapot.png")), (1024, 1024));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_takes_scenes_and_patches_and_refuses_bad_requests() {
    let dir = temp_dir("render");
    let out = dir.join("scene.png");
    let out_arg = out.to_str().unwrap();
    // Unusable arguments exit 2 before any work.
    for args in [
        &["render", "--width", "0"][..],
        &["render", "--height", "16385"],
        &["render", "--camera", "30"],
        &["render", "--camera", "30,20,180"],
        &["render", "--camera", "nan,20"],
    ] {
        let result = gputess(args, None);
        assert_eq!(result.status.code(), Some(2), "{args:?}");
    }
    refused(
        &["render", "no-such-scene.json", "-o", out_arg],
        None,
        "no-such-scene.json",
    );
    let bad_scene = dir.join("bad.json");
    std::fs::write(
        &bad_scene,
        r#"{"curves": [{"points": [[0, 0], [1, 1]], "colour": "red"}]}"#,
    )
    .unwrap();
    refused(
        &["render", bad_scene.to_str().unwrap(), "-o", out_arg],
        None,
        "unknown field `colour`",
    );
    if common::engine().is_none() {
        return;
    }
    let manifest = env!("CARGO_MANIFEST_DIR");
    for (input, extra) in [
        (format!("{manifest}/examples/scene.json"), vec![]),
        (
            format!("{manifest}/data/teapot.bpt"),
            vec!["--wireframe", "--camera", "-60,15,0"],
        ),
    ] {
        let mut args = vec![
            "render",
            input.as_str(),
            "-o",
            out_arg,
            "--width",
            "96",
            "--height",
            "64",
        ];
        args.extend(extra);
        let result = gputess(&args, None);
        assert!(
            result.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&result.stderr)
        );
        assert_eq!(png_size(&out), (96, 64));
    }
    // A device named as a model is read up to a limit, not until memory
    // runs out; the message names it and the limit.
    let endless = dir.join("endless.json");
    std::fs::write(&endless, r#"{"surfaces": [{"file": "/dev/zero"}]}"#).unwrap();
    let message = refused(
        &["render", endless.to_str().unwrap(), "-o", out_arg],
        None,
        "/dev/zero: larger than 1 GiB, the most read from one input",
    );
    assert!(message.contains("surfaces[0]"), "{message}");
    // A regular file past the limit is refused by its size, unread (a
    // sparse file, so the test writes nothing).
    let sparse = dir.join("sparse.bpt");
    std::fs::File::create(&sparse)
        .unwrap()
        .set_len((1 << 30) + 1)
        .unwrap();
    refused(
        &["render", sparse.to_str().unwrap(), "-o", out_arg],
        None,
        "sparse.bpt: larger than 1 GiB, the most read from one input",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gallery_writes_every_figure_and_an_index() {
    if common::engine().is_none() {
        return;
    }
    let dir = temp_dir("gallery");
    let result = gputess(
        &[
            "gallery",
            "-o",
            dir.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "48",
        ],
        None,
    );
    assert_success(&result);
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let drawn: Vec<_> = gputess::render::gallery::figures()
        .into_iter()
        .filter(|f| f.content.is_ok())
        .collect();
    assert!(drawn.len() >= 12);
    for figure in &drawn {
        let file = format!("{}.png", figure.name);
        assert!(
            index.contains(&format!("src=\"{file}\"")),
            "{file} not in the index"
        );
        assert_eq!(png_size(&dir.join(&file)), (64, 48));
    }
    assert!(
        drawn.len() == gputess::render::gallery::figures().len(),
        "every figure is drawn"
    );
    std::fs::remove_dir_all(&dir).unwrap();

    // All or nothing: one output that cannot be written (a folder where
    // the last figure goes) leaves the folder as it was.
    let blocked = temp_dir("gallery-blocked");
    let last = drawn.last().unwrap();
    std::fs::create_dir(blocked.join(format!("{}.png", last.name))).unwrap();
    let refused = gputess(
        &[
            "gallery",
            "-o",
            blocked.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
        ],
        None,
    );
    assert_eq!(refused.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("is a directory"));
    let left: Vec<_> = std::fs::read_dir(&blocked).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
    std::fs::remove_dir_all(&blocked).unwrap();
}

#[test]
fn render_names_the_input_file_in_its_errors_and_never_overwrites_it() {
    let dir = temp_dir("render-errors");
    let png = dir.join("out.png");
    let png_arg = png.to_str().unwrap();
    let not_bpt = dir.join("model.txt");
    std::fs::write(&not_bpt, "1\n16 16\n").unwrap();
    refused(
        &["render", not_bpt.to_str().unwrap(), "-o", png_arg],
        None,
        "model.txt: BPT line",
    );
    let trailing_comma = dir.join("patches.json");
    std::fs::write(
        &trailing_comma,
        r#"{"patches": [{"points": [[[0, 0, 0]]]},]}"#,
    )
    .unwrap();
    refused(
        &["render", trailing_comma.to_str().unwrap(), "-o", png_arg],
        None,
        "patches.json: malformed JSON at line 1",
    );
    // Inputs are recognised by their contents, so a scene may be named
    // like an image.
    let scene = dir.join("scene.png");
    std::fs::write(&scene, r#"{"curves": [{"points": [[0, 0], [1, 1]]}]}"#).unwrap();
    refused(
        &[
            "render",
            scene.to_str().unwrap(),
            "-o",
            scene.to_str().unwrap(),
        ],
        None,
        "is the input; not overwritten",
    );
    // Images are PNG.
    let result = gputess(&["render", "-o", "out.jpg"], None);
    assert_eq!(result.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(&scene).unwrap(),
        r#"{"curves": [{"points": [[0, 0], [1, 1]]}]}"#
    );
    if common::engine().is_some() {
        // A scene on standard input.
        let result = gputess(
            &[
                "render", "-", "-o", png_arg, "--width", "40", "--height", "30",
            ],
            Some(r#"{"curves": [{"points": [[0, 0], [1, 1]]}]}"#),
        );
        assert_success(&result);
        assert_eq!(png_size(&png), (40, 30));
        // A model's GPU limits are the file's problem, not a scene item's.
        let degree_20 = dir.join("deg20.json");
        let row: Vec<[f64; 3]> = (0..21).map(|i| [f64::from(i), 0.0, 0.0]).collect();
        let net: Vec<Vec<[f64; 3]>> = (0..2)
            .map(|j| row.iter().map(|p| [p[0], f64::from(j), 0.0]).collect())
            .collect();
        std::fs::write(
            &degree_20,
            serde_json::json!({"patches": [{"points": net}]}).to_string(),
        )
        .unwrap();
        let stderr = refused(
            &["render", degree_20.to_str().unwrap(), "-o", png_arg],
            None,
            "deg20.json: patch 0",
        );
        assert!(!stderr.contains("scene surfaces"), "{stderr}");
        assert!(!stderr.contains("CPU backend"), "{stderr}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_expands_typed_curves_into_one_output_curve_each() {
    let input = r#"{"samples": 9, "curves": [
        {"type": "hermite", "points": [[0, 0], [1, 0], [2, 1]], "tangents": [[0, 1], [0, -1], [1, 0]]},
        {"type": "catmull_rom", "points": [[0, 0], [1, 1], [2, 0], [3, 1]], "alpha": 0.5, "ends": "reflect"},
        {"type": "circle", "center": [0, 0], "radius": 6},
        {"type": "arc", "center": [0, 0], "radius": 1, "start": 0, "sweep": 1.5707963267948966},
        {"type": "ellipse", "center": [0, 0], "radii": [2, 1], "rotation": 0},
        {"type": "conic", "points": [[0,0],[1,1],[2,0]], "weight": 0.5, "params": [0, 0.5, 1]},
        {"points": [[0, 0], [1, 1]]}
    ]}"#;
    let json = json_output(
        &["eval", "-", "--backend", "cpu", "--derivatives"],
        Some(input),
    );
    // Pieces of 9 samples joined without repeating the joints: s (9 - 1) + 1.
    let counts: Vec<usize> = (0..7)
        .map(|i| points_of(&json, i, "points").len())
        .collect();
    assert_eq!(counts, [17, 25, 33, 9, 33, 3, 9]);
    for (i, &count) in counts.iter().enumerate() {
        assert_eq!(points_of(&json, i, "derivatives").len(), count);
    }
    let circle = points_of(&json, 2, "points");
    // A few ulps of coordinates up to 6 sqrt(2), as the f64 reference rounds.
    for p in &circle {
        assert!((p[0].hypot(p[1]) - 6.0).abs() <= 1e-12, "{p:?}");
    }
    assert_eq!(circle[0], [6.0, 0.0]);
    assert_eq!(circle[32], [6.0, 0.0]);
    // Every spline passes through its points: the joints sit every 8 samples.
    let spline = points_of(&json, 1, "points");
    for (k, expected) in [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]
        .iter()
        .enumerate()
    {
        assert_eq!(&spline[8 * k], expected);
    }
    // An NPY file needs equal merged counts: 33 and 33 agree.
    let dir = temp_dir("typed");
    let output = dir.join("out.npy");
    let rectangular = r#"{"samples": 9, "curves": [
        {"type": "circle", "center": [0, 0], "radius": 6},
        {"points": [[0, 0], [1, 1]], "samples": 33}]}"#;
    let out = gputess(
        &[
            "eval",
            "-",
            "-o",
            output.to_str().unwrap(),
            "--backend",
            "cpu",
        ],
        Some(rectangular),
    );
    assert_success(&out);
    assert!(output.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_typed_curves_are_refused_by_the_file_index() {
    // Curve 0 is four pieces; the message names curve 1 of the file.
    let input = r#"{"samples": 4, "curves": [
        {"type": "circle", "center": [0, 0], "radius": 1},
        {"type": "circle", "center": [0, 0], "radius": 1, "tangents": [[0, 1]]}]}"#;
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(input),
        "curve 1: has a field `tangents`, which a `circle` curve does not take",
    );
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(r#"{"samples": 4, "curves": [{"type": "spiral", "points": [[0, 0]]}]}"#),
        "curve 0: has type \"spiral\"; the valid types are bezier, hermite, catmull_rom",
    );
    refused(
        &["eval", "-", "--backend", "cpu"],
        Some(
            r#"{"samples": 4, "curves": [{"type": "arc", "center": [0, 0], "radius": -1, "sweep": 1}]}"#,
        ),
        "curve 0: has radius -1.0; the radius must be finite and positive",
    );
}

#[test]
fn implicit_writes_polylines_and_names_bad_input() {
    // The issue's command, on both backends: one closed loop of length
    // 12 pi, the same vertex count.
    let mut counts = Vec::new();
    for backend in ["cpu", "gpu"] {
        let json = json_output(
            &[
                "implicit",
                "x^2 + y^2 - 36",
                "--bounds",
                "-8,-8,8,8",
                "--backend",
                backend,
            ],
            None,
        );
        let lines = json["polylines"].as_array().unwrap();
        assert_eq!(lines.len(), 1, "{backend}");
        assert_eq!(lines[0]["closed"], true);
        let points: Vec<[f64; 2]> = serde_json::from_value(lines[0]["points"].clone()).unwrap();
        let n = points.len();
        let length: f64 = (0..n)
            .map(|k| {
                let (a, b) = (points[k], points[(k + 1) % n]);
                (b[0] - a[0]).hypot(b[1] - a[1])
            })
            .sum();
        assert!(
            (length / (12.0 * std::f64::consts::PI) - 1.0).abs() < 1e-3,
            "{length}"
        );
        counts.push(n);
    }
    assert_eq!(counts[0], counts[1]);
    // Subdivision reports what it could not resolve.
    let json = json_output(
        &[
            "implicit",
            "(x^2 + y^2 - 1)^2",
            "--bounds",
            "-2,-2,2,2",
            "--resolution",
            "32",
            "--method",
            "subdivision",
        ],
        None,
    );
    assert!(json["polylines"].as_array().unwrap().is_empty());
    assert!(json["unresolved"].as_array().unwrap().len() > 10);
    // Counts in the grid's cells, the work in boxes.
    assert_eq!(json["cells"], 32 * 32);
    assert!(json["boxes"].as_u64().unwrap() > json["proved_empty"].as_u64().unwrap());
    // Undefined everywhere: one box, every cell skipped, and a note.
    let out = gputess(
        &[
            "implicit",
            "1/0",
            "--bounds",
            "-1,-1,1,1",
            "--resolution",
            "16",
            "--method",
            "subdivision",
        ],
        None,
    );
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (json["cells"].as_u64(), json["skipped_cells"].as_u64()),
        (Some(256), Some(256))
    );
    assert_eq!(json["boxes"], 1);
    assert!(String::from_utf8_lossy(&out.stderr).contains("every cell was skipped"));
    // A space curve.
    let json = json_output(
        &[
            "implicit",
            "x^2 + y^2 + z^2 - 4",
            "(x - 1)^2 + y^2 - 1",
            "--bounds",
            "-3,-3,-3,3,3,3",
        ],
        None,
    );
    assert_eq!(json["polylines"].as_array().unwrap().len(), 1);
    assert_eq!(json["polylines"][0]["closed"], true);
    // Errors in the expression (the input): the column of a syntax
    // error, a suggestion, an unknown variable, each with exit status 1
    // and a message.
    for (args, expected) in [
        (
            vec!["implicit", "x^2 + y^^2", "--bounds", "-8,-8,8,8"],
            "column 9",
        ),
        (
            vec!["implicit", "x^2 + sine(y)", "--bounds", "-8,-8,8,8"],
            "did you mean `sin`",
        ),
        (
            vec!["implicit", "x + z", "--bounds", "-8,-8,8,8"],
            "`z` is not a variable",
        ),
    ] {
        let out = gputess(&args, None);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    // Unusable options, whether the parser or the library finds them
    // (bounds, resolutions and steps out of range): exit status 2, with
    // the library's message.
    let space = ["x^2 + y^2 + z^2 - 4", "x", "--bounds", "-3,-3,-3,3,3,3"];
    for (args, expected) in [
        (vec!["x", "--bounds", "1,2,3"], "4 numbers"),
        (vec!["x", "--bounds", "-1,-1,1,1", "-o", "out.txt"], "SVG"),
        (vec!["x", "--bounds", "1,0,0,1"], "the box is empty along x"),
        (vec!["x", "--bounds", "nan,0,1,1"], "finite"),
        (
            vec!["x", "--bounds", "-1,-1,1,1", "--resolution", "40000"],
            "resolution 40000",
        ),
        (
            vec!["x", "--bounds", "-1,-1,1,1", "--resolution", "0"],
            "resolution 0",
        ),
        (
            vec!["x", "y", "--bounds", "0,0,0,1,1,0"],
            "the box is empty or too wide along z",
        ),
        (
            [&space[..], &["--resolution", "300"]].concat(),
            "resolution 300",
        ),
        ([&space[..], &["--step", "-1"]].concat(), "step is -1"),
        ([&space[..], &["--step", "5"]].concat(), "step is 5"),
        (
            vec!["1/x", "--bounds", "-1,-1,1,1", "-o", "x.npy"],
            "NPY output is for classify",
        ),
        (
            vec![
                "classify",
                "x",
                "--bounds",
                "-1,-1,1,1",
                "--random",
                "10",
                "--eps",
                "-1",
            ],
            "eps is -1",
        ),
    ] {
        let args = [&["implicit"][..], &args].concat();
        let out = gputess(&args, None);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

/// The grid method says why it found nothing, or skipped cells: f
/// without a sign change (0 everywhere, x^2), undefined on part of the
/// region (sqrt(x) on x < 0).
#[test]
fn implicit_notes_explain_empty_and_skipped_grids() {
    for backend in ["gpu", "cpu"] {
        for (f, crossing, skipped, note) in [
            ("0", 0, 0, "no curve found"),
            ("x^2", 0, 0, "no curve found"),
            ("sqrt(x) - 0.5", 8, 32, "32 of 64 cells were skipped"),
            // A pole: skipped cells, no crossing, and no claim of one sign.
            ("1/x", 0, 16, "16 of 64 cells were skipped"),
            ("x", 8, 0, ""),
        ] {
            let args = [
                "implicit",
                f,
                "--bounds",
                "-1,-1,1,1",
                "--resolution",
                "8",
                "--backend",
                backend,
            ];
            let out = gputess(&args, None);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{f}: {stderr}");
            let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(json["crossing_cells"], crossing, "{f}");
            assert_eq!(json["skipped_cells"], skipped, "{f}");
            if note.is_empty() {
                assert!(!stderr.contains("note"), "{f}: {stderr}");
            } else {
                assert!(stderr.contains(note), "{f} on {backend}: {stderr}");
            }
            assert_eq!(
                stderr.contains("no curve found"),
                crossing == 0 && skipped == 0,
                "{f} on {backend}: {stderr}"
            );
        }
    }
    // The JSON field is named only where the output has it.
    let dir = temp_dir("implicit_notes");
    let png = dir.join("pole.png");
    let out = gputess(
        &[
            "implicit",
            "1/x",
            "--bounds",
            "-1,-1,1,1",
            "--resolution",
            "8",
            "-o",
            png.to_str().unwrap(),
        ],
        None,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("16 of 64 cells were skipped:"), "{stderr}");
    assert!(!stderr.contains("skipped_cells"), "{stderr}");
}

/// Space curves take their default step inside the allowed range, and
/// bounds whose squares would overflow or underflow.
#[test]
fn space_curves_take_thin_and_extreme_bounds() {
    for bounds in [
        "-2,-2,-1e-7,2,2,1e-7",
        "-3e160,-3e160,-3e160,3e160,3e160,3e160",
        "0,0,0,1e-300,1e-300,1e-300",
    ] {
        let out = gputess(
            &["implicit", "z", "x^2 + y^2 - 1", "--bounds", bounds],
            None,
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{bounds}: {stderr}");
    }
    // The thin slab's circle is found with the default step.
    let json = json_output(
        &[
            "implicit",
            "z",
            "x^2 + y^2 - 1",
            "--bounds",
            "-2,-2,-1e-7,2,2,1e-7",
        ],
        None,
    );
    assert!(!json["polylines"].as_array().unwrap().is_empty(), "{json}");
}

#[test]
fn implicit_classify_reads_and_writes_npy() {
    let dir = temp_dir("classify");
    let points = [[0.0, 0.0], [7.0, 0.0], [6.0, 0.0], [-1.0, 2.0]];
    let input = dir.join("points.npy");
    std::fs::write(&input, gputess::io::points_npy(&points)).unwrap();
    let output = dir.join("classes.npy");
    for backend in ["cpu", "gpu"] {
        let out = gputess(
            &[
                "implicit",
                "classify",
                "x^2 + y^2 - 36",
                "--points",
                input.to_str().unwrap(),
                "--eps",
                "0.001",
                "-o",
                output.to_str().unwrap(),
                "--backend",
                backend,
            ],
            None,
        );
        assert_success(&out);
        let bytes = std::fs::read(&output).unwrap();
        // Codes: inside 0, outside 1, on 2.
        assert_eq!(&bytes[bytes.len() - 4..], &[0, 1, 2, 0], "{backend}");
    }
    let json = json_output(
        &[
            "implicit",
            "classify",
            "x^2 + y^2 - 36",
            "--bounds",
            "-8,-8,8,8",
            "--random",
            "1000",
            "--summary",
        ],
        None,
    );
    let counts = &json["counts"];
    let total: u64 = ["inside", "outside", "on", "undefined"]
        .iter()
        .map(|k| counts[k].as_u64().unwrap())
        .sum();
    assert_eq!(total, 1000);
    assert!(json.get("classes").is_none());
    // A malformed NPY file is a typed error naming the file.
    let bad = dir.join("bad.npy");
    std::fs::write(&bad, b"\x93NUMPY\x01\x00\x10\x00{'descr': '<i4'}").unwrap();
    let out = gputess(
        &[
            "implicit",
            "classify",
            "x",
            "--points",
            bad.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.npy"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every backend of `eval` answers; the f64 ones agree to rounding, `cpu
/// --precision f32` writes f32, and f32 from the reference is refused. `info` says what `auto` picks and why.
#[test]
fn eval_backends_and_precisions() {
    let reference = json_output(
        &["eval", "-", "--backend", "cpu-reference", "--derivatives"],
        Some(EXAMPLE),
    );
    for backend in ["auto", "cpu"] {
        let json = json_output(
            &["eval", "-", "--backend", backend, "--derivatives"],
            Some(EXAMPLE),
        );
        for key in ["points", "derivatives"] {
            for curve in 0..3 {
                let got = points_of(&json, curve, key);
                let expected = points_of(&reference, curve, key);
                assert_eq!(got.len(), expected.len());
                for (g, e) in got.iter().flatten().zip(expected.iter().flatten()) {
                    // The example's coordinates are within 100 and degrees
                    // within 4: gamma_{3n+6} in f64 times 1e3 covers both.
                    assert!(
                        (g - e).abs() <= 1e-12 * (1.0 + e.abs()),
                        "{backend} {key}: {g} vs {e}"
                    );
                }
            }
        }
    }
    let dir = temp_dir("precision");
    let output = dir.join("f32.npy");
    let out = gputess(
        &[
            "eval",
            "-",
            "--backend",
            "cpu",
            "--precision",
            "f32",
            "--samples",
            "5",
            "-o",
            output.to_str().unwrap(),
        ],
        Some(r#"{"curves": [{"points": [[0, 0], [1, 1]]}, {"points": [[1, 1], [2, 3]]}]}"#),
    );
    assert_success(&out);
    let bytes = std::fs::read(&output).unwrap();
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(
        header.contains("'<f4'") && header.contains("(2, 5, 2)"),
        "{header}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    usage_refused(
        &[
            "eval",
            "-",
            "--backend",
            "cpu-reference",
            "--precision",
            "f32",
        ],
        Some(EXAMPLE),
        "the reference computes in f64",
    );
    let info = gputess(&["info"], None);
    let text = String::from_utf8_lossy(&info.stdout);
    let auto = text
        .lines()
        .find(|l| l.starts_with("auto:"))
        .unwrap_or_default();
    assert!(
        auto.starts_with("auto:     cpu (") || auto.starts_with("auto:     gpu ("),
        "{text}"
    );
    if text.contains("type:     Cpu") {
        assert!(auto.contains("DeviceType::Cpu"), "{text}");
    }
}

/// Lengths that the output type cannot hold, or that the quadrature
/// cannot resolve, are errors naming the document's curve, never `null`
/// or a wrong number.
#[test]
fn arc_lengths_past_the_output_or_unresolvable_are_errors() {
    let huge = r#"{"curves": [{"points": [[0, 0], [1, 0]]}, {"type": "circle", "center": [0, 0], "radius": 1e308}]}"#;
    refused(
        &["arclength", "-", "--backend", "cpu"],
        Some(huge),
        "curve 1: its arc length (inf) is outside the range of f64",
    );
    let squeezed = r#"{"curves": [{"points": [[0, 0], [1, 0]]}, {"points": [[0, 0], [1, 1], [2, 0]], "weights": [1, 1e20, 1]}]}"#;
    refused(
        &["arclength", "-", "--backend", "cpu"],
        Some(squeezed),
        "curve 1: its arc length cannot be integrated to the accuracy asked",
    );
    // Weights 1e10 apart, which the rules used to step over (1.41 for 2.83).
    let far = r#"{"curves": [{"points": [[0, 0], [1, 1], [2, 0]], "weights": [1, 1e10, 1]}]}"#;
    let json = json_output(&["arclength", "-", "--backend", "cpu"], Some(far));
    let length = json["lengths"][0].as_f64().unwrap();
    assert!((length - 8f64.sqrt()).abs() < 1e-8, "{length}");
}

#[test]
fn flatten_refuses_outputs_it_does_not_write() {
    let dir = temp_dir("flatten-names");
    let input = r#"{"curves": [{"points": [[0, 0], [1, 2], [2, 0]]}]}"#;
    let png = dir.join("f.png");
    usage_refused(
        &[
            "flatten",
            "-",
            "--tolerance",
            "0.1",
            "-o",
            png.to_str().unwrap(),
        ],
        Some(input),
        "flatten writes JSON (*.json, a name without an extension, or -) or SVG (*.svg)",
    );
    assert!(!png.exists());
    for name in ["f.json", "f.SVG", "f"] {
        let out = dir.join(name);
        // The CPU backend: flattening has no GPU kernel on GL adapters.
        let run = gputess(
            &[
                "flatten",
                "-",
                "--tolerance",
                "0.1",
                "--backend",
                "cpu",
                "-o",
                out.to_str().unwrap(),
            ],
            Some(input),
        );
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(
            text.starts_with("<svg") || text.starts_with("<?xml"),
            name == "f.SVG",
            "{name}"
        );
    }
}

/// The SVG of a flattened batch fits any finite coordinates into its
/// 1000-unit box: the segment from (1e308, -1e308) to (-1e308, 1e308),
/// whose extent overflows f64, runs corner to corner of the drawing area.
#[test]
fn flatten_svg_fits_coordinates_at_the_top_of_f64() {
    let input = r#"{"curves": [{"points": [[1e308, -1e308], [-1e308, 1e308]]}]}"#;
    let run = gputess(
        &[
            "flatten",
            "-",
            "--tolerance",
            "1e298",
            "--backend",
            "cpu",
            "-o",
            "-",
        ],
        Some(input),
    );
    assert_success(&run);
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["curves"][0]["points"].as_array().unwrap().len(), 2);
    let dir = temp_dir("flatten-huge");
    let out = dir.join("huge.svg");
    let run = gputess(
        &[
            "flatten",
            "-",
            "--tolerance",
            "1e298",
            "--backend",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ],
        Some(input),
    );
    assert_success(&run);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(
        svg.contains(r#"d="M950.000 950.000 L50.000 50.000""#),
        "{svg}"
    );
    // Subnormal extents, whose 900 / size overflows, fit too.
    for (points, path) in [
        (
            "[[1e-308, 1e-308], [2e-308, 0]]",
            "M50.000 50.000 L950.000 950.000",
        ),
        (
            "[[1e-310, 0], [0, 1e-310]]",
            "M950.000 950.000 L50.000 50.000",
        ),
        (
            "[[5e-324, 0], [1e-323, 5e-324]]",
            "M50.000 950.000 L950.000 50.000",
        ),
    ] {
        let input = format!(r#"{{"curves": [{{"points": {points}}}]}}"#);
        let run = gputess(
            &[
                "flatten",
                "-",
                "--tolerance",
                "1",
                "--backend",
                "cpu",
                "-o",
                out.to_str().unwrap(),
            ],
            Some(&input),
        );
        assert_success(&run);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.contains(&format!(r#"d="{path}""#)), "{points}: {svg}");
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn classify_names_a_points_file_of_the_wrong_shape_as_input() {
    let dir = temp_dir("classify-shape");
    // A (4, 3) float64 NPY array, written by hand.
    let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 3), }";
    let mut header = format!("{dict:<117}\n").into_bytes();
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.append(&mut header);
    bytes.extend((0..12).flat_map(|k| f64::from(k).to_le_bytes()));
    let input = dir.join("p3.npy");
    std::fs::write(&input, bytes).unwrap();
    let stderr = refused(
        &[
            "implicit",
            "classify",
            "x^2 + y^2 - 1",
            "--points",
            input.to_str().unwrap(),
            "--backend",
            "cpu",
        ],
        None,
        "p3.npy: classify takes points of 2 coordinates, the array has 3",
    );
    assert!(!stderr.contains("cannot write"), "{stderr}");
    // A JSON points file is an object; the message names the file once
    // and no type of the program's own.
    for (text, message) in [
        (
            "[]",
            "p.json: not a JSON object; expected {\"points\": [[x, y], ...]}",
        ),
        (
            r#"{"points": 3}"#,
            "p.json: malformed JSON at line 1, column 12: invalid type: integer `3`",
        ),
    ] {
        let input = dir.join("p.json");
        std::fs::write(&input, text).unwrap();
        let stderr = refused(
            &[
                "implicit",
                "classify",
                "x - y",
                "--points",
                input.to_str().unwrap(),
            ],
            None,
            message,
        );
        assert!(!stderr.contains("struct"), "{stderr}");
        assert_eq!(stderr.matches("p.json").count(), 1, "{stderr}");
    }
    // On standard input too, an array is JSON (not a BPT count), refused
    // where it stands.
    refused(
        &["tessellate", "-", "-o", "-"],
        Some("\n\n   [\n]"),
        "line 3, column 4: a patches document is a JSON object",
    );
}
