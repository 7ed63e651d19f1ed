//! Headless rendering to RGBA images and PNG files, drawn straight from
//! the device buffers that the evaluation and tessellation kernels wrote.
//!
//! ```no_run
//! use gputess::gpu::Engine;
//! use gputess::render::{default_scene, RenderOptions, Renderer};
//!
//! let engine = Engine::new()?;
//! let renderer = Renderer::new(&engine)?;
//! let frame = renderer.render(&default_scene(), &RenderOptions::new(800, 600))?;
//! frame.image.save_png(std::path::Path::new("teapot.png"))?;
//! # Ok::<(), gputess::Error>(())
//! ```
//!
//! What happens, per scene:
//! 1. [`Renderer::prepare`]: curves go to the GPU as one batch and are
//!    evaluated there ([`Engine::evaluate_on_device`]); surfaces are
//!    tessellated there ([`Engine::tessellate_adaptive_on_device`] or the
//!    uniform grid). Control polygons, nets, polylines, discs, fills and
//!    the plot's grid are uploaded as small host-built arrays.
//! 2. [`Renderer::draw`]: one render pass per tile (4x MSAA, depth) draws
//!    the meshes from the tessellator's vertex and index buffers and every
//!    stroke from the evaluator's point buffers, bound as storage buffers
//!    that the stroke shader turns into anti-aliased capsules. The only
//!    device-to-host copy is the image's (see [`Engine::readbacks`]).
//!
//! Images larger than the device's texture limit (or than
//! [`RenderOptions::max_tile`]) are drawn tile by tile with one camera and
//! stitched; strokes are measured in whole-image pixels, so tiles join
//! without seams.

pub mod camera;
pub mod gallery;
pub mod implicit;
mod plot;
pub mod scene;

use std::path::Path;
use std::time::{Duration, Instant};

use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec3, DVec4};

pub use camera::{Bounds, Camera, PlotView, Projection};
pub use scene::{
    parse_scene, read_scene, Cap, Color, Join, LineStyle, Scene, SceneCurve, SceneFill,
    ScenePoints, ScenePolyline, SceneSurface, Tessellation, View,
};

use crate::error::{Error, PatchError};
use crate::gpu::{DeviceEvaluation, DeviceMesh, Engine};
use crate::{CurveBatch, EvalOptions, Sampling};

/// The largest image side, in pixels: 16384 x 16384 RGBA is 1 GiB.
/// Sides over the device's texture limit are drawn in tiles.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Multisampling: 4 samples a pixel, the count every WebGPU device (and
/// lavapipe, and llvmpipe GL) supports for RGBA8 targets.
pub const SAMPLE_COUNT: u32 = 4;

/// The most samples an automatically sampled curve gets.
pub const MAX_AUTO_SAMPLES: u32 = 1 << 16;

/// The largest distance in pixels between a curve and the chords drawn
/// for it when the sample count is automatic.
pub const CURVE_PIXEL_TOLERANCE: f64 = 0.25;

/// The largest mesh a scene may tessellate, in bytes of device memory.
pub const MAX_SCENE_MESH_BYTES: u64 = 1 << 30;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Tiles are at most this many pixels on a side (memory per tile: about
/// 4096 x 4096 x 4 samples x 8 bytes).
const DEFAULT_TILE: u32 = 4096;

/// Tiles are at least this many pixels on a side (smaller ones multiply
/// the passes for nothing): [`RenderOptions::max_tile`] is raised to it.
pub const MIN_TILE: u32 = 128;

/// Depth pulled towards the viewer for lines drawn on surfaces (in the
/// 0..1 depth range): enough that a wireframe wins over its own
/// triangles, too little to show lines through a surface in front.
const LINE_DEPTH_BIAS: f32 = 2e-4;

/// What an image looks like and how it is cut into tiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// Width in pixels, 1 to [`MAX_IMAGE_SIDE`].
    pub width: u32,
    /// Height in pixels, 1 to [`MAX_IMAGE_SIDE`].
    pub height: u32,
    /// The largest tile side, at least [`MIN_TILE`]; `None` is the
    /// device's texture limit or 4096, whichever is smaller.
    pub max_tile: Option<u32>,
}

impl RenderOptions {
    /// A `width` x `height` image in as few tiles as the device allows.
    #[must_use]
    pub const fn new(width: u32, height: u32) -> RenderOptions {
        RenderOptions {
            width,
            height,
            max_tile: None,
        }
    }

    /// The same, drawn in tiles of at most `side` pixels a side.
    #[must_use]
    pub const fn with_max_tile(mut self, side: u32) -> RenderOptions {
        self.max_tile = Some(side);
        self
    }

    fn check(&self) -> Result<(), Error> {
        let ok = |side: u32| (1..=MAX_IMAGE_SIDE).contains(&side);
        if ok(self.width) && ok(self.height) {
            Ok(())
        } else {
            Err(Error::ImageSize {
                width: self.width,
                height: self.height,
                max: MAX_IMAGE_SIDE,
            })
        }
    }

    fn aspect(&self) -> f64 {
        f64::from(self.width) / f64::from(self.height)
    }
}

/// An RGBA8 image, rows top to bottom, straight alpha.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `4 * width * height` bytes.
    pub pixels: Vec<u8>,
}

impl Image {
    /// The pixel at column `x`, row `y`.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let at = 4 * (y as usize * self.width as usize + x as usize);
        [
            self.pixels[at],
            self.pixels[at + 1],
            self.pixels[at + 2],
            self.pixels[at + 3],
        ]
    }

    /// The image as a PNG file's bytes.
    ///
    /// # Errors
    /// [`Error::Format`] if the encoder fails.
    pub fn to_png(&self) -> Result<Vec<u8>, Error> {
        let mut bytes = Vec::new();
        let encoder = image::codecs::png::PngEncoder::new(&mut bytes);
        image::ImageEncoder::write_image(
            encoder,
            &self.pixels,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| Error::Format {
            format: "PNG",
            reason: e.to_string(),
        })?;
        Ok(bytes)
    }

    /// Writes the image as a PNG file (`-`: standard output), replacing
    /// the file only once the whole image is written.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path; [`Error::Format`] if encoding fails.
    pub fn save_png(&self, path: &Path) -> Result<(), Error> {
        let bytes = self.to_png()?;
        crate::io::write_outputs(&mut [(path, &mut |w: &mut dyn std::io::Write| {
            w.write_all(&bytes)
        })])
    }

    /// Straight-alpha RGBA `color` over the whole image.
    #[must_use]
    pub fn filled(width: u32, height: u32, color: [u8; 4]) -> Image {
        Image {
            width,
            height,
            pixels: color.repeat(width as usize * height as usize),
        }
    }
}

/// Where the time of one frame went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameTimings {
    /// Uploading, evaluating the curves and tessellating the surfaces
    /// ([`Renderer::prepare`]).
    pub prepare: Duration,
    /// Encoding and running the render passes.
    pub render: Duration,
    /// Copying the image to the host.
    pub readback: Duration,
}

/// A rendered frame and its timings.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The picture.
    pub image: Image,
    /// Where the time went.
    pub timings: FrameTimings,
    /// Tiles drawn.
    pub tiles: usize,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    tile: [f32; 4],
    image: [f32; 4],
    eye: [f32; 4],
    key_light: [f32; 4],
    fill_light: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct SurfaceUniform {
    color: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct StrokeUniform {
    color: [f32; 4],
    width: f32,
    first: u32,
    stride: u32,
    dimension: u32,
    mode: u32,
    pieces: u32,
    butt_caps: u32,
    depth_bias: f32,
    miter_joins: u32,
    closed: u32,
    step: u32,
    last: u32,
}

// Stroke modes of `shaders/render_stroke.wgsl`.
const MODE_POLYLINE: u32 = 0;
const MODE_DISCS: u32 = 1;
const MODE_SEGMENTS: u32 = 2;
const MODE_TRIANGLE_EDGES: u32 = 3;

/// The WGSL of the render pipelines, as the device compiles it: the
/// shared frame definitions followed by the pipeline's own file.
#[must_use]
pub fn shader_sources() -> [(&'static str, String); 2] {
    let common = include_str!("../../shaders/render_common.wgsl");
    [
        (
            "render_mesh.wgsl",
            format!(
                "{common}\n{}",
                include_str!("../../shaders/render_mesh.wgsl")
            ),
        ),
        (
            "render_stroke.wgsl",
            format!(
                "{common}\n{}",
                include_str!("../../shaders/render_stroke.wgsl")
            ),
        ),
    ]
}

/// The render pipelines on an [`Engine`]'s device. Cheap to clone.
#[derive(Debug, Clone)]
pub struct Renderer {
    engine: Engine,
    pipelines: std::sync::Arc<Pipelines>,
}

#[derive(Debug)]
struct Pipelines {
    frame_layout: wgpu::BindGroupLayout,
    surface_layout: wgpu::BindGroupLayout,
    stroke_layout: wgpu::BindGroupLayout,
    mesh: wgpu::RenderPipeline,
    fill: wgpu::RenderPipeline,
    stroke: wgpu::RenderPipeline,
    /// Bound as `indices` by strokes that read none.
    no_indices: wgpu::Buffer,
    uniform_alignment: u64,
}

fn uniform_entry(binding: u32, dynamic: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

fn vertex_storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Premultiplied-alpha "over".
const PREMULTIPLIED_OVER: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
};

impl Renderer {
    /// Builds the render pipelines on `engine`'s device.
    ///
    /// # Errors
    /// [`Error::Device`] if the device refuses a pipeline (e.g. it cannot
    /// read storage buffers in vertex shaders).
    pub fn new(engine: &Engine) -> Result<Renderer, Error> {
        let _exclusive = engine.exclusive();
        let device = engine.device();
        let pipelines = engine.scoped("building the render pipelines", || {
            Ok(build_pipelines(device))
        })?;
        Ok(Renderer {
            engine: engine.clone(),
            pipelines: std::sync::Arc::new(pipelines),
        })
    }

    /// The engine the renderer draws with.
    #[must_use]
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// [`Renderer::prepare`] then [`Renderer::draw`].
    ///
    /// # Errors
    /// As those two.
    pub fn render(&self, scene: &Scene, options: &RenderOptions) -> Result<Frame, Error> {
        let start = Instant::now();
        let prepared = self.prepare(scene, options)?;
        let prepare = start.elapsed();
        let mut frame = self.draw(&prepared)?;
        frame.timings.prepare = prepare;
        Ok(frame)
    }

    /// Validates `scene`, evaluates its curves and tessellates its surfaces
    /// on the device for an image of `options`' size, and uploads the rest.
    /// Nothing is read back.
    ///
    /// # Errors
    /// [`Error::ImageSize`]; [`Error::InvalidScene`] naming the item;
    /// the evaluator's and tessellator's errors, with the scene item named;
    /// [`Error::Device`].
    pub fn prepare(&self, scene: &Scene, options: &RenderOptions) -> Result<PreparedScene, Error> {
        options.check()?;
        scene.validate()?;
        let bounds = scene.bounds();
        let (view, local) = resolve_view(scene, &bounds, options)?;
        local.check(scene)?;
        let mut geometry = Geometry::new(local);
        let mut draws = Vec::new();

        // The plot's grid and axes lie under everything else.
        if let ResolvedView::Plot { plot, grid, axes } = view {
            for (points, style) in plot::decorations(&plot, options, grid, axes) {
                draws.push(geometry.segments(&points, style));
            }
        }
        for fill in &scene.fills {
            geometry.fill(fill);
        }

        // Meshes.
        let mut meshes = Vec::new();
        for (i, surface) in scene.surfaces.iter().enumerate() {
            let mesh = self
                .tessellate(surface, &view, &local, options)
                .map_err(|e| in_item(e, &format!("surfaces[{i}]")))?;
            meshes.push((mesh, surface.color));
        }

        // Curves, as one batch.
        let evaluation = self.evaluate(scene, &view, &local, options)?;
        let mut curve_draws = Vec::new();
        if let Some(evaluation) = &evaluation {
            let to_pixels = view.pixel_map(&local, options);
            let steps: Vec<u32> = scene
                .curves
                .iter()
                .zip(evaluation.spans())
                .map(|(curve, span)| draw_step(curve, span.samples, &to_pixels))
                .collect();
            curve_draws = curve_strokes(evaluation, scene, &steps, &mut geometry);
        }

        // Lines on surfaces: wireframes, then control nets.
        for (s, surface) in scene.surfaces.iter().enumerate() {
            if let Some(style) = surface.wireframe {
                for chunk in 0..meshes[s].0.chunks().len() {
                    draws.push(Draw::Wireframe {
                        mesh: s,
                        chunk,
                        style,
                    });
                }
            }
            if let Some(style) = surface.control_net {
                let mut segments = Vec::new();
                for patch in &surface.patches {
                    control_net_segments(patch, &mut segments);
                }
                draws.push(geometry.segments(&segments, style));
            }
        }
        for line in &scene.polylines {
            let outline = Outline {
                closed: line.closed,
                ..Outline::open(line.cap, line.join)
            };
            draws.push(geometry.polyline(&line.points, line.style, outline));
        }
        draws.extend(curve_draws);
        for points in &scene.points {
            draws.push(geometry.discs(&points.points, points.style));
        }

        self.upload(
            scene, view, local, options, meshes, evaluation, geometry, draws,
        )
    }

    fn tessellate(
        &self,
        surface: &SceneSurface,
        view: &ResolvedView,
        local: &LocalFrame,
        options: &RenderOptions,
    ) -> Result<DeviceMesh, Error> {
        let patches = surface
            .patches
            .iter()
            .enumerate()
            .map(|(k, p)| {
                local
                    .patch(p)
                    .map_err(|problem| Error::InvalidPatch { patch: k, problem })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let tolerance = match surface.tessellation {
            Tessellation::Uniform(grid) => {
                return self
                    .engine
                    .tessellate_on_device(&patches, grid, MAX_SCENE_MESH_BYTES)
            }
            Tessellation::Tolerance(t) => t * local.scale.x,
            Tessellation::Pixels(px) => {
                // At least f32's resolution of the scene (about 2^-20 of its
                // unit size), however close the eye.
                (px * view.local_per_pixel(local, options)).max(1e-5)
            }
        };
        let mut tolerance = tolerance;
        // A pixel tolerance finer than f32 can hold (a huge image of a
        // model far from the origin) is widened to what f32 holds.
        for _ in 0..64 {
            match self.engine.adaptive_rates(&patches, tolerance) {
                Ok(rates) => {
                    return self.engine.tessellate_adaptive_on_device(
                        &patches,
                        &rates,
                        MAX_SCENE_MESH_BYTES,
                    )
                }
                Err(Error::InvalidPatch {
                    problem: PatchError::ToleranceBelowGpuPrecision { .. },
                    ..
                }) if matches!(surface.tessellation, Tessellation::Pixels(_)) => {
                    tolerance *= 2.0;
                }
                Err(Error::InvalidPatch {
                    patch,
                    problem:
                        PatchError::ToleranceBelowGpuPrecision {
                            tolerance,
                            precision,
                        },
                }) => {
                    // In the scene's units, not the local frame's.
                    return Err(Error::InvalidPatch {
                        patch,
                        problem: PatchError::ToleranceBelowGpuPrecision {
                            tolerance: tolerance / local.scale.x,
                            precision: precision / local.scale.x,
                        },
                    });
                }
                Err(e) => return Err(e),
            }
        }
        Err(Error::InvalidScene {
            item: "surfaces".into(),
            reason: "no tolerance that f32 holds".into(),
        })
    }

    fn evaluate(
        &self,
        scene: &Scene,
        view: &ResolvedView,
        local: &LocalFrame,
        options: &RenderOptions,
    ) -> Result<Option<DeviceEvaluation>, Error> {
        if scene.curves.is_empty() {
            return Ok(None);
        }
        let to_pixels = view.pixel_map(local, options);
        let mut batch = CurveBatch::new();
        for (i, curve) in scene.curves.iter().enumerate() {
            let samples = curve
                .samples
                .unwrap_or_else(|| auto_samples(curve, &to_pixels));
            // Affine invariance: the curve of the moved control points is
            // the moved curve.
            let points: Vec<[f64; 3]> = curve
                .points
                .iter()
                .map(|&p| local.point(p).to_array())
                .collect();
            batch
                .push_points(
                    &points,
                    curve.weights.as_deref(),
                    Sampling::Uniform(samples),
                )
                .map_err(|e| in_item(e, &format!("curves[{i}]")))?;
        }
        let evaluation = self
            .engine
            .evaluate_on_device(&batch, &EvalOptions::new())
            .map_err(|e| match e {
                Error::InvalidCurve { curve, problem } => Error::InvalidScene {
                    item: format!("curves[{curve}]"),
                    reason: without_cpu_advice(problem.to_string()),
                },
                other => other,
            })?;
        Ok(Some(evaluation))
    }

    #[allow(clippy::too_many_arguments)]
    fn upload(
        &self,
        scene: &Scene,
        view: ResolvedView,
        local: LocalFrame,
        options: &RenderOptions,
        meshes: Vec<(DeviceMesh, Color)>,
        evaluation: Option<DeviceEvaluation>,
        geometry: Geometry,
        draws: Vec<Draw>,
    ) -> Result<PreparedScene, Error> {
        let engine = &self.engine;
        let _exclusive = engine.exclusive();
        let device = engine.device();
        let p = &self.pipelines;
        engine.scoped("uploading a scene", || {
            let create = |label: &str, contents: &[u8], usage| {
                wgpu::util::DeviceExt::create_buffer_init(
                    device,
                    &wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents,
                        usage,
                    },
                )
            };
            let padded = |bytes: &[u8]| {
                let mut v = bytes.to_vec();
                v.resize(v.len().max(16).next_multiple_of(4), 0);
                v
            };
            let line_points = create(
                "scene lines",
                &padded(bytemuck::cast_slice(&geometry.points)),
                wgpu::BufferUsages::STORAGE,
            );
            let fill_vertices = create(
                "scene fills",
                &padded(bytemuck::cast_slice(&geometry.fill_vertices)),
                wgpu::BufferUsages::VERTEX,
            );
            let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("frame"),
                size: std::mem::size_of::<FrameUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("frame"),
                layout: &p.frame_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buffer.as_entire_binding(),
                }],
            });
            // One uniform slot per draw, at the device's offset alignment.
            let slot = p.uniform_alignment;
            let mut uniforms: Vec<u8> = Vec::new();
            let mut push_uniform = |bytes: &[u8]| {
                let offset = uniforms.len() as u64;
                uniforms.extend_from_slice(bytes);
                uniforms.resize((offset + slot) as usize, 0);
                offset as u32
            };
            let mesh_uniforms: Vec<u32> = meshes
                .iter()
                .map(|(_, color)| {
                    push_uniform(bytemuck::bytes_of(&SurfaceUniform { color: color.0 }))
                })
                .collect();
            let fill_uniforms: Vec<u32> = geometry
                .fills
                .iter()
                .map(|f| push_uniform(bytemuck::bytes_of(&SurfaceUniform { color: f.color.0 })))
                .collect();
            let mut strokes = Vec::new();
            for draw in &draws {
                let (source, uniform) = match *draw {
                    Draw::Host {
                        first,
                        pieces,
                        mode,
                        style,
                        outline,
                    } => (
                        StrokeSource::Host,
                        stroke_uniform(
                            style,
                            first,
                            3,
                            dimension_of(&view),
                            mode,
                            pieces,
                            outline,
                            0.0,
                        ),
                    ),
                    Draw::Curve {
                        chunk,
                        first,
                        pieces,
                        style,
                        outline,
                    } => (
                        StrokeSource::Curve(chunk),
                        stroke_uniform(
                            style,
                            first,
                            3,
                            dimension_of(&view),
                            MODE_POLYLINE,
                            pieces,
                            outline,
                            LINE_DEPTH_BIAS,
                        ),
                    ),
                    Draw::Wireframe { mesh, chunk, style } => {
                        let c = &meshes[mesh].0.chunks()[chunk];
                        (
                            StrokeSource::Mesh(mesh, chunk),
                            stroke_uniform(
                                style,
                                0,
                                crate::gpu::VERTEX_FLOATS,
                                3,
                                MODE_TRIANGLE_EDGES,
                                c.index_count as u32,
                                Outline::ROUND,
                                LINE_DEPTH_BIAS,
                            ),
                        )
                    }
                };
                let mut uniform = uniform;
                if matches!(source, StrokeSource::Host)
                    && matches!(view, ResolvedView::Orbit { .. })
                {
                    uniform.depth_bias = LINE_DEPTH_BIAS;
                }
                strokes.push((
                    source,
                    push_uniform(bytemuck::bytes_of(&uniform)),
                    uniform.pieces,
                ));
            }
            // Bindings need one whole slot even when nothing is drawn.
            uniforms.resize(uniforms.len().max(slot as usize), 0);
            let uniform_buffer = create("draw uniforms", &uniforms, wgpu::BufferUsages::UNIFORM);

            let surface_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("surfaces"),
                layout: &p.surface_layout,
                entries: &[uniform_slot(
                    &uniform_buffer,
                    std::mem::size_of::<SurfaceUniform>(),
                )],
            });
            let stroke_group = |points: &wgpu::Buffer, indices: &wgpu::Buffer| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("strokes"),
                    layout: &p.stroke_layout,
                    entries: &[
                        uniform_slot(&uniform_buffer, std::mem::size_of::<StrokeUniform>()),
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: points.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: indices.as_entire_binding(),
                        },
                    ],
                })
            };
            let host_group = stroke_group(&line_points, &p.no_indices);
            let curve_groups: Vec<wgpu::BindGroup> = evaluation
                .iter()
                .flat_map(|e| e.chunks().iter())
                .map(|c| stroke_group(&c.positions, &p.no_indices))
                .chain(
                    geometry
                        .bridges
                        .iter()
                        .map(|_| stroke_group(&line_points, &p.no_indices)),
                )
                .collect();
            let mesh_groups: Vec<Vec<wgpu::BindGroup>> = meshes
                .iter()
                .map(|(m, _)| {
                    m.chunks()
                        .iter()
                        .map(|c| stroke_group(&c.vertices, &c.indices))
                        .collect()
                })
                .collect();
            // Curves split across two chunks: their joining segment is
            // copied, on the device, into the host lines' buffer.
            if !geometry.bridges.is_empty() {
                if let Some(evaluation) = &evaluation {
                    let mut encoder = device.create_command_encoder(&Default::default());
                    for bridge in &geometry.bridges {
                        let chunks = evaluation.chunks();
                        encoder.copy_buffer_to_buffer(
                            &chunks[bridge.from_chunk].positions,
                            bridge.from_scalar as u64 * 4,
                            &line_points,
                            bridge.into_scalar as u64 * 4,
                            12,
                        );
                        encoder.copy_buffer_to_buffer(
                            &chunks[bridge.from_chunk + 1].positions,
                            0,
                            &line_points,
                            bridge.into_scalar as u64 * 4 + 12,
                            12,
                        );
                    }
                    engine.queue().submit([encoder.finish()]);
                }
            }
            Ok(PreparedScene {
                background: scene.background,
                view,
                local,
                options: *options,
                meshes,
                _evaluation: evaluation,
                fill_vertices,
                fills: geometry.fills,
                frame_buffer,
                frame_group,
                _uniform_buffer: uniform_buffer,
                surface_group,
                mesh_uniforms,
                fill_uniforms,
                host_group,
                curve_groups,
                mesh_groups,
                strokes,
                _line_points: line_points,
            })
        })
    }

    /// Draws a prepared scene: one render pass and one image copy per
    /// tile.
    ///
    /// # Errors
    /// [`Error::Device`] (or out of memory) if the device fails.
    pub fn draw(&self, scene: &PreparedScene) -> Result<Frame, Error> {
        let engine = &self.engine;
        let options = scene.options;
        let device_side = engine.device().limits().max_texture_dimension_2d.max(1);
        let tile_side = options
            .max_tile
            .unwrap_or(DEFAULT_TILE)
            .clamp(MIN_TILE.min(device_side), device_side);
        let tile_w = options.width.min(tile_side);
        let tile_h = options.height.min(tile_side);
        let mut image = Image {
            width: options.width,
            height: options.height,
            pixels: Vec::new(),
        };
        let total = 4 * options.width as usize * options.height as usize;
        image
            .pixels
            .try_reserve_exact(total)
            .map_err(|_| Error::TooLarge(format!("an image of {total} bytes")))?;
        image.pixels.resize(total, 0);
        let mut timings = FrameTimings::default();
        let _exclusive = engine.exclusive();
        let targets = engine.scoped("creating render targets", || {
            Ok(Targets::new(engine.device(), tile_w, tile_h))
        })?;
        let mut tiles = 0;
        for y0 in (0..options.height).step_by(tile_h as usize) {
            for x0 in (0..options.width).step_by(tile_w as usize) {
                let w = tile_w.min(options.width - x0);
                let h = tile_h.min(options.height - y0);
                let start = Instant::now();
                engine.scoped("rendering", || {
                    self.encode_tile(scene, &targets, [x0, y0, w, h]);
                    engine.wait()
                })?;
                timings.render += start.elapsed();
                let start = Instant::now();
                let rows = engine.scoped("reading the image back", || {
                    engine.read_texture_rgba8(&targets.resolved, w, h)
                })?;
                let width = options.width as usize;
                for (r, row) in rows.chunks_exact(4 * w as usize).enumerate() {
                    let at = 4 * ((y0 as usize + r) * width + x0 as usize);
                    image.pixels[at..at + row.len()].copy_from_slice(row);
                }
                timings.readback += start.elapsed();
                tiles += 1;
            }
        }
        unpremultiply(&mut image.pixels);
        Ok(Frame {
            image,
            timings,
            tiles,
        })
    }

    fn encode_tile(&self, scene: &PreparedScene, targets: &Targets, [x0, y0, w, h]: [u32; 4]) {
        let engine = &self.engine;
        let p = &self.pipelines;
        let options = scene.options;
        let (width, height) = (f64::from(options.width), f64::from(options.height));
        let (fw, fh) = (f64::from(w), f64::from(h));
        let tile = [
            (width / fw) as f32,
            (height / fh) as f32,
            ((width - 2.0 * f64::from(x0)) / fw - 1.0) as f32,
            (1.0 - height / fh + 2.0 * f64::from(y0) / fh) as f32,
        ];
        let (eye, key_light, fill_light) = scene.view.lighting();
        let uniform = FrameUniform {
            view_proj: camera::to_f32_columns(&scene.view.view_proj_local(&scene.local, &options)),
            tile,
            image: [
                options.width as f32,
                options.height as f32,
                x0 as f32,
                y0 as f32,
            ],
            eye,
            key_light,
            fill_light,
        };
        engine
            .queue()
            .write_buffer(&scene.frame_buffer, 0, bytemuck::bytes_of(&uniform));
        let mut encoder = engine.device().create_command_encoder(&Default::default());
        {
            // The background is premultiplied like everything drawn over it.
            let [r, g, b, a] = scene.background.0.map(f64::from);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &targets.multisampled_view,
                    depth_slice: None,
                    resolve_target: Some(&targets.resolved_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: r * a,
                            g: g * a,
                            b: b * a,
                            a,
                        }),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_viewport(0.0, 0.0, w as f32, h as f32, 0.0, 1.0);
            pass.set_scissor_rect(0, 0, w, h);
            pass.set_bind_group(0, &scene.frame_group, &[]);
            pass.set_pipeline(&p.mesh);
            for ((mesh, _), &offset) in scene.meshes.iter().zip(&scene.mesh_uniforms) {
                pass.set_bind_group(1, &scene.surface_group, &[offset]);
                for chunk in mesh.chunks() {
                    pass.set_vertex_buffer(0, chunk.vertices.slice(..));
                    pass.set_index_buffer(chunk.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..chunk.index_count as u32, 0, 0..1);
                }
            }
            if !scene.fills.is_empty() {
                pass.set_pipeline(&p.fill);
                pass.set_vertex_buffer(0, scene.fill_vertices.slice(..));
                for (fill, &offset) in scene.fills.iter().zip(&scene.fill_uniforms) {
                    pass.set_bind_group(1, &scene.surface_group, &[offset]);
                    pass.draw(fill.first..fill.first + fill.count, 0..1);
                }
            }
            pass.set_pipeline(&p.stroke);
            for (source, offset, pieces) in &scene.strokes {
                if *pieces == 0 {
                    continue;
                }
                let group = match *source {
                    StrokeSource::Host => &scene.host_group,
                    StrokeSource::Curve(k) => &scene.curve_groups[k],
                    StrokeSource::Mesh(m, c) => &scene.mesh_groups[m][c],
                };
                pass.set_bind_group(1, group, &[*offset]);
                pass.draw(0..6, 0..*pieces);
            }
        }
        engine.queue().submit([encoder.finish()]);
    }
}

/// Converts premultiplied RGBA8 (what blending leaves) to straight alpha.
fn unpremultiply(pixels: &mut [u8]) {
    for px in pixels.chunks_exact_mut(4) {
        let a = px[3];
        if a != 0 && a != 255 {
            for c in &mut px[..3] {
                *c = ((u32::from(*c) * 255 + u32::from(a) / 2) / u32::from(a)).min(255) as u8;
            }
        }
    }
}

/// Binding 0 of a draw group: `size` bytes of the draw uniforms, at the
/// dynamic offset given when drawing.
fn uniform_slot(buffer: &wgpu::Buffer, size: usize) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer,
            offset: 0,
            size: std::num::NonZeroU64::new(size as u64),
        }),
    }
}

fn dimension_of(view: &ResolvedView) -> u32 {
    match view {
        ResolvedView::Plot { .. } => 2,
        ResolvedView::Orbit { .. } => 3,
    }
}

#[allow(clippy::too_many_arguments)]
fn stroke_uniform(
    style: LineStyle,
    first: u32,
    stride: u64,
    dimension: u32,
    mode: u32,
    pieces: u32,
    outline: Outline,
    depth_bias: f32,
) -> StrokeUniform {
    StrokeUniform {
        color: style.color.0,
        width: style.width,
        first,
        stride: stride as u32,
        dimension,
        mode,
        pieces,
        butt_caps: u32::from(outline.start_cap == Cap::Butt)
            | (u32::from(outline.end_cap == Cap::Butt) << 1),
        depth_bias,
        miter_joins: u32::from(outline.join == Join::Miter),
        closed: u32::from(outline.closed),
        step: outline.step,
        last: outline.last,
    }
}

/// How a polyline's pieces end and join.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Outline {
    start_cap: Cap,
    end_cap: Cap,
    join: Join,
    /// The last point joins the first.
    closed: bool,
    /// An open polyline goes through every `step`-th point...
    step: u32,
    /// ... and its last point, this one.
    last: u32,
}

impl Outline {
    /// Round everywhere: discs, segment lists, wireframes.
    const ROUND: Outline = Outline {
        start_cap: Cap::Round,
        end_cap: Cap::Round,
        join: Join::Round,
        closed: false,
        step: 1,
        last: 0,
    };

    /// An open polyline through every point (`last` is set when the points
    /// are known).
    fn open(cap: Cap, join: Join) -> Outline {
        Outline {
            start_cap: cap,
            end_cap: cap,
            join,
            closed: false,
            step: 1,
            last: 0,
        }
    }
}

/// The evaluator's and tessellator's errors with the scene item named,
/// less their advice to use the CPU backend, which rendering does not
/// have.
fn in_item(e: Error, item: &str) -> Error {
    match e {
        Error::InvalidCurve { problem, .. } => Error::InvalidScene {
            item: item.to_string(),
            reason: without_cpu_advice(problem.to_string()),
        },
        Error::InvalidPatch { patch, problem } => Error::InvalidScene {
            item: item.to_string(),
            reason: without_cpu_advice(format!("patch {patch}: {problem}")),
        },
        Error::TooLarge(reason) => Error::InvalidScene {
            item: item.to_string(),
            reason: format!("too large: {reason}"),
        },
        Error::MeshIndexOverflow { .. } => Error::InvalidScene {
            item: item.to_string(),
            reason: e.to_string(),
        },
        Error::MeshTooLarge { patch, bytes, cap } => Error::InvalidScene {
            item: item.to_string(),
            reason: format!(
                "the mesh reaches {bytes} bytes at patch {patch}, over the cap of {cap} bytes"
            ),
        },
        other => other,
    }
}

fn without_cpu_advice(reason: String) -> String {
    reason
        .replace(
            "; use the CPU backend or a larger tolerance",
            "; use a larger tolerance",
        )
        .replace(
            "; use a coarser grid or the CPU backend",
            "; use a coarser grid",
        )
        .replace("; use the CPU backend", "")
        .replace(" (the CPU backend takes up to 2^960)", "")
}

/// Samples for a curve's chords to stay within [`CURVE_PIXEL_TOLERANCE`]
/// of it on screen: Wang's bound N >= sqrt(n (n - 1) max |Δ²P| / (8 tol))
/// on the control points in pixels (exact for affine views; for rational
/// curves the second differences are scaled by the weight ratio, a
/// heuristic until the rational bound lands).
fn auto_samples(curve: &SceneCurve, to_pixels: &dyn Fn(DVec3) -> Option<glam::DVec2>) -> u32 {
    let n = curve.points.len().saturating_sub(1);
    if n < 2 {
        return 2;
    }
    let projected: Option<Vec<glam::DVec2>> = curve.points.iter().map(|&p| to_pixels(p)).collect();
    let Some(projected) = projected else {
        // Control points behind the eye: no screen-space bound; sample densely.
        return 1024;
    };
    let second = projected
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).length())
        .fold(0.0f64, f64::max);
    let ratio = curve.weights.as_ref().map_or(1.0, |w| {
        let (lo, hi) = w.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
        hi / lo
    });
    let nf = n as f64;
    let segments = (nf * (nf - 1.0) * second * ratio / (8.0 * CURVE_PIXEL_TOLERANCE))
        .sqrt()
        .ceil();
    (segments.min(f64::from(MAX_AUTO_SAMPLES - 1)) as u32).max(1) + 1
}

/// Every how many samples a curve's polyline is drawn through: all of
/// them, unless there are more than the picture needs (Wang's count for a
/// quarter pixel, or one piece every 2 pixels of the control polygon,
/// whichever is more). Pieces much shorter than a pixel gain nothing, and
/// their miter cuts, computed from sub-pixel differences, stop partitioning
/// the stroke.
fn draw_step(
    curve: &SceneCurve,
    samples: usize,
    to_pixels: &dyn Fn(DVec3) -> Option<glam::DVec2>,
) -> u32 {
    let projected: Option<Vec<glam::DVec2>> = curve.points.iter().map(|&p| to_pixels(p)).collect();
    let Some(projected) = projected else {
        return 1;
    };
    let polygon: f64 = projected.windows(2).map(|w| (w[1] - w[0]).length()).sum();
    let wang = u64::from(auto_samples(curve, to_pixels)).saturating_sub(1);
    let needed = (wang as f64).max((polygon / 2.0).ceil()).max(1.0);
    let step = (samples.saturating_sub(1) as f64 / needed).floor();
    step.clamp(1.0, f64::from(u32::MAX)) as u32
}

/// Segments along the rows and columns of a patch's control net.
fn control_net_segments(patch: &crate::surface::BezierPatch, out: &mut Vec<DVec3>) {
    let (n, m) = patch.degrees();
    for j in 0..=m {
        for i in 0..n {
            out.push(DVec3::from(patch.point(i, j)));
            out.push(DVec3::from(patch.point(i + 1, j)));
        }
    }
    for i in 0..=n {
        for j in 0..m {
            out.push(DVec3::from(patch.point(i, j)));
            out.push(DVec3::from(patch.point(i, j + 1)));
        }
    }
}

/// The strokes of the evaluated curves (and their control polygons and
/// points, drawn over them), in scene order.
fn curve_strokes(
    evaluation: &DeviceEvaluation,
    scene: &Scene,
    steps: &[u32],
    geometry: &mut Geometry,
) -> Vec<Draw> {
    let chunks = evaluation.chunks();
    let mut draws = Vec::new();
    let chunk_groups = chunks.len();
    for ((curve, span), &step) in scene.curves.iter().zip(evaluation.spans()).zip(steps) {
        let range = span.range();
        // The pieces of this curve in each chunk it touches; where a chunk
        // boundary cuts it, the pieces end round over the bridge between
        // them.
        let mut previous: Option<(usize, usize)> = None;
        for (k, chunk) in chunks.iter().enumerate() {
            let lo = range.start.max(chunk.first_scalar);
            let hi = range.end.min(chunk.first_scalar + chunk.scalar_count);
            if lo >= hi {
                continue;
            }
            let points = (hi - lo) / 3;
            let outline = Outline {
                start_cap: if lo == range.start {
                    curve.cap
                } else {
                    Cap::Round
                },
                end_cap: if hi == range.end {
                    curve.cap
                } else {
                    Cap::Round
                },
                join: curve.join,
                closed: false,
                step,
                last: points.saturating_sub(1) as u32,
            };
            draws.push(Draw::Curve {
                chunk: k,
                first: (lo - chunk.first_scalar) as u32,
                pieces: points.saturating_sub(1).div_ceil(step as usize) as u32,
                style: curve.style,
                outline,
            });
            if let Some((prev_chunk, prev_last)) = previous {
                let into = geometry.points.len();
                geometry.points.extend_from_slice(&[0.0; 6]);
                geometry.bridges.push(Bridge {
                    from_chunk: prev_chunk,
                    from_scalar: prev_last,
                    into_scalar: into,
                });
                draws.push(Draw::Curve {
                    chunk: chunk_groups + geometry.bridges.len() - 1,
                    first: into as u32,
                    pieces: 1,
                    style: curve.style,
                    outline: Outline::ROUND,
                });
            }
            previous = Some((k, hi - chunk.first_scalar - 3));
        }
        if let Some(style) = curve.control_polygon {
            draws.push(geometry.polyline(
                &curve.points,
                style,
                Outline::open(Cap::Round, Join::Miter),
            ));
        }
        if let Some(style) = curve.control_points {
            draws.push(geometry.discs(&curve.points, style));
        }
    }
    draws
}

/// A curve's two samples on either side of a chunk boundary, copied on the
/// device into the host lines' buffer.
struct Bridge {
    from_chunk: usize,
    /// The last point of the curve in `from_chunk`, in its scalars.
    from_scalar: usize,
    /// Where the two points go in the host lines' buffer.
    into_scalar: usize,
}

struct FillRange {
    first: u32,
    count: u32,
    color: Color,
}

/// Host-built strokes and fills of one scene, in the local frame.
struct Geometry {
    local: LocalFrame,
    /// x, y, z per point.
    points: Vec<f32>,
    /// 8 floats per vertex, like the tessellator's.
    fill_vertices: Vec<f32>,
    fills: Vec<FillRange>,
    bridges: Vec<Bridge>,
}

impl Geometry {
    fn new(local: LocalFrame) -> Geometry {
        Geometry {
            local,
            points: Vec::new(),
            fill_vertices: Vec::new(),
            fills: Vec::new(),
            bridges: Vec::new(),
        }
    }

    fn push_points(&mut self, points: &[DVec3]) -> u32 {
        let first = self.points.len() as u32;
        for &p in points {
            let p = self.local.point(p).as_vec3();
            self.points.extend_from_slice(&[p.x, p.y, p.z]);
        }
        first
    }

    fn polyline(&mut self, points: &[DVec3], style: LineStyle, outline: Outline) -> Draw {
        // Repeated points (a polygon closed by repeating its first point)
        // would be pieces of length zero, which have no direction to cut
        // a miter along: they are dropped.
        let mut points: Vec<DVec3> = points.to_vec();
        points.dedup();
        let mut outline = outline;
        if outline.closed && points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        if points.len() < 3 {
            outline.closed = false;
        }
        if points.len() == 1 {
            // A polyline of one point is that point, as a curve of degree 0 is.
            return self.discs(&points, style);
        }
        let first = self.push_points(&points);
        let pieces = if outline.closed {
            points.len()
        } else {
            points.len().saturating_sub(1)
        };
        outline.step = 1;
        outline.last = pieces as u32;
        Draw::Host {
            first,
            pieces: pieces as u32,
            mode: MODE_POLYLINE,
            style,
            outline,
        }
    }

    fn segments(&mut self, pairs: &[DVec3], style: LineStyle) -> Draw {
        let first = self.push_points(pairs);
        Draw::Host {
            first,
            pieces: (pairs.len() / 2) as u32,
            mode: MODE_SEGMENTS,
            style,
            outline: Outline::ROUND,
        }
    }

    fn discs(&mut self, points: &[DVec3], style: LineStyle) -> Draw {
        let first = self.push_points(points);
        Draw::Host {
            first,
            pieces: points.len() as u32,
            mode: MODE_DISCS,
            style,
            outline: Outline::ROUND,
        }
    }

    /// A convex polygon as a triangle fan.
    fn fill(&mut self, fill: &SceneFill) {
        let first = (self.fill_vertices.len() / 8) as u32;
        let p = &fill.points;
        for k in 1..p.len().saturating_sub(1) {
            for q in [p[0], p[k], p[k + 1]] {
                let q = self.local.point(q).as_vec3();
                self.fill_vertices
                    .extend_from_slice(&[q.x, q.y, q.z, 0.0, 0.0, 0.0, 0.0, 0.0]);
            }
        }
        let count = (self.fill_vertices.len() / 8) as u32 - first;
        self.fills.push(FillRange {
            first,
            count,
            color: fill.color,
        });
    }
}

/// One stroke of a scene.
enum Draw {
    /// From the host lines' buffer (`first` counts scalars).
    Host {
        first: u32,
        pieces: u32,
        mode: u32,
        style: LineStyle,
        outline: Outline,
    },
    /// A curve's samples in one evaluation chunk (or, for `chunk` past the
    /// last one, a bridge in the host lines' buffer).
    Curve {
        chunk: usize,
        first: u32,
        pieces: u32,
        style: LineStyle,
        outline: Outline,
    },
    /// The triangle edges of one chunk of one mesh.
    Wireframe {
        mesh: usize,
        chunk: usize,
        style: LineStyle,
    },
}

enum StrokeSource {
    Host,
    Curve(usize),
    Mesh(usize, usize),
}

/// The camera of a scene once its bounds are known.
#[derive(Debug, Clone, Copy)]
enum ResolvedView {
    /// A camera in the local frame (see [`LocalFrame`]).
    Orbit { camera: Camera },
    /// A plot of world coordinates.
    Plot {
        plot: PlotView,
        grid: bool,
        axes: bool,
    },
}

impl ResolvedView {
    /// Local coordinates to clip space. Both views are built in the local
    /// frame, where the scene is about unit size, so the matrix's entries
    /// are of order 1 whatever the scene's size and position.
    fn view_proj_local(&self, local: &LocalFrame, options: &RenderOptions) -> DMat4 {
        match self {
            ResolvedView::Orbit { camera } => camera.view_proj(options.aspect()),
            ResolvedView::Plot { plot, .. } => {
                let lo = local.point(DVec3::new(plot.x[0], plot.y[0], 0.0));
                let hi = local.point(DVec3::new(plot.x[1], plot.y[1], 0.0));
                PlotView {
                    x: [lo.x, hi.x],
                    y: [lo.y, hi.y],
                }
                .view_proj()
            }
        }
    }

    fn lighting(&self) -> ([f32; 4], [f32; 4], [f32; 4]) {
        match self {
            ResolvedView::Orbit { camera } => {
                let (key, fill) = camera.lights();
                (camera.eye_uniform(), key, fill)
            }
            ResolvedView::Plot { .. } => {
                let up = [0.0, 0.0, 1.0, 0.0];
                (up, up, up)
            }
        }
    }

    /// Local units per pixel at the scene's centre.
    fn local_per_pixel(&self, local: &LocalFrame, options: &RenderOptions) -> f64 {
        let height = f64::from(options.height);
        match self {
            ResolvedView::Orbit { camera } => match camera.projection {
                Projection::Perspective { fov_y_degrees } => {
                    2.0 * camera::scaled_length(camera.eye - camera.target)
                        * (fov_y_degrees.to_radians() * 0.5).tan()
                        / height
                }
                Projection::Orthographic { half_height } => 2.0 * half_height / height,
            },
            ResolvedView::Plot { plot, .. } => (plot.y[1] - plot.y[0]) * local.scale.y / height,
        }
    }

    /// World to whole-image pixels (`None` behind the eye).
    fn pixel_map(
        &self,
        local: &LocalFrame,
        options: &RenderOptions,
    ) -> impl Fn(DVec3) -> Option<glam::DVec2> {
        let m = self.view_proj_local(local, options);
        let local = *local;
        let (w, h) = (f64::from(options.width), f64::from(options.height));
        move |p: DVec3| {
            let c: DVec4 = m * local.point(p).extend(1.0);
            (c.w > 0.0)
                .then(|| glam::DVec2::new((c.x / c.w + 1.0) * 0.5 * w, (1.0 - c.y / c.w) * 0.5 * h))
        }
    }
}

/// The view and the local frame of `scene`. A 3D camera is built in the
/// local frame (from the control points moved there), so that its
/// matrices stay well scaled for scenes of any size or position.
fn resolve_view(
    scene: &Scene,
    bounds: &Bounds,
    options: &RenderOptions,
) -> Result<(ResolvedView, LocalFrame), Error> {
    let aspect = options.aspect();
    match scene.view {
        View::Orbit {
            azimuth,
            elevation,
            fov_y,
            up,
            eye,
            target,
        } => {
            let local = LocalFrame::of_bounds(bounds);
            let points: Vec<DVec3> = scene
                .control_points()
                .into_iter()
                .map(|p| local.point(p))
                .collect();
            let local_bounds = Bounds::of(points.iter().copied());
            let camera = match eye {
                None => {
                    // Room for the widest stroke or disc, and 4% more.
                    let m = stroke_reach(scene);
                    let fill = [
                        (1.0 - 2.0 * m / f64::from(options.width)).max(0.1) * 0.92,
                        (1.0 - 2.0 * m / f64::from(options.height)).max(0.1) * 0.92,
                    ];
                    Camera::framing(&points, up, azimuth, elevation, fov_y, aspect, fill)
                }
                Some(world_eye) => {
                    let eye = local.point(world_eye);
                    let local_target =
                        target.map_or_else(|| local_bounds.center(), |t| local.point(t));
                    let radius = local_bounds.radius();
                    // The direction from the world's coordinates where they
                    // are given: in the local frame an eye within rounding
                    // of the target (1e-20 away) lands on it.
                    let forward = match target {
                        Some(world_target) => {
                            camera::scaled_direction(world_target - world_eye, DVec3::Y)
                        }
                        None => camera::scaled_direction(local_target - eye, DVec3::Y),
                    };
                    let target = local_target;
                    // An orthographic image depends on the eye's direction
                    // only, so an eye far outside the scene is brought in to
                    // twice the scene's reach from the target: the view's
                    // coordinates then stay within f32 (1e200 away they
                    // overflow it and nothing is drawn).
                    let reach = camera::scaled_length(local_bounds.center() - target) + radius;
                    let eye =
                        if fov_y.is_none() && camera::scaled_length(eye - target) > 2.0 * reach {
                            target - forward * (2.0 * reach)
                        } else {
                            eye
                        };
                    // Only the direction to the target counts: one within
                    // rounding of the eye is moved along it, a reach away.
                    let target = if camera::scaled_length(target - eye) <= reach * 1e-9 {
                        eye + forward * reach
                    } else {
                        target
                    };
                    let distance = camera::scaled_length(eye - target);
                    let far_corner = camera::scaled_length(local_bounds.center() - eye) + radius;
                    // Looking along up: any perpendicular is up in the image.
                    let up = if forward.cross(up.normalize_or(DVec3::Z)).length() < 1e-9 {
                        forward.any_orthonormal_vector()
                    } else {
                        up
                    };
                    Camera {
                        eye,
                        target,
                        up,
                        projection: match fov_y {
                            Some(fov) => Projection::Perspective { fov_y_degrees: fov },
                            None => Projection::Orthographic {
                                half_height: radius * 1.08 / aspect.min(1.0),
                            },
                        },
                        near: (distance * 1e-3).max(far_corner * 1e-4),
                        far: far_corner * 1.01 + distance * 1e-3,
                    }
                }
            };
            Ok((ResolvedView::Orbit { camera }, local))
        }
        View::Plot {
            x,
            y,
            equal_aspect,
            grid,
            axes,
        } => {
            // Room for the widest stroke or disc, and 5% more, on each side.
            let m = stroke_reach(scene);
            let pad = [f64::from(options.width), f64::from(options.height)].map(|side| {
                let margin = (m / side).min(0.4);
                0.05 + margin / (1.0 - 2.0 * margin)
            });
            let mut plot = PlotView::around(bounds, pad, false, aspect);
            if let Some(x) = x {
                plot.x = x;
            }
            if let Some(y) = y {
                plot.y = y;
            }
            if equal_aspect {
                plot = plot.with_equal_aspect(aspect);
            }
            for (name, [lo, hi]) in [("view.x", plot.x), ("view.y", plot.y)] {
                let width = hi - lo;
                if !(width.is_finite() && width > 0.0) {
                    return Err(Error::InvalidScene {
                        item: name.into(),
                        reason: format!(
                            "the visible range [{lo}, {hi}] must have a finite, positive width"
                        ),
                    });
                }
            }
            let local = LocalFrame::of_plot(&plot);
            Ok((ResolvedView::Plot { plot, grid, axes }, local))
        }
    }
}

/// The frame the device works in: world coordinates moved to the view's
/// centre and scaled by a power of two to about unit size, in f64 before
/// anything becomes f32. Bézier curves and patches are affinely invariant
/// (the curve of moved control points is the moved curve), so moving the
/// control points moves the geometry exactly; the camera takes the inverse
/// map. A scene a million units from the origin, or a millionth of a unit
/// across, keeps f32's full relative precision on the device.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LocalFrame {
    origin: DVec3,
    /// Powers of two, per axis: the same on all three in 3D (lighting
    /// needs a similarity), each axis its own in a plot (any affine map
    /// keeps a Bézier curve a Bézier curve).
    scale: DVec3,
}

/// The power of two that brings `size` to [1, 2).
fn unit_scale(size: f64) -> f64 {
    let exponent = if size.is_finite() && size > 0.0 {
        size.log2().floor().clamp(-1000.0, 1000.0)
    } else {
        0.0
    };
    2f64.powi(-(exponent as i32))
}

/// Local coordinates must stay this far inside f32's range.
const LOCAL_LIMIT: f64 = 1e30;

impl LocalFrame {
    /// The frame of a plot: its rectangle's centre, each axis scaled by
    /// its own half range (a plot of 1e-300 against 1 keeps both).
    fn of_plot(plot: &PlotView) -> LocalFrame {
        LocalFrame {
            origin: DVec3::new(
                plot.x[0] * 0.5 + plot.x[1] * 0.5,
                plot.y[0] * 0.5 + plot.y[1] * 0.5,
                0.0,
            ),
            scale: DVec3::new(
                unit_scale(plot.x[1] * 0.5 - plot.x[0] * 0.5),
                unit_scale(plot.y[1] * 0.5 - plot.y[0] * 0.5),
                1.0,
            ),
        }
    }

    /// The frame of a 3D scene: its box's centre and radius.
    fn of_bounds(bounds: &Bounds) -> LocalFrame {
        LocalFrame {
            origin: bounds.center(),
            scale: DVec3::splat(unit_scale(bounds.radius())),
        }
    }

    /// World to local coordinates; scaled first, so that no difference of
    /// two finite values overflows.
    fn point(&self, p: DVec3) -> DVec3 {
        p * self.scale - self.origin * self.scale
    }

    /// World to local coordinates, as a matrix.
    fn world_to_local(self) -> DMat4 {
        DMat4::from_scale(self.scale) * DMat4::from_translation(-self.origin)
    }

    /// The patch with its control points in local coordinates.
    fn patch(
        &self,
        patch: &crate::surface::BezierPatch,
    ) -> Result<crate::surface::BezierPatch, PatchError> {
        let (n, m) = patch.degrees();
        let points = patch
            .points()
            .iter()
            .map(|&p| self.point(DVec3::from(p)).to_array())
            .collect();
        let moved = crate::surface::BezierPatch::new(n, m, points)?;
        match patch.weights() {
            Some(w) => moved.with_weights(w.to_vec()),
            None => Ok(moved),
        }
    }

    /// Refuses points so far outside the view that f32 cannot hold them.
    fn check(&self, scene: &Scene) -> Result<(), Error> {
        let far = |points: &mut dyn Iterator<Item = DVec3>| {
            points.enumerate().find(|(_, p)| {
                let size = self.point(*p).abs().max_element();
                size.is_nan() || size > LOCAL_LIMIT
            })
        };
        let mut found: Option<(String, usize, DVec3)> = None;
        let mut look = |item: String, points: &mut dyn Iterator<Item = DVec3>| {
            if found.is_none() {
                if let Some((k, p)) = far(points) {
                    found = Some((item, k, p));
                }
            }
        };
        for (i, c) in scene.curves.iter().enumerate() {
            look(format!("curves[{i}]"), &mut c.points.iter().copied());
        }
        for (i, s) in scene.surfaces.iter().enumerate() {
            look(
                format!("surfaces[{i}]"),
                &mut s
                    .patches
                    .iter()
                    .flat_map(|p| p.points().iter().map(|&q| DVec3::from(q))),
            );
        }
        for (i, l) in scene.polylines.iter().enumerate() {
            look(format!("polylines[{i}]"), &mut l.points.iter().copied());
        }
        for (i, p) in scene.points.iter().enumerate() {
            look(format!("points[{i}]"), &mut p.points.iter().copied());
        }
        for (i, f) in scene.fills.iter().enumerate() {
            look(format!("fills[{i}]"), &mut f.points.iter().copied());
        }
        match found {
            None => Ok(()),
            Some((item, k, p)) => Err(Error::InvalidScene {
                item,
                reason: format!(
                    "point {k} {:?} lies too far outside the view for the GPU's f32 arithmetic",
                    p.to_array()
                ),
            }),
        }
    }
}

/// How far, in pixels, the widest stroke or disc of `scene` reaches past
/// its centre line: half its width plus the anti-aliasing ramp.
fn stroke_reach(scene: &Scene) -> f64 {
    let curves = scene.curves.iter().flat_map(|c| {
        [Some(c.style), c.control_polygon, c.control_points]
            .into_iter()
            .flatten()
    });
    let surfaces = scene
        .surfaces
        .iter()
        .flat_map(|s| [s.wireframe, s.control_net].into_iter().flatten());
    let lines = scene.polylines.iter().map(|l| l.style);
    let points = scene.points.iter().map(|p| p.style);
    curves
        .chain(surfaces)
        .chain(lines)
        .chain(points)
        .map(|style| 0.5 * f64::from(style.width) + 1.0)
        .fold(0.0, f64::max)
}

/// Everything one scene keeps on the device between frames.
#[derive(Debug)]
pub struct PreparedScene {
    background: Color,
    view: ResolvedView,
    local: LocalFrame,
    options: RenderOptions,
    meshes: Vec<(DeviceMesh, Color)>,
    _evaluation: Option<DeviceEvaluation>,
    fill_vertices: wgpu::Buffer,
    fills: Vec<FillRange>,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    _uniform_buffer: wgpu::Buffer,
    surface_group: wgpu::BindGroup,
    mesh_uniforms: Vec<u32>,
    fill_uniforms: Vec<u32>,
    host_group: wgpu::BindGroup,
    curve_groups: Vec<wgpu::BindGroup>,
    mesh_groups: Vec<Vec<wgpu::BindGroup>>,
    strokes: Vec<(StrokeSource, u32, u32)>,
    _line_points: wgpu::Buffer,
}

impl std::fmt::Debug for FillRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "fill {}..{}", self.first, self.first + self.count)
    }
}

impl std::fmt::Debug for StrokeSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StrokeSource::Host => write!(f, "host"),
            StrokeSource::Curve(k) => write!(f, "curve chunk {k}"),
            StrokeSource::Mesh(m, c) => write!(f, "mesh {m} chunk {c}"),
        }
    }
}

impl PreparedScene {
    /// Triangles of every tessellated surface.
    #[must_use]
    pub fn triangles(&self) -> usize {
        self.meshes
            .iter()
            .flat_map(|(m, _)| m.chunks())
            .map(|c| c.index_count / 3)
            .sum()
    }

    /// The world-to-clip matrix of the whole image (up to a positive
    /// factor, which does not change the projection).
    #[must_use]
    pub fn view_proj(&self) -> DMat4 {
        self.view.view_proj_local(&self.local, &self.options) * self.local.world_to_local()
    }

    /// The tessellated surfaces, in scene order.
    pub fn meshes(&self) -> impl Iterator<Item = &DeviceMesh> {
        self.meshes.iter().map(|(m, _)| m)
    }
}

/// The multisampled colour and depth targets and the resolved colour of
/// one tile size.
struct Targets {
    multisampled_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
}

impl Targets {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, samples, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let multisampled = texture(
            "colour (multisampled)",
            SAMPLE_COUNT,
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let depth = texture(
            "depth",
            SAMPLE_COUNT,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolved = texture(
            "colour",
            1,
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        Targets {
            multisampled_view: multisampled.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            resolved_view: resolved.create_view(&Default::default()),
            resolved,
        }
    }
}

fn build_pipelines(device: &wgpu::Device) -> Pipelines {
    let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("frame"),
        entries: &[uniform_entry(0, false)],
    });
    let surface_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("surface"),
        entries: &[uniform_entry(0, true)],
    });
    let stroke_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("stroke"),
        entries: &[
            uniform_entry(0, true),
            vertex_storage_entry(1),
            vertex_storage_entry(2),
        ],
    });
    let [(mesh_name, mesh_source), (stroke_name, stroke_source)] = shader_sources();
    let module = |label, source: String| {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        })
    };
    let mesh_module = module(mesh_name, mesh_source);
    let stroke_module = module(stroke_name, stroke_source);
    let layout = |label, group: &wgpu::BindGroupLayout| {
        device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(&frame_layout), Some(group)],
            immediate_size: 0,
        })
    };
    let surface_pipeline_layout = layout("surfaces", &surface_layout);
    let stroke_pipeline_layout = layout("strokes", &stroke_layout);
    let vertex_attributes = [
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 0,
            shader_location: 0,
        },
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 12,
            shader_location: 1,
        },
    ];
    let vertex_buffers = [Some(wgpu::VertexBufferLayout {
        array_stride: crate::gpu::VERTEX_FLOATS * 4,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &vertex_attributes,
    })];
    let multisample = wgpu::MultisampleState {
        count: SAMPLE_COUNT,
        mask: !0,
        alpha_to_coverage_enabled: false,
    };
    let depth = |write: bool, compare| {
        Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        })
    };
    let surface_pipeline = |label, fragment: &str, blend: Option<wgpu::BlendState>, write| {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&surface_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &mesh_module,
                entry_point: Some("vs_mesh"),
                compilation_options: Default::default(),
                buffers: &vertex_buffers,
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth(write, wgpu::CompareFunction::LessEqual),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &mesh_module,
                entry_point: Some(fragment),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOR_FORMAT,
                    blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    };
    let mesh = surface_pipeline("meshes", "fs_mesh", None, true);
    let fill = surface_pipeline("fills", "fs_fill", Some(PREMULTIPLIED_OVER), false);
    let stroke = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("strokes"),
        layout: Some(&stroke_pipeline_layout),
        vertex: wgpu::VertexState {
            module: &stroke_module,
            entry_point: Some("vs_stroke"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: depth(false, wgpu::CompareFunction::LessEqual),
        multisample,
        fragment: Some(wgpu::FragmentState {
            module: &stroke_module,
            entry_point: Some("fs_stroke"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend: Some(PREMULTIPLIED_OVER),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let no_indices = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("no indices"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    Pipelines {
        frame_layout,
        surface_layout,
        stroke_layout,
        mesh,
        fill,
        stroke,
        no_indices,
        uniform_alignment: (std::mem::size_of::<StrokeUniform>() as u64).next_multiple_of(
            u64::from(device.limits().min_uniform_buffer_offset_alignment),
        ),
    }
}

/// The default scene: the Utah teapot, shaded, with its control net.
#[must_use]
pub fn default_scene() -> Scene {
    let patches = crate::io::parse_bpt(crate::io::TEAPOT_BPT).unwrap_or_default();
    let mut scene = Scene::new(View::DEFAULT_ORBIT);
    scene.surfaces.push(SceneSurface {
        patches,
        color: scene::DEFAULT_SURFACE_COLOR,
        tessellation: Tessellation::Pixels(scene::DEFAULT_SURFACE_PIXELS),
        wireframe: None,
        control_net: Some(LineStyle::new(Color([0.15, 0.3, 0.55, 0.85]), 1.25)),
    });
    scene.background = Color([0.96, 0.96, 0.97, 1.0]);
    scene
}

// Keeps `_` of unused fields quiet while documenting what is held alive.
#[allow(dead_code)]
fn _holds(_: &PreparedScene) {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};
    use wgpu::naga;

    fn module(source: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        module
    }

    /// (member offsets and names, size) of a WGSL struct.
    fn layout(module: &naga::Module, name: &str) -> (Vec<(u32, String)>, usize) {
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no struct {name}"))
            .1;
        match &ty.inner {
            naga::TypeInner::Struct { members, span } => (
                members
                    .iter()
                    .map(|m| (m.offset, m.name.clone().unwrap_or_default()))
                    .collect(),
                *span as usize,
            ),
            other => panic!("{name} is {other:?}"),
        }
    }

    macro_rules! rust_layout {
        ($rust:ty, [$($field:ident),*]) => {
            (vec![$((offset_of!($rust, $field) as u32, stringify!($field).to_string())),*], size_of::<$rust>())
        };
    }

    #[test]
    fn render_shaders_validate_and_match_the_host_structs() {
        let [(_, mesh), (_, stroke)] = shader_sources();
        let mesh = module(&mesh);
        let stroke = module(&stroke);
        let frame = rust_layout!(
            FrameUniform,
            [view_proj, tile, image, eye, key_light, fill_light]
        );
        assert_eq!(layout(&mesh, "Frame"), frame);
        assert_eq!(layout(&stroke, "Frame"), frame);
        assert_eq!(
            layout(&mesh, "Surface"),
            rust_layout!(SurfaceUniform, [color])
        );
        assert_eq!(
            layout(&stroke, "Stroke"),
            rust_layout!(
                StrokeUniform,
                [
                    color,
                    width,
                    first,
                    stride,
                    dimension,
                    mode,
                    pieces,
                    butt_caps,
                    depth_bias,
                    miter_joins,
                    closed,
                    step,
                    last
                ]
            )
        );
        for (name, value) in [
            ("MODE_POLYLINE", MODE_POLYLINE),
            ("MODE_DISCS", MODE_DISCS),
            ("MODE_SEGMENTS", MODE_SEGMENTS),
            ("MODE_TRIANGLE_EDGES", MODE_TRIANGLE_EDGES),
        ] {
            let constant = stroke
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no {name}"))
                .1;
            let literal = &stroke.global_expressions[constant.init];
            assert_eq!(
                *literal,
                naga::Expression::Literal(naga::Literal::U32(value)),
                "{name}"
            );
        }
    }

    #[test]
    fn unpremultiply_restores_straight_alpha() {
        let mut px = [64, 32, 0, 128, 10, 20, 30, 255, 0, 0, 0, 0];
        unpremultiply(&mut px);
        assert_eq!(px, [128, 64, 0, 128, 10, 20, 30, 255, 0, 0, 0, 0]);
    }

    #[test]
    fn auto_samples_follow_wangs_bound() {
        // A parabola with |Δ²P| = 400 px: N = sqrt(2 * 400 / (8 * 0.25)) = 20.
        let curve = SceneCurve::new(
            vec![
                DVec3::ZERO,
                DVec3::new(100.0, 200.0, 0.0),
                DVec3::new(200.0, 0.0, 0.0),
            ],
            LineStyle::new(Color::BLACK, 1.0),
        );
        let identity = |p: DVec3| Some(p.truncate());
        assert_eq!(auto_samples(&curve, &identity), 21);
    }
}
