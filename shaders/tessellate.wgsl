// Tessellation of tensor-product Bézier patches into interleaved vertices
// (position, normal, uv: 8 floats) and triangle indices: on a uniform grid,
// or adaptively (an interior grid, a boundary ring with counts of its own,
// and transition strips between them; see `surface::adaptive`).
//
// Patches arrive scaled by powers of two (coordinates x 2^-a, weights
// x 2^-b) as homogeneous points (w x, w y, w z, w), row after row (rows run
// in u); then a second time, centred on a point O of their own and scaled
// by 2^-c. Vertex (k, l) of a patch lies at (u, v) = (k / N, l / M).
// Interior vertices are O + 2^c S_c(u, v) (O in two f32 parts, added
// back smaller first), S_c by de Casteljau on every
// row of the centred net, then on the column of the rows' values; normals
// come from the centred net too, so that their rounding is on the patch's
// scale, not on its distance from the origin. Boundary vertices come from
// their boundary curve alone, of the first net, in the orientation the
// host chose for that edge (the same for every patch that shares it), so
// shared edges are bit-identical.

// PATCH_WORKGROUP_SIZE, PATCH_MAX_POINTS, VERTEX_FLOATS and the SHAPE_*
// bit positions come from the host (`gpu::shaders::shared_constants`).

// Mirrored by `gpu::layout::TessellationInfo`.
struct TessellationInfo {
    patch_count: u32,
    vertex_count: u32,
    cell_count: u32,
    workgroups_x: u32,
}

// Mirrored by `gpu::layout::PatchHeader`.
struct PatchHeader {
    // First scalar of the net in `net` (4 per point).
    net_offset: u32,
    // degree_u | degree_v << 8 | reversed edges << SHAPE_REVERSED_SHIFT |
    // collapsed edges << SHAPE_COLLAPSED_SHIFT | edges of equal points (not
    // weights) << SHAPE_POINT_COLLAPSED_SHIFT (bit e: edge e; a collapsed
    // edge's points are all equal).
    shape: u32,
    grid_u: u32,
    grid_v: u32,
    // First vertex and first cell of the patch, chunk-local.
    first_vertex: u32,
    first_cell: u32,
    // 2^a, by which positions are multiplied back.
    output_scale: f32,
    _padding: u32,
    // Adaptive layout only: segments of edges 0 to 3 (grid_u, grid_v are
    // then the interior counts K_u, K_v, and first_cell the first
    // triangle).
    edges: vec4<u32>,
    // Per axis (scaled units): a partial derivative whose every component
    // is at most this has vanished (a degenerate boundary); it is also the
    // components' rounding noise. w: how much larger the twist's noise is.
    // Of the centred net.
    partial_noise: vec4<f32>,
    // xyz: the point O on which the second net is centred (output units),
    // rounded to f32; w: 2^c, by which it was divided.
    origin: vec4<f32>,
    // xyz: the rest of O (O = origin.xyz + origin_low.xyz exactly).
    origin_low: vec4<f32>,
}

@group(0) @binding(0) var<uniform> info: TessellationInfo;
@group(0) @binding(1) var<storage, read> patches: array<PatchHeader>;
@group(0) @binding(2) var<storage, read> net: array<f32>;
// Two vec4s a vertex (VERTEX_FLOATS = 8): (position, normal.x) and
// (normal.yz, u, v); whole-vector stores are far cheaper than scalar ones
// on software rasterisers.
@group(0) @binding(3) var<storage, read_write> vertices: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> indices: array<u32>;

// Point (i, j) of the net as given (boundary curves).
fn control(header: PatchHeader, i: u32, j: u32) -> vec4<f32> {
    let n = header.shape & 0xffu;
    let base = header.net_offset + 4u * (j * (n + 1u) + i);
    return vec4<f32>(net[base], net[base + 1u], net[base + 2u], net[base + 3u]);
}

// Point (i, j) of the centred net (the surface and its partials).
fn centred_control(header: PatchHeader, i: u32, j: u32) -> vec4<f32> {
    let n = header.shape & 0xffu;
    let m = (header.shape >> 8u) & 0xffu;
    let base = header.net_offset + 4u * ((n + 1u) * (m + 1u) + j * (n + 1u) + i);
    return vec4<f32>(net[base], net[base + 1u], net[base + 2u], net[base + 3u]);
}

const FIRST_VERTEX: u32 = 0u;
const FIRST_CELL: u32 = 1u;

// The last patch whose first vertex (or cell) is <= item (binary search).
fn patch_of(item: u32, which: u32) -> u32 {
    var lo = 0u;
    var hi = info.patch_count;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        let first = select(patches[mid].first_vertex, patches[mid].first_cell, which == FIRST_CELL);
        if (first <= item) { lo = mid; } else { hi = mid; }
    }
    return lo;
}

fn grid_parameter(k: u32, segments: u32) -> f32 {
    if (k == segments) { return 1.0; }
    return f32(k) / f32(segments);
}

// De Casteljau on `count` homogeneous points held in `points` (boundary
// curves: the value only).
fn de_casteljau(points: ptr<function, array<vec4<f32>, PATCH_MAX_POINTS>>, count: u32, t: f32) -> vec4<f32> {
    let s = 1.0 - t;
    for (var level = count - 1u; level > 0u; level--) {
        for (var i = 0u; i < level; i++) {
            (*points)[i] = s * (*points)[i] + t * (*points)[i + 1u];
        }
    }
    return (*points)[0];
}

// De Casteljau of degree n <= 3 on points in registers (the unused ones
// are ignored), written out: software rasterisers keep local arrays in
// memory, so the common bicubic patch avoids them.
fn cubic_value(n: u32, p0: vec4<f32>, p1: vec4<f32>, p2: vec4<f32>, p3: vec4<f32>, t: f32) -> vec4<f32> {
    let s = 1.0 - t;
    switch n {
        case 0u: {
            return p0;
        }
        case 1u: {
            return s * p0 + t * p1;
        }
        case 2u: {
            let a0 = s * p0 + t * p1;
            let a1 = s * p1 + t * p2;
            return s * a0 + t * a1;
        }
        default: {
            let a0 = s * p0 + t * p1;
            let a1 = s * p1 + t * p2;
            let a2 = s * p2 + t * p3;
            let b0 = s * a0 + t * a1;
            let b1 = s * a1 + t * a2;
            return s * b0 + t * b1;
        }
    }
}

// The last two homogeneous points of de Casteljau (level n - 1): their
// blend at t is the value, n times their difference the derivative. For
// n = 0, the one point twice.
struct Pair4 {
    lo: vec4<f32>,
    hi: vec4<f32>,
}

// The pair of degree n <= 3 on points in registers (see cubic_value).
fn cubic_pair(n: u32, p0: vec4<f32>, p1: vec4<f32>, p2: vec4<f32>, p3: vec4<f32>, t: f32) -> Pair4 {
    let s = 1.0 - t;
    switch n {
        case 0u: {
            return Pair4(p0, p0);
        }
        case 1u: {
            return Pair4(p0, p1);
        }
        case 2u: {
            return Pair4(s * p0 + t * p1, s * p1 + t * p2);
        }
        default: {
            let a0 = s * p0 + t * p1;
            let a1 = s * p1 + t * p2;
            let a2 = s * p2 + t * p3;
            return Pair4(s * a0 + t * a1, s * a1 + t * a2);
        }
    }
}

// Row j of a patch of degree n <= 3 in u: its pair at u.
fn cubic_row_pair(header: PatchHeader, n: u32, j: u32, u: f32) -> Pair4 {
    let z = vec4<f32>(0.0);
    let p0 = centred_control(header, 0u, j);
    let p1 = select(z, centred_control(header, min(1u, n), j), n >= 1u);
    let p2 = select(z, centred_control(header, min(2u, n), j), n >= 2u);
    let p3 = select(z, centred_control(header, min(3u, n), j), n >= 3u);
    return cubic_pair(n, p0, p1, p2, p3, u);
}

// The surface at (u, v) from the rows' pairs at u carried along v to
// their own pairs: `a` from the rows' low points, `b` from their high
// ones. So `low = a at v` and `high = b at v` are the pair in u of the
// point, `near`, `far` (a and b blended at u) its pair in v, and
// H = (1 - u) low + u high.
//
// A rational partial is n w_lo w_hi (Q_hi - Q_lo) / w^2 (Q the projected
// pair), not the quotient rule's (H_u - S H_u^w) / w, which next to a
// heavy corner cancels about log2 of the weight ratio in bits. Divisions
// are multiplications by reciprocals: lavapipe's quotients near 1e-30
// keep only about 12 bits.
fn compose_surface(n: u32, m: u32, a: Pair4, b: Pair4, u: f32, v: f32) -> SurfacePoint {
    let su = 1.0 - u;
    let sv = 1.0 - v;
    let low = sv * a.lo + v * a.hi;
    let high = sv * b.lo + v * b.hi;
    let near = su * a.lo + u * b.lo;
    let far = su * a.hi + u * b.hi;
    let h = su * low + u * high;
    let inv_w = 1.0 / h.w;
    let position = h.xyz * inv_w;
    let du_scale = (low.w * inv_w) * (high.w * inv_w);
    let dv_scale = (near.w * inv_w) * (far.w * inv_w);
    let du = (f32(n) * du_scale) * (high.xyz * (1.0 / high.w) - low.xyz * (1.0 / low.w));
    let dv = (f32(m) * dv_scale) * (far.xyz * (1.0 / far.w) - near.xyz * (1.0 / near.w));
    // The twist only serves the limits next to collapsed boundaries.
    let h_u = f32(n) * (high - low);
    let h_v = f32(m) * (far - near);
    let h_uv = f32(n * m) * ((b.hi - b.lo) - (a.hi - a.lo));
    let duv = (h_uv.xyz - du * h_v.w - dv * h_u.w - position * h_uv.w) * inv_w;
    return SurfacePoint(position, du, dv, duv, du_scale, dv_scale);
}

// Degrees up to 3 in both directions, in registers.
fn surface_point_low_degree(header: PatchHeader, u: f32, v: f32) -> SurfacePoint {
    let n = header.shape & 0xffu;
    let m = (header.shape >> 8u) & 0xffu;
    let z = Pair4(vec4<f32>(0.0), vec4<f32>(0.0));
    let r0 = cubic_row_pair(header, n, 0u, u);
    var r1 = z;
    var r2 = z;
    var r3 = z;
    if (m >= 1u) { r1 = cubic_row_pair(header, n, 1u, u); }
    if (m >= 2u) { r2 = cubic_row_pair(header, n, 2u, u); }
    if (m >= 3u) { r3 = cubic_row_pair(header, n, 3u, u); }
    let a = cubic_pair(m, r0.lo, r1.lo, r2.lo, r3.lo, v);
    let b = cubic_pair(m, r0.hi, r1.hi, r2.hi, r3.hi, v);
    return compose_surface(n, m, a, b, u, v);
}

// Position and partials of the centred, scaled patch at (u, v), and by how much
// the partials' rounding is smaller than that of the coordinates
// (w_lo w_hi / w^2 of their pairs: 1 for polynomial patches, as small as
// the weight ratio next to a heavy corner, where the partials are short).
struct SurfacePoint {
    position: vec3<f32>,
    du: vec3<f32>,
    dv: vec3<f32>,
    duv: vec3<f32>,
    du_scale: f32,
    dv_scale: f32,
}

fn surface_point(header: PatchHeader, u: f32, v: f32) -> SurfacePoint {
    let n = header.shape & 0xffu;
    let m = (header.shape >> 8u) & 0xffu;
    if (n <= 3u && m <= 3u) {
        return surface_point_low_degree(header, u, v);
    }
    // Each row's pair at u: its low points, and its high ones.
    var lows: array<vec4<f32>, PATCH_MAX_POINTS>;
    var highs: array<vec4<f32>, PATCH_MAX_POINTS>;
    var row: array<vec4<f32>, PATCH_MAX_POINTS>;
    let su = 1.0 - u;
    for (var j = 0u; j <= m; j++) {
        for (var i = 0u; i <= n; i++) {
            row[i] = centred_control(header, i, j);
        }
        for (var level = n; level > 1u; level--) {
            for (var i = 0u; i < level; i++) {
                row[i] = su * row[i] + u * row[i + 1u];
            }
        }
        lows[j] = row[0];
        highs[j] = select(row[0], row[1], n >= 1u);
    }
    // Both columns to their pairs in one recursion (one inlined copy, see
    // shade).
    let sv = 1.0 - v;
    for (var level = m; level > 1u; level--) {
        for (var i = 0u; i < level; i++) {
            lows[i] = sv * lows[i] + v * lows[i + 1u];
            highs[i] = sv * highs[i] + v * highs[i + 1u];
        }
    }
    let a = Pair4(lows[0], select(lows[0], lows[1], m >= 1u));
    let b = Pair4(highs[0], select(highs[0], highs[1], m >= 1u));
    return compose_surface(n, m, a, b, u, v);
}

// A point of the centred, scaled patch and its unit normal.
struct Shaded {
    position: vec3<f32>,
    normal: vec3<f32>,
}

// The position at (u, v) and the unit normal, with the limit
// sign(v - v0) S_uv x S_v (or sign(u - u0) S_u x S_uv) where a boundary row
// (column) collapses, and a step into the patch where it is not resolved
// (both partials vanish, or rounding could make the cross product pure
// noise); where neither is resolved, the better of the two.
// surface_point has a single call site, in the loop: software drivers
// compile every inlined copy of it, and each copy costs seconds of
// compilation on lavapipe.
fn shade(header: PatchHeader, u: f32, v: f32) -> Shaded {
    var out = Shaded(vec3<f32>(0.0), vec3<f32>(0.0, 0.0, 1.0));
    var at_u = u;
    var at_v = v;
    var best_confidence = 0.0;
    for (var attempt = 0u; attempt < 2u; attempt++) {
        let p = surface_point(header, at_u, at_v);
        if (attempt == 0u) {
            out.position = p.position;
        }
        let candidate = normal_candidate(header, p, at_u, at_v);
        if (candidate.w > best_confidence) {
            best_confidence = candidate.w;
            out.normal = candidate.xyz;
        }
        // The noise thresholds are about 4 times the partials' first-order
        // rounding: only below 1/4 may the candidate be noise, and only
        // then is a point 1e-3 away (where the normal may have turned) a
        // better guess.
        if (best_confidence >= 0.25) {
            return out;
        }
        at_u = u + 1e-3 * sign(0.5 - u);
        at_v = v + 1e-3 * sign(0.5 - v);
    }
    return out;
}

// The unit normal from the partials (xyz) and its confidence (w: the cross
// product's length over its rounding bound), or zero
// where it cannot be formed. A partial vanishes on a collapsed boundary
// (known exactly from the host's flags), or where every component is
// within the rounding noise of an f32 de Casteljau on its axis (each axis
// on its own scale, so that a patch stretched along one axis keeps the
// normals its short axes give).
fn normal_candidate(header: PatchHeader, p: SurfacePoint, u: f32, v: f32) -> vec4<f32> {
    // The projected pair's rounding, on the coordinates' scale, shrinks
    // with the partials by w_lo w_hi / w^2.
    let u_noise = p.du_scale * header.partial_noise.xyz;
    let v_noise = p.dv_scale * header.partial_noise.xyz;
    let twist_noise = header.partial_noise.w * header.partial_noise.xyz;
    // Edges whose points are equal (their weights may differ).
    let collapsed = (header.shape >> SHAPE_POINT_COLLAPSED_SHIFT) & 0xfu;
    let on_collapsed_row = (v == 0.0 && (collapsed & 1u) != 0u) || (v == 1.0 && (collapsed & 4u) != 0u);
    let on_collapsed_column = (u == 1.0 && (collapsed & 2u) != 0u) || (u == 0.0 && (collapsed & 8u) != 0u);
    let u_vanishes = on_collapsed_row || all(abs(p.du) <= u_noise);
    let v_vanishes = on_collapsed_column || all(abs(p.dv) <= v_noise);
    if (u_vanishes && v_vanishes) {
        // As noisy as it is (a patch small beside its distance from the
        // origin), a better fallback than +z; zero on a collapsed corner.
        if (on_collapsed_row || on_collapsed_column) {
            return vec4<f32>(0.0);
        }
        return resolved_cross(p.du, u_noise, p.dv, v_noise);
    } else if (on_collapsed_row) {
        // The limit holds on a collapsed boundary only: a partial merely
        // short elsewhere (around a heavy weight) still gives its cross
        // product, at its own confidence.
        let side = select(-1.0, 1.0, v < 0.5);
        return vec4<f32>(side, side, side, 1.0) * resolved_cross(p.duv, twist_noise, p.dv, v_noise);
    } else if (on_collapsed_column) {
        let side = select(-1.0, 1.0, u < 0.5);
        return vec4<f32>(side, side, side, 1.0) * resolved_cross(p.du, u_noise, p.duv, twist_noise);
    }
    return resolved_cross(p.du, u_noise, p.dv, v_noise);
}

// (|a_y b_z| + |a_z b_y|, ...): the cross product with every subtraction
// made an addition of magnitudes.
fn cross_magnitudes(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    let p = abs(a);
    let q = abs(b);
    return vec3<f32>(p.y * q.z + p.z * q.y, p.z * q.x + p.x * q.z, p.x * q.y + p.y * q.x);
}

fn largest_magnitude(a: vec3<f32>) -> f32 {
    return max(max(abs(a.x), abs(a.y)), abs(a.z));
}

// The unit vector along a x b (xyz) and its confidence (w): its length
// over the bound on what the errors e_a, e_b of the components (and the
// cross product's own rounding) move it by; zero where the product is
// zero. Each vector is first scaled to its largest component, and so is
// the product: squares of components near 1e-30 (the short axes of a
// patch 1e30 long) would flush to zero.
fn resolved_cross(a: vec3<f32>, e_a: vec3<f32>, b: vec3<f32>, e_b: vec3<f32>) -> vec4<f32> {
    let size_a = largest_magnitude(a);
    let size_b = largest_magnitude(b);
    if (!(size_a > 0.0 && size_b > 0.0)) {
        return vec4<f32>(0.0);
    }
    // By powers of two (exact): lavapipe's divisions with results near
    // 1e-30 keep only about 12 bits.
    let to_a = vec3<i32>(-frexp(size_a).exp);
    let to_b = vec3<i32>(-frexp(size_b).exp);
    let a1 = ldexp(a, to_a);
    let b1 = ldexp(b, to_b);
    // Relative errors past 1e15 are unresolved anyway; clamped, their
    // products stay finite.
    let ea1 = min(ldexp(e_a, to_a), vec3<f32>(1e15));
    let eb1 = min(ldexp(e_b, to_b), vec3<f32>(1e15));
    let error = cross_magnitudes(a1, eb1) + cross_magnitudes(ea1, b1) + cross_magnitudes(ea1, eb1)
        + cross_magnitudes(a1, b1) * 2.4e-7;
    let n = cross(a1, b1);
    let size_n = largest_magnitude(n);
    if (!(size_n > 0.0)) {
        return vec4<f32>(0.0);
    }
    // Lengths are within sqrt(3) of the largest components; the floor
    // keeps the quotient finite.
    let largest_error = max(1.7320508 * largest_magnitude(error), 1e-30);
    let direction = ldexp(n, vec3<i32>(-frexp(size_n).exp));
    return vec4<f32>(direction / length(direction), size_n / largest_error);
}

// Control point q of boundary edge e, counted in the edge's orientation.
fn edge_control(header: PatchHeader, e: u32, q: u32, count: u32, reversed: bool) -> vec4<f32> {
    let n = header.shape & 0xffu;
    let m = (header.shape >> 8u) & 0xffu;
    let r = select(q, count - 1u - q, reversed);
    switch e {
        case 0u: { return control(header, r, 0u); }
        case 1u: { return control(header, n, r); }
        case 2u: { return control(header, r, m); }
        default: { return control(header, 0u, r); }
    }
}

// Boundary edge e (0: v = 0, 1: u = 1, 2: v = 1, 3: u = 0) at grid line k
// of `segments`, in the orientation the header gives it.
fn edge_point(header: PatchHeader, e: u32, k: u32, segments: u32) -> vec3<f32> {
    let n = header.shape & 0xffu;
    let m = (header.shape >> 8u) & 0xffu;
    let reversed = ((header.shape >> (SHAPE_REVERSED_SHIFT + e)) & 1u) != 0u;
    let along_u = e == 0u || e == 2u;
    let count = select(m, n, along_u) + 1u;
    if (((header.shape >> (SHAPE_COLLAPSED_SHIFT + e)) & 1u) != 0u) {
        // All points equal: the point itself, exactly.
        let h = edge_control(header, e, 0u, count, false);
        return h.xyz / h.w;
    }
    let t = grid_parameter(select(k, segments - k, reversed), segments);
    if (count <= 4u) {
        let z = vec4<f32>(0.0);
        let q0 = edge_control(header, e, 0u, count, reversed);
        let q1 = select(z, edge_control(header, e, min(1u, count - 1u), count, reversed), count >= 2u);
        let q2 = select(z, edge_control(header, e, min(2u, count - 1u), count, reversed), count >= 3u);
        let q3 = select(z, edge_control(header, e, min(3u, count - 1u), count, reversed), count >= 4u);
        let h = cubic_value(count - 1u, q0, q1, q2, q3, t);
        return h.xyz / h.w;
    }
    var points: array<vec4<f32>, PATCH_MAX_POINTS>;
    for (var q = 0u; q < count; q++) {
        points[q] = edge_control(header, e, q, count, reversed);
    }
    let h = de_casteljau(&points, count, t);
    return h.xyz / h.w;
}

// No boundary edge (vertex kernels).
const NO_EDGE: u32 = 4u;

// The invocation's index in the chunk's 2D dispatch.
fn invocation(workgroup: vec3<u32>, lane: u32) -> u32 {
    return (workgroup.y * info.workgroups_x + workgroup.x) * PATCH_WORKGROUP_SIZE + lane;
}

// One invocation per vertex: (k, l) of the patch that holds it.
@compute @workgroup_size(PATCH_WORKGROUP_SIZE)
fn tessellate_vertices(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let g = invocation(workgroup, lane);
    if (g >= info.vertex_count) {
        return;
    }
    // Every patch of a uniform chunk has the same grid: its vertex counts
    // are equal, and the patch of a vertex is a division (a search costs
    // a dependent load per step on software rasterisers).
    let per_patch = (patches[0].grid_u + 1u) * (patches[0].grid_v + 1u);
    let header = patches[min(g / per_patch, info.patch_count - 1u)];
    let local = g - header.first_vertex;
    let row = header.grid_u + 1u;
    let k = local % row;
    let l = local / row;
    let u = grid_parameter(k, header.grid_u);
    let v = grid_parameter(l, header.grid_v);
    // Boundary vertices come from their edge curve (shared with the
    // neighbour, bit for bit): which edge, at which grid line of how many.
    var edge = NO_EDGE;
    var line = k;
    var segments = header.grid_u;
    if (l == 0u) {
        edge = 0u;
    } else if (l == header.grid_v) {
        edge = 2u;
    } else if (k == 0u) {
        edge = 3u;
        line = l;
        segments = header.grid_v;
    } else if (k == header.grid_u) {
        edge = 1u;
        line = l;
        segments = header.grid_v;
    }
    let shaded = shade(header, u, v);
    var position = centred_back(header, shaded.position);
    if (edge != NO_EDGE) {
        position = edge_point(header, edge, line, segments) * header.output_scale;
    }
    write_vertex(g, position, shaded.normal, u, v);
}

// Two triangles per cell, counter-clockwise in (u, v): (a, b, c), (a, c, d)
// with a = (k, l), b = (k + 1, l), c = (k + 1, l + 1), d = (k, l + 1).
@compute @workgroup_size(PATCH_WORKGROUP_SIZE)
fn tessellate_indices(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let c = invocation(workgroup, lane);
    if (c >= info.cell_count) {
        return;
    }
    // The grid is the chunk's (see tessellate_vertices): of the patch's
    // header only its first vertex is read, not the whole struct.
    let grid_u = patches[0].grid_u;
    let cells = grid_u * patches[0].grid_v;
    let owner = min(c / cells, info.patch_count - 1u);
    let local = c - owner * cells;
    let k = local % grid_u;
    let l = local / grid_u;
    let row = grid_u + 1u;
    let a = patches[owner].first_vertex + l * row + k;
    let o = c * 6u;
    indices[o] = a;
    indices[o + 1u] = a + 1u;
    indices[o + 2u] = a + row + 1u;
    indices[o + 3u] = a;
    indices[o + 4u] = a + row + 1u;
    indices[o + 5u] = a + row;
}

// A point of the centred, scaled net in output units: O + 2^c p, the
// low part of O added first so that only the last sum rounds at |O|.
fn centred_back(header: PatchHeader, p: vec3<f32>) -> vec3<f32> {
    return header.origin.xyz + (header.origin_low.xyz + p * header.origin.w);
}

// Writes vertex g: position (output units), unit normal, uv.
fn write_vertex(g: u32, position: vec3<f32>, normal: vec3<f32>, u: f32, v: f32) {
    let o = g * (VERTEX_FLOATS / 4u);
    vertices[o] = vec4<f32>(position, normal.x);
    vertices[o + 1u] = vec4<f32>(normal.yz, u, v);
}

// ---- Adaptive layout ----
// A patch's vertices: the interior grid (K_u - 1) x (K_v - 1), row after
// row, at ((i + 1) / K_u, (j + 1) / K_v); then the boundary ring
// counter-clockwise from (0, 0): E_0 vertices on v = 0, E_1 on u = 1, E_2
// on v = 1 (from u = 1), E_3 on u = 0 (from v = 1). Its triangles: two per
// interior cell, then one strip per side.

// Vertex i of side s's ring (counter-clockwise from the side's first
// corner) as (u, v) and the grid line of its edge curve, counted in the
// curve's own direction.
struct RingPoint {
    uv: vec2<f32>,
    line: u32,
}

fn ring_point(s: u32, i: u32, segments: u32) -> RingPoint {
    switch s {
        case 0u: { return RingPoint(vec2<f32>(grid_parameter(i, segments), 0.0), i); }
        case 1u: { return RingPoint(vec2<f32>(1.0, grid_parameter(i, segments)), i); }
        case 2u: { return RingPoint(vec2<f32>(grid_parameter(segments - i, segments), 1.0), segments - i); }
        default: { return RingPoint(vec2<f32>(0.0, grid_parameter(segments - i, segments)), segments - i); }
    }
}

@compute @workgroup_size(PATCH_WORKGROUP_SIZE)
fn tessellate_adaptive_vertices(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let g = invocation(workgroup, lane);
    if (g >= info.vertex_count) {
        return;
    }
    let header = patches[patch_of(g, FIRST_VERTEX)];
    let local = g - header.first_vertex;
    let row = header.grid_u - 1u;
    let interior = row * (header.grid_v - 1u);
    // Where the vertex is; ring vertices also say which edge curve holds
    // them (one call site each for shade and edge_point, see shade).
    var uv: vec2<f32>;
    var edge = NO_EDGE;
    var line = 0u;
    var segments = 1u;
    if (local < interior) {
        uv = vec2<f32>(
            grid_parameter(local % row + 1u, header.grid_u),
            grid_parameter(local / row + 1u, header.grid_v),
        );
    } else {
        var i = local - interior;
        var s = 0u;
        while (s < 3u && i >= header.edges[s]) {
            i -= header.edges[s];
            s++;
        }
        let ring = ring_point(s, i, header.edges[s]);
        uv = ring.uv;
        edge = s;
        line = ring.line;
        segments = header.edges[s];
    }
    let shaded = shade(header, uv.x, uv.y);
    var position = centred_back(header, shaded.position);
    if (edge != NO_EDGE) {
        position = edge_point(header, edge, line, segments) * header.output_scale;
    }
    write_vertex(g, position, shaded.normal, uv.x, uv.y);
}

// The interior count along side s: K_u for 0 and 2, K_v for 1 and 3.
fn along(header: PatchHeader, s: u32) -> u32 {
    return select(header.grid_v, header.grid_u, s % 2u == 0u);
}

// Inner vertex p of side s's strip, counter-clockwise (patch-local index).
fn strip_inner(header: PatchHeader, s: u32, p: u32) -> u32 {
    let row = header.grid_u - 1u;
    let last_u = header.grid_u - 2u;
    let last_v = header.grid_v - 2u;
    switch s {
        case 0u: { return p; }
        case 1u: { return p * row + last_u; }
        case 2u: { return last_v * row + last_u - p; }
        default: { return (last_v - p) * row; }
    }
}

// The strip merges the edge's vertices (parameters i / E, i = 0..E) with
// the inner row's ((p + 1) / K, p = 0..K-2), edge first on a tie. Its
// step t advances one of them; this is the position in that order of edge
// vertex i's arrival: i - 1 plus the inner arrivals q / K (q = 2..K-1)
// strictly before i / E.
fn edge_arrival(i: u32, e: u32, k: u32) -> u32 {
    let below = (i * k - 1u) / e;
    return i - 1u + min(below, k - 1u) - min(below, 1u);
}

@compute @workgroup_size(PATCH_WORKGROUP_SIZE)
fn tessellate_adaptive_indices(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let t = invocation(workgroup, lane);
    if (t >= info.cell_count) {
        return;
    }
    let header = patches[patch_of(t, FIRST_CELL)];
    var local = t - header.first_cell;
    let base = header.first_vertex;
    let row = header.grid_u - 1u;
    let cells_u = header.grid_u - 2u;
    let interior = 2u * cells_u * (header.grid_v - 2u);
    let o = t * 3u;
    if (local < interior) {
        // (a, b, c) or (a, c, d), as the uniform grid splits a cell.
        let cell = local / 2u;
        let a = base + (cell / cells_u) * row + cell % cells_u;
        let first = local % 2u == 0u;
        indices[o] = a;
        indices[o + 1u] = select(a + row + 1u, a + 1u, first);
        indices[o + 2u] = select(a + row, a + row + 1u, first);
        return;
    }
    local -= interior;
    let ring_start = base + row * (header.grid_v - 1u);
    let ring_len = header.edges[0] + header.edges[1] + header.edges[2] + header.edges[3];
    var s = 0u;
    var side_start = 0u;
    while (s < 3u && local >= header.edges[s] + along(header, s) - 2u) {
        local -= header.edges[s] + along(header, s) - 2u;
        side_start += header.edges[s];
        s++;
    }
    let e = header.edges[s];
    let k = along(header, s);
    // The last edge vertex to arrive at or before step `local`.
    var lo = 0u;
    var hi = e + 1u;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (edge_arrival(mid, e, k) <= local) { lo = mid; } else { hi = mid; }
    }
    let outer = ring_start + (side_start + lo) % ring_len;
    if (lo >= 1u && edge_arrival(lo, e, k) == local) {
        // The edge advances from vertex lo - 1 to lo.
        indices[o] = ring_start + (side_start + lo - 1u) % ring_len;
        indices[o + 1u] = outer;
        indices[o + 2u] = base + strip_inner(header, s, local - (lo - 1u));
    } else {
        // The inner row advances from p to p + 1.
        let p = local - lo;
        indices[o] = outer;
        indices[o + 1u] = base + strip_inner(header, s, p + 1u);
        indices[o + 2u] = base + strip_inner(header, s, p);
    }
}
