// Thick anti-aliased strokes built on the GPU from points in a storage
// buffer: polylines through evaluated curve points, discs at points, and
// the edges of a tessellated mesh (wireframe).
//
// Every piece of a stroke is one screen-aligned quad around a segment,
// whose fragments measure their distance to the segment in whole-image
// pixels; coverage ramps over one pixel at the stroke's edge, so strokes
// are anti-aliased alike on every backend and across tiles. How a piece
// ends depends on its neighbour:
// - round: the segment swept by a disc (a capsule end). Round joins and
//   round caps; a point is a capsule of length zero;
// - miter: the piece is cut along the bisector of the join, exactly where
//   the next piece starts, so that neighbours partition the join without
//   overlapping (a translucent stroke stays uniform) and without gaps. A
//   join sharper than the miter limit is drawn round instead;
// - butt: the polyline's end, cut square with an anti-aliased edge.

// How the pieces of a stroke are read from `points` (and `indices`).
const MODE_POLYLINE: u32 = 0u;       // piece i joins points i and i + 1
const MODE_DISCS: u32 = 1u;          // piece i is point i
const MODE_SEGMENTS: u32 = 2u;       // piece i joins points 2i and 2i + 1
const MODE_TRIANGLE_EDGES: u32 = 3u; // piece i is edge i % 3 of triangle i / 3

// The longest miter, in half widths (1 / cos of half the turning angle):
// 4 keeps turns of up to about 151 degrees mitred.
const MITER_LIMIT: f32 = 4.0;

// How one end of a piece is drawn (`StrokeOut::ends`).
const END_ROUND: f32 = 0.0;
const END_BUTT: f32 = 1.0;
const END_MITER: f32 = 2.0;

struct Stroke {
    // Straight colour; alpha multiplies coverage.
    color: vec4<f32>,
    // Width in pixels.
    width: f32,
    // Index of the first point's first scalar in `points`.
    first: u32,
    // Scalars between consecutive points.
    stride: u32,
    // Coordinates per point that are read (1 to 3; missing ones are 0).
    dimension: u32,
    mode: u32,
    // Pieces in the stroke (an open polyline of k points has k - 1, a
    // closed one k).
    pieces: u32,
    // Butt caps at an open polyline's start (bit 0) and end (bit 1);
    // round caps where a bit is 0.
    butt_caps: u32,
    // Pulled towards the viewer in depth, so that lines on a surface win.
    depth_bias: f32,
    // 1: miter joins between the pieces of a polyline; 0: round joins.
    miter_joins: u32,
    // 1: the polyline's last point joins its first.
    closed: u32,
    // Points per piece of an open polyline (a polyline through every
    // step-th point, and its last one).
    step: u32,
    // The index of an open polyline's last point.
    last: u32,
}

@group(1) @binding(0) var<uniform> stroke: Stroke;
@group(1) @binding(1) var<storage, read> points: array<f32>;
@group(1) @binding(2) var<storage, read> indices: array<u32>;

struct StrokeOut {
    @builtin(position) clip: vec4<f32>,
    // The piece's two ends in whole-image pixels.
    @location(0) @interpolate(flat) start: vec2<f32>,
    @location(1) @interpolate(flat) end: vec2<f32>,
    // How each end is drawn (END_*), start then end.
    @location(2) @interpolate(flat) ends: vec2<f32>,
    // The cut at each end (unit normals, pointing into the piece) for
    // mitred ends: xy at the start, zw at the end.
    @location(3) @interpolate(flat) cuts: vec4<f32>,
}

fn point(k: u32) -> vec4<f32> {
    let base = stroke.first + k * stroke.stride;
    var p = vec4<f32>(points[base], 0.0, 0.0, 1.0);
    if stroke.dimension > 1u {
        p.y = points[base + 1u];
    }
    if stroke.dimension > 2u {
        p.z = points[base + 2u];
    }
    return p;
}

// Points in a closed polyline.
fn closed_points() -> u32 {
    return stroke.pieces;
}

// The point before point k of a polyline, and the one after.
fn previous_point(k: u32) -> u32 {
    if stroke.closed == 1u {
        return (k + closed_points() - 1u) % closed_points();
    }
    return k - min(k, stroke.step);
}

fn next_point(k: u32) -> u32 {
    if stroke.closed == 1u {
        return (k + 1u) % closed_points();
    }
    return min(k + stroke.step, stroke.last);
}

// The indices of the two points of piece `piece`.
fn ends_of(piece: u32) -> vec2<u32> {
    switch stroke.mode {
        case MODE_DISCS: {
            return vec2<u32>(piece, piece);
        }
        case MODE_SEGMENTS: {
            return vec2<u32>(2u * piece, 2u * piece + 1u);
        }
        case MODE_TRIANGLE_EDGES: {
            let triangle = piece / 3u;
            let edge = piece % 3u;
            return vec2<u32>(indices[3u * triangle + edge], indices[3u * triangle + (edge + 1u) % 3u]);
        }
        default: {
            if stroke.closed == 1u {
                return vec2<u32>(piece, (piece + 1u) % closed_points());
            }
            let start = piece * stroke.step;
            return vec2<u32>(start, min(start + stroke.step, stroke.last));
        }
    }
}

// Whole-image pixels of a world point, or a negative w when it is behind
// the near plane.
fn to_pixels(p: vec4<f32>) -> vec3<f32> {
    let c = frame.view_proj * p;
    if c.z < 0.0 || c.w <= 0.0 {
        return vec3<f32>(0.0, 0.0, -1.0);
    }
    return vec3<f32>(ndc_to_pixels(c.xy / c.w), 1.0);
}

// The unit direction from a to b, or (1, 0) when they coincide.
fn direction(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let d = b - a;
    let len = length(d);
    if len > 1e-6 {
        return d / len;
    }
    return vec2<f32>(1.0, 0.0);
}

// The cut of a mitred join between directions `incoming` and `outgoing`
// (its unit normal, along the bisector, pointing with `outgoing`), or
// zero when the join is too sharp for a miter.
fn miter_cut(incoming: vec2<f32>, outgoing: vec2<f32>) -> vec2<f32> {
    let sum = incoming + outgoing;
    let len = length(sum);
    if len < 1e-6 {
        return vec2<f32>(0.0, 0.0);
    }
    let cut = sum / len;
    // 1 / cos(half the turn) = 1 / dot(cut, outgoing).
    if dot(cut, outgoing) * MITER_LIMIT < 1.0 {
        return vec2<f32>(0.0, 0.0);
    }
    return cut;
}

@vertex
fn vs_stroke(@builtin(vertex_index) vertex: u32, @builtin(instance_index) piece: u32) -> StrokeOut {
    var out: StrokeOut;
    let pair = ends_of(piece);
    var a = frame.view_proj * point(pair.x);
    var b = frame.view_proj * point(pair.y);
    // Clip against the near plane (z = 0 in wgpu's clip space) before the
    // perspective divide, so that a piece crossing it stays finite.
    if a.z < 0.0 && b.z < 0.0 {
        out.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
        return out;
    }
    var clipped = false;
    if a.z < 0.0 {
        a = mix(a, b, a.z / (a.z - b.z));
        clipped = true;
    } else if b.z < 0.0 {
        b = mix(b, a, b.z / (b.z - a.z));
        clipped = true;
    }
    let start = ndc_to_pixels(a.xy / a.w);
    let end = ndc_to_pixels(b.xy / b.w);
    let dir = direction(start, end);
    let across = vec2<f32>(-dir.y, dir.x);

    // How the two ends are drawn.
    var ends = vec2<f32>(END_ROUND, END_ROUND);
    var cuts = vec4<f32>(0.0);
    let degenerate = length(end - start) <= 1e-6;
    if stroke.mode == MODE_POLYLINE && !clipped {
        let closed = stroke.closed == 1u;
        let has_previous = piece > 0u || closed;
        let has_next = piece + 1u < stroke.pieces || closed;
        // A piece of length zero has no direction to cut square: it ends
        // round (a dot), like a point.
        if !has_previous && (stroke.butt_caps & 1u) != 0u && !degenerate {
            ends.x = END_BUTT;
        }
        if !has_next && (stroke.butt_caps & 2u) != 0u && !degenerate {
            ends.y = END_BUTT;
        }
        if stroke.miter_joins == 1u && !degenerate {
            if has_previous {
                let previous = to_pixels(point(previous_point(pair.x)));
                if previous.z > 0.0 && length(start - previous.xy) > 1e-6 {
                    let cut = miter_cut(direction(previous.xy, start), dir);
                    if any(cut != vec2<f32>(0.0)) {
                        ends.x = END_MITER;
                        cuts = vec4<f32>(cut, cuts.zw);
                    }
                }
            }
            if has_next {
                let next = to_pixels(point(next_point(pair.y)));
                if next.z > 0.0 && length(next.xy - end) > 1e-6 {
                    // The same expression as the next piece's start cut,
                    // negated: the two pieces split the join exactly.
                    let cut = miter_cut(dir, direction(end, next.xy));
                    if any(cut != vec2<f32>(0.0)) {
                        ends.y = END_MITER;
                        cuts = vec4<f32>(cuts.xy, cut);
                    }
                }
            }
        }
    }

    // Half the width plus the anti-aliasing ramp, and a little more;
    // mitred ends reach out to the miter's tip.
    let reach = 0.5 * max(stroke.width, 1.0) + 1.0;
    let reach_start = select(reach, reach * MITER_LIMIT, ends.x == END_MITER);
    let reach_end = select(reach, reach * MITER_LIMIT, ends.y == END_MITER);
    // Two triangles: (start, -), (end, -), (start, +), (start, +), (end, -), (end, +).
    let at_end = vertex == 1u || vertex == 4u || vertex == 5u;
    var side = 1.0;
    if vertex == 0u || vertex == 1u || vertex == 4u {
        side = -1.0;
    }
    var corner = start - dir * reach_start;
    var depth = a.z / a.w;
    if at_end {
        corner = end + dir * reach_end;
        depth = b.z / b.w;
    }
    corner += across * (side * reach);
    depth = clamp(depth - stroke.depth_bias, 0.0, 1.0);
    out.clip = vec4<f32>(pixels_to_tile_ndc(corner), depth, 1.0);
    out.start = start;
    out.end = end;
    out.ends = ends;
    out.cuts = cuts;
    return out;
}

@fragment
fn fs_stroke(in: StrokeOut) -> @location(0) vec4<f32> {
    // The pixel centre in whole-image pixels.
    let q = in.clip.xy + frame.image.zw;
    let along = in.end - in.start;
    let len2 = dot(along, along);
    // The nearest point of the segment, unbounded at non-round ends (their
    // distance is the distance to the line; the end is cut below).
    var t = 0.0;
    if len2 > 1e-12 {
        t = dot(q - in.start, along) / len2;
        if in.ends.x == END_ROUND {
            t = max(t, 0.0);
        }
        if in.ends.y == END_ROUND {
            t = min(t, 1.0);
        }
    }
    let distance = length(q - (in.start + t * along));
    // Strokes thinner than a pixel are drawn one pixel wide and fainter.
    let width = max(stroke.width, 1.0);
    var coverage = clamp(0.5 * width + 0.5 - distance, 0.0, 1.0) * min(stroke.width, 1.0);
    let len = sqrt(len2);
    var s = 0.0;
    if len > 0.0 {
        s = dot(q - in.start, along) / len;
    }
    if in.ends.x == END_BUTT {
        coverage *= clamp(s + 0.5, 0.0, 1.0);
    }
    if in.ends.y == END_BUTT {
        coverage *= clamp(len - s + 0.5, 0.0, 1.0);
    }
    // Mitred ends: a hard cut (the neighbour draws the other side).
    if in.ends.x == END_MITER && dot(q - in.start, in.cuts.xy) < 0.0 {
        discard;
    }
    if in.ends.y == END_MITER && dot(q - in.end, in.cuts.zw) >= 0.0 {
        discard;
    }
    if coverage <= 0.0 {
        discard;
    }
    let alpha = stroke.color.a * coverage;
    return vec4<f32>(stroke.color.rgb * alpha, alpha);
}
