//! Per-curve GPU jobs (`shaders/curves.wgsl`): arc length, arc-length
//! parameters and adaptive flattening, one invocation per curve.
//!
//! Each curve is moved so that its first control point is the origin and
//! scaled by a power of two so that its extent is about 1 (exact, and
//! affine invariance keeps the curve the same); weights are scaled so the
//! largest is about 1. Arc lengths come back in those local units and are
//! scaled on the host in f64. Flattening runs twice: a count pass, whose
//! per-curve segment counts the host reads back (they size the output
//! exactly and check the cap, naming the curve), then a write pass that
//! writes every curve's vertices at its prefix-sum offset in one buffer.

use bytemuck::{Pod, Zeroable};

use super::eval::{bind_group, bytes_of_len, create_buffer, encode_dispatch, OUTPUT_USAGE};
use super::pack::{workgroup_grid, GPU_MAX_DEGREE, GPU_MAX_MAGNITUDE, GPU_MAX_WEIGHT_RATIO};
use super::shaders::{CurveStage, Kernel};
use super::Engine;
use crate::batch::CurveBatch;
use crate::curve::flatten::{check_tolerance, Flattened};
use crate::error::{CurveError, Error};
use crate::eval::CurveSpan;
use crate::scale::{largest_exponent, scale_by_power_of_two};

/// The most pieces of the GPU's fixed-order arc-length rule per curve.
pub const ARC_MAX_PIECES: u32 = 64;
/// Speed samples that choose the piece count.
pub const ARC_PROBES: u32 = 16;
/// Pieces per unit of relative speed change `|s'| / s_min` (measured on
/// random cubics: the median relative error is then at f32's floor and
/// the 99.9th percentile near 1e-6; see the closing benchmark).
pub const GL_PIECE_FACTOR: f64 = 1.0;
/// The slowest speed the piece count considers, relative to the fastest
/// (a true cusp would otherwise ask for unbounded pieces).
pub const ARC_MIN_SPEED_RATIO: f64 = 1e-4;
/// Shrinks of a rational piece before it is accepted whatever its hull
/// bound (smooth curves never get near it).
pub const FLATTEN_MAX_RATIONAL_SHRINKS: u32 = 1100;
/// Floats a per-item stage writes per item.
fn per_item_floats(stage: CurveStage) -> usize {
    match stage {
        CurveStage::Differential => DIFFERENTIAL_FLOATS as usize,
        _ => 1,
    }
}

/// Floats the differential stage writes per sample.
pub(crate) const DIFFERENTIAL_FLOATS: u32 = 11;

const UNIT_ROUNDOFF: f64 = 1.0 / (1u64 << 24) as f64;

/// One curve as `shaders/curves.wgsl` reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct CurveHeader {
    first_point: u32,
    degree: u32,
    dimension: u32,
    rational: u32,
    output_offset: u32,
    output_count: u32,
    pad0: [u32; 2],
    tolerance: f32,
    scale: f32,
    pad1: [f32; 2],
    origin: [f32; 4],
    end_point: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct CurvesInfo {
    curve_count: u32,
    workgroups_x: u32,
    max_segments: u32,
    pad: u32,
}

/// One chunk's curves, their rebased headers, their points on the
/// device and their pieces' lengths (local units).
type PieceChunk = (
    std::ops::Range<usize>,
    Vec<CurveHeader>,
    wgpu::Buffer,
    Vec<f32>,
);

/// A batch in the kernel's form.
struct Packed {
    headers: Vec<CurveHeader>,
    points: Vec<f32>,
    /// Local lengths times `2^exponent` are lengths.
    exponents: Vec<i32>,
}

/// Packs every curve: origin at `P_0`, extent scaled to about 1, weights
/// to at most 1. With a tolerance, each header gets it in local units less
/// the f32 margin, or the curve is refused when f32 cannot resolve it.
fn pack(batch: &CurveBatch, tolerance: Option<f64>) -> Result<Packed, Error> {
    let mut packed = Packed {
        headers: Vec::with_capacity(batch.len()),
        points: Vec::with_capacity(batch.total_scalars() * 2),
        exponents: Vec::with_capacity(batch.len()),
    };
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let n = curve.degree();
        let d = curve.dimension();
        if n > GPU_MAX_DEGREE {
            return Err(Error::curve(
                i,
                CurveError::DegreeTooHigh {
                    degree: n,
                    max: GPU_MAX_DEGREE,
                    evaluator: "the GPU kernels",
                },
            ));
        }
        if let Some((k, &value)) = curve
            .coords()
            .iter()
            .enumerate()
            .find(|(_, v)| v.abs() >= GPU_MAX_MAGNITUDE)
        {
            return Err(Error::curve(
                i,
                CurveError::OutOfGpuRange {
                    point: k / d,
                    value,
                },
            ));
        }
        let weight_exponent = match curve.weights() {
            Some(w) => {
                let min = w.iter().copied().fold(f64::INFINITY, f64::min);
                let max = w.iter().copied().fold(0.0, f64::max);
                if max > min * GPU_MAX_WEIGHT_RATIO {
                    return Err(Error::curve(
                        i,
                        CurveError::WeightRatioTooLarge {
                            min,
                            max,
                            limit: "2^40 (about 1.1e12)",
                            evaluator: "the GPU kernels",
                        },
                    ));
                }
                largest_exponent(w)
            }
            None => 0,
        };
        let origin = curve.point(0);
        let offsets: Vec<f64> = (0..=n)
            .flat_map(|k| (0..d).map(move |c| (k, c)))
            .map(|(k, c)| curve.point(k)[c] - origin[c])
            .collect();
        let exponent = largest_exponent(&offsets);
        let first_point = (packed.points.len() / 5) as u32;
        for k in 0..=n {
            let w = curve
                .weights()
                .map_or(1.0, |w| scale_by_power_of_two(w[k], -weight_exponent));
            for c in 0..4 {
                let local = if c < d {
                    scale_by_power_of_two(offsets[k * d + c], -exponent)
                } else {
                    0.0
                };
                packed.points.push((w * local) as f32);
            }
            packed.points.push(w as f32);
        }
        let scale = scale_by_power_of_two(1.0, exponent);
        let local_tolerance = match tolerance {
            None => 0.0,
            Some(tol) => {
                let magnitude = curve.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
                // The piece's control points come from two de Casteljau
                // splits: each within delta = 2 gamma_{3n} E of exact (E,
                // the local extent, is at most 2). The hull bound and the
                // vertex carry two deltas each (the perpendicular bound adds
                // its own error in the kernel, per piece); each written
                // vertex also rounds once to f32 in world units.
                let gamma = 3.0 * n as f64 * UNIT_ROUNDOFF / (1.0 - 3.0 * n as f64 * UNIT_ROUNDOFF);
                let delta = 2.0 * gamma * 2.0;
                let margin = 4.0 * delta + 2.0 * UNIT_ROUNDOFF * magnitude / scale;
                let local = tol / scale;
                if !(scale as f32).is_normal() || margin > 0.5 * local {
                    return Err(Error::InvalidOption {
                        option: "tolerance",
                        reason: format!(
                            "curve {i}: {tol:?} is below what f32 resolves for its coordinates (about {:.3e}); use the CPU backend",
                            2.0 * margin * scale
                        ),
                    });
                }
                (local - margin) as f32
            }
        };
        let mut origin4 = [0.0f32; 4];
        let mut end4 = [0.0f32; 4];
        for c in 0..d {
            origin4[c] = origin[c] as f32;
            end4[c] = curve.point(n)[c] as f32;
        }
        packed.headers.push(CurveHeader {
            first_point,
            degree: n as u32,
            dimension: d as u32,
            rational: u32::from(curve.is_rational()),
            output_offset: 0,
            output_count: 0,
            pad0: [0; 2],
            tolerance: local_tolerance,
            scale: scale as f32,
            pad1: [0.0; 2],
            origin: origin4,
            end_point: end4,
        });
        packed.exponents.push(exponent);
    }
    Ok(packed)
}

/// The f32 constants of `shaders/curves.wgsl`, written by
/// [`super::shaders::compose`].
pub(crate) fn float_constants() -> Vec<(String, f64)> {
    let mut constants = vec![
        ("GL_PIECE_FACTOR".to_string(), GL_PIECE_FACTOR),
        ("ARC_MIN_SPEED_RATIO".to_string(), ARC_MIN_SPEED_RATIO),
    ];
    for (k, &(x, w)) in crate::curve::arclength::GAUSS_LEGENDRE_8.iter().enumerate() {
        constants.push((format!("GL_NODE_{k}"), x));
        constants.push((format!("GL_WEIGHT_{k}"), w));
    }
    constants
}

impl Engine {
    /// The per-curve jobs give wrong results on wgpu's OpenGL backend
    /// (measured on llvmpipe: arc lengths as if the speed were constant),
    /// so they are refused there rather than returning garbage.
    fn check_curve_jobs_backend(&self, job: &str) -> Result<(), Error> {
        if self.adapter_info().backend == wgpu::Backend::Gl {
            return Err(Error::Device(format!(
                "{job} is not available on the OpenGL backend (its kernel gives wrong results there); use Vulkan (WGPU_BACKEND=vulkan) or the CPU backend"
            )));
        }
        Ok(())
    }

    /// Runs one stage over `headers` and returns its buffers.
    #[allow(clippy::too_many_arguments)]
    fn run_curves(
        &self,
        stage: CurveStage,
        headers: &[CurveHeader],
        points: &wgpu::Buffer,
        output_floats: u64,
        params_floats: u64,
        max_segments: u32,
    ) -> Result<(wgpu::Buffer, wgpu::Buffer, wgpu::Buffer), Error> {
        let kernel = Kernel::Curves(stage);
        let pipeline = self.pipeline(kernel, false)?;
        let (x, y) = workgroup_grid(headers.len(), self.inner.max_workgroups_per_dimension);
        let info = CurvesInfo {
            curve_count: headers.len() as u32,
            workgroups_x: x,
            max_segments,
            pad: 0,
        };
        let device = self.device();
        let info_buffer = self.init_buffer(&[info], wgpu::BufferUsages::UNIFORM, "curves info");
        let header_buffer = self.init_buffer(headers, wgpu::BufferUsages::STORAGE, "curve headers");
        let counts = create_buffer(
            device,
            bytes_of_len::<u32>(headers.len()),
            OUTPUT_USAGE,
            "curve counts",
        );
        let output = create_buffer(
            device,
            bytes_of_len::<f32>(output_floats as usize),
            OUTPUT_USAGE,
            "curve output",
        );
        let params = create_buffer(
            device,
            bytes_of_len::<f32>(params_floats as usize),
            OUTPUT_USAGE,
            "vertex params",
        );
        let group = bind_group(
            device,
            &self.inner.curves_layout,
            kernel,
            &[
                ("info", &info_buffer),
                ("headers", &header_buffer),
                ("points", points),
                ("counts", &counts),
                ("output", &output),
                ("vertex_params", &params),
            ],
        );
        let mut encoder = device.create_command_encoder(&Default::default());
        encode_dispatch(&mut encoder, &pipeline, &group, (x, y));
        self.queue().submit([encoder.finish()]);
        self.wait()?;
        Ok((counts, output, params))
    }

    /// A per-item stage over `items` (pairs of a curve and a sample), with
    /// optional per-item parameters in `vertex_params`.
    fn run_items(
        &self,
        stage: CurveStage,
        headers: &[CurveHeader],
        points: &wgpu::Buffer,
        items: &[u32],
        params: Option<&[f32]>,
        output_floats: u64,
    ) -> Result<wgpu::Buffer, Error> {
        let blocks = items;
        let kernel = Kernel::Curves(stage);
        let pipeline = self.pipeline(kernel, false)?;
        let count = output_floats as usize / per_item_floats(stage);
        let (x, y) = workgroup_grid(count, self.inner.max_workgroups_per_dimension);
        let info = CurvesInfo {
            curve_count: count as u32,
            workgroups_x: x,
            max_segments: 0,
            pad: 0,
        };
        let device = self.device();
        let storage = wgpu::BufferUsages::STORAGE;
        let info_buffer = self.init_buffer(&[info], wgpu::BufferUsages::UNIFORM, "curves info");
        let header_buffer = self.init_buffer(headers, storage, "curve headers");
        let block_buffer = self.init_buffer(blocks, storage, "parameter blocks");
        let output = create_buffer(
            device,
            bytes_of_len::<f32>(output_floats as usize),
            OUTPUT_USAGE,
            "parameters",
        );
        let unused = match params {
            Some(p) => self.init_buffer(p, storage, "sample parameters"),
            None => create_buffer(device, bytes_of_len::<f32>(1), OUTPUT_USAGE, "unused"),
        };
        let group = bind_group(
            device,
            &self.inner.curves_layout,
            kernel,
            &[
                ("info", &info_buffer),
                ("headers", &header_buffer),
                ("points", points),
                ("counts", &block_buffer),
                ("output", &output),
                ("vertex_params", &unused),
            ],
        );
        let mut encoder = device.create_command_encoder(&Default::default());
        encode_dispatch(&mut encoder, &pipeline, &group, (x, y));
        self.queue().submit([encoder.finish()]);
        self.wait()?;
        Ok(output)
    }

    /// Chunks of consecutive curves whose headers and points each fit one
    /// binding, with `extra(i)` more bytes per curve of output.
    fn curve_chunks(
        &self,
        packed: &Packed,
        extra: impl Fn(usize) -> u64,
    ) -> Vec<std::ops::Range<usize>> {
        let limit = self.max_chunk_bytes();
        let header_bytes = size_of::<CurveHeader>() as u64;
        let mut chunks = Vec::new();
        let mut start = 0;
        while start < packed.headers.len() {
            let (mut points, mut out, mut end) = (0u64, 0u64, start);
            while end < packed.headers.len() {
                let h = &packed.headers[end];
                let p = (u64::from(h.degree) + 1) * 20;
                let o = extra(end);
                let fits = (points + p) <= limit
                    && (out + o) <= limit
                    && (end + 1 - start) as u64 * header_bytes <= limit;
                if !fits && end > start {
                    break;
                }
                points += p;
                out += o;
                end += 1;
            }
            chunks.push(start..end);
            start = end;
        }
        chunks
    }

    /// Uploads the points of `range` and rebases the headers on them.
    fn upload_points(
        &self,
        packed: &Packed,
        range: &std::ops::Range<usize>,
    ) -> (Vec<CurveHeader>, wgpu::Buffer) {
        let first = packed.headers[range.start].first_point;
        let last = &packed.headers[range.end - 1];
        let end = (last.first_point + last.degree + 1) as usize * 5;
        let points = &packed.points[first as usize * 5..end];
        let buffer = self.init_buffer(points, wgpu::BufferUsages::STORAGE, "curve points");
        let headers = packed.headers[range.clone()]
            .iter()
            .map(|h| CurveHeader {
                first_point: h.first_point - first,
                ..*h
            })
            .collect();
        (headers, buffer)
    }

    /// The fixed-order rule's piece count of every curve (chosen on the
    /// host in f64, [`crate::curve::arclength::fixed_order_pieces`]).
    fn arc_pieces(batch: &CurveBatch) -> Vec<u32> {
        (0..batch.len())
            .map(|i| {
                crate::curve::arclength::fixed_order_pieces(
                    batch.curve(i),
                    GL_PIECE_FACTOR,
                    ARC_PROBES,
                    ARC_MIN_SPEED_RATIO,
                    ARC_MAX_PIECES,
                )
            })
            .collect()
    }

    /// Every piece's integral, in local units, one invocation per piece,
    /// as `(chunk range, headers, point buffer, piece lengths)` per chunk.
    fn piece_lengths(&self, packed: &Packed, pieces: &[u32]) -> Result<Vec<PieceChunk>, Error> {
        let mut chunks = Vec::new();
        for range in self.curve_chunks(packed, |i| u64::from(pieces[i]) * 8) {
            let (mut headers, points) = self.upload_points(packed, &range);
            let mut items: Vec<u32> = Vec::new();
            for (k, i) in range.clone().enumerate() {
                headers[k].output_count = pieces[i];
                for piece in 0..pieces[i] {
                    items.push(k as u32);
                    items.push(piece);
                }
            }
            let count = items.len() as u64 / 2;
            let output = self.run_items(
                CurveStage::ArcLength,
                &headers,
                &points,
                &items,
                None,
                count.max(1),
            )?;
            let mut lengths: Vec<f32> = Vec::new();
            self.read_buffer(&output, count * 4, &mut lengths)?;
            chunks.push((range, headers, points, lengths));
        }
        Ok(chunks)
    }

    /// The arc length of every curve of `batch` (its samples are ignored)
    /// by the fixed-order rule of
    /// [`crate::curve::arclength::fixed_order_length`] in f32, one
    /// invocation per piece, summed on the host in f64. A curve whose
    /// speed varies too sharply for the rule (its piece count reaches
    /// [`ARC_MAX_PIECES`]: near-cusps, weight ratios over about 100) is
    /// measured by the f64 reference instead (to 1e-9), so that no length
    /// misses the rule's accuracy silently.
    ///
    /// ```
    /// # let Ok(engine) = gputess::gpu::Engine::new() else { return Ok(()) };
    /// # if engine.adapter_info().backend == wgpu::Backend::Gl { return Ok(()) }
    /// let mut batch = gputess::CurveBatch::new();
    /// batch.push_points(&[[0.0, 0.0], [3.0, 4.0]], None, gputess::Sampling::Uniform(2))?;
    /// assert!((engine.arc_lengths(&batch)?[0] - 5.0).abs() < 1e-5);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// As the evaluation kernels refuse curves (degree over 32, f32 range,
    /// weight ratio), and device errors.
    pub fn arc_lengths(&self, batch: &CurveBatch) -> Result<Vec<f32>, Error> {
        self.check_curve_jobs_backend("arc length")?;
        let _exclusive = self.exclusive();
        let packed = pack(batch, None)?;
        let pieces = Self::arc_pieces(batch);
        let mut lengths = Vec::with_capacity(batch.len());
        self.scoped("computing arc lengths", || {
            for (range, _, _, local) in self.piece_lengths(&packed, &pieces)? {
                let mut next = 0usize;
                for i in range {
                    let m = pieces[i] as usize;
                    let sum: f64 = local[next..next + m].iter().map(|&l| f64::from(l)).sum();
                    next += m;
                    let length = if pieces[i] >= ARC_MAX_PIECES {
                        crate::curve::arclength::arc_length(batch.curve(i), 1e-9)
                            .map_err(|e| e.at_curve(i))?
                    } else {
                        scale_by_power_of_two(sum, packed.exponents[i])
                    };
                    let narrow = length as f32;
                    if !narrow.is_finite() || (narrow == 0.0 && length != 0.0) {
                        return Err(Error::curve(
                            i,
                            CurveError::ResultOutOfRange {
                                quantity: "arc length",
                                value: length,
                                output: "f32",
                                hint: "; use the CPU backend",
                            },
                        ));
                    }
                    lengths.push(narrow);
                }
            }
            Ok(())
        })?;
        Ok(lengths)
    }

    /// Parameters at equal arc-length steps: for curve `i`, `samples(i)`
    /// parameters `t_j` with `s(t_j) = j / (samples - 1) * s(1)`: the
    /// pieces' lengths as in [`Engine::arc_lengths`], their cumulative
    /// table, then one invocation per sample (Newton inside its piece).
    /// Curves whose piece count saturates get the f64 reference's
    /// parameters, as their lengths do.
    ///
    /// # Errors
    /// As [`Engine::arc_lengths`].
    pub fn arc_length_params(
        &self,
        batch: &CurveBatch,
        samples: impl Fn(usize) -> u32,
    ) -> Result<Vec<Vec<f32>>, Error> {
        self.check_curve_jobs_backend("arc-length sampling")?;
        let _exclusive = self.exclusive();
        let packed = pack(batch, None)?;
        let pieces = Self::arc_pieces(batch);
        let mut result = Vec::with_capacity(batch.len());
        self.scoped("computing arc-length parameters", || {
            for (range, mut headers, points, local) in self.piece_lengths(&packed, &pieces)? {
                // Cumulative tables (m + 1 entries a curve) and the samples.
                let mut table: Vec<f32> = Vec::new();
                let mut items: Vec<u32> = Vec::new();
                let mut next = 0usize;
                for (k, i) in range.clone().enumerate() {
                    let m = pieces[i] as usize;
                    let first = table.len() as u32;
                    let mut total = 0.0f64;
                    table.push(0.0);
                    for &l in &local[next..next + m] {
                        total += f64::from(l);
                        table.push(total as f32);
                    }
                    next += m;
                    headers[k].output_offset = samples(i);
                    for j in 0..samples(i) {
                        items.extend_from_slice(&[k as u32, j, first]);
                    }
                }
                let count = items.len() as u64 / 3;
                let output = self.run_items(
                    CurveStage::ArcLengthParams,
                    &headers,
                    &points,
                    &items,
                    Some(&table),
                    count.max(1),
                )?;
                let mut params: Vec<f32> = Vec::new();
                self.read_buffer(&output, count * 4, &mut params)?;
                let mut start = 0usize;
                for i in range {
                    let n = samples(i) as usize;
                    if pieces[i] >= ARC_MAX_PIECES {
                        let table =
                            crate::curve::arclength::ArcLengthTable::new(batch.curve(i), 1e-9)
                                .map_err(|e| e.at_curve(i))?;
                        result.push(
                            table
                                .equal_length_params(n)
                                .into_iter()
                                .map(|t| t as f32)
                                .collect(),
                        );
                    } else {
                        result.push(params[start..start + n].to_vec());
                    }
                    start += n;
                }
            }
            Ok(())
        })?;
        Ok(result)
    }

    /// The unit tangent, normal and curvature of every curve of `batch` at
    /// its parameters, in f32 ([`crate::curve::frame`]'s conventions; one
    /// invocation per sample, the curvature's division done on the host).
    ///
    /// # Errors
    /// As [`Engine::arc_lengths`].
    pub fn differential(
        &self,
        batch: &CurveBatch,
    ) -> Result<crate::curve::frame::Differential<f32>, Error> {
        self.check_curve_jobs_backend("curvature")?;
        use crate::curve::frame::Differential;
        let _exclusive = self.exclusive();
        let packed = pack(batch, None)?;
        let mut out = Differential {
            spans: Vec::with_capacity(batch.len()),
            tangents: Vec::with_capacity(batch.total_scalars()),
            normals: Vec::with_capacity(batch.total_scalars()),
            curvatures: Vec::with_capacity(batch.total_points()),
        };
        let floats = u64::from(DIFFERENTIAL_FLOATS);
        self.scoped("computing curvature", || {
            for range in self.curve_chunks(&packed, |i| batch.samples(i) as u64 * floats * 4) {
                let (headers, points) = self.upload_points(&packed, &range);
                let mut items: Vec<u32> = Vec::new();
                let mut params: Vec<f32> = Vec::new();
                for (k, i) in range.clone().enumerate() {
                    for j in 0..batch.samples(i) {
                        items.push(k as u32);
                        items.push(j as u32);
                        params.push(batch.parameter(i, j) as f32);
                    }
                }
                if params.is_empty() {
                    for i in range.clone() {
                        out.spans.push(CurveSpan {
                            offset: out.tangents.len(),
                            samples: 0,
                            dimension: batch.curve(i).dimension(),
                        });
                    }
                    continue;
                }
                let output = self.run_items(
                    CurveStage::Differential,
                    &headers,
                    &points,
                    &items,
                    Some(&params),
                    params.len() as u64 * floats,
                )?;
                let mut values: Vec<f32> = Vec::new();
                self.read_buffer(&output, params.len() as u64 * floats * 4, &mut values)?;
                let mut sample = 0usize;
                for i in range.clone() {
                    let d = batch.curve(i).dimension();
                    let exponent = packed.exponents[i];
                    out.spans.push(CurveSpan {
                        offset: out.tangents.len(),
                        samples: batch.samples(i),
                        dimension: d,
                    });
                    for _ in 0..batch.samples(i) {
                        let v = &values[sample * floats as usize..(sample + 1) * floats as usize];
                        out.tangents.extend_from_slice(&v[..d]);
                        out.normals.extend_from_slice(&v[4..4 + d]);
                        let (numerator, speed, m) =
                            (f64::from(v[8]), f64::from(v[9]), f64::from(v[10]));
                        let local = if d < 2 || m == 0.0 {
                            0.0
                        } else if speed > 0.0 {
                            numerator / speed.powi(3) / m
                        } else {
                            f64::INFINITY
                        };
                        let world = scale_by_power_of_two(local, -exponent);
                        let narrow = world as f32;
                        if (world.is_finite() && !narrow.is_finite())
                            || (narrow == 0.0 && world != 0.0)
                        {
                            return Err(Error::curve(
                                i,
                                CurveError::ResultOutOfRange {
                                    quantity: "curvature",
                                    value: world,
                                    output: "f32",
                                    hint: "; use the CPU backend",
                                },
                            ));
                        }
                        out.curvatures.push(narrow);
                        sample += 1;
                    }
                }
            }
            Ok(())
        })?;
        Ok(out)
    }

    /// Flattens every curve of `batch` to `tolerance` (see
    /// [`crate::curve::flatten`]; the same march in f32, with the f32
    /// rounding taken off the tolerance first), all curves' vertices in
    /// one buffer.
    ///
    /// # Errors
    /// [`Error::InvalidOption`] for a bad tolerance, or one below f32's
    /// resolution for a curve (naming it); [`Error::TooManySegments`] when
    /// the segments would pass `max_segments`, naming the curve; as
    /// [`Engine::arc_lengths`] otherwise.
    pub fn flatten(
        &self,
        batch: &CurveBatch,
        tolerance: f64,
        max_segments: u64,
    ) -> Result<Flattened<f32>, Error> {
        self.check_curve_jobs_backend("flattening")?;
        check_tolerance(tolerance)?;
        let _exclusive = self.exclusive();
        let packed = pack(batch, Some(tolerance))?;
        let per_curve_cap = max_segments.min(u64::from(u32::MAX) / 8) as u32;
        let mut spans = Vec::with_capacity(batch.len());
        let mut points: Vec<f32> = Vec::new();
        let mut params: Vec<f32> = Vec::new();
        let mut total_segments = 0u64;
        let limit = self.max_chunk_bytes();
        self.scoped("flattening curves", || {
            for range in self.curve_chunks(&packed, |_| 4) {
                let (headers, point_buffer) = self.upload_points(&packed, &range);
                let (counts, _, _) = self.run_curves(
                    CurveStage::FlattenCount,
                    &headers,
                    &point_buffer,
                    1,
                    1,
                    per_curve_cap,
                )?;
                let mut segments: Vec<u32> = Vec::new();
                self.read_buffer(&counts, headers.len() as u64 * 4, &mut segments)?;
                for (k, &s) in segments.iter().enumerate() {
                    total_segments += u64::from(s);
                    if total_segments > max_segments || s > per_curve_cap {
                        return Err(Error::TooManySegments {
                            curve: range.start + k,
                            segments: total_segments.max(u64::from(s)),
                            cap: max_segments,
                        });
                    }
                }
                // Write passes over runs of curves whose vertices fit a binding.
                let mut start = 0;
                while start < headers.len() {
                    let mut end = start;
                    let mut floats = 0u64;
                    let mut vertices = 0u64;
                    while end < headers.len() {
                        let v = u64::from(segments[end]) + 1;
                        let f = v * u64::from(headers[end].dimension);
                        if end > start && (floats + f) * 4 > limit {
                            break;
                        }
                        floats += f;
                        vertices += v;
                        end += 1;
                    }
                    let mut run: Vec<CurveHeader> = headers[start..end].to_vec();
                    let (mut offset, mut scalar) = (0u32, 0u32);
                    for (h, &s) in run.iter_mut().zip(&segments[start..end]) {
                        h.output_offset = offset;
                        h.output_count = scalar;
                        offset += s + 1;
                        scalar += (s + 1) * h.dimension;
                    }
                    let (_, output, vertex_params) = self.run_curves(
                        CurveStage::FlattenWrite,
                        &run,
                        &point_buffer,
                        floats,
                        vertices,
                        per_curve_cap,
                    )?;
                    let mut run_points: Vec<f32> = Vec::new();
                    let mut run_params: Vec<f32> = Vec::new();
                    self.read_buffer(&output, floats * 4, &mut run_points)?;
                    self.read_buffer(&vertex_params, vertices * 4, &mut run_params)?;
                    for (h, &s) in run.iter().zip(&segments[start..end]) {
                        spans.push(CurveSpan {
                            offset: points.len() + h.output_count as usize,
                            samples: s as usize + 1,
                            dimension: h.dimension as usize,
                        });
                    }
                    points.extend_from_slice(&run_points);
                    params.extend_from_slice(&run_params);
                    start = end;
                }
            }
            Ok(())
        })?;
        Ok(Flattened {
            spans,
            points,
            params,
        })
    }
}
