//! Implicit curves on the GPU: the bulk sign test and chain coding, in
//! kernels composed from `shaders/implicit.wgsl` and the WGSL generated
//! from the expression ([`crate::implicit::wgsl`]), validated by naga and
//! built once per expression.
//!
//! Contouring runs in bands of grid rows sized to the device's bindings:
//! per band, one pass writes f at its nodes, one counts the crossing cells
//! (one atomic counter read back), and one writes a record per crossing
//! cell at a slot taken from another counter: an output whose size the
//! device decides. The host sorts the records by cell and links them
//! ([`crate::implicit::link_segments`]) exactly as the CPU reference does.

use super::eval::{bytes_of_len, create_buffer, encode_dispatch, layout_entry, OUTPUT_USAGE};
use super::pack::{workgroup_grid, WORKGROUP_SIZE};
use super::{lock_cache, Engine};
use crate::error::Error;
use crate::implicit::{
    self, wgsl, CellCrossing, Class, ContourOptions, Contours, Expr, Grid, ImplicitError,
};

/// Words of one crossing record (cell, flags, four edge cuts).
const RECORD_WORDS: usize = 6;

/// The kernel's entry points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum ImplicitStage {
    Classify,
    GridValues,
    CellsCount,
    CellsWrite,
}

impl ImplicitStage {
    fn entry_point(self) -> &'static str {
        match self {
            ImplicitStage::Classify => "classify_points",
            ImplicitStage::GridValues => "grid_values",
            ImplicitStage::CellsCount => "cells_count",
            ImplicitStage::CellsWrite => "cells_write",
        }
    }
}

/// The uniform of `shaders/implicit.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct ImplicitInfo {
    origin: [f32; 2],
    extent: [f32; 2],
    cells_x: u32,
    cells_y: u32,
    first_row: u32,
    rows: u32,
    count: u32,
    workgroups_x: u32,
    eps: f32,
    capacity: u32,
    list_capacity: u32,
    listed: u32,
}

/// The static part of the kernel.
pub const IMPLICIT_WGSL: &str = include_str!("../../shaders/implicit.wgsl");

/// The whole kernel source for `expr` (a function of x and y): constants,
/// the generated functions, then `shaders/implicit.wgsl`, validated by
/// naga. The runtime and the tests both call this.
pub fn implicit_kernel_source(expr: &Expr) -> Result<String, ImplicitError> {
    let source = compose_source(expr)?;
    wgsl::validate(&source)?;
    Ok(source)
}

/// [`implicit_kernel_source`] before validation: the engine validates a
/// source once, when it builds its pipelines, not on every call.
fn compose_source(expr: &Expr) -> Result<String, ImplicitError> {
    let mut source = format!(
        "const IMPLICIT_WORKGROUP_SIZE: u32 = {WORKGROUP_SIZE}u;\nconst DISCONTINUITY_RATIO: f32 = {:?};\n",
        implicit::DISCONTINUITY_RATIO as f32
    );
    source.push_str(&wgsl::function_source(expr, 2)?);
    source.push_str("// ---- shaders/implicit.wgsl ----\n");
    source.push_str(IMPLICIT_WGSL);
    Ok(source)
}

/// The bind group layout of the implicit kernels.
pub(super) fn implicit_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("gputess implicit"),
        entries: &[
            layout_entry(0, wgpu::BufferBindingType::Uniform),
            layout_entry(1, storage(true)),
            layout_entry(2, storage(false)),
            layout_entry(3, storage(false)),
            layout_entry(4, storage(false)),
        ],
    })
}

/// A cut within the bisection's resolution (2^-20 of the edge) of a node
/// is put on the node, so that crossings at nodes and chains ending on the
/// bounds land exactly there.
fn snap(t: f64) -> f64 {
    const NEAR: f64 = 1.0 / (1u64 << 19) as f64;
    if t < NEAR {
        0.0
    } else if t > 1.0 - NEAR {
        1.0
    } else {
        t
    }
}

/// Checks that f32 can hold a value the kernel needs.
fn f32_range(what: &str, v: f64) -> Result<f32, ImplicitError> {
    let f = v as f32;
    if f.is_finite() && (v == 0.0 || f.abs() >= f32::MIN_POSITIVE) {
        Ok(f)
    } else {
        Err(ImplicitError::OutOfGpuRange {
            what: what.into(),
            value: v,
        })
    }
}

/// The f32 grid description: bounds in range and cells wider than f32's
/// rounding at that magnitude (otherwise neighbouring nodes would coincide).
fn grid_info(grid: &Grid) -> Result<ImplicitInfo, ImplicitError> {
    let b = grid.bounds;
    let mut info = ImplicitInfo {
        cells_x: grid.nx,
        cells_y: grid.ny,
        ..Default::default()
    };
    for axis in 0..2 {
        let lo = f32_range("the bounds' lower corner", b.min[axis])?;
        let hi = f32_range("the bounds' upper corner", b.max[axis])?;
        let size = f32_range("the bounds' size", b.max[axis] - b.min[axis])?;
        let magnitude = b.min[axis].abs().max(b.max[axis].abs());
        let cell = grid.spacing()[axis];
        // Nodes must stay distinct in f32 with room to spare: a cell at
        // least 8 f32 steps wide.
        if cell < 8.0 * f64::from(f32::EPSILON) * magnitude {
            return Err(ImplicitError::OutOfGpuRange {
                what: format!(
                    "the cell size along {} (at coordinates up to {magnitude:e})",
                    ["x", "y"][axis]
                ),
                value: cell,
            });
        }
        let _ = hi;
        info.origin[axis] = lo;
        info.extent[axis] = size;
    }
    Ok(info)
}

impl Engine {
    /// The pipeline of `stage` for the kernel `source`, built once per
    /// engine and expression.
    fn implicit_pipeline(
        &self,
        source: &str,
        stage: ImplicitStage,
    ) -> Result<wgpu::ComputePipeline, Error> {
        let key = (source.to_string(), stage);
        let validated = {
            let mut cache = lock_cache(&self.inner.implicit_pipelines)?;
            if let Some(p) = cache.get(&key) {
                return Ok(p);
            }
            cache.any_key(|(known, _)| known == source)
        };
        // Validated once per source kept, before its first pipeline; built
        // with the cache unlocked, as in `Engine::specialised_pipeline`.
        if !validated {
            wgsl::validate(source)?;
        }
        let device = self.device();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gputess implicit"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(stage.entry_point()),
            layout: Some(&self.inner.implicit_pipeline_layout),
            module: &module,
            entry_point: Some(stage.entry_point()),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Device(format!(
                "building kernel {}: {e}",
                stage.entry_point()
            )));
        }
        Ok(lock_cache(&self.inner.implicit_pipelines)?.keep(key, pipeline))
    }

    /// Runs `pipeline` in `invocations` invocations with the given buffers
    /// (bindings 1 to 4).
    fn implicit_dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        mut info: ImplicitInfo,
        invocations: usize,
        buffers: [&wgpu::Buffer; 4],
    ) -> Result<(), Error> {
        let grid = workgroup_grid(invocations, self.inner.max_workgroups_per_dimension);
        info.workgroups_x = grid.0;
        let info_buffer = self.init_buffer(&[info], wgpu::BufferUsages::UNIFORM, "implicit info");
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: info_buffer.as_entire_binding(),
        }];
        for (k, buffer) in buffers.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: k as u32 + 1,
                resource: buffer.as_entire_binding(),
            });
        }
        let group = self.device().create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gputess implicit"),
            layout: &self.inner.implicit_layout,
            entries: &entries,
        });
        let mut encoder = self.device().create_command_encoder(&Default::default());
        encode_dispatch(&mut encoder, pipeline, &group, grid);
        self.queue().submit([encoder.finish()]);
        self.wait()
    }

    /// The sign test of every point on the GPU, in f32: the rule of
    /// [`Class::of`] with f and |grad f| from the kernel generated from
    /// `f`. Points are chunked to the device's limits.
    ///
    /// ```
    /// # let Ok(engine) = gputess::gpu::Engine::new() else { return Ok(()) };
    /// use gputess::implicit::{Class, Expr};
    /// let circle = Expr::parse_2d("x^2 + y^2 - 36")?;
    /// let classes = engine.classify(&circle, &[[0.0, 0.0], [9.0, 1.0], [6.0, 0.0]], 1e-3)?;
    /// assert_eq!(classes, [Class::Inside, Class::Outside, Class::On]);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// Non-finite points or points outside f32's range, a negative `eps`,
    /// an expression of x, y, z, and device errors.
    pub fn classify(&self, f: &Expr, points: &[[f64; 2]], eps: f64) -> Result<Vec<Class>, Error> {
        implicit::check_points(points)?;
        let mut narrow = Vec::with_capacity(points.len());
        for (k, p) in points.iter().enumerate() {
            let (x, y) = (p[0] as f32, p[1] as f32);
            let fits = |v: f64, f: f32| f.is_finite() && (v == 0.0 || f.abs() >= f32::MIN_POSITIVE);
            if !(fits(p[0], x) && fits(p[1], y)) {
                let bad = if fits(p[0], x) { p[1] } else { p[0] };
                return Err(f32_range(&format!("point {k}"), bad)
                    .err()
                    .map_or_else(|| Error::Device("point range check".into()), Error::from));
            }
            narrow.push([x, y]);
        }
        self.classify_f32(f, &narrow, eps)
    }

    /// [`Engine::classify`] of points already in f32 (no conversion pass).
    pub fn classify_f32(
        &self,
        f: &Expr,
        points: &[[f32; 2]],
        eps: f64,
    ) -> Result<Vec<Class>, Error> {
        implicit::check_eps(eps)?;
        let eps32 = eps as f32;
        if let Some((point, axis, value)) = points.iter().enumerate().find_map(|(k, p)| {
            p.iter()
                .position(|v| !v.is_finite())
                .map(|a| (k, a, f64::from(p[a])))
        }) {
            return Err(ImplicitError::NonFinitePoint { point, axis, value }.into());
        }
        let _guard = self.exclusive();
        let source = compose_source(f)?;
        self.scoped("classifying points", || {
            let pipeline = self.implicit_pipeline(&source, ImplicitStage::Classify)?;
            let device = self.device();
            // Eight bytes a point in, one out: chunks of whole words.
            let per_chunk = ((self.max_chunk_bytes() / 8) as usize / 4 * 4).max(4);
            let unused = create_buffer(device, 16, OUTPUT_USAGE, "unused");
            let counters = create_buffer(device, 16, OUTPUT_USAGE, "unused counters");
            let mut classes = Vec::with_capacity(points.len());
            for chunk in points.chunks(per_chunk) {
                let input = self.init_buffer(chunk, wgpu::BufferUsages::STORAGE, "points");
                let words = chunk.len().div_ceil(4);
                let output =
                    create_buffer(device, bytes_of_len::<u32>(words), OUTPUT_USAGE, "classes");
                let info = ImplicitInfo {
                    eps: eps32,
                    count: chunk.len() as u32,
                    ..Default::default()
                };
                self.implicit_dispatch(
                    &pipeline,
                    info,
                    words,
                    [&input, &unused, &counters, &output],
                )?;
                let mut packed: Vec<u32> = Vec::with_capacity(words);
                self.read_buffer(&output, words as u64 * 4, &mut packed)?;
                for (k, _) in chunk.iter().enumerate() {
                    let code = (packed[k / 4] >> (8 * (k % 4))) & 0xff;
                    classes.push(Class::from_code(code).unwrap_or(Class::Undefined));
                }
            }
            Ok(classes)
        })
    }

    /// Chain coding on the GPU: f at every node of `grid` in f32, the
    /// crossing cells found and their edges cut (bisection to 2^-20 of the
    /// edge, then interpolation) on the device, and the records linked on
    /// the host by the reference's rules ([`crate::implicit::contour`]),
    /// so the same curve gives the same topology wherever no node's sign
    /// is within f32 rounding of zero.
    ///
    /// ```
    /// # let Ok(engine) = gputess::gpu::Engine::new() else { return Ok(()) };
    /// use gputess::implicit::{Bounds, Expr, Grid};
    /// let circle = Expr::parse_2d("x^2 + y^2 - 36")?;
    /// let grid = Grid::new(Bounds::new([-8.0, -8.0], [8.0, 8.0])?, 512)?;
    /// let curves = engine.contour(&circle, &grid, &Default::default())?;
    /// assert_eq!(curves.polylines.len(), 1);
    /// let length = curves.polylines[0].length();
    /// assert!((length / (12.0 * std::f64::consts::PI) - 1.0).abs() < 1e-3);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// Bounds outside f32's range or cells below its resolution there, an
    /// expression of x, y, z or with constants f32 cannot hold, more
    /// crossing cells than `options.max_crossings`, device errors.
    pub fn contour(
        &self,
        f: &Expr,
        grid: &Grid,
        options: &ContourOptions,
    ) -> Result<Contours, Error> {
        let base = grid_info(grid)?;
        let source = compose_source(f)?;
        let _guard = self.exclusive();
        self.scoped("contouring", || {
            let stages = [
                ImplicitStage::GridValues,
                ImplicitStage::CellsCount,
                ImplicitStage::CellsWrite,
            ];
            let mut pipelines = Vec::new();
            for stage in stages {
                pipelines.push(self.implicit_pipeline(&source, stage)?);
            }
            let row_bytes = (u64::from(grid.nx) + 1) * 4;
            let rows_per_band = (self.max_chunk_bytes() / row_bytes)
                .saturating_sub(1)
                .max(1);
            let mut crossings = Vec::new();
            let mut skipped = 0u64;
            let mut first_row = 0u32;
            while first_row < grid.ny {
                let rows = (u64::from(grid.ny - first_row)).min(rows_per_band) as u32;
                let (mut band, band_skipped) = self.contour_band(
                    &pipelines,
                    base,
                    grid,
                    first_row,
                    rows,
                    options,
                    crossings.len() as u64,
                )?;
                skipped += band_skipped;
                crossings.append(&mut band);
                first_row += rows;
            }
            crossings.sort_unstable_by_key(|c| (c.j, c.i));
            Ok(Contours {
                polylines: implicit::link_segments(grid, &crossings),
                skipped_cells: skipped,
                crossing_cells: crossings.len() as u64,
                cells: u64::from(grid.nx) * u64::from(grid.ny),
            })
        })
    }

    /// The crossing records and skipped cells of rows
    /// `first_row..first_row + rows`.
    #[allow(clippy::too_many_arguments)]
    fn contour_band(
        &self,
        pipelines: &[wgpu::ComputePipeline],
        base: ImplicitInfo,
        grid: &Grid,
        first_row: u32,
        rows: u32,
        options: &ContourOptions,
        found_so_far: u64,
    ) -> Result<(Vec<CellCrossing>, u64), Error> {
        let device = self.device();
        let nodes = (grid.nx as usize + 1) * (rows as usize + 1);
        let cells = grid.nx as usize * rows as usize;
        let info = ImplicitInfo {
            first_row,
            rows,
            ..base
        };
        let node_info = ImplicitInfo {
            count: nodes as u32,
            ..info
        };
        // The crossing cells' list: room for a curve of length many times
        // the box's perimeter; a busier field overflows it and the write
        // pass visits every cell instead.
        let list_capacity = cells.min((64 * (grid.nx as usize + rows as usize)).max(1 << 16));
        let cell_info = ImplicitInfo {
            count: cells as u32,
            list_capacity: list_capacity as u32,
            ..info
        };
        let unused = create_buffer(device, 16, wgpu::BufferUsages::STORAGE, "unused");
        let values = create_buffer(
            device,
            bytes_of_len::<u32>(nodes),
            OUTPUT_USAGE,
            "node values",
        );
        let counters = self.init_buffer(
            &[0u32; 4],
            OUTPUT_USAGE | wgpu::BufferUsages::COPY_DST,
            "counters",
        );
        let list = create_buffer(
            device,
            bytes_of_len::<u32>(list_capacity),
            OUTPUT_USAGE,
            "crossing cells",
        );
        self.implicit_dispatch(
            &pipelines[0],
            node_info,
            nodes,
            [&unused, &values, &counters, &list],
        )?;
        self.implicit_dispatch(
            &pipelines[1],
            cell_info,
            cells,
            [&unused, &values, &counters, &list],
        )?;
        let mut counts: Vec<u32> = Vec::new();
        self.read_buffer(&counters, 16, &mut counts)?;
        let (crossing, skipped) = (u64::from(counts[0]), u64::from(counts[1]));
        if found_so_far + crossing > options.max_crossings {
            return Err(ImplicitError::TooManyCrossings {
                cells: found_so_far + crossing,
                cap: options.max_crossings,
            }
            .into());
        }
        let record_bytes = (RECORD_WORDS * 4) as u64;
        if crossing * record_bytes > self.max_chunk_bytes() && rows > 1 {
            // Too many records for one binding: two half bands.
            let half = rows / 2;
            let (mut a, sa) = self.contour_band(
                pipelines,
                base,
                grid,
                first_row,
                half,
                options,
                found_so_far,
            )?;
            let (mut b, sb) = self.contour_band(
                pipelines,
                base,
                grid,
                first_row + half,
                rows - half,
                options,
                found_so_far + a.len() as u64,
            )?;
            a.append(&mut b);
            return Ok((a, sa + sb));
        }
        if crossing == 0 {
            return Ok((Vec::new(), skipped));
        }
        let output = create_buffer(
            device,
            crossing * record_bytes,
            OUTPUT_USAGE,
            "crossing records",
        );
        let listed = crossing as usize <= list_capacity;
        let write_info = ImplicitInfo {
            capacity: crossing as u32,
            listed: u32::from(listed),
            count: if listed {
                crossing as u32
            } else {
                cells as u32
            },
            ..cell_info
        };
        let invocations = if listed { crossing as usize } else { cells };
        self.implicit_dispatch(
            &pipelines[2],
            write_info,
            invocations,
            [&list, &values, &counters, &output],
        )?;
        let mut words: Vec<u32> = Vec::new();
        self.read_buffer(&output, crossing * record_bytes, &mut words)?;
        let discontinuous = words
            .chunks_exact(RECORD_WORDS)
            .filter(|r| r[1] & 32 != 0)
            .count() as u64;
        let records = words
            .chunks_exact(RECORD_WORDS)
            .filter(|r| r[1] & 32 == 0)
            .map(|r| CellCrossing {
                i: r[0] % grid.nx,
                j: r[0] / grid.nx,
                negative_corners: (r[1] & 15) as u8,
                centre_negative: r[1] & 16 != 0,
                t: [r[2], r[3], r[4], r[5]].map(|bits| snap(f64::from(f32::from_bits(bits)))),
            })
            .collect();
        Ok((records, skipped + discontinuous))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;
    use wgpu::naga;

    fn module(text: &str) -> naga::Module {
        let expr = Expr::parse_2d(text).expect("expression");
        let source = implicit_kernel_source(&expr).expect("kernel validates");
        naga::front::wgsl::parse_str(&source).expect("parses")
    }

    /// The uniform's Rust twin has the WGSL struct's layout.
    #[test]
    fn info_matches_the_wgsl_layout() {
        let m = module("x^2 + y^2 - 36");
        let (members, span) = m
            .types
            .iter()
            .find_map(|(_, ty)| match (&ty.name, &ty.inner) {
                (Some(n), naga::TypeInner::Struct { members, span }) if n == "ImplicitInfo" => {
                    Some((
                        members
                            .iter()
                            .map(|m| (m.offset as usize, m.name.clone().unwrap_or_default()))
                            .collect::<Vec<_>>(),
                        *span as usize,
                    ))
                }
                _ => None,
            })
            .expect("ImplicitInfo in the module");
        let rust = vec![
            (offset_of!(ImplicitInfo, origin), "origin"),
            (offset_of!(ImplicitInfo, extent), "extent"),
            (offset_of!(ImplicitInfo, cells_x), "cells_x"),
            (offset_of!(ImplicitInfo, cells_y), "cells_y"),
            (offset_of!(ImplicitInfo, first_row), "first_row"),
            (offset_of!(ImplicitInfo, rows), "rows"),
            (offset_of!(ImplicitInfo, count), "count"),
            (offset_of!(ImplicitInfo, workgroups_x), "workgroups_x"),
            (offset_of!(ImplicitInfo, eps), "eps"),
            (offset_of!(ImplicitInfo, capacity), "capacity"),
            (offset_of!(ImplicitInfo, list_capacity), "list_capacity"),
            (offset_of!(ImplicitInfo, listed), "listed"),
        ];
        let rust: Vec<(usize, String)> =
            rust.into_iter().map(|(o, n)| (o, n.to_string())).collect();
        assert_eq!(members, rust);
        assert_eq!(span, std::mem::size_of::<ImplicitInfo>());
    }

    /// Every stage's entry point exists, and the bindings are the layout's.
    #[test]
    fn entry_points_and_bindings() {
        let m = module("sin(x) * cos(y) - atan2(y, x) + sqrt(abs(x)) - ln(1 + y^2)");
        for stage in [
            ImplicitStage::Classify,
            ImplicitStage::GridValues,
            ImplicitStage::CellsCount,
            ImplicitStage::CellsWrite,
        ] {
            assert!(
                m.entry_points.iter().any(|e| e.name == stage.entry_point()),
                "{stage:?}"
            );
        }
        let mut bindings: Vec<(u32, String, bool)> = m
            .global_variables
            .iter()
            .filter_map(|(_, g)| {
                let b = g.binding.as_ref()?;
                let writable = matches!(g.space, naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE));
                Some((b.binding, g.name.clone().unwrap_or_default(), writable))
            })
            .collect();
        bindings.sort();
        let expected = [
            (0, "info", false),
            (1, "input", false),
            (2, "values", true),
            (3, "counters", true),
            (4, "output", true),
        ];
        let expected: Vec<(u32, String, bool)> = expected
            .iter()
            .map(|(b, n, w)| (*b, n.to_string(), *w))
            .collect();
        assert_eq!(bindings, expected);
    }

    /// Expressions of x, y, z and constants f32 cannot hold are typed
    /// refusals before anything reaches naga or the device.
    #[test]
    fn refusals_before_validation() {
        let space = Expr::parse("x + z").expect("expression");
        assert!(matches!(
            implicit_kernel_source(&space),
            Err(ImplicitError::Dimension { .. })
        ));
        let big = Expr::parse_2d("x - 1e39").expect("expression");
        assert!(matches!(
            implicit_kernel_source(&big),
            Err(ImplicitError::NumberOutOfGpuRange { .. })
        ));
        let tiny = Expr::parse_2d("x - 1e-39").expect("expression");
        assert!(matches!(
            implicit_kernel_source(&tiny),
            Err(ImplicitError::NumberOutOfGpuRange { .. })
        ));
    }
}
