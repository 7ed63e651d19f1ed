// What every render pipeline of one frame (one tile) shares.
//
// Tiles: a large image is drawn tile by tile with the same camera. Every
// position is first placed in the whole image's normalised device
// coordinates, then mapped to the tile's: ndc_tile = ndc * tile.xy + tile.zw.
struct Frame {
    // The camera: world to clip space of the whole image (depth 0..1).
    view_proj: mat4x4<f32>,
    // ndc_tile = ndc * tile.xy + tile.zw.
    tile: vec4<f32>,
    // xy: the whole image's size in pixels; zw: the tile's top-left pixel.
    image: vec4<f32>,
    // The eye (w = 1) for perspective views, or the direction towards the
    // viewer (w = 0) for orthographic ones.
    eye: vec4<f32>,
    // Directions towards the key and the fill light, in world space.
    key_light: vec4<f32>,
    fill_light: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;

// A clip-space position of the whole image mapped to the tile's clip space.
fn to_tile(clip: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(clip.xy * frame.tile.xy + frame.tile.zw * clip.w, clip.zw);
}

// Whole-image pixel coordinates (y down) of a point given in its ndc.
fn ndc_to_pixels(ndc: vec2<f32>) -> vec2<f32> {
    return vec2<f32>((ndc.x + 1.0) * 0.5 * frame.image.x, (1.0 - ndc.y) * 0.5 * frame.image.y);
}

// The tile's ndc of a whole-image pixel position.
fn pixels_to_tile_ndc(pixels: vec2<f32>) -> vec2<f32> {
    let ndc = vec2<f32>(pixels.x / frame.image.x * 2.0 - 1.0, 1.0 - pixels.y / frame.image.y * 2.0);
    return ndc * frame.tile.xy + frame.tile.zw;
}
