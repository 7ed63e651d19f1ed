// The ragged batch layout shared by every curve-evaluation kernel.
//
// A chunk's output points are numbered 0..point_count in curve order. The
// host cuts every curve's points into tiles of at most TILE_POINTS
// consecutive samples; one invocation evaluates one tile, so the header
// and control points are loaded once per tile rather than once per point
// (loads dominate on software rasterisers). Tiles come in three tiers, each
// with its own kernel: degree <= LOW_DEGREE_MAX (control points in four
// registers), <= MEDIUM_DEGREE_MAX (eight registers), and the rest (local
// arrays, which software rasterisers keep in memory).

// WORKGROUP_SIZE, TILE_POINTS, TILE_COUNT_SHIFT, the degree tiers, MAX_DEGREE,
// MAX_POINTS and the FLAG_* bits come from the host
// (`gpu::shaders::shared_constants`).

// Mirrored by `gpu::layout::ChunkInfo`.
struct ChunkInfo {
    // Tiles [0, low_end) are low-degree, [low_end, medium_end) medium,
    // [medium_end, tile_count) general.
    low_end: u32,
    medium_end: u32,
    tile_count: u32,
    // Always 0 (the compensated kernels hide values behind it).
    always_zero: u32,
    // Workgroups along x of each tier's 2D dispatch.
    low_workgroups_x: u32,
    medium_workgroups_x: u32,
    general_workgroups_x: u32,
    _padding1: u32,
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
    // 2^a: the host uploads coordinates as x 2^-a (and weights scaled by
    // another power of two) so every intermediate stays near 1; results
    // are multiplied back by this exact power of two.
    output_scale: f32,
}

// Mirrored by `gpu::layout::Tile`.
struct Tile {
    // Chunk-local index of the tile's first output point.
    first_point: u32,
    // Header index | (points in the tile - 1) << TILE_COUNT_SHIFT.
    curve_and_count: u32,
}

@group(0) @binding(0) var<uniform> chunk: ChunkInfo;
@group(0) @binding(1) var<storage, read> headers: array<CurveHeader>;
@group(0) @binding(2) var<storage, read> coords: array<f32>;
@group(0) @binding(3) var<storage, read> params: array<f32>;
@group(0) @binding(4) var<storage, read> tiles: array<Tile>;
@group(0) @binding(5) var<storage, read> binomials: array<f32>;
@group(0) @binding(6) var<storage, read_write> positions: array<f32>;
@group(0) @binding(7) var<storage, read_write> derivatives: array<f32>;

// Set per pipeline: whether C'(t) is written to `derivatives`.
override WITH_DERIVATIVES: bool = false;

// One tile, decoded: which curve, which samples, where they go.
struct TileWork {
    coord_offset: u32,
    degree: u32,
    dimension: u32,
    rational: bool,
    explicit_params: bool,
    // Points in this tile.
    count: u32,
    // Sample index of the first point within the whole curve.
    first_sample: u32,
    sample_count: u32,
    step: f32,
    // Index in `params` of the first point's t (explicit sampling).
    param_offset: u32,
    // First output scalar of the tile.
    output: u32,
    output_scale: f32,
}

// Returned by the tile lookups past the end of their dispatch.
const NO_TILE: u32 = 0xffffffffu;

// Linear index of a 2D dispatch (x runs fastest).
fn linear_invocation(workgroup: vec3<u32>, workgroups_x: u32, lane: u32) -> u32 {
    return (workgroup.y * workgroups_x + workgroup.x) * WORKGROUP_SIZE + lane;
}

// This invocation's tile in a tier's dispatch over tiles [first, end), or NO_TILE.
fn tier_tile(workgroup: vec3<u32>, lane: u32, first: u32, end: u32, workgroups_x: u32) -> u32 {
    let index = first + linear_invocation(workgroup, workgroups_x, lane);
    return select(NO_TILE, index, index < end);
}

fn low_degree_tile(workgroup: vec3<u32>, lane: u32) -> u32 {
    return tier_tile(workgroup, lane, 0u, chunk.low_end, chunk.low_workgroups_x);
}

fn medium_degree_tile(workgroup: vec3<u32>, lane: u32) -> u32 {
    return tier_tile(workgroup, lane, chunk.low_end, chunk.medium_end, chunk.medium_workgroups_x);
}

fn general_tile(workgroup: vec3<u32>, lane: u32) -> u32 {
    return tier_tile(workgroup, lane, chunk.medium_end, chunk.tile_count, chunk.general_workgroups_x);
}

fn tile_work(index: u32) -> TileWork {
    let tile = tiles[index];
    let header = headers[tile.curve_and_count & ((1u << TILE_COUNT_SHIFT) - 1u)];
    let local = tile.first_point - header.output_point;
    let flags = header.shape >> 16u;
    var w: TileWork;
    w.coord_offset = header.coord_offset;
    w.degree = header.shape & 0xffu;
    w.dimension = (header.shape >> 8u) & 0xffu;
    w.rational = (flags & FLAG_RATIONAL) != 0u;
    w.explicit_params = (flags & FLAG_EXPLICIT_PARAMS) != 0u;
    w.count = (tile.curve_and_count >> TILE_COUNT_SHIFT) + 1u;
    w.first_sample = header.sample_base + local;
    w.sample_count = header.sample_count;
    w.step = header.step;
    w.param_offset = header.param_offset + local;
    w.output = header.output_scalar + local * w.dimension;
    w.output_scale = header.output_scale;
    return w;
}

// The parameter of point k of the tile.
fn tile_parameter(w: TileWork, k: u32) -> f32 {
    if (w.explicit_params) {
        return params[w.param_offset + k];
    }
    let j = w.first_sample + k;
    if (w.sample_count > 1u && j + 1u == w.sample_count) {
        // The last uniform sample is exactly t = 1, so C(1) = P_n.
        return 1.0;
    }
    return f32(j) * w.step;
}

// A homogeneous control point (w P, w); (P, 1) for polynomial curves.
struct Homogeneous {
    point: vec4<f32>,
    weight: f32,
}

// Control point i of the tile's curve, zero-padded to four coordinates.
fn load_homogeneous(w: TileWork, i: u32) -> Homogeneous {
    let base = w.coord_offset + i * (w.dimension + select(0u, 1u, w.rational));
    var p = vec4<f32>(coords[base], 0.0, 0.0, 0.0);
    if (w.dimension > 1u) { p.y = coords[base + 1u]; }
    if (w.dimension > 2u) { p.z = coords[base + 2u]; }
    if (w.dimension > 3u) { p.w = coords[base + 3u]; }
    if (w.rational) {
        let weight = coords[base + w.dimension];
        return Homogeneous(p * weight, weight);
    }
    return Homogeneous(p, 1.0);
}

// The control points of a curve of degree <= LOW_DEGREE_MAX, in registers;
// the unused ones are zero.
struct LowDegreeControl {
    p0: Homogeneous,
    p1: Homogeneous,
    p2: Homogeneous,
    p3: Homogeneous,
}

fn load_low_degree(w: TileWork) -> LowDegreeControl {
    let z = Homogeneous(vec4<f32>(0.0), 0.0);
    var c = LowDegreeControl(load_homogeneous(w, 0u), z, z, z);
    if (w.degree >= 1u) { c.p1 = load_homogeneous(w, 1u); }
    if (w.degree >= 2u) { c.p2 = load_homogeneous(w, 2u); }
    if (w.degree >= 3u) { c.p3 = load_homogeneous(w, 3u); }
    return c;
}

// Eight registers for degrees <= MEDIUM_DEGREE_MAX; the unused ones are zero.
struct MediumDegreeControl {
    p0: Homogeneous,
    p1: Homogeneous,
    p2: Homogeneous,
    p3: Homogeneous,
    p4: Homogeneous,
    p5: Homogeneous,
    p6: Homogeneous,
    p7: Homogeneous,
}

fn load_medium_degree(w: TileWork) -> MediumDegreeControl {
    let z = Homogeneous(vec4<f32>(0.0), 0.0);
    var c = MediumDegreeControl(z, z, z, z, z, z, z, z);
    let n = w.degree;
    c.p0 = load_homogeneous(w, 0u);
    c.p1 = load_homogeneous(w, 1u);
    c.p2 = load_homogeneous(w, 2u);
    c.p3 = load_homogeneous(w, 3u);
    c.p4 = load_homogeneous(w, 4u);
    if (n >= 5u) { c.p5 = load_homogeneous(w, 5u); }
    if (n >= 6u) { c.p6 = load_homogeneous(w, 6u); }
    if (n >= 7u) { c.p7 = load_homogeneous(w, 7u); }
    return c;
}

fn scale(p: Homogeneous, s: f32) -> Homogeneous {
    return Homogeneous(p.point * s, p.weight * s);
}

fn difference(a: Homogeneous, b: Homogeneous) -> Homogeneous {
    return Homogeneous(a.point - b.point, a.weight - b.weight);
}

// a u + b s: one step of the Horner-like nestings below.
fn nest(a: Homogeneous, u: f32, b: Homogeneous, s: f32) -> Homogeneous {
    return Homogeneous(a.point * u + b.point * s, a.weight * u + b.weight * s);
}

// (1 - t) a + t b on both parts, with u = 1 - t computed once by the caller.
fn blend(a: Homogeneous, b: Homogeneous, t: f32, u: f32) -> Homogeneous {
    return nest(a, u, b, t);
}

fn store_position(w: TileWork, k: u32, value: vec4<f32>) {
    let o = w.output + k * w.dimension;
    positions[o] = value.x;
    if (w.dimension > 1u) { positions[o + 1u] = value.y; }
    if (w.dimension > 2u) { positions[o + 2u] = value.z; }
    if (w.dimension > 3u) { positions[o + 3u] = value.w; }
}

fn store_derivative(w: TileWork, k: u32, value: vec4<f32>) {
    let o = w.output + k * w.dimension;
    derivatives[o] = value.x;
    if (w.dimension > 1u) { derivatives[o + 1u] = value.y; }
    if (w.dimension > 2u) { derivatives[o + 2u] = value.z; }
    if (w.dimension > 3u) { derivatives[o + 3u] = value.w; }
}
