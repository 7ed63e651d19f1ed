//! Uniform tessellation of Bézier patches on the GPU
//! (`shaders/tessellate.wgsl`), straight into vertex and index buffers.
//!
//! Patches are packed in chunks whose vertex and index arrays each fit one
//! storage binding; every chunk keeps its own buffers on the device
//! (`STORAGE | VERTEX | COPY_SRC` and `STORAGE | INDEX | COPY_SRC`), with
//! indices local to the chunk, so a render pass can draw each chunk as it
//! is. [`DeviceMesh::read_back`] assembles the same [`Mesh`] layout as the
//! CPU reference, in f32.

use super::eval::{bind_group, bytes_of_len, create_buffer, encode_dispatch, OUTPUT_USAGE};
use super::layout::{
    PatchHeader, TessellationInfo, SHAPE_COLLAPSED_SHIFT, SHAPE_POINT_COLLAPSED_SHIFT,
    SHAPE_REVERSED_SHIFT,
};
use super::pack::{to_kernel_f32, workgroup_grid, GPU_MAX_MAGNITUDE};
use super::shaders::{Kernel, MeshLayout, MeshStage};
use super::Engine;
use crate::error::{Error, PatchError};
use crate::scale::{largest_exponent, scale_by_power_of_two};
use crate::surface::adaptive::check_rates;
use crate::surface::mesh::{
    check_mesh_size, check_mesh_sizes, edge_is_collapsed, edge_is_reversed,
};
use crate::surface::{BezierPatch, Grid, Mesh, PatchRange, PatchRates};

/// The largest degree per direction of the GPU tessellation kernels.
pub const PATCH_MAX_DEGREE: usize = 16;

/// The largest weight ratio (`max w / min w`) of a patch the GPU
/// tessellates: `2^20`. Positions would stay accurate up to the curve
/// kernels' `2^40`, but near a light corner the partials of a patch whose
/// weights span more are below f32's resolution, and its normals with
/// them (they can flip).
pub const PATCH_MAX_WEIGHT_RATIO: f64 = (1u64 << 20) as f64;

/// Floats per vertex: position, normal, uv.
pub(crate) const VERTEX_FLOATS: u64 = 8;

/// One chunk of a [`DeviceMesh`]: consecutive patches, their vertices
/// (8 f32 each: position, normal, uv) and their triangles.
#[derive(Debug)]
pub struct MeshChunk {
    /// Index of the chunk's first patch.
    pub first_patch: usize,
    /// Patches in the chunk.
    pub patch_count: usize,
    /// Global index of the chunk's first vertex.
    pub first_vertex: usize,
    /// Vertices in the chunk.
    pub vertex_count: usize,
    /// Index entries in the chunk (three per triangle), local to its
    /// vertices: entry 0 is the chunk's first vertex.
    pub index_count: usize,
    /// Interleaved vertices, usage `STORAGE | VERTEX | COPY_SRC`.
    pub vertices: wgpu::Buffer,
    /// `u32` indices, usage `STORAGE | INDEX | COPY_SRC`.
    pub indices: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Workgroup grids of the vertex and the index kernel.
    grids: [(u32, u32); 2],
}

/// A tessellation kept on the device: one [`MeshChunk`] per chunk.
#[derive(Debug)]
pub struct DeviceMesh {
    engine: Engine,
    pipelines: [wgpu::ComputePipeline; 2],
    chunks: Vec<MeshChunk>,
    patches: Vec<PatchRange>,
}

impl DeviceMesh {
    /// Runs the kernels again over the uploaded patches and waits; used to
    /// time the device alone.
    ///
    /// # Errors
    /// [`Error::Device`] if the device fails.
    pub fn compute(&self) -> Result<(), Error> {
        let engine = &self.engine;
        let _exclusive = engine.exclusive();
        engine.scoped("tessellating patches", || {
            let mut encoder = engine.device().create_command_encoder(&Default::default());
            for chunk in &self.chunks {
                for (pipeline, grid) in self.pipelines.iter().zip(chunk.grids) {
                    encode_dispatch(&mut encoder, pipeline, &chunk.bind_group, grid);
                }
            }
            engine.queue().submit([encoder.finish()]);
            engine.wait()
        })
    }

    /// Bytes the kernels write: 32 per vertex and 4 per index.
    #[must_use]
    pub fn output_bytes(&self) -> u64 {
        self.chunks
            .iter()
            .map(|c| c.vertex_count as u64 * VERTEX_FLOATS * 4 + c.index_count as u64 * 4)
            .sum()
    }

    /// The chunks, in patch order.
    #[must_use]
    pub fn chunks(&self) -> &[MeshChunk] {
        &self.chunks
    }

    /// Copies the mesh to the host, with global indices.
    ///
    /// # Errors
    /// [`Error::Device`] (or out of memory) if a copy fails.
    pub fn read_back(&self) -> Result<Mesh<f32>, Error> {
        let engine = &self.engine;
        let _exclusive = engine.exclusive();
        let mut mesh = Mesh {
            patches: self.patches.clone(),
            ..Mesh::default()
        };
        engine.scoped("reading a mesh back", || {
            for chunk in &self.chunks {
                let mut floats: Vec<f32> = Vec::new();
                let bytes = chunk.vertex_count as u64 * VERTEX_FLOATS * 4;
                engine.read_buffer(&chunk.vertices, bytes, &mut floats)?;
                for v in floats.chunks_exact(VERTEX_FLOATS as usize) {
                    mesh.positions.push([v[0], v[1], v[2]]);
                    mesh.normals.push([v[3], v[4], v[5]]);
                    mesh.uvs.push([v[6], v[7]]);
                }
                let mut indices: Vec<u32> = Vec::new();
                engine.read_buffer(&chunk.indices, chunk.index_count as u64 * 4, &mut indices)?;
                let base = chunk.first_vertex as u32;
                mesh.indices.extend(indices.iter().map(|i| i + base));
            }
            Ok(())
        })?;
        Ok(mesh)
    }
}

/// How the vertices and triangles of one patch are laid out.
#[derive(Debug, Clone, Copy)]
enum Layout {
    /// The `(u + 1) x (v + 1)` grid; the index kernel runs once per cell.
    Uniform(Grid),
    /// The adaptive layout (`surface::tessellate_adaptive`); the index
    /// kernel runs once per triangle.
    Adaptive(PatchRates),
}

impl Layout {
    fn vertices(&self) -> u64 {
        match self {
            Layout::Uniform(grid) => grid.vertices(),
            Layout::Adaptive(rates) => rates.vertices(),
        }
    }

    /// Invocations of the index kernel.
    fn index_items(&self) -> u64 {
        match self {
            Layout::Uniform(grid) => u64::from(grid.u) * u64::from(grid.v),
            Layout::Adaptive(rates) => rates.triangles(),
        }
    }

    fn index_entries(&self) -> u64 {
        match self {
            Layout::Uniform(grid) => grid.index_entries(),
            Layout::Adaptive(rates) => 3 * rates.triangles(),
        }
    }

    /// The vertex and the index kernel.
    fn kernels(&self) -> [Kernel; 2] {
        let layout = match self {
            Layout::Uniform(_) => MeshLayout::Uniform,
            Layout::Adaptive(_) => MeshLayout::Adaptive,
        };
        [MeshStage::Vertices, MeshStage::Indices].map(|stage| Kernel::Tessellate { layout, stage })
    }
}

/// A patch packed for the kernel: its header (offsets to be set per
/// chunk) and homogeneous, scaled net.
struct PackedPatch {
    header: PatchHeader,
    net: Vec<f32>,
    vertices: u64,
    /// Index kernel invocations.
    items: u64,
    entries: u64,
}

/// Checks what only the GPU limits and packs `patch` as the kernel reads
/// it: coordinates times `2^-a` and weights times `2^-b` (exact), as
/// homogeneous `(w x, w y, w z, w)` in f32.
fn pack_patch(index: usize, patch: &BezierPatch, layout: Layout) -> Result<PackedPatch, Error> {
    let fail = |problem| Error::InvalidPatch {
        patch: index,
        problem,
    };
    let (n, m) = patch.degrees();
    if let Some(degree) = [n, m].into_iter().find(|&d| d > PATCH_MAX_DEGREE) {
        return Err(fail(PatchError::DegreeTooHigh {
            degree,
            max: PATCH_MAX_DEGREE,
        }));
    }
    let flat: Vec<f64> = patch.points().iter().flatten().copied().collect();
    if let Some((k, &value)) = flat
        .iter()
        .enumerate()
        .find(|(_, x)| x.abs() >= GPU_MAX_MAGNITUDE)
    {
        let point = k / 3;
        return Err(fail(PatchError::OutOfGpuRange {
            row: point / (n + 1),
            column: point % (n + 1),
            value,
        }));
    }
    let weight_exponent = match patch.weights() {
        Some(w) => {
            let min = w.iter().copied().fold(f64::INFINITY, f64::min);
            let max = w.iter().copied().fold(0.0, f64::max);
            if max > min * PATCH_MAX_WEIGHT_RATIO {
                return Err(fail(PatchError::WeightRatioTooLarge { min, max }));
            }
            largest_exponent(w)
        }
        None => 0,
    };
    let largest = flat.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if largest > 0.0 && largest < f64::from(f32::MIN_POSITIVE) {
        // Every vertex would be zero or subnormal in f32, and the normals
        // of a patch flushed to a point are meaningless.
        return Err(fail(PatchError::BelowGpuRange { largest }));
    }
    let a = largest_exponent(&flat).clamp(-126, 127);
    let CentredNet {
        origin,
        coordinates: centred,
        exponent: c,
        ..
    } = centred_net(patch);
    // Two nets: the patch as given (boundary curves, bit-identical with
    // the neighbours'), then centred on `centre` (the surface and its
    // partials, whose rounding is then on the patch's own scale rather
    // than its distance from the origin).
    let mut net = Vec::with_capacity(8 * patch.points().len());
    for (shift, coordinates) in [(a, &flat), (c, &centred)] {
        for j in 0..=m {
            for i in 0..=n {
                let w = scale_by_power_of_two(patch.weight(i, j), -weight_exponent);
                let k = 3 * (j * (n + 1) + i);
                for &x in &coordinates[k..k + 3] {
                    net.push(to_kernel_f32(w * scale_by_power_of_two(x, -shift)));
                }
                net.push(to_kernel_f32(w));
            }
        }
    }
    let reversed = (0..4)
        .filter(|&e| edge_is_reversed(&patch.edge_curve(e)))
        .fold(0u32, |bits, e| bits | 1 << e);
    let collapsed = (0..4)
        .filter(|&e| edge_is_collapsed(&patch.edge_curve(e)))
        .fold(0u32, |bits, e| bits | 1 << e);
    // Edge e's points (0: v = 0, 1: u = 1, 2: v = 1, 3: u = 0).
    let edge_point = |e: usize, k: usize| match e {
        0 => patch.point(k, 0),
        1 => patch.point(n, k),
        2 => patch.point(k, m),
        _ => patch.point(0, k),
    };
    let point_collapsed = (0..4)
        .filter(|&e| {
            let count = if e % 2 == 0 { n } else { m };
            (1..=count).all(|k| edge_point(e, k) == edge_point(e, 0))
        })
        .fold(0u32, |bits, e| bits | 1 << e);
    let (grid, edges) = match layout {
        Layout::Uniform(grid) => (grid, [grid.u, grid.v, grid.u, grid.v]),
        Layout::Adaptive(rates) => (rates.inner, rates.edges),
    };
    Ok(PackedPatch {
        header: PatchHeader {
            net_offset: 0,
            shape: n as u32
                | (m as u32) << 8
                | reversed << SHAPE_REVERSED_SHIFT
                | collapsed << SHAPE_COLLAPSED_SHIFT
                | point_collapsed << SHAPE_POINT_COLLAPSED_SHIFT,
            grid_u: grid.u,
            grid_v: grid.v,
            edges,
            first_vertex: 0,
            first_cell: 0,
            output_scale: scale_by_power_of_two(1.0, a) as f32,
            _padding: 0,
            partial_noise: partial_noise(&centred, patch.degrees(), c),
            origin: [
                origin.high[0],
                origin.high[1],
                origin.high[2],
                scale_by_power_of_two(1.0, c) as f32,
            ],
            origin_low: [origin.low[0], origin.low[1], origin.low[2], 0.0],
        },
        net,
        vertices: layout.vertices(),
        items: layout.index_items(),
        entries: layout.index_entries(),
    })
}

/// `PatchHeader::partial_noise` for the `centred` coordinates (`x, y,
/// z` per point) scaled by `2^-c`: per axis, the rounding noise of the
/// partials' components, above which they have not vanished. Along a
/// nearly collapsed row de Casteljau leaves about `4nu` of the axis'
/// largest coordinate (exactly collapsed rows are flagged in `shape`); an
/// axis of tiny coordinates keeps, as its floor, the error of results
/// flushed to zero.
fn partial_noise(centred: &[f64], (n, m): (usize, usize), c: i32) -> [f32; 4] {
    let relative = 4.0 * (n + m + 1) as f64 * f64::from(f32::EPSILON);
    let flush = (3.0 * (n + m) as f64 + 8.0) * f64::from(f32::MIN_POSITIVE);
    let mut noise = [0.0f32; 4];
    for (axis, noise) in noise.iter_mut().take(3).enumerate() {
        let largest = centred
            .iter()
            .skip(axis)
            .step_by(3)
            .fold(0.0f64, |l, x| l.max(x.abs()));
        *noise = (relative * scale_by_power_of_two(largest, -c)).max(flush) as f32;
    }
    // `S_uv` carries one more difference quotient.
    noise[3] = (n.max(m) + 1) as f32;
    noise
}

/// The point `O` on which the kernel centres a patch for its surface and
/// normals, as two f32 (`high + low`, exact in f64): one f32 alone would
/// leave up to half its spacing at `O`'s magnitude in the centred net,
/// which for a patch that small beside its distance is the patch again
/// far from its origin.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PatchOrigin {
    pub high: [f32; 3],
    pub low: [f32; 3],
}

impl PatchOrigin {
    /// `high + low` (exact: `low` is within half of `high`'s spacing).
    pub fn centre(&self) -> [f64; 3] {
        std::array::from_fn(|c| f64::from(self.high[c]) + f64::from(self.low[c]))
    }
}

/// The second net the kernel reads, as the packing and the bounds see it.
pub(crate) struct CentredNet {
    /// The point `O` it is centred on.
    pub origin: PatchOrigin,
    /// `P - O` point after point (`x, y, z`; exact to f64's rounding of
    /// each difference), or all zero where `is_point`.
    pub coordinates: Vec<f64>,
    /// `c`: the net is scaled by `2^-c` for the kernel.
    pub exponent: i32,
    /// Every control point is the same: the differences would hold only
    /// the rounding of `O` (noise that the partials would blow up into
    /// random normals), so the net is zero.
    pub is_point: bool,
}

/// `patch` centred on the middle of its bounding box (see [`CentredNet`]).
pub(crate) fn centred_net(patch: &BezierPatch) -> CentredNet {
    let origin = patch_origin(patch);
    let centre = origin.centre();
    let first = patch.points()[0];
    let is_point = patch.points().iter().all(|p| *p == first);
    let coordinates: Vec<f64> = if is_point {
        vec![0.0; 3 * patch.points().len()]
    } else {
        patch
            .points()
            .iter()
            .flat_map(|p| (0..3).map(move |c| p[c] - centre[c]))
            .collect()
    };
    CentredNet {
        origin,
        exponent: largest_exponent(&coordinates).clamp(-126, 127),
        coordinates,
        is_point,
    }
}

/// The middle of `patch`'s control net bounding box, as a [`PatchOrigin`]
/// (neither part subnormal, as the kernel reads them).
fn patch_origin(patch: &BezierPatch) -> PatchOrigin {
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for p in patch.points() {
        for c in 0..3 {
            low[c] = low[c].min(p[c]);
            high[c] = high[c].max(p[c]);
        }
    }
    // Halves first: `low + high` could overflow.
    let middle: [f64; 3] = std::array::from_fn(|c| 0.5 * low[c] + 0.5 * high[c]);
    let upper = middle.map(to_kernel_f32);
    PatchOrigin {
        high: upper,
        low: std::array::from_fn(|c| to_kernel_f32(middle[c] - f64::from(upper[c]))),
    }
}

impl Engine {
    /// Tessellates every patch on a uniform `grid` on the GPU and reads
    /// the mesh back: the layout of [`crate::surface::tessellate_uniform`],
    /// in f32, watertight in the same way (shared edges are bit-identical).
    ///
    /// # Errors
    /// As [`Engine::tessellate_on_device`], and [`Error::Device`] if the
    /// readback fails.
    pub fn tessellate(
        &self,
        patches: &[BezierPatch],
        grid: Grid,
        max_bytes: u64,
    ) -> Result<Mesh<f32>, Error> {
        self.tessellate_on_device(patches, grid, max_bytes)?
            .read_back()
    }

    /// Tessellates every patch on a uniform `grid` into buffers that stay
    /// on the device (see [`DeviceMesh`]).
    ///
    /// # Errors
    /// Before any work: [`Error::InvalidPatch`] for a grid with a zero
    /// count, a degree over [`PATCH_MAX_DEGREE`], coordinates past f32,
    /// weights spanning more than [`PATCH_MAX_WEIGHT_RATIO`], coordinates
    /// all below f32's normal range, or one patch larger than a
    /// device binding; [`Error::MeshTooLarge`] over `max_bytes` (32 bytes a
    /// vertex and 4 an index) or `u32` indices.
    /// After: [`Error::Device`] if the device fails.
    pub fn tessellate_on_device(
        &self,
        patches: &[BezierPatch],
        grid: Grid,
        max_bytes: u64,
    ) -> Result<DeviceMesh, Error> {
        check_mesh_size(patches.len(), grid, 32, max_bytes)?;
        self.tessellate_layouts(patches, &vec![Layout::Uniform(grid); patches.len()])
    }

    /// Segment counts that hold `tolerance` for the GPU's mesh, the f32
    /// error of its vertices included: [`crate::surface::adaptive_rates`]
    /// at `tolerance` less the largest
    /// [`super::accuracy::patch_position_bound`].
    ///
    /// ```no_run
    /// # use gputess::gpu::Engine;
    /// # use gputess::surface::BezierPatch;
    /// # let engine = Engine::new()?;
    /// # let patches: Vec<BezierPatch> = gputess::io::parse_bpt("1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 1\n")?;
    /// let rates = engine.adaptive_rates(&patches, 1e-3)?;
    /// let mesh = engine.tessellate_adaptive(&patches, &rates, u64::MAX)?;
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// As [`crate::surface::adaptive_rates`], and
    /// [`PatchError::ToleranceBelowGpuPrecision`] for the first patch whose
    /// vertex error bound reaches half the tolerance (f32 cannot resolve it
    /// at that patch's coordinates: use the CPU backend).
    pub fn adaptive_rates(
        &self,
        patches: &[BezierPatch],
        tolerance: f64,
    ) -> Result<Vec<PatchRates>, Error> {
        crate::surface::adaptive::check_tolerance(tolerance)?;
        let mut worst = 0.0f64;
        for (k, patch) in patches.iter().enumerate() {
            let precision = super::accuracy::patch_position_bound(patch);
            if precision.is_nan() || precision >= tolerance / 2.0 {
                return Err(Error::InvalidPatch {
                    patch: k,
                    problem: PatchError::ToleranceBelowGpuPrecision {
                        tolerance,
                        precision,
                    },
                });
            }
            worst = worst.max(precision);
        }
        crate::surface::adaptive_rates(patches, tolerance - worst)
    }

    /// Tessellates every patch with its adaptive segment counts on the
    /// GPU and reads the mesh back: the layout of
    /// [`crate::surface::tessellate_adaptive`], in f32, with the same
    /// indices and bit-identical shared edges.
    ///
    /// # Errors
    /// As [`Engine::tessellate_adaptive_on_device`], and [`Error::Device`]
    /// if the readback fails.
    pub fn tessellate_adaptive(
        &self,
        patches: &[BezierPatch],
        rates: &[PatchRates],
        max_bytes: u64,
    ) -> Result<Mesh<f32>, Error> {
        self.tessellate_adaptive_on_device(patches, rates, max_bytes)?
            .read_back()
    }

    /// Tessellates every patch with its adaptive segment counts (from
    /// [`crate::surface::adaptive_rates`]) into buffers that stay on the
    /// device.
    ///
    /// # Errors
    /// As [`Engine::tessellate_on_device`], with the checks of
    /// [`crate::surface::tessellate_adaptive`] on `rates`.
    pub fn tessellate_adaptive_on_device(
        &self,
        patches: &[BezierPatch],
        rates: &[PatchRates],
        max_bytes: u64,
    ) -> Result<DeviceMesh, Error> {
        check_rates(patches.len(), rates)?;
        check_mesh_sizes(
            rates.iter().map(|r| (r.vertices(), 3 * r.triangles())),
            32,
            max_bytes,
        )?;
        let layouts: Vec<Layout> = rates.iter().map(|&r| Layout::Adaptive(r)).collect();
        self.tessellate_layouts(patches, &layouts)
    }

    /// Packs, chunks and tessellates patches laid out as `layouts` (all of
    /// one kind).
    fn tessellate_layouts(
        &self,
        patches: &[BezierPatch],
        layouts: &[Layout],
    ) -> Result<DeviceMesh, Error> {
        let _exclusive = self.exclusive();
        let limit = self.max_chunk_bytes();
        let packed: Vec<PackedPatch> = patches
            .iter()
            .zip(layouts)
            .enumerate()
            .map(|(k, (p, &layout))| {
                let packed = pack_patch(k, p, layout)?;
                // A patch past any one of the chunk's limits would never
                // fit a chunk.
                for (what, bytes) in [
                    ("vertices", packed.vertices * VERTEX_FLOATS * 4),
                    ("indices", packed.entries * 4),
                    ("control net", packed.net.len() as u64 * 4),
                ] {
                    if bytes > limit {
                        return Err(Error::InvalidPatch {
                            patch: k,
                            problem: PatchError::TooLargeForDevice { what, bytes, limit },
                        });
                    }
                }
                Ok(packed)
            })
            .collect::<Result<_, _>>()?;
        let kernels = layouts
            .first()
            .map_or(Layout::Uniform(Grid::square(1)).kernels(), Layout::kernels);
        let pipelines = [
            self.pipeline(kernels[0], false)?,
            self.pipeline(kernels[1], false)?,
        ];
        self.scoped("tessellating patches", || {
            let mut chunks = Vec::new();
            let mut ranges = Vec::with_capacity(patches.len());
            let mut encoder = self.device().create_command_encoder(&Default::default());
            let mut start = 0;
            let mut first_vertex = 0usize;
            let mut first_index = 0usize;
            while start < packed.len() {
                // Every array of a chunk (vertices, indices, nets, headers)
                // fits one binding.
                let (mut vertices, mut entries, mut net, mut end) = (0u64, 0u64, 0u64, start);
                let header_bytes = size_of::<PatchHeader>() as u64;
                while end < packed.len()
                    && (vertices + packed[end].vertices) * VERTEX_FLOATS * 4 <= limit
                    && (entries + packed[end].entries) * 4 <= limit
                    && (net + packed[end].net.len() as u64) * 4 <= limit
                    && (end + 1 - start) as u64 * header_bytes <= limit
                {
                    vertices += packed[end].vertices;
                    entries += packed[end].entries;
                    net += packed[end].net.len() as u64;
                    end += 1;
                }
                let chunk = self.encode_tessellation_chunk(
                    &mut encoder,
                    &pipelines,
                    &packed[start..end],
                    (start, first_vertex),
                )?;
                for p in &packed[start..end] {
                    ranges.push(PatchRange {
                        first_vertex: first_vertex as u32,
                        vertex_count: p.vertices as u32,
                        first_index: first_index as u32,
                        index_count: p.entries as u32,
                    });
                    first_vertex += p.vertices as usize;
                    first_index += p.entries as usize;
                }
                chunks.push(chunk);
                start = end;
            }
            self.queue().submit([encoder.finish()]);
            self.wait()?;
            Ok(DeviceMesh {
                engine: self.clone(),
                pipelines: pipelines.clone(),
                chunks,
                patches: ranges,
            })
        })
    }

    /// Uploads one chunk's headers and nets, creates its output buffers and
    /// encodes both kernels.
    fn encode_tessellation_chunk(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipelines: &[wgpu::ComputePipeline; 2],
        patches: &[PackedPatch],
        (first_patch, first_vertex): (usize, usize),
    ) -> Result<MeshChunk, Error> {
        let mut headers = Vec::with_capacity(patches.len());
        let mut net = Vec::new();
        let (mut vertices, mut items, mut entries) = (0u64, 0u64, 0u64);
        for p in patches {
            let mut header = p.header;
            header.net_offset = net.len() as u32;
            header.first_vertex = vertices as u32;
            header.first_cell = items as u32;
            headers.push(header);
            net.extend_from_slice(&p.net);
            vertices += p.vertices;
            items += p.items;
            entries += p.entries;
        }
        // One grid width for both kernels (there are more vertices than
        // index kernel items, give or take a ring of triangles).
        let groups = |items: u64| (items as usize).div_ceil(super::WORKGROUP_SIZE);
        let (x, y_vertices) =
            workgroup_grid(vertices as usize, self.inner.max_workgroups_per_dimension);
        let y_cells = groups(items).div_ceil(x.max(1) as usize) as u32;
        let info = TessellationInfo {
            patch_count: headers.len() as u32,
            vertex_count: vertices as u32,
            cell_count: items as u32,
            workgroups_x: x,
        };
        let device = self.device();
        let storage = wgpu::BufferUsages::STORAGE;
        let info_buffer =
            self.init_buffer(&[info], wgpu::BufferUsages::UNIFORM, "tessellation info");
        let header_buffer = self.init_buffer(&headers, storage, "patch headers");
        let net_buffer = self.init_buffer(&net, storage, "patch nets");
        let vertex_buffer = create_buffer(
            device,
            bytes_of_len::<f32>((vertices * VERTEX_FLOATS) as usize),
            OUTPUT_USAGE,
            "mesh vertices",
        );
        let index_buffer = create_buffer(
            device,
            bytes_of_len::<u32>(entries as usize),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_SRC,
            "mesh indices",
        );
        let bind_group = bind_group(
            device,
            &self.inner.tessellation_layout,
            Kernel::Tessellate {
                layout: MeshLayout::Uniform,
                stage: MeshStage::Vertices,
            },
            &[
                ("info", &info_buffer),
                ("patches", &header_buffer),
                ("net", &net_buffer),
                ("vertices", &vertex_buffer),
                ("indices", &index_buffer),
            ],
        );
        encode_dispatch(encoder, &pipelines[0], &bind_group, (x, y_vertices));
        encode_dispatch(encoder, &pipelines[1], &bind_group, (x, y_cells));
        Ok(MeshChunk {
            first_patch,
            patch_count: patches.len(),
            first_vertex,
            vertex_count: vertices as usize,
            index_count: entries as usize,
            vertices: vertex_buffer,
            indices: index_buffer,
            bind_group,
            grids: [(x, y_vertices), (x, y_cells)],
        })
    }
}
