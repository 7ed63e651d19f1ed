// The ragged batch layout shared by every curve-evaluation kernel.
//
// One invocation evaluates one (curve, parameter) pair. Output points of a
// chunk are numbered 0..point_count in curve order; each workgroup finds
// its curves through `workgroup_first_curve` (the curve holding the
// workgroup's first point, plus a sentinel), then a short binary search.

const WORKGROUP_SIZE: u32 = 64u;
const MAX_DEGREE: u32 = 32u;
const MAX_POINTS: u32 = 33u; // MAX_DEGREE + 1

const FLAG_RATIONAL: u32 = 1u;
const FLAG_EXPLICIT_PARAMS: u32 = 2u;

// Mirrored by `gpu::layout::ChunkInfo`.
struct ChunkInfo {
    point_count: u32,
    workgroups_x: u32,
    curve_count: u32,
    _padding: u32,
}

// Mirrored by `gpu::layout::CurveHeader`: one curve, or the part of a
// curve that falls inside this chunk.
struct CurveHeader {
    // First scalar of the control points in `coords`; each point is
    // `dimension` coordinates, followed by its weight when rational.
    coord_offset: u32,
    // degree | dimension << 8 | flags << 16
    shape: u32,
    // First output point (chunk-local) and its first output scalar.
    output_point: u32,
    output_scalar: u32,
    // Sample index of the first output point within the whole curve.
    sample_base: u32,
    // Total samples of the whole curve (uniform sampling).
    sample_count: u32,
    // Explicit sampling: index in `params` of the first output point's t.
    param_offset: u32,
    // Uniform sampling: t_j = f32(j) * step, step = f32(1 / (n - 1)).
    step: f32,
}

@group(0) @binding(0) var<uniform> chunk: ChunkInfo;
@group(0) @binding(1) var<storage, read> headers: array<CurveHeader>;
@group(0) @binding(2) var<storage, read> coords: array<f32>;
@group(0) @binding(3) var<storage, read> params: array<f32>;
@group(0) @binding(4) var<storage, read> workgroup_first_curve: array<u32>;
@group(0) @binding(5) var<storage, read> binomials: array<f32>;
@group(0) @binding(6) var<storage, read_write> positions: array<f32>;
@group(0) @binding(7) var<storage, read_write> derivatives: array<f32>;

// Set per pipeline: whether C'(t) is written to `derivatives`.
override WITH_DERIVATIVES: bool = false;

struct Sample {
    coord_offset: u32,
    degree: u32,
    dimension: u32,
    rational: bool,
    t: f32,
    // First output scalar of this sample.
    output: u32,
}

// Linear workgroup index of a 2D dispatch (x runs fastest).
fn linear_workgroup(id: vec3<u32>) -> u32 {
    return id.y * chunk.workgroups_x + id.x;
}

fn locate_sample(workgroup: u32, point: u32) -> Sample {
    // Largest curve c in [lo, hi] with headers[c].output_point <= point.
    var lo = workgroup_first_curve[workgroup];
    var hi = workgroup_first_curve[workgroup + 1u];
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (headers[mid].output_point <= point) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    let header = headers[lo];
    let local = point - header.output_point;
    let flags = header.shape >> 16u;
    let j = header.sample_base + local;
    var t: f32;
    if ((flags & FLAG_EXPLICIT_PARAMS) != 0u) {
        t = params[header.param_offset + local];
    } else if (header.sample_count > 1u && j + 1u == header.sample_count) {
        // The last uniform sample is exactly t = 1, so C(1) = P_n.
        t = 1.0;
    } else {
        t = f32(j) * header.step;
    }
    var s: Sample;
    s.coord_offset = header.coord_offset;
    s.degree = header.shape & 0xffu;
    s.dimension = (header.shape >> 8u) & 0xffu;
    s.rational = (flags & FLAG_RATIONAL) != 0u;
    s.t = t;
    s.output = header.output_scalar + local * s.dimension;
    return s;
}

// Scalars per stored control point.
fn point_stride(s: Sample) -> u32 {
    return s.dimension + select(0u, 1u, s.rational);
}

// The coordinates of the control point stored at `base`, zero-padded.
fn load_coords(base: u32, dimension: u32) -> vec4<f32> {
    var p = vec4<f32>(coords[base], 0.0, 0.0, 0.0);
    if (dimension > 1u) { p.y = coords[base + 1u]; }
    if (dimension > 2u) { p.z = coords[base + 2u]; }
    if (dimension > 3u) { p.w = coords[base + 3u]; }
    return p;
}

fn store_position(s: Sample, value: vec4<f32>) {
    positions[s.output] = value.x;
    if (s.dimension > 1u) { positions[s.output + 1u] = value.y; }
    if (s.dimension > 2u) { positions[s.output + 2u] = value.z; }
    if (s.dimension > 3u) { positions[s.output + 3u] = value.w; }
}

fn store_derivative(s: Sample, value: vec4<f32>) {
    derivatives[s.output] = value.x;
    if (s.dimension > 1u) { derivatives[s.output + 1u] = value.y; }
    if (s.dimension > 2u) { derivatives[s.output + 2u] = value.z; }
    if (s.dimension > 3u) { derivatives[s.output + 3u] = value.w; }
}
