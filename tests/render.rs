//! The renderer: images against checked-in references (perceptual FLIP
//! metric), and checks that need no reference (background, silhouette
//! area, stroke area, determinism, no readback before the image copy,
//! tiles, bad input).
//!
//! `GPUTESS_BLESS=1 cargo test --test render` rewrites the references.
//! A failed comparison writes `target/render-tests/NAME-actual.png` and
//! `NAME-diff.png` (the FLIP error map).

mod common;

use std::path::{Path, PathBuf};

use common::engine;
use glam::{DMat4, DVec3, DVec4};
use gputess::render::{
    self, gallery, Cap, Color, Image, Join, LineStyle, RenderOptions, Renderer, Scene, SceneCurve,
    ScenePolyline, Tessellation, View,
};
use gputess::surface::{tessellate_uniform, Grid};
use gputess::Error;

/// Mean FLIP error below which two renderings of one scene count as the
/// same picture. FLIP is 0 for identical images and about 1 for a pixel
/// turned from black to white. Backends may place anti-aliased edges a
/// fraction of a pixel apart and round colours differently: measured here,
/// llvmpipe GL against the lavapipe references, the worst mean is 3e-5 and
/// the worst 99th percentile 0.026 (the surface figure). The negative
/// control (one curve moved by 2 pixels) gives a mean of 0.045 and a 99th
/// percentile of 0.9: the thresholds sit far above the first and about a
/// ninth of the second.
const MAX_MEAN_FLIP: f32 = 0.005;

/// The 99th percentile of the FLIP error: a few edge pixels may differ
/// much; one percent of the image may not (see [`MAX_MEAN_FLIP`]).
const MAX_P99_FLIP: f32 = 0.1;

fn renderer() -> Option<&'static Renderer> {
    static RENDERER: std::sync::OnceLock<Option<Renderer>> = std::sync::OnceLock::new();
    RENDERER
        .get_or_init(|| engine().map(|e| Renderer::new(e).expect("render pipelines")))
        .as_ref()
}

const SMALL: RenderOptions = RenderOptions::new(192, 144);

fn figure(name: &str) -> Scene {
    gallery::figures()
        .into_iter()
        .find(|f| f.name == name)
        .and_then(|f| f.content.ok())
        .unwrap_or_else(|| panic!("no drawn figure {name}"))
}

fn rgb(image: &Image) -> Vec<u8> {
    image
        .pixels
        .chunks_exact(4)
        .flat_map(|p| {
            // Over white, as a viewer shows a transparent PNG.
            let a = u16::from(p[3]);
            [0, 1, 2].map(|c| ((u16::from(p[c]) * a + 255 * (255 - a) + 127) / 255) as u8)
        })
        .collect()
}

/// (mean, 99th percentile) FLIP error of `actual` against `reference`,
/// and the error map as an RGB heat map.
fn flip(reference: &Image, actual: &Image) -> (f32, f32, Vec<u8>) {
    assert_eq!(
        (reference.width, reference.height),
        (actual.width, actual.height)
    );
    let (w, h) = (reference.width, reference.height);
    let error = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(reference)),
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(actual)),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&error);
    let heat = error.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    (pool.mean(), pool.get_percentile(0.99, true), heat)
}

fn load_png(path: &Path) -> Option<Image> {
    let image = image::open(path).ok()?.to_rgba8();
    Some(Image {
        width: image.width(),
        height: image.height(),
        pixels: image.into_raw(),
    })
}

fn output_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/render-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Renders `scene` and compares it with `tests/reference/NAME.png`.
fn check_against_reference(name: &str, scene: &Scene, options: &RenderOptions) {
    let Some(renderer) = renderer() else { return };
    let actual = renderer.render(scene, options).unwrap().image;
    let reference_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(format!("{name}.png"));
    if std::env::var_os("GPUTESS_BLESS").is_some() {
        actual.save_png(&reference_path).unwrap();
        eprintln!("wrote {}", reference_path.display());
        return;
    }
    let reference = load_png(&reference_path).unwrap_or_else(|| {
        panic!(
            "{} is missing: run with GPUTESS_BLESS=1",
            reference_path.display()
        )
    });
    let (mean, p99, heat) = flip(&reference, &actual);
    eprintln!("{name}: mean FLIP {mean:.5}, 99th percentile {p99:.4}");
    if mean > MAX_MEAN_FLIP || p99 > MAX_P99_FLIP {
        let dir = output_dir();
        actual
            .save_png(&dir.join(format!("{name}-actual.png")))
            .unwrap();
        image::save_buffer(
            dir.join(format!("{name}-diff.png")),
            &heat,
            actual.width,
            actual.height,
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
        panic!(
            "{name}: mean FLIP {mean:.5} (max {MAX_MEAN_FLIP}), 99th percentile {p99:.4} (max {MAX_P99_FLIP}); see {}",
            dir.display()
        );
    }
}

#[test]
fn teapot_matches_its_reference() {
    check_against_reference("teapot", &render::default_scene(), &SMALL);
}

#[test]
fn teapot_in_tiles_matches_the_same_reference() {
    // 192 x 144 in tiles of at most 128 x 128 (the smallest tile): 2 x 2
    // tiles, three of them partial.
    check_against_reference(
        "teapot",
        &render::default_scene(),
        &SMALL.with_max_tile(render::MIN_TILE),
    );
}

#[test]
fn plots_match_their_references() {
    for name in ["bezier-degrees", "convex-hull", "weights", "de-casteljau"] {
        check_against_reference(name, &figure(name), &SMALL);
    }
}

#[test]
fn surface_with_net_and_wireframe_matches_its_reference() {
    check_against_reference("surface", &figure("surface"), &SMALL);
}

#[test]
fn comparison_catches_a_curve_moved_by_two_pixels() {
    let Some(renderer) = renderer() else { return };
    let mut scene = figure("bezier-degrees");
    scene.view = View::Plot {
        x: Some([-0.5, 9.0]),
        y: Some([-0.5, 3.0]),
        equal_aspect: false,
        grid: true,
        axes: true,
    };
    let original = renderer.render(&scene, &SMALL).unwrap().image;
    // 2 pixels of 192 across 9.5 units.
    let shift = 2.0 * 9.5 / 192.0;
    for p in &mut scene.curves[2].points {
        p.x += shift;
    }
    let moved = renderer.render(&scene, &SMALL).unwrap().image;
    let (mean, p99, _) = flip(&original, &moved);
    eprintln!("moved curve: mean FLIP {mean:.5}, 99th percentile {p99:.4}");
    assert!(
        mean > MAX_MEAN_FLIP || p99 > MAX_P99_FLIP,
        "a curve moved by 2 pixels passes the comparison (mean {mean}, p99 {p99})"
    );
}

#[test]
fn empty_scene_is_all_background() {
    let Some(renderer) = renderer() else { return };
    for view in [
        View::DEFAULT_ORBIT,
        View::Plot {
            x: None,
            y: None,
            equal_aspect: false,
            grid: false,
            axes: false,
        },
    ] {
        let mut scene = Scene::new(view);
        scene.background = Color([0.2, 0.4, 0.6, 1.0]);
        let image = renderer
            .render(&scene, &RenderOptions::new(37, 23))
            .unwrap()
            .image;
        let expected = scene.background.to_rgba8();
        assert!(
            image.pixels.chunks_exact(4).all(|p| p == expected),
            "{view:?}"
        );
    }
}

/// The area, in pixels, of the union of `triangles` (whole-image pixel
/// coordinates), sampled at 4 x 4 points per pixel.
fn covered_area(triangles: &[[glam::DVec2; 3]], width: u32, height: u32) -> f64 {
    const SUB: usize = 4;
    let (w, h) = (width as usize * SUB, height as usize * SUB);
    let mut covered = vec![false; w * h];
    for [a, b, c] in triangles {
        let edge = |p: glam::DVec2, q: glam::DVec2, r: glam::DVec2| (q - p).perp_dot(r - p);
        let area = edge(*a, *b, *c);
        if area == 0.0 {
            continue;
        }
        let lo = a.min(*b).min(*c) * SUB as f64;
        let hi = a.max(*b).max(*c) * SUB as f64;
        for y in (lo.y.floor().max(0.0) as usize)..(hi.y.ceil().min(h as f64) as usize) {
            for x in (lo.x.floor().max(0.0) as usize)..(hi.x.ceil().min(w as f64) as usize) {
                let p =
                    glam::DVec2::new((x as f64 + 0.5) / SUB as f64, (y as f64 + 0.5) / SUB as f64);
                let (e0, e1, e2) = (edge(*b, *c, p), edge(*c, *a, p), edge(*a, *b, p));
                let inside = if area > 0.0 {
                    e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0
                } else {
                    e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0
                };
                if inside {
                    covered[y * w + x] = true;
                }
            }
        }
    }
    covered.iter().filter(|&&c| c).count() as f64 / (SUB * SUB) as f64
}

fn alpha_area(image: &Image) -> f64 {
    image
        .pixels
        .chunks_exact(4)
        .map(|p| f64::from(p[3]) / 255.0)
        .sum()
}

#[test]
fn teapot_silhouette_covers_what_the_cpu_mesh_predicts() {
    let Some(renderer) = renderer() else { return };
    let grid = Grid::square(12);
    for (width, height, view) in [
        (240, 180, View::DEFAULT_ORBIT),
        (
            200,
            200,
            View::Orbit {
                azimuth: -70.0,
                elevation: 10.0,
                fov_y: None,
                up: DVec3::Z,
                eye: None,
                target: None,
            },
        ),
    ] {
        let mut scene = render::default_scene();
        scene.view = view;
        scene.background = Color::TRANSPARENT;
        scene.surfaces[0].control_net = None;
        scene.surfaces[0].tessellation = Tessellation::Uniform(grid);
        let options = RenderOptions::new(width, height);
        let prepared = renderer.prepare(&scene, &options).unwrap();
        let image = renderer.draw(&prepared).unwrap().image;
        let m: DMat4 = prepared.view_proj();
        let mesh = tessellate_uniform(&scene.surfaces[0].patches, grid, u64::MAX).unwrap();
        let to_pixels = |p: [f64; 3]| {
            let c: DVec4 = m * DVec3::from(p).extend(1.0);
            glam::DVec2::new(
                (c.x / c.w + 1.0) * 0.5 * f64::from(width),
                (1.0 - c.y / c.w) * 0.5 * f64::from(height),
            )
        };
        let triangles: Vec<[glam::DVec2; 3]> = mesh
            .indices
            .chunks_exact(3)
            .map(|t| [0, 1, 2].map(|k| to_pixels(mesh.positions[t[k] as usize])))
            .collect();
        let predicted = covered_area(&triangles, width, height);
        let drawn = alpha_area(&image);
        let fraction = predicted / f64::from(width * height);
        eprintln!("silhouette {view:?}: drawn {drawn:.0} px, predicted {predicted:.0} px ({:.1}% of the image)", 100.0 * fraction);
        assert!(
            fraction > 0.2,
            "the teapot fills too little of the image to test: {fraction}"
        );
        assert!(
            (drawn - predicted).abs() <= 0.02 * predicted,
            "drawn {drawn} px against {predicted} px predicted"
        );
    }
}

/// A plot whose units are pixels: x in [0, width], y in [0, height].
fn pixel_plot(width: u32, height: u32) -> Scene {
    let mut scene = Scene::new(View::Plot {
        x: Some([0.0, f64::from(width)]),
        y: Some([0.0, f64::from(height)]),
        equal_aspect: false,
        grid: false,
        axes: false,
    });
    scene.background = Color::TRANSPARENT;
    scene
}

#[test]
fn polyline_of_width_w_and_length_l_covers_w_times_l_pixels() {
    let Some(renderer) = renderer() else { return };
    let (width, height) = (256, 160);
    for w in [1.5f32, 3.0, 8.0] {
        for (cap, cap_area) in [
            (Cap::Butt, 0.0),
            (Cap::Round, std::f64::consts::PI * f64::from(w * w) / 4.0),
        ] {
            for (a, b) in [
                (DVec3::new(30.0, 80.3, 0.0), DVec3::new(226.0, 80.3, 0.0)),
                (DVec3::new(40.0, 20.0, 0.0), DVec3::new(210.7, 137.2, 0.0)),
            ] {
                let mut scene = pixel_plot(width, height);
                let mut line = ScenePolyline::new(
                    vec![a, a.lerp(b, 0.37), b],
                    LineStyle::new(Color::BLACK, w),
                );
                line.cap = cap;
                line.join = if w > 2.0 { Join::Round } else { Join::Miter };
                scene.polylines.push(line);
                let image = renderer
                    .render(&scene, &RenderOptions::new(width, height))
                    .unwrap()
                    .image;
                let expected = f64::from(w) * (b - a).length() + cap_area;
                let drawn = alpha_area(&image);
                assert!(
                    (drawn - expected).abs() <= 0.02 * expected,
                    "width {w}, {cap:?}, {a} to {b}: {drawn:.1} px drawn, {expected:.1} expected"
                );
            }
        }
    }
}

#[test]
fn a_closed_square_with_miter_joins_covers_its_frame() {
    let Some(renderer) = renderer() else { return };
    let (width, height) = (160, 160);
    for (side, w) in [(100.0, 6.0f32), (61.3, 2.5)] {
        let mut scene = pixel_plot(width, height);
        let c = DVec3::new(80.0, 80.0, 0.0);
        let h = side / 2.0;
        let mut square = ScenePolyline::new(
            vec![
                c + DVec3::new(-h, -h, 0.0),
                c + DVec3::new(h, -h, 0.0),
                c + DVec3::new(h, h, 0.0),
                c + DVec3::new(-h, h, 0.0),
            ],
            LineStyle::new(Color::BLACK, w),
        );
        square.closed = true;
        scene.polylines.push(square);
        let image = renderer
            .render(&scene, &RenderOptions::new(width, height))
            .unwrap()
            .image;
        // (side + w)^2 - (side - w)^2 = 4 side w: sharp corners, no overlap.
        let expected = 4.0 * side * f64::from(w);
        let drawn = alpha_area(&image);
        assert!(
            (drawn - expected).abs() <= 0.02 * expected,
            "side {side}, width {w}: {drawn:.1} px drawn, {expected:.1} expected"
        );
    }
}

#[test]
fn translucent_strokes_with_miter_joins_do_not_darken_at_joints() {
    let Some(renderer) = renderer() else { return };
    let (width, height) = (200, 120);
    let alpha = 0.5;
    let zigzag: Vec<DVec3> = (0..9)
        .map(|k| {
            DVec3::new(
                20.0 + 20.0 * f64::from(k),
                if k % 2 == 0 { 30.0 } else { 90.0 },
                0.0,
            )
        })
        .collect();
    let max_alpha = |join| {
        let mut scene = pixel_plot(width, height);
        let mut line = ScenePolyline::new(
            zigzag.clone(),
            LineStyle::new(Color([0.0, 0.0, 0.0, alpha]), 8.0),
        );
        line.join = join;
        scene.polylines.push(line);
        let image = renderer
            .render(&scene, &RenderOptions::new(width, height))
            .unwrap()
            .image;
        image.pixels.chunks_exact(4).map(|p| p[3]).max().unwrap()
    };
    let limit = (alpha * 255.0).round() as u8 + 1;
    let mitred = max_alpha(Join::Miter);
    assert!(
        mitred <= limit,
        "mitred joints reach alpha {mitred} (stroke alpha {limit})"
    );
    // The control: round joins overlap at every joint.
    let rounded = max_alpha(Join::Round);
    assert!(rounded > limit + 20, "round joints only reach {rounded}");
}

#[test]
fn a_rational_circle_of_width_w_covers_its_annulus() {
    let Some(renderer) = renderer() else { return };
    let (width, height) = (200, 200);
    let (r, w) = (70.0, 4.0f32);
    let mut scene = pixel_plot(width, height);
    let c = DVec3::new(100.0, 100.0, 0.0);
    for k in 0..4 {
        let a = f64::from(k) * std::f64::consts::FRAC_PI_2;
        let d0 = DVec3::new(a.cos(), a.sin(), 0.0);
        let d1 = DVec3::new(-a.sin(), a.cos(), 0.0);
        let mut arc = SceneCurve::new(
            vec![c + d0 * r, c + (d0 + d1) * r, c + d1 * r],
            LineStyle::new(Color::BLACK, w),
        );
        arc.weights = Some(vec![1.0, std::f64::consts::FRAC_1_SQRT_2, 1.0]);
        arc.cap = Cap::Butt;
        scene.curves.push(arc);
    }
    let image = renderer
        .render(&scene, &RenderOptions::new(width, height))
        .unwrap()
        .image;
    // pi ((r + w/2)^2 - (r - w/2)^2) = 2 pi r w.
    let expected = 2.0 * std::f64::consts::PI * r * f64::from(w);
    let drawn = alpha_area(&image);
    assert!(
        (drawn - expected).abs() <= 0.02 * expected,
        "{drawn:.1} px drawn, {expected:.1} expected"
    );
}

#[test]
fn images_are_identical_from_run_to_run() {
    let Some(renderer) = renderer() else { return };
    for scene in [render::default_scene(), figure("convex-hull")] {
        let first = renderer.render(&scene, &SMALL).unwrap().image;
        let second = renderer.render(&scene, &SMALL).unwrap().image;
        assert!(first == second, "two renderings differ");
    }
}

#[test]
fn geometry_goes_from_the_kernels_to_the_render_pass_without_a_readback() {
    if renderer().is_none() {
        return;
    }
    // An engine of its own: the other tests' images count on the shared one.
    let engine = gputess::gpu::Engine::new().unwrap();
    let renderer = Renderer::new(&engine).unwrap();
    let mut scene = render::default_scene();
    scene.surfaces[0].wireframe = Some(LineStyle::new(Color::BLACK, 1.0));
    scene.curves.push(SceneCurve::new(
        vec![
            DVec3::ZERO,
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(3.0, 0.0, 1.0),
        ],
        LineStyle::new(Color::BLACK, 2.0),
    ));
    let before = engine.readbacks();
    let prepared = renderer.prepare(&scene, &SMALL).unwrap();
    assert_eq!(
        engine.readbacks(),
        before,
        "prepare (evaluate, tessellate, upload) read something back"
    );
    assert!(prepared.triangles() > 0);
    let frame = renderer.draw(&prepared).unwrap();
    assert_eq!(frame.tiles, 1);
    assert_eq!(
        engine.readbacks(),
        before + 1,
        "a one-tile frame reads back one image and nothing else"
    );
    // In tiles: one image copy per tile, still nothing else.
    let options = RenderOptions::new(300, 200).with_max_tile(128);
    let prepared = renderer.prepare(&scene, &options).unwrap();
    let before = engine.readbacks();
    let frame = renderer.draw(&prepared).unwrap();
    assert_eq!(frame.tiles, 3 * 2);
    assert_eq!(engine.readbacks(), before + 6);
    // Tiles smaller than the smallest are raised to it.
    let tiny = renderer
        .prepare(&scene, &RenderOptions::new(200, 100).with_max_tile(1))
        .unwrap();
    assert_eq!(renderer.draw(&tiny).unwrap().tiles, 2);
}

#[test]
fn image_sizes_outside_the_cap_are_refused() {
    let Some(renderer) = renderer() else { return };
    let scene = render::default_scene();
    for (w, h) in [(0, 10), (10, 0), (render::MAX_IMAGE_SIDE + 1, 8)] {
        match renderer.render(&scene, &RenderOptions::new(w, h)) {
            Err(Error::ImageSize { width, height, max }) => {
                assert_eq!((width, height, max), (w, h, render::MAX_IMAGE_SIDE));
            }
            other => panic!("{w}x{h}: {other:?}"),
        }
    }
}

#[test]
fn bad_geometry_is_refused_with_the_item_named() {
    let Some(renderer) = renderer() else { return };
    let style = LineStyle::new(Color::BLACK, 2.0);
    let mut nan = Scene::new(View::DEFAULT_ORBIT);
    nan.curves
        .push(SceneCurve::new(vec![DVec3::ZERO, DVec3::ONE], style));
    nan.curves.push(SceneCurve::new(
        vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0)],
        style,
    ));
    let mut weights = Scene::new(View::DEFAULT_ORBIT);
    let mut c = SceneCurve::new(vec![DVec3::ZERO, DVec3::ONE], style);
    c.weights = Some(vec![1.0, -1.0]);
    weights.curves.push(c);
    let mut width = Scene::new(View::DEFAULT_ORBIT);
    width.curves.push(SceneCurve::new(
        vec![DVec3::ZERO, DVec3::ONE],
        LineStyle::new(Color::BLACK, f32::NAN),
    ));
    let mut surface_in_plot = render::default_scene();
    surface_in_plot.view = View::DEFAULT_PLOT;
    for (scene, item, words) in [
        (nan, "curves[1]", "not finite"),
        (weights, "curves[0]", "positive"),
        (width, "curves[0]", "width"),
        (surface_in_plot, "surfaces[0]", "3D view"),
    ] {
        match renderer.render(&scene, &SMALL) {
            Err(Error::InvalidScene { item: got, reason }) => {
                assert_eq!(got, item, "{reason}");
                assert!(reason.contains(words), "{item}: {reason}");
            }
            other => panic!("{item}: {other:?}"),
        }
    }
}

#[test]
fn scene_files_are_checked_field_by_field() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let cases = [
        (
            r##"{"curves": [{"points": [[0, 0], [1, 1]], "colour": "#ff0000"}]}"##,
            "colour",
        ),
        (r#"{"views": {}}"#, "views"),
        (
            r#"{"surfaces": [{"file": "no-such-model.bpt"}]}"#,
            "no-such-model.bpt",
        ),
        (
            r#"{"curves": [{"points": [[0, 0, 0, 0], [1, 1]]}]}"#,
            "curves[0]",
        ),
        (
            r#"{"curves": [{"points": [[0, 0], [1, 1]], "color": "blue"}]}"#,
            "#rrggbb",
        ),
        // The line's field is named, and the colour as given.
        (
            r#"{"surfaces": [{"builtin": "teapot", "control_net": {"color": "nope"}}]}"#,
            r#"surfaces[0].control_net: colour "nope""#,
        ),
        (
            r#"{"fills": [{"points": [[0, 0], [2, 0], [1, 0.2], [1, 2]]}]}"#,
            "convex",
        ),
        (r#"{"view": {"mode": "plot", "x": [1, 0]}}"#, "view.x"),
        // Bounds in the shortest form that reads back, not 309 digits.
        (
            r#"{"view": {"mode": "plot", "x": [1e308, -1e308]}}"#,
            "view.x: [1e308, -1e308] must be",
        ),
        // An eye and target further apart than f64 holds; 0 is a valid fov.
        (
            r#"{"view": {"mode": "3d", "eye": [0, 0, 1e308], "target": [0, 0, -1e308]}}"#,
            "scene view: eye and target must be finite and apart, their distance within f64's range",
        ),
        (
            r#"{"view": {"mode": "3d", "fov": 0.001}}"#,
            "fov 0.001 must be 0 (orthographic) or 0.01 to 179 degrees",
        ),
        (
            r#"{"surfaces": [{"builtin": "teapot", "grid": 4, "tolerance": 0.1}]}"#,
            "not both",
        ),
        (
            r#"{"points": [{"points": [[0, 0]], "size": 0}]}"#,
            "scene points[0]: size 0",
        ),
        (
            r#"{"surfaces": [{"builtin": "teapot", "control_net": {"width": 5000}}]}"#,
            "scene surfaces[0].control_net: width 5000",
        ),
        (
            r#"{"surfaces": [{"builtin": "teapot", "wireframe": "yes"}]}"#,
            "scene surfaces[0].wireframe: must be true, false or a style",
        ),
        (
            r#"{"fills": [{"points": [[0, 0], [1, 0], [2, 0]]}]}"#,
            "no area",
        ),
        (r#"[]"#, "(the document): must be a JSON object"),
        (
            r#"{"curves": [[[[0, 0], [1, 1]]]]}"#,
            "scene curves[0]: must be a JSON object",
        ),
        (
            r#"{"curves": [{"points": [[0, 0], [1, 1]], "control_points": [1]}]}"#,
            "curves[0].control_points: must be true, false or a style",
        ),
        (
            r#"{"surfaces": [{"patches": [{"points": [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0]]]}]}]}"#,
            "scene surfaces[0]: patches: patch 0",
        ),
        (
            r#"{"surfaces": [{"file": "curves.json"}]}"#,
            "scene surfaces[0]:",
        ),
        // A value of the wrong JSON type is found by its path too.
        (
            r#"{"curves": [{"points": [[0, 0], [1, 1]]}, {"points": [[0, 0], [1, 1]], "color": 5}]}"#,
            "curves[1].color: a colour",
        ),
        (
            r#"{"curves": [{"points": [[0, 0], [1, 1]], "width": "x"}]}"#,
            r#"curves[0].width: invalid type: string "x""#,
        ),
        (
            r#"{"fills": [{"points": [[0, 0], [1, true], [0, 1]]}]}"#,
            "fills[0].points[1][1]: invalid type: boolean",
        ),
        (
            "{\"view\": {\"mode\": \"3d\",\n \"fov\": \"wide\"}}",
            r#"scene view.fov: invalid type: string "wide""#,
        ),
        (
            r#"{"view": {"mode": "plot", "x": [0, "a"]}}"#,
            r#"scene view.x[1]: invalid type: string "a""#,
        ),
        (
            r#"{"view": {"mode": "plot", "fov": 30}}"#,
            "scene view: unknown field `fov`",
        ),
        (
            r#"{"view": {"mode": "4d"}}"#,
            r#"scene view.mode: "4d" is not a mode"#,
        ),
        (
            r#"{"view": {"fov": 30}}"#,
            "scene view: missing field `mode`",
        ),
        (
            r#"{"surfaces": [{"builtin": "teapot"}, {"patches": [{"points": [[[0, 0, 0], [1, 0, "z"]]]}]}]}"#,
            r#"scene surfaces[1].patches[0].points[0][1][2]: invalid type: string "z""#,
        ),
        (
            r#"{"surfaces": [{"patches": [{"points": [[[0, 0, 0]]], "w": 1}]}]}"#,
            "scene surfaces[0].patches[0]: unknown field `w`",
        ),
        (r#"{"view": {"mode": "3d", "fov": 1e-30}}"#, "fov"),
        (
            r#"{"view": {"mode": "plot", "x": [-1e308, 1e308]}}"#,
            "view.x",
        ),
        (
            &format!(
                r#"{{"curves": [{{"points": {:?}}}]}}"#,
                vec![[0.0, 0.0]; 34]
            ),
            "has degree 33, over the GPU kernels' limit of 32",
        ),
    ];
    for (text, words) in cases {
        let e = render::parse_scene(text, &base).expect_err(text);
        assert!(e.to_string().contains(words), "{text}: {e}");
    }
    let example = render::read_scene(&base.join("scene.json")).unwrap();
    assert!(!example.curves.is_empty() && !example.surfaces.is_empty());
    let empty = render::parse_scene("{}", &base).unwrap();
    assert!(empty.curves.is_empty() && empty.surfaces.is_empty());
}

#[test]
fn the_example_scene_renders() {
    let Some(renderer) = renderer() else { return };
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let scene = render::read_scene(&base.join("scene.json")).unwrap();
    let frame = renderer.render(&scene, &SMALL).unwrap();
    let background = scene.background.to_rgba8();
    let drawn = frame
        .image
        .pixels
        .chunks_exact(4)
        .filter(|p| *p != background)
        .count();
    assert!(
        drawn > 1000,
        "only {drawn} pixels differ from the background"
    );
}

/// `scene` with every coordinate mapped by x -> s x + t.
fn moved(scene: &Scene, s: f64, t: DVec3) -> Scene {
    let map = |p: &mut DVec3| *p = *p * s + t;
    let mut out = scene.clone();
    for c in &mut out.curves {
        c.points.iter_mut().for_each(map);
    }
    for l in &mut out.polylines {
        l.points.iter_mut().for_each(map);
    }
    for p in &mut out.points {
        p.points.iter_mut().for_each(map);
    }
    for f in &mut out.fills {
        f.points.iter_mut().for_each(map);
    }
    for surface in &mut out.surfaces {
        surface.patches = surface
            .patches
            .iter()
            .map(|p| {
                let (n, m) = p.degrees();
                let points = p
                    .points()
                    .iter()
                    .map(|&q| (DVec3::from(q) * s + t).to_array())
                    .collect();
                let moved = gputess::surface::BezierPatch::new(n, m, points).unwrap();
                match p.weights() {
                    Some(w) => moved.with_weights(w.to_vec()).unwrap(),
                    None => moved,
                }
            })
            .collect();
        if let Tessellation::Tolerance(tol) = &mut surface.tessellation {
            *tol *= s;
        }
    }
    if let View::Plot { x, y, .. } = &mut out.view {
        assert_eq!(t.z, 0.0, "plots show the plane z = 0");
        *x = x.map(|[a, b]| [a * s + t.x, b * s + t.x]);
        *y = y.map(|[a, b]| [a * s + t.y, b * s + t.y]);
    }
    out
}

#[test]
fn scenes_far_from_the_origin_or_tiny_render_like_the_original() {
    let Some(renderer) = renderer() else { return };
    // 1e7 is where f32 keeps only one unit of resolution: without moving
    // the scene to the view's centre on the host, the teapot would be a
    // few jagged pixels.
    for (name, mut scene) in [
        ("teapot", render::default_scene()),
        ("convex-hull", figure("convex-hull")),
        ("surface", figure("surface")),
    ] {
        // The axes go through the origin when it is in view, along the
        // edges when not: the comparison leaves them out.
        if let View::Plot { grid, axes, .. } = &mut scene.view {
            (*grid, *axes) = (false, false);
        }
        let original = renderer.render(&scene, &SMALL).unwrap().image;
        let is_plot = matches!(scene.view, View::Plot { .. });
        for (s, mut t) in [
            (1.0, DVec3::new(1e7, -3e7, 2e7)),
            (1e-6, DVec3::new(0.5, 0.25, -1.0)),
            (1e6, DVec3::ZERO),
            (1e100, DVec3::new(3e100, 0.0, 0.0)),
            (1e-100, DVec3::ZERO),
            (1e300, DVec3::ZERO),
        ] {
            if is_plot {
                t.z = 0.0;
            }
            let image = renderer.render(&moved(&scene, s, t), &SMALL).unwrap().image;
            let (mean, p99, _) = flip(&original, &image);
            assert!(
                mean <= MAX_MEAN_FLIP && p99 <= MAX_P99_FLIP,
                "{name} scaled by {s} and moved by {t}: mean FLIP {mean}, 99th percentile {p99}"
            );
        }
    }
}

#[test]
fn extreme_but_finite_coordinates_render_or_are_refused_by_name() {
    let Some(renderer) = renderer() else { return };
    // Finite extents up to f64's range render (the local frame scales them).
    let mut huge = Scene::new(View::DEFAULT_PLOT);
    huge.polylines.push(ScenePolyline::new(
        vec![DVec3::ZERO, DVec3::new(1e308, 1e308, 0.0)],
        LineStyle::new(Color::BLACK, 3.0),
    ));
    let image = renderer.render(&huge, &SMALL).unwrap().image;
    assert!(
        image.pixels.chunks_exact(4).any(|p| p[0] < 128),
        "the line is missing"
    );
    // A plot of 1e-300 against 1: each axis keeps its own scale.
    let mut tiny = Scene::new(View::Plot {
        x: Some([0.0, 1.0]),
        y: Some([-1e-300, 1e-300]),
        equal_aspect: false,
        grid: false,
        axes: false,
    });
    tiny.polylines.push(ScenePolyline::new(
        vec![DVec3::new(0.0, -1e-300, 0.0), DVec3::new(1.0, 1e-300, 0.0)],
        LineStyle::new(Color::BLACK, 3.0),
    ));
    let image = renderer.render(&tiny, &SMALL).unwrap().image;
    let dark = image.pixels.chunks_exact(4).filter(|p| p[0] < 128).count();
    assert!(dark > 300, "the diagonal is missing ({dark} dark pixels)");
    // A point that f32 cannot hold in the view's frame is refused.
    let mut far = pixel_plot(100, 100);
    far.points.push(render::ScenePoints {
        points: vec![DVec3::new(50.0, 50.0, 0.0), DVec3::new(1e300, 0.0, 0.0)],
        style: LineStyle::new(Color::BLACK, 4.0),
    });
    match renderer.render(&far, &SMALL) {
        Err(Error::InvalidScene { item, reason }) => {
            assert_eq!(item, "points[0]");
            assert!(
                reason.contains("point 1") && reason.contains("too far outside the view"),
                "{reason}"
            );
        }
        other => panic!("{other:?}"),
    }
    // A one-point polyline is a dot, as a one-point curve is.
    let mut dot = pixel_plot(40, 40);
    dot.polylines.push(ScenePolyline::new(
        vec![DVec3::new(20.0, 20.0, 0.0)],
        LineStyle::new(Color::BLACK, 6.0),
    ));
    let image = renderer
        .render(&dot, &RenderOptions::new(40, 40))
        .unwrap()
        .image;
    let area = alpha_area(&image);
    let disc = std::f64::consts::PI * 9.0;
    assert!(
        (area - disc).abs() < 0.1 * disc,
        "dot area {area}, disc {disc}"
    );
}

/// The largest alpha of any pixel: a translucent stroke drawn once
/// everywhere never exceeds its own alpha.
fn max_alpha(image: &Image) -> u8 {
    image
        .pixels
        .chunks_exact(4)
        .map(|p| p[3])
        .max()
        .unwrap_or(0)
}

#[test]
fn translucent_strokes_stay_uniform_with_repeated_points_and_dense_samples() {
    let Some(renderer) = renderer() else { return };
    let (width, height) = (240, 120);
    let alpha = 0.3;
    let limit = (alpha * 255.0f32).round() as u8 + 1;
    let style = LineStyle::new(Color([0.0, 0.0, 0.0, alpha]), 10.0);
    // A square closed by repeating its first point, and a doubled corner.
    let mut square = pixel_plot(width, height);
    let mut line = ScenePolyline::new(
        [
            [20.0, 20.0],
            [100.0, 20.0],
            [100.0, 100.0],
            [100.0, 100.0],
            [20.0, 100.0],
            [20.0, 20.0],
        ]
        .iter()
        .map(|p| DVec3::new(p[0], p[1], 0.0))
        .collect(),
        style,
    );
    line.closed = true;
    square.polylines.push(line);
    let image = renderer
        .render(&square, &RenderOptions::new(width, height))
        .unwrap()
        .image;
    assert!(
        max_alpha(&image) <= limit,
        "repeated points darken: alpha {}",
        max_alpha(&image)
    );
    // A curve sampled far more densely than its pixels.
    let arch = |samples: Option<u32>| {
        let mut scene = pixel_plot(width, height);
        let mut curve = SceneCurve::new(
            vec![
                DVec3::new(20.0, 10.0, 0.0),
                DVec3::new(120.0, 200.0, 0.0),
                DVec3::new(220.0, 10.0, 0.0),
            ],
            style,
        );
        curve.samples = samples;
        scene.curves.push(curve);
        renderer
            .render(&scene, &RenderOptions::new(width, height))
            .unwrap()
            .image
    };
    let automatic = arch(None);
    assert!(max_alpha(&automatic) <= limit);
    for samples in [8192, 262_144] {
        let dense = arch(Some(samples));
        assert!(
            max_alpha(&dense) <= limit,
            "{samples} samples darken: alpha {}",
            max_alpha(&dense)
        );
        // The same stroke: chords through other samples move its edges by
        // under a quarter pixel, not its area.
        let (a, b) = (alpha_area(&automatic), alpha_area(&dense));
        assert!(
            (a - b).abs() <= 0.01 * a,
            "{samples} samples cover {b} px, automatic sampling {a} px"
        );
    }
}

#[test]
fn a_zero_length_polyline_is_a_dot_whatever_its_caps() {
    let Some(renderer) = renderer() else { return };
    let area = |cap| {
        let mut scene = pixel_plot(40, 40);
        let mut line = ScenePolyline::new(
            vec![DVec3::new(20.0, 20.0, 0.0); 2],
            LineStyle::new(Color::BLACK, 8.0),
        );
        line.cap = cap;
        scene.polylines.push(line);
        alpha_area(
            &renderer
                .render(&scene, &RenderOptions::new(40, 40))
                .unwrap()
                .image,
        )
    };
    let disc = std::f64::consts::PI * 16.0;
    for cap in [Cap::Round, Cap::Butt] {
        let a = area(cap);
        assert!((a - disc).abs() < 0.1 * disc, "{cap:?}: {a} against {disc}");
    }
}

/// An eye placed far beyond where `length()` of its offset overflows
/// (1e154) still gets a camera: orthographic from 1e200 away the teapot
/// fills the frame as from nearby, and perspective from there it is
/// smaller than a pixel (the image is the background), with no error.
#[test]
fn an_eye_far_beyond_squared_lengths_still_sees_the_scene() {
    let Some(renderer) = renderer() else { return };
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let scene = |view: &str| {
        render::parse_scene(
            &format!(r##"{{"background": "#ffffff", "view": {view}, "surfaces": [{{"builtin": "teapot"}}]}}"##),
            &base,
        )
        .unwrap()
    };
    let covered = |image: &render::Image| {
        image
            .pixels
            .chunks_exact(4)
            .filter(|p| p[..3] != [255, 255, 255])
            .count()
    };
    let options = RenderOptions::new(64, 64);
    let near = renderer
        .render(
            &scene(r#"{"mode": "3d", "eye": [0, -10, 3], "fov": 0}"#),
            &options,
        )
        .unwrap();
    let far = renderer
        .render(
            &scene(r#"{"mode": "3d", "eye": [0, -1e200, 3e199], "fov": 0}"#),
            &options,
        )
        .unwrap();
    let (near, far_covered) = (covered(&near.image), covered(&far.image));
    assert!(near > 500, "{near} pixels of teapot from nearby");
    assert!(
        far_covered.abs_diff(near) * 10 < near,
        "orthographic: {far_covered} pixels from 1e200 away, {near} from nearby"
    );
    let tiny = renderer
        .render(
            &scene(r#"{"mode": "3d", "eye": [0, -1e200, 3e199]}"#),
            &options,
        )
        .unwrap();
    assert_eq!(covered(&tiny.image), 0);
}

/// Plot views a few subnormals wide (whose tick step is 0 or subnormal)
/// render; their labels once asked `format!` for more decimals than it
/// takes, a panic.
#[test]
fn plot_views_a_few_subnormals_wide_render() {
    let Some(renderer) = renderer() else { return };
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    for view in [
        r#""x": [0, 5e-324], "y": [0, 1]"#,
        r#""x": [-5e-324, 5e-324], "y": [0, 1], "grid": true"#,
        r#""x": [0, 1], "y": [0, 1e-320]"#,
    ] {
        let scene =
            render::parse_scene(&format!(r#"{{"view": {{"mode": "plot", {view}}}}}"#), &base)
                .unwrap();
        let frame = renderer
            .render(&scene, &RenderOptions::new(96, 96))
            .unwrap();
        assert_eq!((frame.image.width, frame.image.height), (96, 96), "{view}");
    }
}

/// An eye within rounding of its target (1e-20 to 1e-300 away, which in
/// the scene's local frame lands on the target) looks the way the world
/// coordinates say, as one 1e-6 away does, in perspective and
/// orthographic views.
#[test]
fn an_eye_next_to_its_target_still_sees_the_scene() {
    let Some(renderer) = renderer() else { return };
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let covered = |d: f64, fov: f64| {
        let text = format!(
            r##"{{"background": "#ffffff", "view": {{"mode": "3d", "eye": [{d:e}, 0, 0], "target": [0, 0, 0], "fov": {fov}}},
                "curves": [{{"points": [[-5, -1, -1], [-5, 1, 1]], "width": 4}}, {{"points": [[-6, 1, -1], [-6, -1, 1]], "width": 4}}]}}"##
        );
        let scene = render::parse_scene(&text, &base).unwrap();
        let frame = renderer
            .render(&scene, &RenderOptions::new(64, 64))
            .unwrap();
        frame
            .image
            .pixels
            .chunks_exact(4)
            .filter(|p| p[..3] != [255, 255, 255])
            .count()
    };
    for fov in [60.0, 0.0] {
        let near = covered(1e-6, fov);
        assert!(near > 50, "fov {fov}: {near} pixels from 1e-6 away");
        for d in [1e-20, 1e-100, 1e-300] {
            let n = covered(d, fov);
            assert!(
                n.abs_diff(near) * 10 < near,
                "fov {fov}, eye {d:e} away: {n} pixels, {near} from 1e-6"
            );
        }
    }
}
