// Thick anti-aliased strokes built on the GPU from points in a storage
// buffer: polylines through evaluated curve points, discs at points, and
// the edges of a tessellated mesh (wireframe). Every piece is a capsule
// (a segment swept by a disc of the stroke's width), drawn as one screen-
// aligned quad whose fragments measure their distance to the segment: round
// joins and round caps come for free, and coverage gives a one-pixel
// anti-aliased edge on every backend. A point is a capsule of length zero.

// How the pieces of a stroke are read from `points` (and `indices`).
const MODE_POLYLINE: u32 = 0u;       // piece i joins points i and i + 1
const MODE_DISCS: u32 = 1u;          // piece i is point i
const MODE_SEGMENTS: u32 = 2u;       // piece i joins points 2i and 2i + 1
const MODE_TRIANGLE_EDGES: u32 = 3u; // piece i is edge i % 3 of triangle i / 3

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
    // Pieces in the stroke (a polyline of k points has k - 1).
    pieces: u32,
    // 1: butt caps at the polyline's two ends; 0: round caps.
    butt_caps: u32,
    // Pulled towards the viewer in depth, so that lines on a surface win.
    depth_bias: f32,
}

@group(1) @binding(0) var<uniform> stroke: Stroke;
@group(1) @binding(1) var<storage, read> points: array<f32>;
@group(1) @binding(2) var<storage, read> indices: array<u32>;

struct StrokeOut {
    @builtin(position) clip: vec4<f32>,
    // The piece's two ends in whole-image pixels.
    @location(0) @interpolate(flat) start: vec2<f32>,
    @location(1) @interpolate(flat) end: vec2<f32>,
    // x: butt cap at the start, y: at the end (0 or 1).
    @location(2) @interpolate(flat) caps: vec2<f32>,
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

// The indices of the two points of piece `piece`.
fn ends(piece: u32) -> vec2<u32> {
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
            return vec2<u32>(piece, piece + 1u);
        }
    }
}

@vertex
fn vs_stroke(@builtin(vertex_index) vertex: u32, @builtin(instance_index) piece: u32) -> StrokeOut {
    var out: StrokeOut;
    let pair = ends(piece);
    var a = frame.view_proj * point(pair.x);
    var b = frame.view_proj * point(pair.y);
    // Clip against the near plane (z = 0 in wgpu's clip space) before the
    // perspective divide, so that a piece crossing it stays finite.
    if a.z < 0.0 && b.z < 0.0 {
        out.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
        return out;
    }
    if a.z < 0.0 {
        a = mix(a, b, a.z / (a.z - b.z));
    } else if b.z < 0.0 {
        b = mix(b, a, b.z / (b.z - a.z));
    }
    let start = ndc_to_pixels(a.xy / a.w);
    let end = ndc_to_pixels(b.xy / b.w);
    let along = end - start;
    let len = length(along);
    var dir = vec2<f32>(1.0, 0.0);
    if len > 1e-6 {
        dir = along / len;
    }
    let across = vec2<f32>(-dir.y, dir.x);
    // Half the width plus the anti-aliasing ramp, and a little more.
    let reach = 0.5 * max(stroke.width, 1.0) + 1.0;
    // Two triangles: (start, -), (end, -), (start, +), (start, +), (end, -), (end, +).
    let at_end = vertex == 1u || vertex == 4u || vertex == 5u;
    var side = 1.0;
    if vertex == 0u || vertex == 1u || vertex == 4u {
        side = -1.0;
    }
    var corner = start - dir * reach;
    var depth = a.z / a.w;
    if at_end {
        corner = end + dir * reach;
        depth = b.z / b.w;
    }
    corner += across * (side * reach);
    depth = clamp(depth - stroke.depth_bias, 0.0, 1.0);
    out.clip = vec4<f32>(pixels_to_tile_ndc(corner), depth, 1.0);
    out.start = start;
    out.end = end;
    var caps = vec2<f32>(0.0, 0.0);
    if stroke.mode == MODE_POLYLINE && stroke.butt_caps == 1u {
        caps = vec2<f32>(select(0.0, 1.0, piece == 0u), select(0.0, 1.0, piece + 1u == stroke.pieces));
    }
    out.caps = caps;
    return out;
}

@fragment
fn fs_stroke(in: StrokeOut) -> @location(0) vec4<f32> {
    // The pixel centre in whole-image pixels.
    let q = in.clip.xy + frame.image.zw;
    let along = in.end - in.start;
    let len2 = dot(along, along);
    var t = 0.0;
    if len2 > 1e-12 {
        t = clamp(dot(q - in.start, along) / len2, 0.0, 1.0);
    }
    let distance = length(q - (in.start + t * along));
    // Strokes thinner than a pixel are drawn one pixel wide and fainter.
    let width = max(stroke.width, 1.0);
    var coverage = clamp(0.5 * width + 0.5 - distance, 0.0, 1.0) * min(stroke.width, 1.0);
    if in.caps.x > 0.5 || in.caps.y > 0.5 {
        let len = sqrt(len2);
        var s = 0.0;
        if len > 0.0 {
            s = dot(q - in.start, along) / len;
        }
        if in.caps.x > 0.5 {
            coverage *= clamp(s + 0.5, 0.0, 1.0);
        }
        if in.caps.y > 0.5 {
            coverage *= clamp(len - s + 0.5, 0.0, 1.0);
        }
    }
    if coverage <= 0.0 {
        discard;
    }
    let alpha = stroke.color.a * coverage;
    return vec4<f32>(stroke.color.rgb * alpha, alpha);
}
