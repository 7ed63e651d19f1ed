// From homogeneous results (N, W) and (N', W') to the curve: the
// homogeneous division R = N / W and the quotient rule R' = (N' - R W') / W.

struct Jet {
    position: vec4<f32>,
    derivative: vec4<f32>,
}

fn project_homogeneous(n: vec4<f32>, w: f32, dn: vec4<f32>, dw: f32) -> Jet {
    var jet: Jet;
    jet.position = n / w;
    jet.derivative = (dn - jet.position * dw) / w;
    return jet;
}

fn write_jet(s: Sample, jet: Jet) {
    store_position(s, jet.position);
    if (WITH_DERIVATIVES) {
        store_derivative(s, jet.derivative);
    }
}
