//! The CPU backend: the f64 reference applied to a whole batch.

pub mod fast;

use crate::batch::CurveBatch;
use crate::curve::{BezierView, Method};
use crate::error::Error;
use crate::eval::{EvalOptions, Evaluated};
use crate::scale::{largest_exponent, scale_by_power_of_two};

/// Evaluates every curve of `batch` at its parameters in f64.
///
/// This is the specification the GPU kernels are tested against: plain
/// loops over the reference maths of [`crate::curve::BezierView`]. A curve
/// whose coordinates or weights are far from 1 is first scaled by powers
/// of two (exact), so that no intermediate overflows or underflows f64
/// where the result itself is representable.
///
/// ```
/// use gputess::{cpu, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [2.0, 2.0]], None, Sampling::Uniform(3))?;
/// let out = cpu::evaluate(&batch, &EvalOptions::new().with_derivatives(true))?;
/// assert_eq!(out.positions(), &[0.0, 0.0, 1.0, 1.0, 2.0, 2.0]);
/// assert_eq!(out.curve_derivatives(0).unwrap(), &[2.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidCurve`] with [`crate::CurveError::WeightRatioTooLarge`]
/// for weights spanning more than [`MAX_WEIGHT_RATIO`];
/// [`Error::OutputTooLarge`] when the output would exceed
/// [`EvalOptions::output_cap`], [`Error::TooLarge`] when it cannot be
/// allocated, [`Error::InvalidCurve`] with
/// [`crate::CurveError::ResultOverflow`] when a result exceeds f64 (a
/// derivative of a curve spanning nearly the whole f64 range).
pub fn evaluate(batch: &CurveBatch, options: &EvalOptions) -> Result<Evaluated<f64>, Error> {
    check_weight_ratios(batch)?;
    options.check_output_size::<f64>(batch)?;
    let mut positions = allocate_output(batch.total_scalars())?;
    let mut derivatives = options
        .derivatives
        .then(|| allocate_output(batch.total_scalars()))
        .transpose()?;
    let order = u8::from(options.derivatives);
    let mut work = Vec::new();
    let mut scaled = ScaledCurve::default();
    for i in 0..batch.len() {
        let (curve, exponent) = scaled.of(batch.curve(i));
        for j in 0..batch.samples(i) {
            let t = batch.parameter(i, j);
            let jet = match options.method {
                Method::DeCasteljau | Method::CompensatedDeCasteljau => {
                    curve.jet_de_casteljau(t, order, &mut work)
                }
                Method::Bernstein => curve.jet_bernstein(t, order),
            };
            let back = |x: &f64| scale_by_power_of_two(*x, exponent);
            positions.extend(jet.position.iter().map(back));
            if let Some(d) = derivatives.as_mut() {
                d.extend(jet.first.iter().map(back));
            }
        }
    }
    Evaluated::new(batch, positions, derivatives).check_finite(batch)
}

/// The arc length of every curve of `batch` (its sampling is ignored) to
/// the relative `accuracy` ([`crate::curve::arclength::arc_length`]).
///
/// ```
/// let mut batch = gputess::CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [3.0, 4.0]], None, gputess::Sampling::Uniform(2))?;
/// assert_eq!(gputess::cpu::arc_lengths(&batch, 1e-12)?, vec![5.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidOption`] for an accuracy outside `(0, 1)`.
pub fn arc_lengths(batch: &CurveBatch, accuracy: f64) -> Result<Vec<f64>, Error> {
    crate::curve::arclength::check_accuracy(accuracy)?;
    (0..batch.len())
        .map(|i| {
            let length = crate::curve::arclength::arc_length(batch.curve(i), accuracy)
                .map_err(|e| e.at_curve(i))?;
            if length.is_finite() {
                Ok(length)
            } else {
                Err(Error::curve(
                    i,
                    crate::CurveError::ResultOutOfRange {
                        quantity: "arc length",
                        value: length,
                        output: "f64",
                        hint: "",
                    },
                ))
            }
        })
        .collect()
}

/// Flattens every curve of `batch` to `tolerance`
/// ([`crate::curve::flatten`]), all vertices in one array.
///
/// # Errors
/// [`Error::InvalidOption`] for a tolerance that is not positive and
/// finite; [`Error::TooManySegments`] naming the curve at which the
/// segments pass `max_segments`.
pub fn flatten(
    batch: &CurveBatch,
    tolerance: f64,
    max_segments: u64,
) -> Result<crate::curve::flatten::Flattened<f64>, Error> {
    use crate::curve::flatten::{check_tolerance, flatten_params, polyline_at};
    check_tolerance(tolerance)?;
    let mut spans = Vec::with_capacity(batch.len());
    let (mut points, mut params) = (Vec::new(), Vec::new());
    let mut total = 0u64;
    for i in 0..batch.len() {
        let left = max_segments - total;
        let curve_params = flatten_params(batch.curve(i), tolerance, left).map_err(|segments| {
            Error::TooManySegments {
                curve: i,
                segments: total + segments,
                cap: max_segments,
            }
        })?;
        total += curve_params.len() as u64 - 1;
        let line = polyline_at(batch.curve(i), curve_params);
        // A fine tolerance can ask for more vertices than the host holds:
        // refuse it rather than abort.
        let grown = points
            .try_reserve(line.points.len())
            .and_then(|()| params.try_reserve(line.params.len()));
        if grown.is_err() {
            return Err(Error::TooLarge(format!(
                "curve {i}: flattening to {tolerance:e} needs {total} or more segments, more than this host's memory holds"
            )));
        }
        spans.push(crate::eval::CurveSpan {
            offset: points.len(),
            samples: line.len(),
            dimension: line.dimension,
        });
        points.extend_from_slice(&line.points);
        params.extend_from_slice(&line.params);
    }
    Ok(crate::curve::flatten::Flattened {
        spans,
        points,
        params,
    })
}

/// The unit tangent, normal and curvature of every curve of `batch` at
/// its parameters ([`crate::curve::frame::Frame`]).
///
/// ```
/// let mut batch = gputess::CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], None, gputess::Sampling::Uniform(3))?;
/// let d = gputess::cpu::differential(&batch)?;
/// // The parabola's apex: C' = (2, 0), C'' = (0, -4), κ = (2 (-4) - 0) / 2^3.
/// assert_eq!(d.curve_curvatures(0)[1], -1.0);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// As [`evaluate`] for weight ratios.
pub fn differential(batch: &CurveBatch) -> Result<crate::curve::frame::Differential<f64>, Error> {
    use crate::curve::frame::{Differential, Frame};
    check_weight_ratios(batch)?;
    let mut out = Differential {
        spans: Vec::with_capacity(batch.len()),
        tangents: allocate_output(batch.total_scalars())?,
        normals: allocate_output(batch.total_scalars())?,
        curvatures: allocate_output(batch.total_points())?,
    };
    let mut work = Vec::new();
    let mut scaled = ScaledCurve::default();
    for i in 0..batch.len() {
        let (curve, exponent) = scaled.of(batch.curve(i));
        out.spans.push(crate::eval::CurveSpan {
            offset: out.tangents.len(),
            samples: batch.samples(i),
            dimension: curve.dimension(),
        });
        for j in 0..batch.samples(i) {
            let jet = curve.jet_de_casteljau(batch.parameter(i, j), 2, &mut work);
            let frame = Frame::of(&jet);
            out.tangents.extend_from_slice(&frame.tangent);
            out.normals.extend_from_slice(&frame.normal);
            // Coordinates were divided by 2^exponent; curvature is 1 / length.
            out.curvatures
                .push(scale_by_power_of_two(frame.curvature, -exponent));
        }
    }
    Ok(out)
}

/// The largest ratio `max w_i / min w_i` of a rational curve's weights
/// that the reference takes, `2^960`: once the largest weight is scaled to
/// about 1, the smallest stays above `2^-961`, far from f64's underflow at
/// `2^-1022` (beyond, `W(t)` itself can underflow to zero).
pub const MAX_WEIGHT_RATIO: f64 = f64::from_bits((960 + 1023) << 52);

fn check_weight_ratios(batch: &CurveBatch) -> Result<(), Error> {
    for i in 0..batch.len() {
        if let Some(w) = batch.curve(i).weights() {
            let min = w.iter().copied().fold(f64::INFINITY, f64::min);
            let max = w.iter().copied().fold(0.0, f64::max);
            if max > min * MAX_WEIGHT_RATIO {
                return Err(Error::curve(
                    i,
                    crate::CurveError::WeightRatioTooLarge {
                        min,
                        max,
                        limit: "2^960 (about 9.7e288)",
                        evaluator: "the CPU reference",
                    },
                ));
            }
        }
    }
    Ok(())
}

/// Storage for a curve scaled by powers of two, reused from curve to curve.
#[derive(Default)]
struct ScaledCurve {
    coords: Vec<f64>,
    weights: Vec<f64>,
}

impl ScaledCurve {
    /// `curve` itself when its largest coordinate and weight are within
    /// `2^±256` of 1 (no f64 intermediate can then overflow), else a copy
    /// with coordinates times `2^-a` and weights times `2^-b`, and `a`
    /// (results are multiplied by `2^a`).
    fn of<'a>(&'a mut self, curve: BezierView<'a>) -> (BezierView<'a>, i32) {
        let a = largest_exponent(curve.coords());
        let b = curve.weights().map_or(0, largest_exponent);
        if a.abs() <= 256 && b.abs() <= 256 {
            return (curve, 0);
        }
        self.coords.clear();
        self.coords
            .extend(curve.coords().iter().map(|&x| scale_by_power_of_two(x, -a)));
        let weights = curve.weights().map(|w| {
            self.weights.clear();
            self.weights
                .extend(w.iter().map(|&x| scale_by_power_of_two(x, -b)));
            &self.weights[..]
        });
        (
            BezierView::new_unchecked(curve.dimension(), &self.coords, weights),
            a,
        )
    }
}

/// Refuses caller arrays for an `..._into` evaluation whose length is not
/// the batch's [`CurveBatch::total_scalars`], naming the array.
pub(crate) fn check_output_lengths<S>(
    batch: &CurveBatch,
    positions: &[S],
    derivatives: Option<&[S]>,
) -> Result<(), Error> {
    let expected = batch.total_scalars();
    let lengths = std::iter::once(("positions", positions.len()))
        .chain(derivatives.map(|d| ("derivatives", d.len())));
    for (option, len) in lengths {
        if len != expected {
            return Err(Error::InvalidOption {
                option,
                reason: format!(
                    "the array holds {len} values; this batch has {expected} output scalars"
                ),
            });
        }
    }
    Ok(())
}

/// An empty vector with room for `scalars` values, its whole huge pages
/// advised ([`advise_huge_pages`]), or an error naming the size when the
/// host cannot provide it.
pub(crate) fn allocate_output<S>(scalars: usize) -> Result<Vec<S>, Error> {
    let v = reserve_output(scalars)?;
    advise_huge_pages(&v);
    Ok(v)
}

/// [`allocate_output`] without the advice: for a probe of the address
/// space that is freed at once.
pub(crate) fn reserve_output<S>(scalars: usize) -> Result<Vec<S>, Error> {
    let mut v = Vec::new();
    v.try_reserve_exact(scalars).map_err(|_| {
        Error::TooLarge(format!(
            "the output needs {scalars} scalars ({} bytes), more than this host can allocate",
            scalars.saturating_mul(std::mem::size_of::<S>())
        ))
    })?;
    Ok(v)
}

/// The size of a transparent huge page on x86-64 and on aarch64 kernels
/// with 4 KiB base pages; only whole, aligned ones of these are advised.
/// (With 16 or 64 KiB base pages a huge page is 32 or 512 MiB, and the
/// advice, though harmless, backs fewer of them.)
#[cfg(target_os = "linux")]
const HUGE_PAGE_BYTES: usize = 2 << 20;

/// Asks Linux to back the whole 2 MiB pages inside `values`' allocation
/// with transparent huge pages, before anything touches them.
///
/// Why: a bulk output is hundreds of megabytes written once, and in 4 KiB
/// pages its first-touch page faults cost several times the evaluation
/// (1M cubics x 64 into a new f32 output: 162 ms with 4 KiB pages, 38 ms
/// with huge ones, against 21 ms into a reused buffer, on the 2-core
/// reference machine). The CLI gets the same through glibc's
/// `glibc.malloc.hugetlb` tunable (see `src/main.rs`), which only a
/// process's start can set; a library or Python caller gets it here. The
/// advice changes no value and is skipped where the kernel does not take
/// it (`never` mode, other systems); in `madvise` mode, the usual
/// default, it is what turns huge pages on.
pub(crate) fn advise_huge_pages<S>(values: &Vec<S>) {
    #[cfg(target_os = "linux")]
    {
        let bytes = values.capacity().saturating_mul(std::mem::size_of::<S>());
        let Some((first, last)) = whole_huge_pages(values.as_ptr() as usize, bytes) else {
            return;
        };
        // SAFETY: [first, last) lies inside the allocation that `values`
        // owns (`whole_huge_pages`), starts on a page boundary as madvise
        // requires, and MADV_HUGEPAGE is advice about how to back those
        // pages: it neither frees nor changes any byte. A refusal (EINVAL
        // where THP is compiled out) changes nothing, so its result is
        // not needed.
        #[allow(unsafe_code)]
        unsafe {
            libc::madvise(
                first as *mut libc::c_void,
                last - first,
                libc::MADV_HUGEPAGE,
            );
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = values;
}

/// The whole, aligned huge pages `[first, last)` inside the `bytes` that
/// start at address `start`, if there is one.
#[cfg(target_os = "linux")]
fn whole_huge_pages(start: usize, bytes: usize) -> Option<(usize, usize)> {
    let end = start.checked_add(bytes)?;
    let first = start.checked_next_multiple_of(HUGE_PAGE_BYTES)?;
    let last = end - end % HUGE_PAGE_BYTES;
    (first < last).then_some((first, last))
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::{whole_huge_pages, HUGE_PAGE_BYTES};

    /// The `VmFlags` of the mapping of this process that holds `address`,
    /// from `/proc/self/smaps` (a mapping's header line starts with its
    /// address range, `low-high` in hex; its `VmFlags:` line ends it).
    fn vm_flags_at(address: usize) -> Option<String> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            let first = line.split_whitespace().next().unwrap_or("");
            if let Some((low, high)) = first.split_once('-') {
                if let (Ok(low), Ok(high)) = (
                    usize::from_str_radix(low, 16),
                    usize::from_str_radix(high, 16),
                ) {
                    inside = (low..high).contains(&address);
                    continue;
                }
            }
            if let (true, Some(flags)) = (inside, line.strip_prefix("VmFlags:")) {
                return Some(flags.trim().to_string());
            }
        }
        None
    }

    #[test]
    fn a_large_output_is_advised_huge_pages_before_it_is_touched() {
        if !std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled").exists() {
            eprintln!("skipped: this kernel has no transparent huge pages");
            return;
        }
        let output = super::allocate_output::<f32>(4 << 20).expect("16 MiB");
        let inside = (output.as_ptr() as usize).next_multiple_of(HUGE_PAGE_BYTES);
        let flags = vm_flags_at(inside).expect("the output's mapping");
        assert!(
            flags.split_whitespace().any(|f| f == "hg"),
            "no huge-page advice on a 16 MiB output: VmFlags {flags}"
        );
    }

    #[test]
    fn only_whole_aligned_huge_pages_inside_the_allocation_are_advised() {
        const H: usize = HUGE_PAGE_BYTES;
        // The start rounds up and the end down, to whole 2 MiB pages.
        assert_eq!(whole_huge_pages(H + 16, 3 * H), Some((2 * H, 4 * H)));
        assert_eq!(whole_huge_pages(2 * H, 2 * H), Some((2 * H, 4 * H)));
        // No whole page inside: nothing is advised.
        assert_eq!(whole_huge_pages(H + 16, 2 * H - 32), None);
        assert_eq!(whole_huge_pages(2 * H, H - 1), None);
        assert_eq!(whole_huge_pages(4096, 0), None);
        // An end past the address space is no range at all.
        assert_eq!(whole_huge_pages(usize::MAX - 8, 64), None);
    }
}
