// From homogeneous results to the curve: R = N / W and the quotient rule
// R' = (N' - R W') / W. Polynomial curves skip the division (W = 1).

// Position and first derivative of the homogeneous curve (N, W).
struct HomogeneousJet {
    position: vec4<real>,
    weight: real,
    derivative: vec4<real>,
    weight_derivative: real,
}

struct Jet {
    position: vec4<real>,
    derivative: vec4<real>,
}

fn project_jet(rational: bool, h: HomogeneousJet) -> Jet {
    if (!rational) {
        return Jet(h.position, h.derivative);
    }
    let position = h.position / h.weight;
    return Jet(position, (h.derivative - position * h.weight_derivative) / h.weight);
}

// What is stored of a jet: R and R' scaled back by w.output_scale, R' +0
// exactly for a constant curve (with the degree a pipeline constant,
// compilers may fold (0 - R 0) / W to -0).
fn output_jet(w: TileWork, h: HomogeneousJet) -> Jet {
    let jet = project_jet(w.rational, h);
    var derivative = jet.derivative * w.output_scale;
    if (w.degree == 0u) {
        derivative = vec4<real>(0.0);
    }
    return Jet(jet.position * w.output_scale, derivative);
}

fn write_jet(w: TileWork, k: u32, h: HomogeneousJet) {
    let jet = output_jet(w, h);
    store_position(w, k, jet.position);
    if (WITH_DERIVATIVES) {
        store_derivative(w, k, jet.derivative);
    }
}
