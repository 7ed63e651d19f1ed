// Per-curve jobs over Bézier curves of any degree up to CURVE_MAX_POINTS - 1:
// arc length (fixed-order Gauss-Legendre), arc-length parameters, and the
// two passes of adaptive flattening (count, then write). One invocation
// per curve. Control points arrive translated (P0 at the origin) and
// scaled by a power of two, in homogeneous form (w x, w y, w z, w q, w).

struct CurvesInfo {
    curve_count: u32,
    workgroups_x: u32,
    // A curve's flattening stops counting past this many segments.
    max_segments: u32,
    _pad: u32,
}

struct CurveHeader {
    first_point: u32,
    degree: u32,
    dimension: u32,
    rational: u32,
    // Flattening: first vertex (chunk-local); parameters: first sample.
    output_offset: u32,
    // Parameters: samples; flattening: first output scalar (chunk-local).
    output_count: u32,
    _pad0: u32,
    _pad1: u32,
    // Local units, with the f32 margin already taken off.
    tolerance: f32,
    // World = origin + scale * local.
    scale: f32,
    _pad2: f32,
    _pad3: f32,
    origin: vec4<f32>,
    // The f32 rounding of the last control point, written as the last vertex.
    end_point: vec4<f32>,
}

@group(0) @binding(0) var<uniform> info: CurvesInfo;
@group(0) @binding(1) var<storage, read> headers: array<CurveHeader>;
@group(0) @binding(2) var<storage, read> points: array<f32>;
@group(0) @binding(3) var<storage, read_write> counts: array<u32>;
@group(0) @binding(4) var<storage, read_write> output: array<f32>;
@group(0) @binding(5) var<storage, read_write> vertex_params: array<f32>;

var<private> ctrl: array<vec4<f32>, CURVE_MAX_POINTS>;
var<private> ctrl_w: array<f32, CURVE_MAX_POINTS>;
// Polynomial curves: the hodograph n (P_{i+1} - P_i).
var<private> hodo: array<vec4<f32>, CURVE_MAX_POINTS>;
var<private> work: array<vec4<f32>, CURVE_MAX_POINTS>;
var<private> work_w: array<f32, CURVE_MAX_POINTS>;
var<private> piece: array<vec4<f32>, CURVE_MAX_POINTS>;
var<private> piece_w: array<f32, CURVE_MAX_POINTS>;
// Polynomial curves: the second-derivative curve n (n-1) Δ²P_i (degree
// n - 2), its largest coefficient, and its piece on [a, b].
var<private> second: array<vec4<f32>, CURVE_MAX_POINTS>;
var<private> second_max: f32;
var<private> second_piece: array<vec4<f32>, CURVE_MAX_POINTS>;

fn curve_index(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * info.workgroups_x * CURVES_WORKGROUP_SIZE;
}

fn load_curve(h: CurveHeader) {
    let n = h.degree;
    for (var i = 0u; i <= n; i++) {
        let k = (h.first_point + i) * 5u;
        ctrl[i] = vec4<f32>(points[k], points[k + 1u], points[k + 2u], points[k + 3u]);
        ctrl_w[i] = points[k + 4u];
    }
    if (h.rational == 0u) {
        for (var i = 0u; i < n; i++) {
            hodo[i] = f32(n) * (ctrl[i + 1u] - ctrl[i]);
        }
        second_max = 0.0;
        for (var i = 0u; i + 2u <= n; i++) {
            second[i] = f32(n * (n - 1u)) * (ctrl[i + 2u] - 2.0 * ctrl[i + 1u] + ctrl[i]);
            second_max = max(second_max, length(second[i]));
        }
    }
}

// u's multiples: gamma_k = k u / (1 - k u).
fn gamma(k: u32) -> f32 {
    let ku = f32(k) * 5.9604645e-8;
    return ku / (1.0 - ku);
}

// The piece of the second-derivative curve on [a, b], by the same two
// in-place splits as `curve::flatten::subcurve`. Subdividing C'' itself
// (rather than differencing the piece's points) keeps its f32 error
// relative to |C''|, not to the curve's extent.
fn load_second_piece(m: u32, a: f32, b: f32) {
    for (var i = 0u; i <= m; i++) {
        second_piece[i] = second[i];
    }
    for (var level = 1u; level <= m; level++) {
        for (var i = m; i >= level; i--) {
            second_piece[i] = (1.0 - b) * second_piece[i - 1u] + b * second_piece[i];
        }
    }
    var r = 0.0;
    if (b > 0.0) {
        r = a / b;
    }
    for (var level = 1u; level <= m; level++) {
        for (var i = 0u; i + level <= m; i++) {
            second_piece[i] = (1.0 - r) * second_piece[i] + r * second_piece[i + 1u];
        }
    }
}

// |C'(t)|: de Casteljau on the hodograph (polynomial), or on the
// homogeneous points and the quotient rule R' = (N' - R W') / W.
fn speed(h: CurveHeader, t: f32) -> f32 {
    let n = h.degree;
    if (n == 0u) {
        return 0.0;
    }
    let s = 1.0 - t;
    if (h.rational == 0u) {
        for (var i = 0u; i < n; i++) {
            work[i] = hodo[i];
        }
        for (var level = n - 1u; level > 0u; level--) {
            for (var i = 0u; i < level; i++) {
                work[i] = s * work[i] + t * work[i + 1u];
            }
        }
        return length(work[0]);
    }
    for (var i = 0u; i <= n; i++) {
        work[i] = ctrl[i];
        work_w[i] = ctrl_w[i];
    }
    for (var level = n; level > 1u; level--) {
        for (var i = 0u; i < level; i++) {
            work[i] = s * work[i] + t * work[i + 1u];
            work_w[i] = s * work_w[i] + t * work_w[i + 1u];
        }
    }
    let w = s * work_w[0] + t * work_w[1];
    let p = (s * work[0] + t * work[1]) / w;
    let dn = f32(n) * (work[1] - work[0]);
    let dw = f32(n) * (work_w[1] - work_w[0]);
    return length((dn - p * dw) / w);
}

// ∫_a^b |C'| by the 8-point Gauss-Legendre rule.
fn gauss_legendre(h: CurveHeader, a: f32, b: f32) -> f32 {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    var sum = 0.0;
    sum += GL_WEIGHT_0 * (speed(h, mid - half * GL_NODE_0) + speed(h, mid + half * GL_NODE_0));
    sum += GL_WEIGHT_1 * (speed(h, mid - half * GL_NODE_1) + speed(h, mid + half * GL_NODE_1));
    sum += GL_WEIGHT_2 * (speed(h, mid - half * GL_NODE_2) + speed(h, mid + half * GL_NODE_2));
    sum += GL_WEIGHT_3 * (speed(h, mid - half * GL_NODE_3) + speed(h, mid + half * GL_NODE_3));
    return sum * half;
}

// One invocation per piece of the fixed-order rule: `counts` holds
// (curve, piece) pairs and the header's `output_count` the curve's piece
// count (chosen on the host). Long loops in one invocation lost work on
// lavapipe, so each invocation stays short.
@compute @workgroup_size(CURVES_WORKGROUP_SIZE)
fn arc_length(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = curve_index(gid);
    if (item >= info.curve_count) {
        return;
    }
    let h = headers[counts[2u * item]];
    let k = counts[2u * item + 1u];
    let m = h.output_count;
    load_curve(h);
    // Local units: the host scales back and sums in f64.
    output[item] = gauss_legendre(h, f32(k) / f32(m), f32(k + 1u) / f32(m));
}

// Parameters at equal arc length, one invocation per sample: `counts`
// holds (curve, sample, first table entry) triples, the header the piece
// count (`output_count`) and the samples (`output_offset`), and
// `vertex_params` the
// curves' cumulative piece lengths (local units, from the arc-length
// stage); Newton on s(t) - target inside the sample's piece, bisection
// when a step leaves the bracket.
@compute @workgroup_size(CURVES_WORKGROUP_SIZE)
fn arc_length_params(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = curve_index(gid);
    if (item >= info.curve_count) {
        return;
    }
    let h = headers[counts[3u * item]];
    let j = counts[3u * item + 1u];
    let first = counts[3u * item + 2u];
    let m = h.output_count;
    let samples = h.output_offset;
    load_curve(h);
    let total = vertex_params[first + m];
    var t = 0.0;
    if (j + 1u == samples && j > 0u) {
        t = 1.0;
    } else if (j > 0u && total > 0.0) {
        let target_length = total * f32(j) / f32(samples - 1u);
        // The last piece whose start is below the target.
        var k = 0u;
        for (var q = 1u; q < m; q++) {
            if (vertex_params[first + q] < target_length) {
                k = q;
            }
        }
        var lo = f32(k) / f32(m);
        var hi = f32(k + 1u) / f32(m);
        let start = lo;
        let width = vertex_params[first + k + 1u] - vertex_params[first + k];
        let wanted = target_length - vertex_params[first + k];
        t = lo + (hi - lo) * select(0.0, wanted / width, width > 0.0);
        for (var iteration = 0u; iteration < NEWTON_STEPS; iteration++) {
            let f = gauss_legendre(h, start, t) - wanted;
            if (f > 0.0) {
                hi = t;
            } else {
                lo = t;
            }
            let v = speed(h, t);
            let newton = t - f / v;
            // Inclusive: a converged step lands on a bracket end.
            if (v > 0.0 && newton >= lo && newton <= hi) {
                t = newton;
            } else {
                t = 0.5 * (lo + hi);
            }
        }
    }
    output[item] = t;
}

// Newton from the in-piece linear guess; bisection where it leaves the bracket.
const NEWTON_STEPS: u32 = 6u;

// ---- flattening ----

// The piece [a, b] of the curve into `piece` by two de Casteljau splits.
fn load_piece(n: u32, a: f32, b: f32) {
    for (var i = 0u; i <= n; i++) {
        work[i] = ctrl[i];
        work_w[i] = ctrl_w[i];
    }
    // Left part [0, b]: the first point of every level.
    piece[0] = work[0];
    piece_w[0] = work_w[0];
    let sb = 1.0 - b;
    for (var level = n; level > 0u; level--) {
        for (var i = 0u; i < level; i++) {
            work[i] = sb * work[i] + b * work[i + 1u];
            work_w[i] = sb * work_w[i] + b * work_w[i + 1u];
        }
        piece[n + 1u - level] = work[0];
        piece_w[n + 1u - level] = work_w[0];
    }
    // Its right part from a / b: the last point of every level.
    var r = 0.0;
    if (b > 0.0) {
        r = a / b;
    }
    let sr = 1.0 - r;
    for (var i = 0u; i <= n; i++) {
        work[i] = piece[i];
        work_w[i] = piece_w[i];
    }
    piece[n] = work[n];
    piece_w[n] = work_w[n];
    for (var level = n; level > 0u; level--) {
        for (var i = 0u; i < level; i++) {
            work[i] = sr * work[i] + r * work[i + 1u];
            work_w[i] = sr * work_w[i] + r * work_w[i + 1u];
        }
        piece[level - 1u] = work[level - 1u];
        piece_w[level - 1u] = work_w[level - 1u];
    }
    for (var i = 0u; i <= n; i++) {
        piece[i] = piece[i] / piece_w[i];
    }
}

fn distance_to_segment(p: vec4<f32>, a: vec4<f32>, b: vec4<f32>) -> f32 {
    let ab = b - a;
    let ap = p - a;
    let len2 = dot(ab, ab);
    var s = 0.0;
    if (len2 > 0.0) {
        s = clamp(dot(ap, ab) / len2, 0.0, 1.0);
    }
    return length(ap - s * ab);
}

fn perpendicular(v: vec4<f32>, unit: vec4<f32>) -> f32 {
    return length(v - dot(v, unit) * unit);
}

struct Check {
    holds: bool,
    bound: f32,
}

// The bounds of `curve::flatten`, on the piece in `piece` (Euclidean).
fn check_piece(h: CurveHeader, a: f32, b: f32) -> Check {
    let n = h.degree;
    let tol = h.tolerance;
    let chord = piece[n] - piece[0];
    let chord_length = length(chord);
    var hull = 0.0;
    for (var i = 1u; i < n; i++) {
        hull = max(hull, distance_to_segment(piece[i], piece[0], piece[n]));
    }
    if (hull <= tol || chord_length == 0.0) {
        return Check(hull <= tol, hull);
    }
    let unit = chord / chord_length;
    var monotone = true;
    for (var i = 0u; i < n; i++) {
        monotone = monotone && dot(piece[i + 1u] - piece[i], unit) >= 0.0;
    }
    var bound = 0.0;
    if (h.rational == 0u) {
        // The piece's C'' in its own parameter is (b - a)^2 C''(t): the
        // bound is (b - a)^2 / 8 max |C''_piece ⊥ T|, plus its f32 error:
        // gamma_{3n+2} of the largest |C''| coefficient, and the chord
        // direction's error (its ends carry delta = 4 gamma_{3n} each).
        let m = n - 2u;
        load_second_piece(m, a, b);
        for (var i = 0u; i <= m; i++) {
            bound = max(bound, perpendicular(second_piece[i], unit));
        }
        let scale = (b - a) * (b - a) / 8.0;
        let delta = 4.0 * gamma(3u * n);
        bound = bound * scale * (1.0 + 4.0 * delta / chord_length)
            + gamma(3u * n + 2u) * second_max * scale;
    } else if (n == 2u) {
        let w = piece_w[1] / sqrt(piece_w[0] * piece_w[2]);
        bound = w / (1.0 + w) * perpendicular(piece[1] - piece[0], unit);
    } else {
        return Check(false, hull);
    }
    if (monotone) {
        return Check(bound <= tol, bound);
    }
    return Check(false, max(hull, bound));
}

fn check_interval(h: CurveHeader, a: f32, b: f32) -> Check {
    load_piece(h.degree, a, b);
    return check_piece(h, a, b);
}

// The parametric (Wang) count of the piece in `piece`: n (n-1) / 8 max|Δ²Q|.
fn parametric_parts(h: CurveHeader) -> u32 {
    let n = h.degree;
    var m = 0.0;
    for (var i = 0u; i + 2u <= n; i++) {
        m = max(m, length(piece[i + 2u] - 2.0 * piece[i + 1u] + piece[i]));
    }
    return max(1u, u32(ceil(sqrt(f32(n * (n - 1u)) / 8.0 * m / h.tolerance))));
}

fn emit(h: CurveHeader, write: bool, count: u32, t: f32) {
    if (!write) {
        return;
    }
    let k = h.output_offset + count;
    vertex_params[k] = t;
    var p = h.end_point;
    if (t < 1.0) {
        // The piece ends at C(t): its last control point.
        p = h.origin + h.scale * piece[h.degree];
    }
    for (var c = 0u; c < h.dimension; c++) {
        output[h.output_count + count * h.dimension + c] = p[c];
    }
}

// The greedy march of `curve::flatten` (the same steps in f32). Returns the
// number of segments; writes the vertices when `write`.
fn march(h: CurveHeader, write: bool) -> u32 {
    let n = h.degree;
    // Vertex 0: the first control point.
    if (write) {
        let k = h.output_offset;
        vertex_params[k] = 0.0;
        for (var c = 0u; c < h.dimension; c++) {
            output[h.output_count + c] = h.origin[c];
        }
    }
    if (n <= 1u) {
        emit(h, write, 1u, 1.0);
        return 1u;
    }
    var wang = 0.0;
    for (var i = 0u; i + 2u <= n; i++) {
        wang = max(wang, length(ctrl[i + 2u] - 2.0 * ctrl[i + 1u] + ctrl[i]));
    }
    let first = max(1.0, ceil(sqrt(f32(n * (n - 1u)) / (8.0 * h.tolerance) * wang)));
    var step = 1.0 / min(first, f32(info.max_segments));
    var a = 0.0;
    var count = 0u;
    var tries = FLATTEN_MAX_SHRINKS;
    if (h.rational != 0u) {
        tries = FLATTEN_MAX_RATIONAL_SHRINKS;
    }
    while (a < 1.0 && count <= info.max_segments) {
        var piece_step = min(step, 1.0 - a);
        var done = false;
        var b = 1.0;
        for (var attempt = 0u; attempt < tries; attempt++) {
            b = select(a + piece_step, 1.0, a + piece_step >= 1.0);
            let verdict = check_interval(h, a, b);
            if (verdict.holds) {
                if (b < 1.0 && verdict.bound < 0.8 * h.tolerance) {
                    var grow = 4.0;
                    if (verdict.bound > 0.0) {
                        grow = min(4.0, 0.97 * sqrt(h.tolerance / verdict.bound));
                    }
                    let longer = select(a + piece_step * grow, 1.0, a + piece_step * grow >= 1.0);
                    if (check_interval(h, a, longer).holds) {
                        b = longer;
                    } else {
                        // Reload the accepted piece for its end point.
                        load_piece(n, a, b);
                    }
                }
                done = true;
                break;
            }
            var shrink = 0.5;
            if (verdict.bound > 0.0) {
                shrink = clamp(0.97 * sqrt(h.tolerance / verdict.bound), 0.25, 0.9);
            }
            piece_step *= shrink;
            if (a + piece_step <= a) {
                // Below the resolution of t: accept the smallest piece.
                break;
            }
        }
        if (!done && h.rational == 0u && a + piece_step > a) {
            // Cut by the parametric bound, which needs no check.
            b = min(a + piece_step, 1.0);
            load_piece(n, a, b);
            let parts = parametric_parts(h);
            for (var q = 1u; q <= parts && count <= info.max_segments; q++) {
                let t = select(a + (b - a) * (f32(q) / f32(parts)), b, q == parts);
                if (write) {
                    load_piece(n, a, t);
                }
                count++;
                emit(h, write, count, t);
            }
        } else {
            if (!done) {
                b = select(a + piece_step, 1.0, a + piece_step >= 1.0);
                if (b <= a) {
                    b = min(1.0, a + 1.0e-7);
                }
                load_piece(n, a, b);
            }
            count++;
            emit(h, write, count, b);
        }
        step = max(b - a, 1.0e-7);
        a = b;
    }
    return count;
}

@compute @workgroup_size(CURVES_WORKGROUP_SIZE)
fn flatten_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let index = curve_index(gid);
    if (index >= info.curve_count) {
        return;
    }
    let h = headers[index];
    load_curve(h);
    counts[index] = march(h, false);
}

@compute @workgroup_size(CURVES_WORKGROUP_SIZE)
fn flatten_write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let index = curve_index(gid);
    if (index >= info.curve_count) {
        return;
    }
    let h = headers[index];
    load_curve(h);
    let written = march(h, true);
    counts[index] = written;
}

// ---- differential geometry ----

// One invocation per sample: `counts` holds (curve, sample) pairs and
// `vertex_params` the sample's parameter. Writes DIFFERENTIAL_FLOATS floats:
// the unit tangent (4), the normal (4), and, for C' and C'' divided by m
// (the larger's largest component), the curvature's numerator (the signed
// cross product in 2D, |C' x C''| otherwise), the speed |C'| and m; the
// host divides (κ = numerator / speed^3 / m, infinite at a cusp).
@compute @workgroup_size(CURVES_WORKGROUP_SIZE)
fn differential(@builtin(global_invocation_id) gid: vec3<u32>) {
    let item = curve_index(gid);
    if (item >= info.curve_count) {
        return;
    }
    let h = headers[counts[2u * item]];
    let sample = counts[2u * item + 1u];
    let t = vertex_params[item];
    let n = h.degree;
    load_curve(h);
    for (var i = 0u; i <= n; i++) {
        work[i] = ctrl[i];
        work_w[i] = ctrl_w[i];
    }
    // De Casteljau with the derivatives read off the last levels:
    // N' = n (b1 - b0) at level 1, N'' = n (n-1) (b2 - 2 b1 + b0) at level 2.
    let s = 1.0 - t;
    var first = vec4<f32>(0.0);
    var first_w = 0.0;
    var second = vec4<f32>(0.0);
    var second_w = 0.0;
    for (var level = n; level > 0u; level--) {
        if (level == 2u) {
            let nn = f32(n * (n - 1u));
            second = nn * (work[2] - 2.0 * work[1] + work[0]);
            second_w = nn * (work_w[2] - 2.0 * work_w[1] + work_w[0]);
        }
        if (level == 1u) {
            first = f32(n) * (work[1] - work[0]);
            first_w = f32(n) * (work_w[1] - work_w[0]);
        }
        for (var i = 0u; i < level; i++) {
            work[i] = s * work[i] + t * work[i + 1u];
            work_w[i] = s * work_w[i] + t * work_w[i + 1u];
        }
    }
    let w = work_w[0];
    let p = work[0] / w;
    let d1 = (first - p * first_w) / w;
    let d2 = (second - 2.0 * d1 * first_w - p * second_w) / w;
    // Scaled by the larger derivative, as the reference does.
    let m = max(max(abs(d1.x), max(abs(d1.y), max(abs(d1.z), abs(d1.w)))),
                max(abs(d2.x), max(abs(d2.y), max(abs(d2.z), abs(d2.w)))));
    var tangent = vec4<f32>(0.0);
    var normal = vec4<f32>(0.0);
    var numerator = 0.0;
    var speed = 0.0;
    if (m > 0.0) {
        let a = d1 / m;
        let b = d2 / m;
        speed = length(a);
        // Within rounding of zero (relative to C''): a cusp, as on the CPU.
        if (speed <= 64.0 * 1.1920929e-7 * length(b)) {
            speed = 0.0;
        }
        var direction = a;
        if (speed == 0.0) {
            direction = b;
        }
        tangent = direction / length(direction);
        if (h.dimension == 2u) {
            normal = vec4<f32>(-tangent.y, tangent.x, 0.0, 0.0);
            numerator = a.x * b.y - a.y * b.x;
        } else if (h.dimension > 2u) {
            var perpendicular = b - dot(b, tangent) * tangent;
            // Within rounding of zero (C'' along C', a straight stretch),
            // as on the CPU: no normal rather than the direction of noise,
            // and κ = 0.
            if (length(perpendicular) > 64.0 * 1.1920929e-7 * length(b)) {
                // Once more against T, as on the CPU.
                perpendicular = perpendicular - dot(perpendicular, tangent) * tangent;
                normal = perpendicular / length(perpendicular);
                if (h.dimension == 3u) {
                    numerator = length(cross(a.xyz, b.xyz));
                } else {
                    // Lagrange's identity; it cancels where the curve is nearly straight.
                    numerator = sqrt(max(0.0, dot(a, a) * dot(b, b) - dot(a, b) * dot(a, b)));
                }
            }
        }
    }
    let k = item * DIFFERENTIAL_FLOATS;
    for (var c = 0u; c < 4u; c++) {
        output[k + c] = tangent[c];
        output[k + 4u + c] = normal[c];
    }
    output[k + 8u] = numerator;
    output[k + 9u] = speed;
    output[k + 10u] = m;
}
