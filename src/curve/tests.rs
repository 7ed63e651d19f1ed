//! Properties the mathematics promises, checked on random curves.

use super::*;
use crate::error::CurveError;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn random_curve(rng: &mut StdRng, degree: usize, dimension: usize, rational: bool) -> BezierCurve {
    let coords = (0..(degree + 1) * dimension)
        .map(|_| rng.random_range(-10.0..10.0))
        .collect();
    let curve = BezierCurve::new(dimension, coords).unwrap();
    if rational {
        let weights = (0..=degree).map(|_| rng.random_range(0.2..5.0)).collect();
        curve.with_weights(weights).unwrap()
    } else {
        curve
    }
}

/// Random curves of every degree 0..=24, every dimension, both kinds.
fn corpus(seed: u64) -> Vec<BezierCurve> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut curves = Vec::new();
    for degree in 0..=24 {
        for dimension in 1..=4 {
            for rational in [false, true] {
                curves.push(random_curve(&mut rng, degree, dimension, rational));
            }
        }
    }
    curves
}

fn params() -> impl Iterator<Item = f64> {
    (0..=40).map(|j| j as f64 / 40.0)
}

/// Scale of a curve's control points, for relative tolerances.
fn scale(c: &BezierCurve) -> f64 {
    c.coords().iter().fold(1.0f64, |m, x| m.max(x.abs()))
}

fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: dimension");
    let err = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(err <= tol, "{what}: |{a:?} - {b:?}| = {err:e} > {tol:e}");
}

#[test]
fn endpoints_are_interpolated() {
    for c in corpus(1) {
        let n = c.degree();
        assert_close(&c.eval(0.0), c.point(0), 1e-14 * scale(&c), "C(0) = P0");
        assert_close(&c.eval(1.0), c.point(n), 1e-14 * scale(&c), "C(1) = Pn");
    }
}

#[test]
fn end_tangents_follow_the_first_and_last_legs() {
    for c in corpus(2).into_iter().filter(|c| c.degree() >= 1) {
        let n = c.degree();
        let w = |i: usize| c.weights().map_or(1.0, |w| w[i]);
        let leg = |a: usize, b: usize, ratio: f64| -> Vec<f64> {
            (0..c.dimension())
                .map(|k| n as f64 * ratio * (c.point(b)[k] - c.point(a)[k]))
                .collect()
        };
        // C'(0) = n (w1/w0) (P1 - P0), C'(1) = n (w_{n-1}/w_n) (Pn - P_{n-1}).
        let tol = 1e-11 * scale(&c) * (n * n) as f64 * 25.0;
        assert_close(&c.derivative(0.0), &leg(0, 1, w(1) / w(0)), tol, "C'(0)");
        assert_close(
            &c.derivative(1.0),
            &leg(n - 1, n, w(n - 1) / w(n)),
            tol,
            "C'(1)",
        );
    }
}

#[test]
fn de_casteljau_and_bernstein_agree() {
    for c in corpus(3) {
        let v = c.view();
        for t in params() {
            let tol = 1e-12 * scale(&c) * 25.0;
            assert_close(&v.eval_de_casteljau(t), &v.eval_bernstein(t), tol, "eval");
            let (a, b) = (
                v.jet_de_casteljau(t, 2, &mut Vec::new()),
                v.jet_bernstein(t, 2),
            );
            let n2 = (c.degree() * c.degree()) as f64;
            assert_close(&a.first, &b.first, tol * n2, "first derivative");
            assert_close(&a.second, &b.second, tol * n2 * n2, "second derivative");
        }
    }
}

#[test]
fn derivatives_match_finite_differences() {
    let h = 1e-5;
    for c in corpus(4).into_iter().filter(|c| c.degree() <= 10) {
        for t in (1..20).map(|j| j as f64 / 20.0) {
            let fd1: Vec<f64> = (0..c.dimension())
                .map(|k| (c.eval(t + h)[k] - c.eval(t - h)[k]) / (2.0 * h))
                .collect();
            let fd2: Vec<f64> = (0..c.dimension())
                .map(|k| (c.eval(t + h)[k] - 2.0 * c.eval(t)[k] + c.eval(t - h)[k]) / (h * h))
                .collect();
            let jet = c.view().jet(t);
            let s = scale(&c) * 1e3;
            assert_close(&jet.first, &fd1, 1e-6 * s, "C' vs central difference");
            assert_close(&jet.second, &fd2, 1e-2 * s, "C'' vs second difference");
        }
    }
}

#[test]
fn hodograph_is_the_derivative() {
    for c in corpus(5).into_iter().filter(|c| !c.is_rational()) {
        let hodo = c.hodograph().unwrap();
        assert_eq!(hodo.degree(), c.degree().saturating_sub(1));
        for t in params() {
            assert_close(
                &hodo.eval(t),
                &c.derivative(t),
                1e-11 * scale(&c) * 100.0,
                "hodograph",
            );
        }
    }
    assert!(corpus(5)
        .iter()
        .filter(|c| c.is_rational())
        .all(|c| c.hodograph().is_none()));
}

#[test]
fn reversed_control_points_give_the_reversed_curve() {
    for c in corpus(6) {
        let r = c.reversed();
        for t in params() {
            assert_close(&r.eval(t), &c.eval(1.0 - t), 1e-12 * scale(&c), "reversed");
        }
    }
}

#[test]
fn affine_maps_commute_with_evaluation() {
    let mut rng = StdRng::seed_from_u64(7);
    for c in corpus(7) {
        let d = c.dimension();
        let matrix: Vec<f64> = (0..d * d).map(|_| rng.random_range(-2.0..2.0)).collect();
        let offset: Vec<f64> = (0..d).map(|_| rng.random_range(-5.0..5.0)).collect();
        let apply = |p: &[f64]| -> [f64; MAX_DIMENSION] {
            let mut out = [0.0; MAX_DIMENSION];
            for r in 0..d {
                out[r] = offset[r] + (0..d).map(|k| matrix[r * d + k] * p[k]).sum::<f64>();
            }
            out
        };
        let mapped = c.map_points(apply).unwrap();
        for t in params() {
            let expected = apply(&c.eval(t));
            assert_close(
                &mapped.eval(t),
                &expected[..d],
                1e-11 * scale(&c) * 10.0,
                "affine",
            );
        }
    }
}

/// Points of a 2D curve lie in the convex hull of its control points.
#[test]
fn points_stay_in_the_convex_hull() {
    fn hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut lower: Vec<[f64; 2]> = Vec::new();
        for &p in &pts {
            while lower.len() >= 2
                && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0
            {
                lower.pop();
            }
            lower.push(p);
        }
        let mut upper: Vec<[f64; 2]> = Vec::new();
        for &p in pts.iter().rev() {
            while upper.len() >= 2
                && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0
            {
                upper.pop();
            }
            upper.push(p);
        }
        lower.pop();
        upper.pop();
        lower.extend(upper);
        lower
    }
    for c in corpus(8)
        .into_iter()
        .filter(|c| c.dimension() == 2 && c.degree() >= 2)
    {
        let pts: Vec<[f64; 2]> = (0..=c.degree())
            .map(|i| [c.point(i)[0], c.point(i)[1]])
            .collect();
        let h = hull(pts);
        for t in params() {
            let p = c.eval(t);
            for k in 0..h.len() {
                let (a, b) = (h[k], h[(k + 1) % h.len()]);
                let edge = [b[0] - a[0], b[1] - a[1]];
                let side = edge[0] * (p[1] - a[1]) - edge[1] * (p[0] - a[0]);
                let len = (edge[0] * edge[0] + edge[1] * edge[1]).sqrt();
                assert!(
                    side >= -1e-12 * len * scale(&c),
                    "C({t}) outside hull edge {k}"
                );
            }
        }
    }
}

/// A line crosses the curve no more often than it crosses the control polygon.
#[test]
fn variation_diminishing() {
    let mut rng = StdRng::seed_from_u64(9);
    for c in corpus(9)
        .into_iter()
        .filter(|c| c.dimension() == 2 && !c.is_rational())
    {
        for _ in 0..8 {
            let (nx, ny, k) = (
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-3.0..3.0),
            );
            let f = |p: &[f64]| nx * p[0] + ny * p[1] - k;
            let changes = |values: Vec<f64>| {
                let signs: Vec<bool> = values
                    .into_iter()
                    .filter(|v| *v != 0.0)
                    .map(|v| v > 0.0)
                    .collect();
                signs.windows(2).filter(|w| w[0] != w[1]).count()
            };
            let polygon = changes((0..=c.degree()).map(|i| f(c.point(i))).collect());
            let curve = changes((0..=2000).map(|j| f(&c.eval(j as f64 / 2000.0))).collect());
            assert!(
                curve <= polygon,
                "curve crosses {curve} times, polygon {polygon}"
            );
        }
    }
}

#[test]
fn elevation_leaves_the_curve_unchanged() {
    for c in corpus(10) {
        let e = c.elevate().unwrap();
        assert_eq!(e.degree(), c.degree() + 1);
        for t in params() {
            assert_close(&e.eval(t), &c.eval(t), 1e-12 * scale(&c) * 10.0, "elevated");
        }
    }
    let top = BezierCurve::new(1, vec![0.0; MAX_DEGREE + 1]).unwrap();
    assert!(matches!(
        top.elevate(),
        Err(CurveError::DegreeTooHigh { .. })
    ));
}

#[test]
fn splitting_leaves_the_curve_unchanged() {
    let mut rng = StdRng::seed_from_u64(11);
    for c in corpus(11) {
        let at = rng.random_range(0.05..0.95);
        let (left, right) = c.split(at);
        for t in params() {
            let tol = 1e-11 * scale(&c) * 10.0;
            assert_close(&left.eval(t), &c.eval(at * t), tol, "left half");
            assert_close(
                &right.eval(t),
                &c.eval(at + (1.0 - at) * t),
                tol,
                "right half",
            );
        }
    }
}

#[test]
fn power_basis_round_trips() {
    for c in corpus(12).into_iter().filter(|c| c.degree() <= 12) {
        let p = c.to_power_basis();
        for t in params() {
            // The monomial form is ill-conditioned: 2^n growth of coefficients.
            let tol = 1e-13 * scale(&c) * 2f64.powi(c.degree() as i32) * 10.0;
            assert_close(&p.eval(t), &c.eval(t), tol, "power basis");
        }
        let back = p.to_bezier().unwrap();
        let tol = 1e-12 * scale(&c) * 4f64.powi(c.degree() as i32);
        assert_close(back.coords(), c.coords(), tol, "back to Bézier");
    }
}

#[test]
fn cubic_matrix_form_matches_de_casteljau() {
    let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]]).unwrap();
    for t in params() {
        let monomials = [1.0, t, t * t, t * t * t];
        for axis in 0..2 {
            let value: f64 = (0..4)
                .map(|k| {
                    monomials[k]
                        * (0..4)
                            .map(|i| CUBIC_MATRIX[k][i] * c.point(i)[axis])
                            .sum::<f64>()
                })
                .sum();
            assert!((value - c.eval(t)[axis]).abs() < 1e-14);
        }
    }
}

#[test]
fn rational_quarter_circle_has_radius_one() {
    let arc = BezierCurve::from_points(&[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
        .unwrap()
        .with_weights(vec![1.0, std::f64::consts::FRAC_1_SQRT_2, 1.0])
        .unwrap();
    for j in 0..=1000 {
        let t = j as f64 / 1000.0;
        let r = arc.eval(t).length();
        assert!((r - 1.0).abs() <= 1e-14, "radius at {t} is {r}");
        let rb = arc.view().eval_bernstein(t).length();
        assert!((rb - 1.0).abs() <= 1e-14, "Bernstein radius at {t} is {rb}");
        // The tangent is perpendicular to the radius.
        let (p, d) = (arc.eval(t), arc.derivative(t));
        assert!((p[0] * d[0] + p[1] * d[1]).abs() < 1e-14 * d.length());
    }
}

#[test]
fn invalid_curves_get_typed_errors() {
    use CurveError::*;
    assert_eq!(BezierCurve::new(2, vec![]), Err(NoPoints));
    assert_eq!(
        BezierCurve::new(0, vec![1.0]),
        Err(UnsupportedDimension { dimension: 0 })
    );
    assert_eq!(
        BezierCurve::new(5, vec![1.0; 5]),
        Err(UnsupportedDimension { dimension: 5 })
    );
    assert_eq!(
        BezierCurve::new(2, vec![1.0; 3]),
        Err(RaggedCoordinates {
            len: 3,
            dimension: 2
        })
    );
    assert!(matches!(
        BezierCurve::new(2, vec![0.0, 1.0, f64::NAN, 0.0]),
        Err(NonFiniteCoordinate {
            point: 1,
            axis: 0,
            ..
        })
    ));
    assert!(matches!(
        BezierCurve::from_slices(&[vec![0.0, 0.0], vec![1.0]]),
        Err(MixedDimension {
            point: 1,
            expected: 2,
            found: 1
        })
    ));
    let line = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 1.0]]).unwrap();
    assert_eq!(
        line.clone().with_weights(vec![1.0]),
        Err(WeightCountMismatch {
            points: 2,
            weights: 1
        })
    );
    assert_eq!(
        line.clone().with_weights(vec![1.0, -0.5]),
        Err(NonPositiveWeight {
            point: 1,
            value: -0.5
        })
    );
    assert_eq!(
        line.clone().with_weights(vec![1.0, 0.0]),
        Err(NonPositiveWeight {
            point: 1,
            value: 0.0
        })
    );
    assert!(matches!(
        line.with_weights(vec![f64::INFINITY, 1.0]),
        Err(NonFiniteWeight { point: 0, .. })
    ));
    assert!(matches!(
        BezierCurve::new(1, vec![0.0; MAX_DEGREE + 2]),
        Err(DegreeTooHigh { degree, .. }) if degree == MAX_DEGREE + 1
    ));
}

/// A coordinate whose control values are all -0 evaluates to -0 by both
/// methods, polynomial and rational, at every parameter (Bernstein's sum
/// once started from +0 and turned them into +0).
#[test]
fn negative_zero_coordinates_stay_negative_zero_by_both_methods() {
    for degree in 0..=6 {
        let coords: Vec<f64> = (0..=degree).flat_map(|i| [-0.0, i as f64 - 2.5]).collect();
        let polynomial = BezierCurve::new(2, coords).unwrap();
        let rational = polynomial
            .clone()
            .with_weights((0..=degree).map(|i| 0.5 + i as f64).collect())
            .unwrap();
        for curve in [&polynomial, &rational] {
            for t in [0.0, 0.125, 0.5, 0.7, 1.0] {
                for method in [Method::DeCasteljau, Method::Bernstein] {
                    let x = curve.view().eval_with(method, t)[0];
                    assert!(
                        x == 0.0 && x.is_sign_negative(),
                        "degree {degree}, rational {}, {method:?} at {t}: {x:?}",
                        curve.is_rational()
                    );
                }
            }
        }
    }
}
