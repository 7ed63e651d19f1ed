//! Implicit curves by the f64 reference: known curves (circle, ellipse,
//! the ovals of Cassini, a thin feature, Viviani's curve), the invariants
//! of the output, and bad input.

use gputess::implicit::{
    classify, contour, subdivide, trace_space_curve, Bounds, Bounds3, Class, ContourOptions,
    Contours, Expr, FromFn, Grid, ImplicitError, ImplicitFn, SpaceOptions, SubdivisionOptions,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

fn grid(min: [f64; 2], max: [f64; 2], resolution: u32) -> Grid {
    Grid::new(Bounds::new(min, max).unwrap(), resolution).unwrap()
}

fn run(text: &str, g: &Grid) -> Contours {
    contour(
        &Expr::parse_2d(text).unwrap(),
        g,
        &ContourOptions::default(),
    )
    .unwrap()
}

/// |f| / |grad f| at every vertex: the first-order distance to the curve.
fn worst_distance(f: &dyn ImplicitFn, contours: &Contours) -> f64 {
    contours
        .polylines
        .iter()
        .flat_map(|l| &l.points)
        .map(|p| {
            let (v, g) = f.jet([p[0], p[1], 0.0]);
            v.abs() / g[0].hypot(g[1])
        })
        .fold(0.0, f64::max)
}

#[test]
fn circle_is_one_counter_clockwise_loop_of_length_12_pi() {
    let g = grid([-8.0, -8.0], [8.0, 8.0], 512);
    let f = Expr::parse_2d("x^2 + y^2 - 36").unwrap();
    let c = contour(&f, &g, &Default::default()).unwrap();
    assert_eq!(c.polylines.len(), 1);
    let loop_ = &c.polylines[0];
    assert!(loop_.closed);
    let length = loop_.length();
    assert!((length / (12.0 * PI) - 1.0).abs() < 1e-3, "{length}");
    // Inside on the left: the loop turns counter-clockwise; its area is
    // that of the inscribed polygon, just under 36 pi.
    let area = loop_.signed_area();
    assert!(
        area > 0.0 && (area / (36.0 * PI) - 1.0).abs() < 1e-3,
        "{area}"
    );
    // Crossings refined to f64 rounding, far inside the cell size.
    assert!(
        worst_distance(&f, &c) < 1e-12 * 8.0,
        "{}",
        worst_distance(&f, &c)
    );
    assert_eq!(c.skipped_cells, 0);
    assert_eq!(c.cells, 512 * 512);
}

/// The complete elliptic integral of the second kind E(m), m = k^2, by the
/// arithmetic-geometric mean.
fn elliptic_e(m: f64) -> f64 {
    let (mut a, mut g) = (1.0f64, (1.0 - m).sqrt());
    let mut sum = m / 2.0;
    let mut power = 0.5;
    while (a - g).abs() > 1e-16 {
        let c = (a - g) / 2.0;
        let next = ((a + g) / 2.0, (a * g).sqrt());
        power *= 2.0;
        sum += power * c * c;
        (a, g) = next;
    }
    PI / (2.0 * a) * (1.0 - sum)
}

#[test]
fn ellipse_perimeter_matches_its_elliptic_integral() {
    let (a, b) = (7.0f64, 3.0f64);
    let perimeter = 4.0 * a * elliptic_e(1.0 - (b * b) / (a * a));
    let g = grid([-8.0, -4.0], [8.0, 4.0], 1024);
    let c = run("x^2 / 49 + y^2 / 9 - 1", &g);
    assert_eq!(c.polylines.len(), 1);
    assert!(c.polylines[0].closed);
    let measured = c.polylines[0].length();
    // An inscribed polygon's chords of length h at curvature k fall short
    // by about k^2 h^2 / 24 relatively: well under 1e-4 here.
    assert!(
        measured < perimeter && (measured / perimeter - 1.0).abs() < 1e-4,
        "{measured} vs {perimeter}"
    );
    assert_eq!((g.nx, g.ny), (1024, 512));
}

/// (x^2 + y^2)^2 - 2 a^2 (x^2 - y^2) + a^4 - b^4: two ovals for b < a, one
/// loop for b > a (a = 1).
#[test]
fn ovals_of_cassini_split_below_the_lemniscate() {
    let g = grid([-2.0, -1.5], [2.0, 1.5], 400);
    for (b, loops) in [(0.9, 2), (0.99, 2), (1.01, 1), (1.2, 1)] {
        let text = format!("(x^2 + y^2)^2 - 2 * (x^2 - y^2) + 1 - {b}^4");
        let f = Expr::parse_2d(&text).unwrap();
        let c = contour(&f, &g, &Default::default()).unwrap();
        assert_eq!(c.polylines.len(), loops, "b = {b}");
        assert!(c.polylines.iter().all(|l| l.closed));
        assert!(c.polylines.iter().all(|l| l.signed_area() > 0.0));
        if loops == 2 {
            // Mirror images: one in each half plane.
            let xs: Vec<f64> = c
                .polylines
                .iter()
                .map(|l| l.points[0][0].signum())
                .collect();
            assert_eq!(xs.iter().sum::<f64>(), 0.0);
        }
        assert!(worst_distance(&f, &c) < 1e-9 * g.cell_size());
        // Subdivision at the same resolution gives the same polylines.
        let s = subdivide(&f, &g, &SubdivisionOptions::default()).unwrap();
        assert_eq!(s.contours.polylines, c.polylines, "b = {b}");
        // Unresolved cells can only be near misses: the curve passes
        // within a cell of them.
        for cell in &s.unresolved {
            let centre = [
                (cell.bounds[0] + cell.bounds[2]) / 2.0,
                (cell.bounds[1] + cell.bounds[3]) / 2.0,
            ];
            let nearest = c
                .polylines
                .iter()
                .flat_map(|l| &l.points)
                .map(|p| (p[0] - centre[0]).hypot(p[1] - centre[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1.5 * g.cell_size(), "b = {b}: {cell:?}");
        }
        assert_eq!(s.contours.cells, c.cells);
        assert!(s.boxes < c.cells / 4, "{} boxes", s.boxes);
    }
}

#[test]
fn saddle_cells_follow_the_centre_value() {
    // One cell around the origin: x y -+ 0.001 is negative at the corners
    // (1, -1) and (-1, 1) and has the sign of -+0.001 at the centre, which
    // joins the negative corners (-) or separates them (+).
    let g = grid([-1.0, -1.0], [1.0, 1.0], 1);
    let c = run("x * y - 0.001", &g);
    assert_eq!(c.polylines.len(), 2);
    let joined = run("x * y + 0.001", &g);
    assert_eq!(joined.polylines.len(), 2);
    // The two rules cut different corners.
    assert_ne!(c.polylines, joined.polylines);
    for lines in [&c, &joined] {
        assert!(lines
            .polylines
            .iter()
            .all(|l| !l.closed && l.points.len() == 2));
    }
}

#[test]
fn curves_leaving_the_bounds_are_open_chains_ending_on_the_edges() {
    let g = grid([0.0, 0.0], [8.0, 8.0], 256);
    let c = run("x^2 + y^2 - 36", &g);
    assert_eq!(c.polylines.len(), 1);
    let arc = &c.polylines[0];
    assert!(!arc.closed);
    let (first, last) = (arc.points[0], arc.points[arc.points.len() - 1]);
    // Negative side (the disc) on the left: the arc runs from (6, 0) to (0, 6).
    assert!(
        (first[0] - 6.0).abs() < 1e-12 && first[1] == 0.0,
        "{first:?}"
    );
    assert!(last[0] == 0.0 && (last[1] - 6.0).abs() < 1e-12, "{last:?}");
    assert!((arc.length() / (3.0 * PI) - 1.0).abs() < 1e-3);
}

#[test]
fn cells_where_f_is_undefined_are_skipped_and_counted() {
    // sqrt(x) is undefined for x < 0: a quarter of the cells are skipped;
    // the curve x = 1 is still found, as a chain from bottom to top.
    let g = grid([-2.0, -2.0], [2.0, 2.0], 64);
    let c = run("sqrt(x) - 1", &g);
    assert_eq!(c.skipped_cells, 64 * 32);
    assert_eq!(c.polylines.len(), 1);
    assert!(c.polylines[0]
        .points
        .iter()
        .all(|p| (p[0] - 1.0).abs() < 1e-12));
    // ln(x^2 + y^2 - 1) is undefined inside the unit disc: the circle of
    // radius sqrt(2) is found around the skipped cells.
    let c = run("ln(x^2 + y^2 - 1)", &g);
    assert!(c.skipped_cells > 0);
    assert_eq!(c.polylines.len(), 1);
    assert!((c.polylines[0].length() / (2.0 * PI * 2f64.sqrt()) - 1.0).abs() < 1e-2);
}

#[test]
fn subdivision_finds_a_thin_feature_that_a_coarse_grid_misses() {
    // The circle of radius 6 and a speck of radius 0.02 between nodes.
    let text = "min(x^2 + y^2 - 36, (x - 7.1)^2 + (y - 5.1)^2 - 0.0004)";
    let f = Expr::parse_2d(text).unwrap();
    let coarse = grid([-8.0, -8.0], [8.0, 8.0], 64);
    let c = contour(&f, &coarse, &Default::default()).unwrap();
    assert_eq!(
        c.polylines.len(),
        1,
        "the coarse grid sees only the big circle"
    );
    // Subdivision at the same resolution reports the speck's cell.
    let s = subdivide(&f, &coarse, &Default::default()).unwrap();
    assert_eq!(s.contours.polylines.len(), 1);
    assert_eq!(s.unresolved.len(), 1, "{:#?}", s.unresolved);
    let cell = s.unresolved[0];
    assert!(cell.zero_found);
    assert!(cell.bounds[0] <= 7.1 && 7.1 <= cell.bounds[2]);
    assert!(cell.bounds[1] <= 5.1 && 5.1 <= cell.bounds[3]);
    // Down to a pixel size of 16/4096 it resolves the speck as a loop,
    // evaluating a small fraction of the 4096^2 cells.
    let fine = grid([-8.0, -8.0], [8.0, 8.0], 4096);
    let s = subdivide(&f, &fine, &Default::default()).unwrap();
    assert_eq!(s.contours.polylines.len(), 2);
    assert!(s.unresolved.is_empty());
    let speck = s
        .contours
        .polylines
        .iter()
        .find(|l| l.length() < 1.0)
        .expect("the speck");
    assert!(speck.closed);
    assert!(
        (speck.length() / (2.0 * PI * 0.02) - 1.0).abs() < 1e-2,
        "{}",
        speck.length()
    );
    assert!(s.boxes < 4096 * 4096 / 50, "{} boxes", s.boxes);
}

#[test]
fn subdivision_reports_a_tangency_it_cannot_resolve() {
    // (x^2 + y^2 - 1)^2 touches zero without changing sign: no grid sees
    // it; subdivision reports the cells along the circle.
    let f = Expr::parse_2d("(x^2 + y^2 - 1)^2").unwrap();
    let g = grid([-2.0, -2.0], [2.0, 2.0], 64);
    assert!(contour(&f, &g, &Default::default())
        .unwrap()
        .polylines
        .is_empty());
    let s = subdivide(&f, &g, &Default::default()).unwrap();
    assert!(s.contours.polylines.is_empty());
    // At least the cells the unit circle passes through (about 4 * 2pi / h).
    let h = g.cell_size();
    assert!(
        s.unresolved.len() as f64 > 4.0 / h,
        "{}",
        s.unresolved.len()
    );
    for cell in &s.unresolved {
        let near = [cell.bounds[0], cell.bounds[2]]
            .iter()
            .flat_map(|&x| [cell.bounds[1], cell.bounds[3]].map(|y| (x * x + y * y).sqrt()))
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
                (lo.min(r), hi.max(r))
            });
        assert!(
            near.0 <= 1.0 + 2.0 * h && near.1 >= 1.0 - 2.0 * h,
            "{cell:?}"
        );
        // f never changes sign; it is exactly 0 at a point of the search
        // only at the circle's dyadic points (+-1, 0) and (0, +-1).
        if cell.zero_found {
            let holds = |x: f64, y: f64| {
                cell.bounds[0] <= x
                    && x <= cell.bounds[2]
                    && cell.bounds[1] <= y
                    && y <= cell.bounds[3]
            };
            assert!(
                holds(1.0, 0.0) || holds(-1.0, 0.0) || holds(0.0, 1.0) || holds(0.0, -1.0),
                "{cell:?}"
            );
        }
    }
    // A closure has no interval bounds: a typed refusal.
    let closure = FromFn(|p: [f64; 3]| p[0]);
    assert_eq!(
        subdivide(&closure, &g, &Default::default()),
        Err(ImplicitError::NoIntervalBounds)
    );
}

#[test]
fn closures_contour_like_expressions() {
    let g = grid([-8.0, -8.0], [8.0, 8.0], 128);
    let closure = FromFn(|p: [f64; 3]| p[0] * p[0] + p[1] * p[1] - 36.0);
    let a = contour(&closure, &g, &Default::default()).unwrap();
    let b = run("x^2 + y^2 - 36", &g);
    assert_eq!(a.polylines.len(), 1);
    for (p, q) in a.polylines[0].points.iter().zip(&b.polylines[0].points) {
        assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
    }
}

#[test]
fn classify_agrees_with_the_distance_to_a_circle() {
    let f = Expr::parse_2d("x^2 + y^2 - 36").unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    let points: Vec<[f64; 2]> = (0..20_000)
        .map(|_| [rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0)])
        .collect();
    let eps = 0.05;
    let classes = classify(&f, &points, eps).unwrap();
    for (p, class) in points.iter().zip(&classes) {
        let r = p[0].hypot(p[1]);
        // |f| / |grad f| = |r^2 - 36| / 2r = |r - 6| (r + 6) / 2r.
        let band = (r * r - 36.0).abs() / (2.0 * r);
        let expected = if band <= eps {
            Class::On
        } else if r < 6.0 {
            Class::Inside
        } else {
            Class::Outside
        };
        assert_eq!(*class, expected, "{p:?}");
    }
    assert!(classes.contains(&Class::On));
    let undefined = classify(&Expr::parse_2d("sqrt(x)").unwrap(), &[[-1.0, 0.0]], 0.0).unwrap();
    assert_eq!(undefined, [Class::Undefined]);
}

/// Viviani's curve: the sphere of radius 2 cut by the cylinder of radius 1
/// through its centre, (1 + cos t, sin t, 2 sin(t / 2)) for t in [0, 4 pi):
/// one closed loop through the double point (2, 0, 0).
#[test]
fn viviani_curve_is_one_closed_loop_of_the_right_length() {
    let sphere = Expr::parse("x^2 + y^2 + z^2 - 4").unwrap();
    let cylinder = Expr::parse("(x - 1)^2 + y^2 - 1").unwrap();
    let bounds = Bounds3::new([-2.5; 3], [2.5; 3]).unwrap();
    let options = SpaceOptions {
        step: Some(0.01),
        ..Default::default()
    };
    let found = trace_space_curve(&sphere, &cylinder, &bounds, &options).unwrap();
    assert_eq!(
        found.curves.len(),
        1,
        "{:?}",
        found
            .curves
            .iter()
            .map(|c| (c.points.len(), c.closed))
            .collect::<Vec<_>>()
    );
    let curve = &found.curves[0];
    assert!(curve.closed && !curve.truncated);
    // Its length, ∫ sqrt(1 + cos^2(t/2)) dt over [0, 4 pi], by Simpson's rule.
    let n = 200_000;
    let h = 4.0 * PI / f64::from(n);
    let speed = |t: f64| (1.0 + (t / 2.0).cos().powi(2)).sqrt();
    let exact: f64 = (0..=n)
        .map(|k| {
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * speed(f64::from(k) * h)
        })
        .sum::<f64>()
        * h
        / 3.0;
    let length = curve.length();
    assert!((length / exact - 1.0).abs() < 1e-4, "{length} vs {exact}");
    for p in &curve.points {
        assert!(
            sphere.value(*p).abs() < 1e-9 && cylinder.value(*p).abs() < 1e-9,
            "{p:?}"
        );
    }
    // It passes the double point twice, on crossing branches.
    let near = curve
        .points
        .iter()
        .filter(|p| ((p[0] - 2.0).powi(2) + p[1] * p[1] + p[2] * p[2]).sqrt() < 0.01)
        .count();
    assert!(near >= 2, "{near}");
}

#[test]
fn space_curves_that_leave_the_bounds_are_open() {
    // A sphere cut by the plane z = 0.5, in a box that cuts the circle.
    let sphere = Expr::parse("x^2 + y^2 + z^2 - 1").unwrap();
    let plane = Expr::parse("z - 0.5").unwrap();
    let bounds = Bounds3::new([0.0, -2.0, -2.0], [2.0, 2.0, 2.0]).unwrap();
    let found = trace_space_curve(&sphere, &plane, &bounds, &Default::default()).unwrap();
    assert_eq!(found.curves.len(), 1);
    let arc = &found.curves[0];
    assert!(!arc.closed);
    // Half the circle of radius sqrt(3)/2, less at most a step at each end.
    let r = 0.75f64.sqrt();
    assert!((arc.length() - PI * r).abs() < 0.05, "{}", arc.length());
    // Two circles: the sphere cut by (z - 0.5)(z + 0.5) = 0.
    let planes = Expr::parse("(z - 0.5) * (z + 0.5)").unwrap();
    let all = Bounds3::new([-2.0; 3], [2.0; 3]).unwrap();
    let found = trace_space_curve(&sphere, &planes, &all, &Default::default()).unwrap();
    assert_eq!(found.curves.len(), 2);
    assert!(found
        .curves
        .iter()
        .all(|c| c.closed && (c.length() / (2.0 * PI * r) - 1.0).abs() < 1e-3));
}

#[test]
fn bad_input_gets_typed_errors() {
    assert!(matches!(
        Bounds::new([0.0, 0.0], [0.0, 1.0]),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new([0.0, 1.0], [1.0, 0.0]),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new([f64::NAN, 0.0], [1.0, 1.0]),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new([-1e308, 0.0], [1e308, 1.0]),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    let b = Bounds::new([0.0, 0.0], [1.0, 1.0]).unwrap();
    assert!(matches!(
        Grid::new(b, 0),
        Err(ImplicitError::InvalidResolution { .. })
    ));
    assert!(matches!(
        Grid::new(b, 1 << 20),
        Err(ImplicitError::InvalidResolution { .. })
    ));
    let g = Grid::new(b, 256).unwrap();
    let f = Expr::parse_2d("sin(40 * x) * sin(40 * y)").unwrap();
    let capped = contour(&f, &g, &ContourOptions { max_crossings: 100 });
    assert!(
        matches!(
            capped,
            Err(ImplicitError::TooManyCrossings { cap: 100, .. })
        ),
        "{capped:?}"
    );
    let e = classify(&f, &[[0.0, 0.0], [f64::INFINITY, 0.0]], 0.1).unwrap_err();
    assert_eq!(
        e,
        ImplicitError::NonFinitePoint {
            point: 1,
            axis: 0,
            value: f64::INFINITY
        }
    );
    assert!(matches!(
        classify(&f, &[[0.0, 0.0]], -1.0),
        Err(ImplicitError::InvalidParameter { .. })
    ));
    assert!(matches!(
        Bounds3::new([0.0; 3], [1.0, 1.0, 0.0]),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    let sphere = Expr::parse("x^2 + y^2 + z^2 - 1").unwrap();
    let b3 = Bounds3::new([-1.0; 3], [1.0; 3]).unwrap();
    let zero = SpaceOptions {
        step: Some(0.0),
        ..Default::default()
    };
    assert!(matches!(
        trace_space_curve(&sphere, &sphere, &b3, &zero),
        Err(ImplicitError::InvalidParameter { .. })
    ));
    // Two equal surfaces have no transversal intersection: nothing traced,
    // no hang.
    let same = trace_space_curve(&sphere, &sphere, &b3, &Default::default()).unwrap();
    assert!(same.curves.is_empty());
}

#[test]
fn poles_and_jumps_are_skipped_not_drawn() {
    // f changes sign across a pole or a jump without vanishing: no curve.
    for (text, bounds, real) in [
        ("1 / (x^2 + y^2 - 1)", ([-2.0, -2.0], [2.1, 2.0]), 0),
        ("1 / x - y", ([-1.0, -2.0], [1.1, 2.0]), 2),
        ("tan(x) - y", ([-5.0, -5.0], [5.0, 5.0]), 4),
    ] {
        let g = grid(bounds.0, bounds.1, 63);
        let f = Expr::parse_2d(text).unwrap();
        let c = contour(&f, &g, &Default::default()).unwrap();
        assert!(c.skipped_cells > 0, "{text}");
        // The real branches only: every vertex on the curve.
        assert!(worst_distance(&f, &c) < 1e-9 * g.cell_size(), "{text}");
        let long = c.polylines.iter().filter(|l| l.points.len() > 2).count();
        assert!(
            long <= real + 1 && (real == 0) == c.polylines.is_empty(),
            "{text}: {} polylines",
            c.polylines.len()
        );
        let s = subdivide(&f, &g, &Default::default()).unwrap();
        assert_eq!(s.contours.polylines, c.polylines, "{text}");
    }
}

#[test]
fn subdivision_reports_a_line_of_double_roots() {
    // x^2 vanishes on the whole line x = 0 without changing sign; the
    // grid's nodes lie on it.
    let g = grid([-1.0, -1.0], [1.0, 1.0], 64);
    let s = subdivide(&Expr::parse_2d("x^2").unwrap(), &g, &Default::default()).unwrap();
    assert!(s.contours.polylines.is_empty());
    assert!(s.unresolved.len() >= 64, "{}", s.unresolved.len());
    assert!(s
        .unresolved
        .iter()
        .all(|c| c.bounds[0] <= 0.0 && c.bounds[2] >= 0.0));
    let point = subdivide(
        &Expr::parse_2d("x^2 + y^2").unwrap(),
        &g,
        &Default::default(),
    )
    .unwrap();
    assert!(!point.unresolved.is_empty());
    assert!(point
        .unresolved
        .iter()
        .all(|c| c.zero_found || c.bounds[0].abs() < 0.1));
}

#[test]
fn degenerate_space_curves_are_refused_or_empty() {
    let sphere = Expr::parse("x^2 + y^2 + z^2 - 1").unwrap();
    let b = Bounds3::new([-3.0; 3], [3.0; 3]).unwrap();
    // A tangent plane meets the sphere in one point: no curve.
    let touching = trace_space_curve(
        &sphere,
        &Expr::parse("z - 1").unwrap(),
        &b,
        &Default::default(),
    )
    .unwrap();
    assert!(
        touching.curves.iter().all(|c| c.length() < 0.1),
        "{:?}",
        touching
            .curves
            .iter()
            .map(|c| c.points.len())
            .collect::<Vec<_>>()
    );
    // Steps out of proportion with the bounds.
    for step in [1e-12, 1e9] {
        let options = SpaceOptions {
            step: Some(step),
            ..Default::default()
        };
        let r = trace_space_curve(&sphere, &Expr::parse("z - x").unwrap(), &b, &options);
        assert!(
            matches!(r, Err(ImplicitError::InvalidParameter { name: "step", .. })),
            "{r:?}"
        );
    }
    // The point budget holds across curves.
    let options = SpaceOptions {
        max_points: 500,
        ..Default::default()
    };
    let planes = Expr::parse("sin(3 * z)").unwrap();
    let found = trace_space_curve(&sphere, &planes, &b, &options).unwrap();
    let total: usize = found.curves.iter().map(|c| c.points.len()).sum();
    assert!(total <= 500 + found.curves.len(), "{total}");
}

#[test]
fn round_two_edge_cases() {
    // Space curves do not depend on how f and g are scaled.
    let b = Bounds3::new([-2.0; 3], [2.0; 3]).unwrap();
    for (f, g) in [
        ("1e6 * (x^2 + y^2 + z^2 - 1)", "z"),
        ("x^2 + y^2 + z^2 - 1", "1e-6 * z"),
    ] {
        let found = trace_space_curve(
            &Expr::parse(f).unwrap(),
            &Expr::parse(g).unwrap(),
            &b,
            &Default::default(),
        )
        .unwrap();
        assert_eq!(found.curves.len(), 1, "{f}, {g}");
        assert!(
            (found.curves[0].length() / (2.0 * PI) - 1.0).abs() < 1e-3,
            "{f}, {g}"
        );
    }
    // A steep function: regula falsi stalls, the bisections do not.
    let f = Expr::parse_2d("exp(700 * (y - x - 0.01)) - 1").unwrap();
    let g = grid([-1.0, -1.0], [1.0, 1.0], 4);
    let c = contour(&f, &g, &Default::default()).unwrap();
    for p in c.polylines.iter().flat_map(|l| &l.points) {
        assert!((p[1] - p[0] - 0.01).abs() < 1e-12, "{p:?}");
    }
    // Cells below f64's resolution at their coordinates.
    // At 1e15, f64's step is 0.125: a cell must span 8 of them.
    let far = Bounds::new([1e15, 0.0], [1e15 + 64.0, 64.0]).unwrap();
    assert!(matches!(
        Grid::new(far, 64),
        Err(ImplicitError::InvalidBounds { .. })
    ));
    assert!(Grid::new(far, 16).is_ok());
}
