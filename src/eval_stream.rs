//! `gputess eval` on NPY input: control points read, evaluated and written
//! a chunk of curves at a time, so that memory stays bounded however large
//! the output (a 40 GB result needs the same few tens of megabytes as a
//! small one). Reading and validating run on one thread, evaluating on
//! another and writing on a third, with at most one chunk waiting between
//! each two.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use gputess::backend::{Backend, Evaluator, Output, Precision};
use gputess::io::{self, NpyCurves, NpyWriter, Scalar};
use gputess::{CurveBatch, Error, EvalOptions, Evaluated, Method, Sampling};

/// Output bytes per array in one chunk. Below glibc's largest mmap
/// threshold (32 MiB), so that freed chunks are reused from the heap
/// instead of being mapped, faulted in and unmapped again every time.
const CHUNK_ARRAY_BYTES: u64 = 16 << 20;

/// One streamed evaluation.
#[derive(Debug)]
pub struct StreamJob<'a> {
    pub input: &'a Path,
    pub weights: Option<&'a Path>,
    pub output: &'a Path,
    pub samples: u32,
    pub method: Method,
    pub derivatives: bool,
    /// Curves per chunk; `None` sizes chunks to [`CHUNK_ARRAY_BYTES`].
    pub chunk_curves: Option<usize>,
    /// Refuse an output (all files) larger than this many bytes.
    pub max_output: Option<u64>,
}

/// What a run did, for the summary line.
#[derive(Debug)]
pub struct Summary {
    pub curves: usize,
    pub samples: usize,
    pub dimension: usize,
    pub chunks: usize,
    pub bytes_written: u64,
    pub seconds: f64,
}

/// Where derivatives go beside `output`: `NAME.derivatives.npy`.
pub fn derivatives_path(output: &Path) -> std::path::PathBuf {
    output.with_extension("derivatives.npy")
}

/// Runs `job` on `evaluator`.
///
/// # Errors
/// [`Error::Io`] naming the file for unusable input or a failed write;
/// [`Error::InvalidCurve`] naming the curve by its index in the file;
/// [`Error::InvalidOption`] for an output over `--max-output`. Nothing is
/// left at the output paths after an error.
pub fn run(job: &StreamJob<'_>, evaluator: &Evaluator) -> Result<Summary, Error> {
    STREAMING.store(true, std::sync::atomic::Ordering::Relaxed);
    let result = match evaluator.precision() {
        Precision::F32 => stream::<f32>(job, evaluator, |out| match out {
            Output::F32(result) => Some(result),
            Output::F64(_) => None,
        }),
        Precision::F64 => stream::<f64>(job, evaluator, |out| match out {
            Output::F64(result) => Some(result),
            Output::F32(_) => None,
        }),
    };
    STREAMING.store(false, std::sync::atomic::Ordering::Relaxed);
    if interrupted() && result.is_err() {
        // Everything is cleaned up: leave with the status of an interrupt.
        eprintln!("gputess: interrupted; no output was written");
        std::process::exit(130);
    }
    result
}

/// The positions file and, with derivatives, its sibling.
struct Writers<S> {
    positions: NpyWriter<S>,
    derivatives: Option<NpyWriter<S>>,
}

fn stream<S: Scalar + Send>(
    job: &StreamJob<'_>,
    evaluator: &Evaluator,
    typed: fn(Output) -> Option<Evaluated<S>>,
) -> Result<Summary, Error> {
    let started = Instant::now();
    let mut curves = NpyCurves::open(job.input, job.weights)?;
    let (count, _, dimension) = curves.shape();
    let samples = job.samples as usize;
    let arrays = 1 + u64::from(job.derivatives);
    let scalar_bytes = std::mem::size_of::<S>() as u64;
    let curve_bytes = (samples * dimension.max(1)) as u64 * scalar_bytes;
    let total_bytes = curve_bytes
        .checked_mul(count as u64)
        .and_then(|b| b.checked_mul(arrays))
        .ok_or_else(|| Error::TooLarge(format!("{count} curves x {samples} samples")))?;
    if let Some(cap) = job.max_output {
        if total_bytes > cap {
            return Err(Error::InvalidOption {
                option: "--max-output",
                reason: format!(
                    "the output would be {total_bytes} bytes, over the cap of {cap} bytes"
                ),
            });
        }
    }
    // The input chunk (held as f64, several times over while it is read,
    // validated and packed) stays within the same budget as the output.
    let input_bytes = (curves.shape().1 * dimension.max(1)) as u64 * 8 * 3 + 64;
    let chunk_curves = job
        .chunk_curves
        .unwrap_or_else(|| {
            let per_curve = curve_bytes.max(input_bytes).max(1);
            usize::try_from(CHUNK_ARRAY_BYTES / per_curve).unwrap_or(1)
        })
        .max(1);
    // A curve whose own output is over the budget runs in pieces of
    // samples, at explicit parameters equal to the backend's uniform ones
    // (so that the bits do not depend on the split).
    // (The fast CPU backend's basis table holds a value per sample and
    // control point: count it too.)
    let points = curves.shape().1 as u64;
    let per_sample = (dimension.max(1) as u64 * scalar_bytes * (points + arrays)).max(1);
    let sample_piece = (per_sample * samples as u64 > CHUNK_ARRAY_BYTES).then(|| {
        usize::try_from(CHUNK_ARRAY_BYTES / per_sample)
            .unwrap_or(usize::MAX)
            .max(1)
    });
    let kernels = (evaluator.backend() == Backend::Gpu).then(|| evaluator.precision());
    let parameter = move |j: usize| match kernels {
        Some(Precision::F32) => f64::from(gputess::gpu::kernel_parameter(j as u32, job.samples)),
        Some(Precision::F64) => gputess::gpu::kernel_parameter_f64(j as u32, job.samples),
        None => gputess::batch::uniform_parameter(j, samples),
    };
    let shape = [count, samples, dimension];
    let mut writers = Writers {
        positions: NpyWriter::<S>::create(job.output, &shape)?,
        derivatives: job
            .derivatives
            .then(|| NpyWriter::<S>::create(&derivatives_path(job.output), &shape))
            .transpose()?,
    };
    let progress = progress_bar(count as u64 * samples as u64, total_bytes);
    let mut options = EvalOptions::new()
        .with_method(job.method)
        .with_derivatives(job.derivatives);
    // Every chunk is a batch of the same shape: when the whole input is
    // worth a specialised pipeline, every chunk runs it, however small.
    let degree = curves.shape().1.saturating_sub(1);
    let whole_work = gputess::gpu::specialisation_work(
        job.method,
        degree,
        (count as u64).saturating_mul(samples as u64),
    );
    if whole_work >= options.specialise_from_work {
        options = options.with_specialise_from_work(0);
    }
    let mut chunks = 0;
    let outcome = std::thread::scope(|scope| {
        let (send, receive) = std::sync::mpsc::sync_channel::<Evaluated<S>>(1);
        let progress = &progress;
        let writer = scope.spawn(move || -> (Writers<S>, Result<(), Error>) {
            for result in receive {
                let written = writers.positions.write(result.positions()).and_then(|()| {
                    match (&mut writers.derivatives, result.derivatives()) {
                        (Some(out), Some(values)) => out.write(values),
                        _ => Ok(()),
                    }
                });
                if let Err(e) = written {
                    return (writers, Err(e));
                }
                progress.inc((result.positions().len() / dimension.max(1)) as u64);
            }
            (writers, Ok(()))
        });
        // Reading and validating a chunk overlaps the evaluation of the
        // one before it.
        let (send_batch, receive_batch) =
            std::sync::mpsc::sync_channel::<Result<(usize, CurveBatch), Error>>(1);
        scope.spawn(move || {
            let mut params = Vec::new();
            while curves.remaining() > 0 {
                if interrupted() {
                    let _ = send_batch.send(Err(stopped(job)));
                    break;
                }
                let mut batch = CurveBatch::new();
                let Some(piece) = sample_piece else {
                    let read = curves
                        .read_chunk(chunk_curves, Sampling::Uniform(job.samples), &mut batch)
                        .map(|first| (first, batch));
                    let failed = read.is_err();
                    if send_batch.send(read).is_err() || failed {
                        break;
                    }
                    continue;
                };
                // One curve, validated once, then its samples in pieces.
                let first = match curves.read_chunk(1, Sampling::Uniform(1), &mut batch) {
                    Ok(first) => first,
                    Err(e) => {
                        let _ = send_batch.send(Err(e));
                        break;
                    }
                };
                let curve = batch.curve(0);
                for start in (0..samples).step_by(piece) {
                    if interrupted() {
                        let _ = send_batch.send(Err(stopped(job)));
                        return;
                    }
                    params.clear();
                    params.extend((start..samples.min(start + piece)).map(parameter));
                    let mut part = CurveBatch::new();
                    let pushed = part
                        .push_flat(
                            curve.dimension(),
                            curve.coords(),
                            curve.weights(),
                            Sampling::Params(&params),
                        )
                        .map(|_| (first, part));
                    let failed = pushed.is_err();
                    if send_batch.send(pushed).is_err() || failed {
                        return;
                    }
                }
            }
        });
        let evaluated = (|| -> Result<(), Error> {
            for read in receive_batch {
                let (first, batch) = read?;
                let output = evaluator
                    .evaluate(&batch, &options)
                    .map_err(|e| in_file(e, first))?;
                let result = typed(output).ok_or_else(|| {
                    Error::Device("the backend returned another precision than it promised".into())
                })?;
                chunks += 1;
                if send.send(result).is_err() {
                    // The writer stopped on an error; it reports it.
                    break;
                }
            }
            Ok(())
        })();
        drop(send);
        match writer.join() {
            // An evaluation error first: a failed write follows from it.
            Ok((writers, written)) => evaluated.and(written).map(|()| writers),
            Err(_) => Err(Error::Io {
                path: job.output.display().to_string(),
                message: "the thread writing the output stopped unexpectedly".into(),
            }),
        }
    });
    progress.finish_and_clear();
    let writers = outcome?;
    // An interrupt after the last chunk was read still keeps the files
    // from appearing.
    if interrupted() {
        return Err(stopped(job));
    }
    // Finished in order, persisted together: both files or neither.
    let mut finished = vec![writers.positions.finish()?];
    if let Some(derivatives) = writers.derivatives {
        finished.push(derivatives.finish()?);
    }
    io::persist(finished)?;
    Ok(Summary {
        curves: count,
        samples,
        dimension,
        chunks,
        bytes_written: total_bytes,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The error of a stream stopped by an interrupt.
fn stopped(job: &StreamJob<'_>) -> Error {
    Error::Io {
        path: job.output.display().to_string(),
        message: "interrupted; nothing was written".into(),
    }
}

/// An error about a chunk's batch restated with the file's curve index.
fn in_file(error: Error, first: usize) -> Error {
    match error {
        Error::InvalidCurve { curve, problem } => Error::InvalidCurve {
            curve: first + curve,
            problem,
        },
        Error::OutputTooLarge { curve, bytes, cap } => Error::OutputTooLarge {
            curve: first + curve,
            bytes,
            cap,
        },
        other => other,
    }
}

/// A bar on standard error when it is a terminal, hidden otherwise (a log
/// file or a pipe gets only the summary line).
fn progress_bar(points: u64, total_bytes: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(points);
    let style = indicatif::ProgressStyle::with_template(
        "{bar:40} {percent:>3}% {human_pos}/{human_len} points, {msg} ({per_sec}, {eta} left)",
    );
    if let Ok(style) = style {
        bar.set_style(style);
    }
    bar.set_message(format!("{:.2} GB out", total_bytes as f64 / 1e9));
    bar
}

/// Set by the interrupt handler while a stream runs: the reader stops at
/// the next chunk and the temporary files are removed on the way out.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
/// Whether a stream is running (the handler then defers to it).
static STREAMING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Installs the handler of Ctrl-C and SIGTERM: during a stream it asks the
/// stream to stop (so that no partial file stays behind); otherwise it
/// exits at once with the shell's status for an interrupt.
pub fn handle_interrupts() {
    let _ = ctrlc::set_handler(|| {
        if STREAMING.load(std::sync::atomic::Ordering::Relaxed) {
            INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
        } else {
            std::process::exit(130);
        }
    });
}

/// The process's peak resident memory (Linux's `VmHWM`), when known.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}
