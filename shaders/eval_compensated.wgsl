// Compensated de Casteljau (Graillat, Langlois and Louvet; Jiang et al.
// 2010): every level's rounding errors are computed exactly by error-free
// transformations and carried in a second triangle, which is added to the
// result at the end. One invocation evaluates one tile: degrees 0-3 (the
// low tier) and 4-7 (the medium tier) in registers, higher degrees with
// the control points and both triangles in local arrays (the general
// tier; the host routes the high degrees there), or, in pipelines
// specialised to one degree, in registers (the wide tier).
// gpu::registers generates the medium and wide tiers' functions and the
// entry points of the three register tiers.
//
// The error-free transformations hold only if the compiler keeps every
// operation as written: no contraction into fma, no reassociation. The
// host checks that on each adapter before it uses these kernels
// (`Engine::compensated_arithmetic`): the transformations on known pairs
// must be exact, and ill-conditioned curves must meet the compensated
// bound. The host mirror of this file is `cpu::fast` (compensated_curve):
// change both together.

// Dekker's splitting factor for f32: 2^12 + 1.
const SPLIT: f32 = 4097.0;

// A value and the exact error of the operation that produced it.
struct Exact {
    value: vec4<f32>,
    error: vec4<f32>,
}

// `x`, unchanged, but the compiler cannot see that: the host always
// writes zero where the condition reads, which the compiler cannot know.
// Algebraic rewrites that hold in real arithmetic, such as
// (a + b) - a -> b or c - (c - a) -> a, delete exactly the rounding errors
// these functions compute (Mesa's compiler applies them: the self-test
// saw TwoSum's error come out 0); an opaque operand blocks them.
fn opaque(x: vec4<f32>) -> vec4<f32> {
    return select(x, vec4<f32>(0.0), chunk.always_zero != 0u);
}

// TwoSum (Knuth): a + b = value + error exactly.
fn two_sum(a: vec4<f32>, b: vec4<f32>) -> Exact {
    let s = opaque(a + b);
    let z = opaque(s - a);
    return Exact(s, (a - (s - z)) + (b - z));
}

// Dekker's split: a = high + low, each half of the significand.
fn split(a: vec4<f32>) -> Exact {
    let c = opaque(SPLIT * a);
    let high = c - opaque(c - a);
    return Exact(high, a - high);
}

// TwoProduct without fma (Dekker): a b = value + error exactly.
fn two_product(a: vec4<f32>, b: vec4<f32>) -> Exact {
    let p = opaque(a * b);
    let x = split(a);
    let y = split(b);
    return Exact(p, x.error * y.error - (((p - x.value * y.value) - x.error * y.value) - x.value * y.error));
}

// The scalar forms, for the weight lane.
fn opaque1(x: f32) -> f32 {
    return select(x, 0.0, chunk.always_zero != 0u);
}

fn two_sum1(a: f32, b: f32) -> vec2<f32> {
    let s = opaque1(a + b);
    let z = opaque1(s - a);
    return vec2<f32>(s, (a - (s - z)) + (b - z));
}

fn split1(a: f32) -> vec2<f32> {
    let c = opaque1(SPLIT * a);
    let high = c - opaque1(c - a);
    return vec2<f32>(high, a - high);
}

fn two_product1(a: f32, b: f32) -> vec2<f32> {
    let p = opaque1(a * b);
    let x = split1(a);
    let y = split1(b);
    return vec2<f32>(p, x.y * y.y - (((p - x.x * y.x) - x.y * y.x) - x.x * y.y));
}

// TwoProduct with `a` already split (the factors s = 1 - t and t are
// split once per sample, not once per product): the same operations on the
// same values as `two_product(a, b)`.
fn two_product_split(a: vec4<f32>, x: Exact, b: vec4<f32>) -> Exact {
    let p = opaque(a * b);
    let y = split(b);
    return Exact(p, x.error * y.error - (((p - x.value * y.value) - x.error * y.value) - x.value * y.error));
}

// A point of the triangles: value and error, homogeneous (the weight lane
// is carried only for rational curves).
struct Compensated {
    b: vec4<f32>,
    e: vec4<f32>,
    bw: f32,
    ew: f32,
}

// The factors of one sample: s + rho = 1 - t exactly, with s and t split.
struct StepFactors {
    t: vec4<f32>,
    s: vec4<f32>,
    rho: vec4<f32>,
    t_split: Exact,
    s_split: Exact,
    rational: bool,
}

fn step_factors(t1: f32, rational: bool) -> StepFactors {
    let one_minus = two_sum1(1.0, -t1);
    let t = vec4<f32>(t1);
    let s = vec4<f32>(one_minus.x);
    return StepFactors(t, s, vec4<f32>(one_minus.y), split(t), split(s), rational);
}

// One step of the compensated triangle, b <- s b_i + t b_{i+1}, and its
// error, e <- pi_1 + pi_2 + sigma + rho b_i + (s e_i + t e_{i+1}): the
// operations of the general tier's loop, in the same order.
fn compensated_step(left: Compensated, right: Compensated, f: StepFactors) -> Compensated {
    let p1 = two_product_split(f.s, f.s_split, left.b);
    let p2 = two_product_split(f.t, f.t_split, right.b);
    let sum = two_sum(p1.value, p2.value);
    var out = Compensated(
        sum.value,
        (((p1.error + p2.error) + sum.error) + f.rho * left.b) + (f.s * left.e + f.t * right.e),
        1.0,
        0.0,
    );
    if (f.rational) {
        let s1 = f.s.x;
        let t1 = f.t.x;
        let q1 = two_product1(s1, left.bw);
        let q2 = two_product1(t1, right.bw);
        let wsum = two_sum1(q1.x, q2.x);
        out.bw = wsum.x;
        out.ew = (((q1.y + q2.y) + wsum.y) + f.rho.x * left.bw) + (s1 * left.ew + t1 * right.ew);
    }
    return out;
}

// b + e, with b's sign where the error is zero (b + (+0) would turn a -0
// point into +0, where the plain triangle keeps it).
fn with_error(b: vec4<f32>, e: vec4<f32>) -> vec4<f32> {
    return select(b + e, b, e == vec4<f32>(0.0));
}

fn with_weight_error(b: f32, e: f32) -> f32 {
    return select(b + e, b, e == 0.0);
}

// The last step from level n - 1 (b0, b1): the point, and the derivative
// n ((b_1 + e_1) - (b_0 + e_0)).
fn compensated_last(b0: Compensated, b1: Compensated, f: StepFactors, degree: f32) -> HomogeneousJet {
    let slope = degree * ((b1.b + b1.e) - (b0.b + b0.e));
    let weight_slope = degree * ((b1.bw + b1.ew) - (b0.bw + b0.ew));
    let p = compensated_step(b0, b1, f);
    return HomogeneousJet(with_error(p.b, p.e), with_weight_error(p.bw, p.ew), slope, weight_slope);
}

// A control point: w_i P_i from TwoProduct (its error starts the error
// triangle, so that the product is exact) and w_i; or P_i.
fn load_compensated(w: TileWork, i: u32) -> Compensated {
    let p = load_point(w, i);
    if (w.rational) {
        let h = load_weight(w, i);
        let product = two_product(p, vec4<f32>(h));
        return Compensated(product.value, product.error, h, 0.0);
    }
    return Compensated(p, vec4<f32>(0.0), 1.0, 0.0);
}

// The control points of a curve of degree <= LOW_DEGREE_MAX, in registers;
// the unused ones are zero.
struct LowDegreeCompensated {
    p0: Compensated,
    p1: Compensated,
    p2: Compensated,
    p3: Compensated,
}

fn load_compensated_low_degree(w: TileWork) -> LowDegreeCompensated {
    let z = Compensated(vec4<f32>(0.0), vec4<f32>(0.0), 0.0, 0.0);
    var c = LowDegreeCompensated(load_compensated(w, 0u), z, z, z);
    if (w.degree >= 1u) { c.p1 = load_compensated(w, 1u); }
    if (w.degree >= 2u) { c.p2 = load_compensated(w, 2u); }
    if (w.degree >= 3u) { c.p3 = load_compensated(w, 3u); }
    return c;
}

// Degrees 0 to LOW_DEGREE_MAX (3) with both triangles in registers, written
// out; the general tier's arithmetic on the same values.
fn compensated_low_degree(n: u32, c: LowDegreeCompensated, f: StepFactors) -> HomogeneousJet {
    switch n {
        case 0u: {
            return HomogeneousJet(with_error(c.p0.b, c.p0.e), with_weight_error(c.p0.bw, c.p0.ew), vec4<f32>(0.0), 0.0);
        }
        case 1u: {
            return compensated_last(c.p0, c.p1, f, 1.0);
        }
        case 2u: {
            return compensated_last(compensated_step(c.p0, c.p1, f), compensated_step(c.p1, c.p2, f), f, 2.0);
        }
        default: {
            let a0 = compensated_step(c.p0, c.p1, f);
            let a1 = compensated_step(c.p1, c.p2, f);
            let a2 = compensated_step(c.p2, c.p3, f);
            return compensated_last(compensated_step(a0, a1, f), compensated_step(a1, a2, f), f, 3.0);
        }
    }
}

// Degrees above MEDIUM_DEGREE_MAX: the control points and the triangles in
// local arrays, one array per kind of value (an array of `Compensated`
// structs measured 30-45% slower on lavapipe at degrees 7 to 15).
fn compensated_tile(index: u32) {
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let n = w.degree;
    // Homogeneous control points (`point`, `weight`); w_i P_i comes from
    // TwoProduct, whose error starts the error triangle, so that the
    // products are exact.
    var point: array<vec4<f32>, MAX_POINTS>;
    var point_error: array<vec4<f32>, MAX_POINTS>;
    var weight: array<f32, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        let c = load_compensated(w, i);
        point[i] = c.b;
        point_error[i] = c.e;
        weight[i] = c.bw;
    }
    // The triangles of values (b, bw) and of errors (e, ew).
    var b: array<vec4<f32>, MAX_POINTS>;
    var e: array<vec4<f32>, MAX_POINTS>;
    var bw: array<f32, MAX_POINTS>;
    var ew: array<f32, MAX_POINTS>;
    for (var k = 0u; k < w.count; k++) {
        let t1 = tile_parameter(w, k);
        let t = vec4<f32>(t1);
        // 1 - t = s + rho exactly.
        let one_minus = two_sum1(1.0, -t1);
        let s1 = one_minus.x;
        let rho1 = one_minus.y;
        let s = vec4<f32>(s1);
        let rho = vec4<f32>(rho1);
        for (var i = 0u; i <= n; i++) {
            b[i] = point[i];
            e[i] = point_error[i];
            bw[i] = weight[i];
            ew[i] = 0.0;
        }
        var slope = vec4<f32>(0.0);
        var weight_slope = 0.0;
        if (n >= 1u) {
            // One flat loop over the triangle (llvmpipe's GL compiler got
            // nested loops over such arrays wrong): level `level`
            // replaces b_0 .. b_{n-level}.
            var level = 1u;
            var i = 0u;
            loop {
                if (i == 0u && level == n) {
                    // Level n - 1 gives C'(t) = n ((b_1 + e_1) - (b_0 + e_0)).
                    let degree = f32(n);
                    slope = degree * ((b[1] + e[1]) - (b[0] + e[0]));
                    weight_slope = degree * ((bw[1] + ew[1]) - (bw[0] + ew[0]));
                }
                let here = b[i];
                let next = b[i + 1u];
                let p1 = two_product(s, here);
                let p2 = two_product(t, next);
                let sum = two_sum(p1.value, p2.value);
                e[i] = (((p1.error + p2.error) + sum.error) + rho * here) + (s * e[i] + t * e[i + 1u]);
                b[i] = sum.value;
                let here_w = bw[i];
                let q1 = two_product1(s1, here_w);
                let q2 = two_product1(t1, bw[i + 1u]);
                let wsum = two_sum1(q1.x, q2.x);
                ew[i] = (((q1.y + q2.y) + wsum.y) + rho1 * here_w) + (s1 * ew[i] + t1 * ew[i + 1u]);
                bw[i] = wsum.x;
                i++;
                if (i + level > n) {
                    if (level == n) {
                        break;
                    }
                    level++;
                    i = 0u;
                }
            }
        }
        write_jet(w, k, HomogeneousJet(with_error(b[0], e[0]), with_weight_error(bw[0], ew[0]), slope, weight_slope));
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_compensated(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    compensated_tile(general_tile(workgroup, lane));
}

// The self-test of the transformations above (`Engine::compensated_arithmetic`):
// pair i is (coords[2i], coords[2i + 1]); positions[4i .. 4i + 4] receive
// TwoSum's value and error, then TwoProduct's. The host checks that each
// value and error add up to the exact sum and product.
@compute @workgroup_size(WORKGROUP_SIZE)
fn compensation_self_test(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (2u * i + 1u >= arrayLength(&coords)) {
        return;
    }
    let a = vec4<f32>(coords[2u * i]);
    let b = vec4<f32>(coords[2u * i + 1u]);
    let sum = two_sum(a, b);
    let product = two_product(a, b);
    positions[4u * i] = sum.value.x;
    positions[4u * i + 1u] = sum.error.x;
    positions[4u * i + 2u] = product.value.x;
    positions[4u * i + 3u] = product.error.x;
}
