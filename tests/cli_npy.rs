//! `gputess eval` on NPY control points: streamed chunk by chunk, it gives
//! the same bits as the same curves given as JSON, and refuses unusable
//! files by name and curve, leaving nothing behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn gputess(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gputess"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("gputess runs")
}

fn succeeds(args: &[&str]) -> Output {
    let out = gputess(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refused(args: &[&str], message: &str) {
    let out = gputess(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(
        stderr.contains(message),
        "{args:?}: expected '{message}' in '{stderr}'"
    );
}

/// As [`refused`], for a usage error (exit status 2): options that do not
/// go together, or with NPY input.
fn usage_refused(args: &[&str], message: &str) {
    let out = gputess(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(message),
        "{args:?}: expected '{message}' in '{stderr}'"
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gputess-npy-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An NPY 1.0 file of `values` (`descr` bytes each) with `shape`, written
/// by hand so that the test does not depend on the writer it checks.
fn npy_bytes(descr: &str, shape: &[usize], data: &[u8], fortran: bool) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let dims = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let order = if fortran { "True" } else { "False" };
    npy_with_dict(
        &format!("{{'descr': '{descr}', 'fortran_order': {order}, 'shape': {dims}, }}"),
        data,
    )
}

/// An NPY 1.0 file of the header dictionary `dict` as written, padded,
/// then `data`.
fn npy_with_dict(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut dict = dict.to_string();
    while !(10 + dict.len() + 1).is_multiple_of(64) {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend_from_slice(data);
    out
}

fn f8_npy(shape: &[usize], values: &[f64]) -> Vec<u8> {
    let data: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
    npy_bytes("<f8", shape, &data, false)
}

/// Deterministic values in [-1, 1) (a fixed-seed LCG).
fn random_values(count: usize, seed: u64) -> Vec<f64> {
    let mut state = seed;
    (0..count)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// The same curves as a JSON batch.
fn json_batch(
    curves: usize,
    points: usize,
    dim: usize,
    coords: &[f64],
    weights: Option<&[f64]>,
) -> String {
    let mut out = String::from("{\"curves\": [");
    for c in 0..curves {
        if c > 0 {
            out.push(',');
        }
        let pts: Vec<String> = (0..points)
            .map(|p| {
                let start = (c * points + p) * dim;
                let xs: Vec<String> = coords[start..start + dim]
                    .iter()
                    .map(|x| format!("{x:?}"))
                    .collect();
                format!("[{}]", xs.join(","))
            })
            .collect();
        out.push_str(&format!("{{\"points\": [{}]", pts.join(",")));
        if let Some(w) = weights {
            let ws: Vec<String> = w[c * points..(c + 1) * points]
                .iter()
                .map(|x| format!("{x:?}"))
                .collect();
            out.push_str(&format!(", \"weights\": [{}]", ws.join(",")));
        }
        out.push('}');
    }
    out.push_str("]}");
    out
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

/// Chunked NPY input gives exactly the bytes of the JSON path, for every
/// backend and precision, plain and rational, with derivatives, with
/// chunks that do not divide the batch.
#[test]
fn npy_input_gives_the_bits_of_json_input() {
    let dir = temp_dir("same");
    let (curves, points, dim) = (203, 5, 3);
    let coords = random_values(curves * points * dim, 7);
    let weights: Vec<f64> = random_values(curves * points, 8)
        .iter()
        .map(|w| 0.5 + w.abs() * 1.5)
        .collect();
    let input = dir.join("points.npy");
    std::fs::write(&input, f8_npy(&[curves, points, dim], &coords)).unwrap();
    let weights_npy = dir.join("weights.npy");
    std::fs::write(&weights_npy, f8_npy(&[curves, points], &weights)).unwrap();
    let gpu = std::env::var_os("GPUTESS_REQUIRE_GPU").is_some();
    let mut runs = vec![
        ("cpu", "f64", "de-casteljau"),
        ("cpu", "f32", "bernstein"),
        ("cpu", "f32", "compensated-de-casteljau"),
        ("cpu-reference", "f64", "de-casteljau"),
    ];
    if gpu {
        runs.push(("gpu", "f32", "de-casteljau"));
        runs.push(("gpu", "f32", "bernstein"));
    }
    for rational in [false, true] {
        let json = dir.join("points.json");
        let w = rational.then_some(weights.as_slice());
        std::fs::write(&json, json_batch(curves, points, dim, &coords, w)).unwrap();
        for &(backend, precision, method) in &runs {
            let from_json = dir.join("from_json.npy");
            let from_npy = dir.join("from_npy.npy");
            let common = [
                "--samples",
                "17",
                "--backend",
                backend,
                "--precision",
                precision,
                "--method",
                method,
                "--derivatives",
            ];
            let mut args = vec!["eval", s(&json), "-o", s(&from_json)];
            args.extend(common);
            succeeds(&args);
            let mut args = vec![
                "eval",
                s(&input),
                "-o",
                s(&from_npy),
                "--chunk-curves",
                "10",
            ];
            if rational {
                args.extend(["--weights", s(&weights_npy)]);
            }
            args.extend(common);
            let out = succeeds(&args);
            let summary = String::from_utf8_lossy(&out.stderr);
            assert!(
                summary.contains("203 curves x 17 samples (dimension 3) in 21 chunks"),
                "{summary}"
            );
            // Rates carry an SI prefix that keeps their figure at 1 or
            // more, however small the job ("12.3 k points/s", not "0.0 M").
            let rates = summary.split(" s: ").nth(1).unwrap_or_default();
            let (points, bytes) = rates.split_once(", ").unwrap_or_default();
            for (rate, units) in [
                (
                    points,
                    ["points/s", "k points/s", "M points/s", "G points/s"],
                ),
                (
                    bytes.split(" written").next().unwrap_or_default(),
                    ["B/s", "kB/s", "MB/s", "GB/s"],
                ),
            ] {
                let (figure, unit) = rate.split_once(' ').unwrap_or_default();
                assert!(
                    figure.parse::<f64>().is_ok_and(|f| f >= 1.0) && units.contains(&unit),
                    "rate '{rate}' in {summary}"
                );
            }
            let case = format!("{backend} {precision} {method} rational {rational}");
            assert_eq!(
                std::fs::read(&from_json).unwrap(),
                std::fs::read(&from_npy).unwrap(),
                "{case}: positions"
            );
            assert_eq!(
                std::fs::read(dir.join("from_json.derivatives.npy")).unwrap(),
                std::fs::read(dir.join("from_npy.derivatives.npy")).unwrap(),
                "{case}: derivatives"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `<f4` control points are widened exactly, and the output streams to
/// standard output as one NPY array.
#[test]
fn f4_input_and_standard_output() {
    let dir = temp_dir("f4");
    let (curves, points, dim) = (40, 4, 2);
    let coords: Vec<f64> = random_values(curves * points * dim, 3)
        .iter()
        .map(|&x| f64::from(x as f32))
        .collect();
    let f4: Vec<u8> = coords
        .iter()
        .flat_map(|&x| (x as f32).to_le_bytes())
        .collect();
    let narrow = dir.join("f4.npy");
    std::fs::write(
        &narrow,
        npy_bytes("<f4", &[curves, points, dim], &f4, false),
    )
    .unwrap();
    let wide = dir.join("f8.npy");
    std::fs::write(&wide, f8_npy(&[curves, points, dim], &coords)).unwrap();
    let args = |input: &Path| {
        succeeds(&[
            "eval",
            s(input),
            "--samples",
            "9",
            "--backend",
            "cpu",
            "-o",
            "-",
            "--chunk-curves",
            "3",
        ])
        .stdout
    };
    let from_f4 = args(&narrow);
    assert_eq!(from_f4, args(&wide));
    assert!(from_f4.starts_with(b"\x93NUMPY"));
    let header_len = u16::from_le_bytes([from_f4[8], from_f4[9]]) as usize;
    assert_eq!(from_f4.len(), 10 + header_len + curves * 9 * dim * 8);
    let header = std::str::from_utf8(&from_f4[10..10 + header_len]).unwrap();
    assert!(header.contains("'shape': (40, 9, 2)"), "{header}");
    // The endpoints are interpolated exactly: sample 0 is P0.
    let first = f64::from_le_bytes(
        from_f4[10 + header_len..18 + header_len]
            .try_into()
            .unwrap(),
    );
    assert_eq!(first, coords[0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Unusable files and arguments are refused with the file or curve named,
/// and leave nothing at the output paths.
#[test]
fn unusable_npy_input_is_refused_by_name_and_leaves_nothing() {
    let dir = temp_dir("bad");
    let good_coords = random_values(50 * 4 * 2, 11);
    let write = |name: &str, bytes: Vec<u8>| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let good = write("good.npy", f8_npy(&[50, 4, 2], &good_coords));
    let mut nan = good_coords.clone();
    nan[(37 * 4 + 2) * 2 + 1] = f64::NAN;
    let nan = write("nan.npy", f8_npy(&[50, 4, 2], &nan));
    let mut weights = vec![1.0; 50 * 4];
    weights[44 * 4 + 3] = -2.0;
    let negative = write("negative_weight.npy", f8_npy(&[50, 4], &weights));
    let wrong_weights = write("wrong_weights.npy", f8_npy(&[50, 3], &vec![1.0; 150]));
    let rank2 = write("rank2.npy", f8_npy(&[50, 8], &good_coords));
    let mut truncated_bytes = f8_npy(&[50, 4, 2], &good_coords);
    truncated_bytes.truncate(truncated_bytes.len() - 8);
    let truncated = write("truncated.npy", truncated_bytes);
    let ints: Vec<u8> = (0..400i64).flat_map(|x| x.to_le_bytes()).collect();
    let int = write("int.npy", npy_bytes("<i8", &[50, 4, 2], &ints, false));
    let big_endian = write("big.npy", npy_bytes(">f8", &[50, 4, 2], &ints, false));
    let fortran = write("fortran.npy", npy_bytes("<f8", &[50, 4, 2], &ints, true));
    let not_npy = write("text.npy", b"curves, please".to_vec());
    let degree = write("degree.npy", f8_npy(&[2, 70, 1], &vec![0.5; 140]));
    let json = write(
        "batch.json",
        br#"{"curves": [{"points": [[0, 0], [1, 1]]}]}"#.to_vec(),
    );
    let out = dir.join("out.npy");
    let before = files_in(&dir);
    let run_eval = |input: &Path, extra: &[&str], message: &str, usage: bool| {
        let mut args = vec![
            "eval",
            s(input),
            "-o",
            s(&out),
            "--backend",
            "cpu",
            "--chunk-curves",
            "8",
        ];
        args.extend(extra);
        if usage {
            usage_refused(&args, message);
        } else {
            refused(&args, message);
        }
        assert_eq!(files_in(&dir), before, "{input:?} {extra:?} left a file");
    };
    let eval = |input: &Path, extra: &[&str], message: &str| run_eval(input, extra, message, false);
    let eval_usage =
        |input: &Path, extra: &[&str], message: &str| run_eval(input, extra, message, true);
    let samples = ["--samples", "16"];
    eval(&nan, &samples, "curve 37");
    eval(
        &good,
        &["--samples", "16", "--weights", s(&negative)],
        "curve 44",
    );
    eval(
        &good,
        &["--samples", "16", "--weights", s(&wrong_weights)],
        "weights need shape (curves, points) = (50, 4)",
    );
    eval(
        &rank2,
        &samples,
        "shape [50, 8]: control points need shape (curves, points, dimension)",
    );
    eval(
        &truncated,
        &samples,
        "needs 3200 bytes of data, the file has 3192",
    );
    eval(&int, &samples, "dtype '<i8' is not little-endian f8 or f4");
    eval(&big_endian, &samples, "dtype '>f8'");
    eval(&fortran, &samples, "Fortran-order");
    eval(&not_npy, &samples, "no \\x93NUMPY magic");
    eval(&degree, &samples, "degree 69, over the limit of 64");
    eval(&dir.join("missing.npy"), &samples, "missing.npy");
    eval_usage(&good, &[], "--samples");
    eval_usage(&good, &["--samples", "16", "--curvature"], "--curvature");
    eval(
        &good,
        &["--samples", "16", "--max-output", "10K"],
        "over the cap of 10240 bytes",
    );
    eval_usage(&json, &["--weights", s(&negative)], "NPY input only");
    usage_refused(
        &[
            "eval",
            s(&good),
            "--samples",
            "4",
            "-o",
            s(&dir.join("out.json")),
        ],
        "NPY input is written as NPY",
    );
    // A directory is named as one, not as a name without .npy.
    refused(
        &["eval", s(&good), "--samples", "4", "-o", s(&dir)],
        "is a directory; name a file ending in .npy",
    );
    usage_refused(
        &[
            "eval",
            s(&good),
            "--samples",
            "4",
            "-o",
            "-",
            "--derivatives",
        ],
        "--derivatives",
    );
    assert_eq!(files_in(&dir), before);
    // A failed write (the derivatives' path is a directory) leaves neither file.
    std::fs::create_dir(dir.join("out.derivatives.npy")).unwrap();
    refused(
        &[
            "eval",
            s(&good),
            "--samples",
            "4",
            "-o",
            s(&out),
            "--derivatives",
            "--backend",
            "cpu",
        ],
        "out.derivatives.npy",
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A curve whose samples alone are over the chunk budget runs in pieces
/// of samples, with the bits of the unsplit evaluation.
#[test]
fn curves_with_millions_of_samples_run_in_pieces_with_the_same_bits() {
    let dir = temp_dir("pieces");
    let coords = random_values(2 * 4 * 2, 21);
    let input = dir.join("two.npy");
    std::fs::write(&input, f8_npy(&[2, 4, 2], &coords)).unwrap();
    let json = dir.join("two.json");
    std::fs::write(&json, json_batch(2, 4, 2, &coords, None)).unwrap();
    let mut runs = vec![("cpu", "f64", "300000"), ("cpu", "f32", "600000")];
    if std::env::var_os("GPUTESS_REQUIRE_GPU").is_some() {
        runs.push(("gpu", "f32", "450000"));
        // The f64 kernels too where the adapter has them: each piece must
        // take their f64 parameters, not the f32 kernels'.
        let info = String::from_utf8_lossy(&succeeds(&["info"]).stdout).into_owned();
        if info.contains("f64 kernels:         yes") {
            runs.push(("gpu", "f64", "300000"));
        }
    }
    for (backend, precision, samples) in runs {
        let (a, b) = (dir.join("a.npy"), dir.join("b.npy"));
        let common = [
            "--samples",
            samples,
            "--backend",
            backend,
            "--precision",
            precision,
            "--derivatives",
        ];
        let mut args = vec!["eval", s(&json), "-o", s(&a)];
        args.extend(common);
        succeeds(&args);
        let mut args = vec!["eval", s(&input), "-o", s(&b)];
        args.extend(common);
        let out = succeeds(&args);
        let summary = String::from_utf8_lossy(&out.stderr);
        let chunks: usize = summary
            .split(" chunks")
            .next()
            .and_then(|head| head.rsplit(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        assert!(chunks > 2, "{backend} {precision}: not split: {summary}");
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "{backend} {precision}: positions"
        );
        assert!(
            std::fs::read(dir.join("a.derivatives.npy")).unwrap()
                == std::fs::read(dir.join("b.derivatives.npy")).unwrap(),
            "{backend} {precision}: derivatives"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Outputs never overwrite the inputs, a directory in the way of one output
/// leaves the user's other file alone, and the header is read as numpy
/// writes and reads it.
#[test]
fn inputs_and_existing_files_are_safe_and_headers_follow_numpy() {
    let dir = temp_dir("safe");
    let coords = random_values(5 * 4 * 2, 31);
    let data: Vec<u8> = coords.iter().flat_map(|x| x.to_le_bytes()).collect();
    let input = dir.join("in.npy");
    std::fs::write(&input, f8_npy(&[5, 4, 2], &coords)).unwrap();
    let original = std::fs::read(&input).unwrap();
    let weights = dir.join("w.npy");
    std::fs::write(&weights, f8_npy(&[5, 4], &[1.0; 20])).unwrap();
    let base = ["--samples", "4", "--backend", "cpu"];
    let with = |extra: &[&str]| {
        let mut args = vec!["eval", s(&input)];
        args.extend(base);
        args.extend(extra);
        args.into_iter().map(str::to_string).collect::<Vec<_>>()
    };
    let run = |args: &[String], message: &str| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, message);
    };
    run(&with(&["-o", s(&input)]), "is the input");
    // A file named just `.npy` ends in .npy.
    let dot_npy = dir.join(".npy");
    let args = with(&["-o", s(&dot_npy)]);
    succeeds(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(std::fs::read(&dot_npy).unwrap().starts_with(b"\x93NUMPY"));
    run(
        &with(&["-o", s(&weights), "--weights", s(&weights)]),
        "is the input",
    );
    std::os::unix::fs::symlink(&input, dir.join("link.npy")).unwrap();
    run(&with(&["-o", s(&dir.join("link.npy"))]), "is the input");
    assert_eq!(std::fs::read(&input).unwrap(), original);
    // The positions file exists; the derivatives' path is a directory.
    let out = dir.join("out.npy");
    std::fs::write(&out, b"keep me").unwrap();
    std::fs::create_dir(dir.join("out.derivatives.npy")).unwrap();
    run(&with(&["-o", s(&out), "--derivatives"]), "is a directory");
    assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
    // Header forms numpy accepts are read; forms it refuses are refused.
    let expected = {
        succeeds(&[
            "eval",
            s(&input),
            "--samples",
            "4",
            "--backend",
            "cpu",
            "-o",
            s(&out),
        ]);
        std::fs::read(&out).unwrap()
    };
    let with_header = |dict: &str, data: &[u8]| {
        let path = dir.join("header.dat");
        std::fs::write(&path, npy_with_dict(dict, data)).unwrap();
        path
    };
    for good in [
        r#"{"descr": "<f8", "fortran_order": False, "shape": (5, 4, 2)}"#,
        "{ 'descr' : '=f8' , 'fortran_order' : False , 'shape' : ( 5 , 4 , 2 ) , }",
        "{'shape': (5, 4, 2), 'fortran_order': False, 'descr': 'f8'}",
    ] {
        let path = with_header(good, &data);
        // Found to be NPY by its content, whatever the name.
        let got = succeeds(&[
            "eval",
            s(&path),
            "--samples",
            "4",
            "--backend",
            "cpu",
            "-o",
            "-",
        ])
        .stdout;
        assert_eq!(got, expected, "{good}");
    }
    for (bad, message) in [
        (
            "{'descr': '<f8', 'shape': (5, 4, 2)}",
            "needs the keys 'descr', 'fortran_order' and 'shape'",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 4, 2), 'shape': (2, 4, 2)}",
            "appears twice",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 4, 2), 'extra': 'x'}",
            "unexpected key 'extra'",
        ),
        (
            "{'descr': '<f8', 'fortran_order': 1, 'shape': (5, 4, 2)}",
            "malformed value",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 4, 2)} junk",
            "after the header's closing brace",
        ),
        (
            "{'descr': [('x', '<f8'), ('y', '<f8')], 'fortran_order': False, 'shape': (5, 4)}",
            "structured dtype",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (5, 0, 2)}",
            "at least one control point",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 4, 5)}",
            "dimension 5",
        ),
        (
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 66, 1)}",
            "degree 65, over the limit of 64",
        ),
    ] {
        let bytes = if bad.contains("(5, 0, 2)") || bad.contains("(0, 4, 5)") {
            Vec::new()
        } else if bad.contains("(1, 66, 1)") {
            vec![0; 66 * 8]
        } else if bad.contains("(5, 4)") {
            vec![0; 5 * 4 * 16]
        } else {
            data.clone()
        };
        let path = with_header(bad, &bytes);
        refused(
            &[
                "eval",
                s(&path),
                "--samples",
                "4",
                "--backend",
                "cpu",
                "-o",
                "-",
            ],
            message,
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ctrl-C (SIGINT) during a stream stops it, exits 130 and leaves no
/// temporary file.
#[test]
fn an_interrupted_stream_leaves_nothing() {
    let dir = temp_dir("interrupt");
    let input = dir.join("many.npy");
    let curves = 20_000;
    std::fs::write(
        &input,
        f8_npy(&[curves, 4, 2], &random_values(curves * 8, 41)),
    )
    .unwrap();
    let out = dir.join("out.npy");
    let child = Command::new(env!("CARGO_BIN_EXE_gputess"))
        .args([
            "eval",
            s(&input),
            "--samples",
            "5000",
            "--backend",
            "cpu",
            "--chunk-curves",
            "50",
            "-o",
            s(&out),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the temporary file exists, then interrupt.
    let started = std::time::Instant::now();
    while files_in(&dir).len() < 2 && started.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let finished = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&finished.stderr);
    assert_eq!(finished.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_eq!(files_in(&dir), ["many.npy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A JSON batch from a pipe is read whole: the NPY sniffing reads only
/// regular files.
#[test]
fn json_from_a_named_pipe_is_not_sniffed_away() {
    let dir = temp_dir("fifo");
    let fifo = dir.join("batch.json");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let writer_path = fifo.clone();
    let writer = std::thread::spawn(move || {
        std::fs::write(
            &writer_path,
            br#"{"samples": 3, "curves": [{"points": [[0, 0], [2, 4]]}]}"#,
        )
    });
    let out = succeeds(&["eval", s(&fifo), "--backend", "cpu"]);
    writer.join().unwrap().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("[1.0, 2.0]"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}
