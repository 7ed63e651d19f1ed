// Implicit curves f(x, y) = 0: the bulk sign test and the three passes of
// chain coding (node values, count the crossing cells, write them). The
// host prepends the functions generated from the expression,
// implicit_value(p) and implicit_jet(p) (see src/implicit/wgsl.rs), and
// the constant IMPLICIT_WORKGROUP_SIZE.
//
// Undefined values travel as NaN bit patterns through storage only; no
// arithmetic ever touches them (bit tests decide), since NaN's behaviour
// in arithmetic is undefined on some drivers.

struct ImplicitInfo {
    // Grid: the bounds' lower corner and size.
    origin: vec2<f32>,
    extent: vec2<f32>,
    // Grid: cells along x and y of the whole grid.
    cells_x: u32,
    cells_y: u32,
    // Grid: the first cell row of this band, and its rows.
    first_row: u32,
    rows: u32,
    // Items of this dispatch (points, nodes or cells).
    count: u32,
    workgroups_x: u32,
    // Sign test: the distance band of "on".
    eps: f32,
    // Write pass: crossing records the output holds.
    capacity: u32,
    // Count pass: cell indices the list (output) holds; write pass: 1
    // when it runs over that list (in input) instead of every cell.
    list_capacity: u32,
    listed: u32,
}

@group(0) @binding(0) var<uniform> info: ImplicitInfo;
// Points (x, y as f32 bits) for the sign test; the list of crossing
// cells for the write pass.
@group(0) @binding(1) var<storage, read> input: array<u32>;
@group(0) @binding(2) var<storage, read_write> values: array<u32>;
@group(0) @binding(3) var<storage, read_write> counters: array<atomic<u32>, 4>;
@group(0) @binding(4) var<storage, read_write> output: array<u32>;

const UNDEFINED_BITS: u32 = 0x7fc00000u;
// Bisection steps on a crossed edge: the bracket shrinks to 2^-20 of the
// edge before the final interpolation.
const REFINE_STEPS: u32 = 20u;

fn item_index(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * info.workgroups_x * IMPLICIT_WORKGROUP_SIZE;
}

// Node (i, j) of the grid, mirroring Grid::node (exact at the far edge).
fn grid_node(i: u32, j: u32) -> vec2<f32> {
    var p = info.origin + info.extent * vec2<f32>(f32(i) / f32(info.cells_x), f32(j) / f32(info.cells_y));
    if (i == info.cells_x) { p.x = info.origin.x + info.extent.x; }
    if (j == info.cells_y) { p.y = info.origin.y + info.extent.y; }
    return p;
}

fn is_defined(bits: u32) -> bool {
    return (bits & 0x7f800000u) != 0x7f800000u;
}

// Four points a workgroup item: one byte of class each (0 inside,
// 1 outside, 2 on, 3 undefined), packed little-end first.
@compute @workgroup_size(IMPLICIT_WORKGROUP_SIZE)
fn classify_points(@builtin(global_invocation_id) gid: vec3<u32>) {
    let word = item_index(gid);
    let first = word * 4u;
    if (first >= info.count) { return; }
    var packed = 0u;
    for (var k = 0u; k < 4u; k++) {
        let index = first + k;
        var code = 3u;
        if (index < info.count) {
            let p = vec2<f32>(bitcast<f32>(input[2u * index]), bitcast<f32>(input[2u * index + 1u]));
            let jet = implicit_jet(p);
            if (jet.ok) {
                let grad_norm = length(jet.grad);
                if (abs(jet.value) <= info.eps * grad_norm) {
                    code = 2u;
                } else if (jet.value < 0.0) {
                    code = 0u;
                } else {
                    code = 1u;
                }
            }
        }
        packed = packed | (code << (8u * k));
    }
    output[word] = packed;
}

// f at every node of the band: (rows + 1) x (cells_x + 1) values.
@compute @workgroup_size(IMPLICIT_WORKGROUP_SIZE)
fn grid_values(@builtin(global_invocation_id) gid: vec3<u32>) {
    let index = item_index(gid);
    if (index >= info.count) { return; }
    let row = info.cells_x + 1u;
    let i = index % row;
    let j = info.first_row + index / row;
    let r = implicit_value(grid_node(i, j));
    values[index] = select(UNDEFINED_BITS, bitcast<u32>(r.value), r.ok);
}

// The corner values of band cell (i, local row jj), counter-clockwise from
// the lower left.
fn corner_bits(i: u32, jj: u32) -> vec4<u32> {
    let row = info.cells_x + 1u;
    let below = jj * row + i;
    let above = below + row;
    return vec4<u32>(values[below], values[below + 1u], values[above + 1u], values[above]);
}

fn negative_corners(bits: vec4<u32>) -> u32 {
    var code = 0u;
    for (var k = 0u; k < 4u; k++) {
        if (bitcast<f32>(bits[k]) < 0.0) { code = code | (1u << k); }
    }
    return code;
}

// counters[0]: crossing cells, listed in output while list_capacity
// lasts, so that the write pass visits only them; counters[1]: skipped
// cells (a corner undefined); counters[2]: the write pass's next record.
@compute @workgroup_size(IMPLICIT_WORKGROUP_SIZE)
fn cells_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let index = item_index(gid);
    if (index >= info.count) { return; }
    let bits = corner_bits(index % info.cells_x, index / info.cells_x);
    if (!(is_defined(bits.x) && is_defined(bits.y) && is_defined(bits.z) && is_defined(bits.w))) {
        atomicAdd(&counters[1], 1u);
        return;
    }
    let code = negative_corners(bits);
    if (code != 0u && code != 15u) {
        let slot = atomicAdd(&counters[0], 1u);
        if (slot < info.list_capacity) { output[slot] = index; }
    }
}

// Where f crosses zero between a (value fa) and b (value fb), as a
// fraction from a: bisection, then linear interpolation in the bracket. An
// undefined point counts as non-negative, like a node.
fn refine_edge(a: vec2<f32>, b: vec2<f32>, fa: f32, fb: f32) -> f32 {
    var lo = 0.0;
    var hi = 1.0;
    var flo = fa;
    var fhi = fb;
    let lo_negative = fa < 0.0;
    for (var k = 0u; k < REFINE_STEPS; k++) {
        let t = 0.5 * (lo + hi);
        let r = implicit_value(a + (b - a) * t);
        let v = select(1.1754944e-38, r.value, r.ok);
        if ((v < 0.0) == lo_negative) {
            lo = t;
            flo = v;
        } else {
            hi = t;
            fhi = v;
        }
    }
    let d = flo - fhi;
    var t = 0.5 * (lo + hi);
    if (d != 0.0) { t = lo + (hi - lo) * clamp(flo / d, 0.0, 1.0); }
    // A sign change where |f| stays large is a pole or a jump, not a
    // crossing (DISCONTINUITY_RATIO, as in the reference): flagged by a
    // negative result.
    let r = implicit_value(a + (b - a) * t);
    if (!r.ok || !(abs(r.value) <= DISCONTINUITY_RATIO * max(abs(fa), abs(fb)))) { return -1.0; }
    return t;
}

// One record of six words per crossing cell: the cell (i + j cells_x),
// the negative corners in bits 0-3, the centre's sign in bit 4, a pole or
// jump in bit 5 (the host skips the cell), and the
// cut of each crossed edge (bottom, right, top, left; from its lower
// node) as f32 bits.
@compute @workgroup_size(IMPLICIT_WORKGROUP_SIZE)
fn cells_write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = item_index(gid);
    if (item >= info.count) { return; }
    var index = item;
    if (info.listed == 1u) { index = input[item]; }
    let i = index % info.cells_x;
    let jj = index / info.cells_x;
    let bits = corner_bits(i, jj);
    if (!(is_defined(bits.x) && is_defined(bits.y) && is_defined(bits.z) && is_defined(bits.w))) {
        return;
    }
    let code = negative_corners(bits);
    if (code == 0u || code == 15u) { return; }
    let slot = atomicAdd(&counters[2], 1u);
    if (slot >= info.capacity) { return; }
    let j = info.first_row + jj;
    let corner = array<vec2<f32>, 4>(grid_node(i, j), grid_node(i + 1u, j), grid_node(i + 1u, j + 1u), grid_node(i, j + 1u));
    let value = vec4<f32>(bitcast<f32>(bits.x), bitcast<f32>(bits.y), bitcast<f32>(bits.z), bitcast<f32>(bits.w));
    var flags = code;
    if (code == 5u || code == 10u) {
        let centre = implicit_value(0.5 * (corner[0] + corner[2]));
        var centre_value = 0.25 * (value.x + value.y + value.z + value.w);
        if (centre.ok) { centre_value = centre.value; }
        if (centre_value < 0.0) { flags = flags | 16u; }
    }
    var cut = vec4<f32>(0.0);
    let negative = vec4<bool>((code & 1u) != 0u, (code & 2u) != 0u, (code & 4u) != 0u, (code & 8u) != 0u);
    if (negative.x != negative.y) { cut.x = refine_edge(corner[0], corner[1], value.x, value.y); }
    if (negative.y != negative.z) { cut.y = refine_edge(corner[1], corner[2], value.y, value.z); }
    if (negative.w != negative.z) { cut.z = refine_edge(corner[3], corner[2], value.w, value.z); }
    if (negative.x != negative.w) { cut.w = refine_edge(corner[0], corner[3], value.x, value.w); }
    if (min(min(cut.x, cut.y), min(cut.z, cut.w)) < 0.0) { flags = flags | 32u; }
    let base = slot * 6u;
    output[base] = i + j * info.cells_x;
    output[base + 1u] = flags;
    output[base + 2u] = bitcast<u32>(cut.x);
    output[base + 3u] = bitcast<u32>(cut.y);
    output[base + 4u] = bitcast<u32>(cut.z);
    output[base + 5u] = bitcast<u32>(cut.w);
}
