//! The crate's error types.
//!
//! Everything that can go wrong with user data is a typed value that names
//! the offending item (curve index, point index, axis) and what is wrong
//! with it. Nothing in the library panics on user input.

use std::fmt;

/// What is wrong with one curve's data, independent of where it sits in a
/// batch. [`Error::InvalidCurve`] adds the curve's index.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CurveError {
    /// The curve has no control points (a Bézier curve of degree `n` needs
    /// `n + 1`).
    #[error("has no control points")]
    NoPoints,
    /// The dimension is outside `1..=4`.
    #[error("has dimension {dimension}; supported dimensions are 1 to 4")]
    UnsupportedDimension {
        /// The dimension given.
        dimension: usize,
    },
    /// One point has a different number of coordinates than the first.
    #[error("point {point} has {found} coordinates but point 0 has {expected}")]
    MixedDimension {
        /// Index of the offending point.
        point: usize,
        /// The dimension of point 0.
        expected: usize,
        /// The dimension of this point.
        found: usize,
    },
    /// A flat coordinate array whose length is not a multiple of the dimension.
    #[error("has {len} coordinates, which is not a multiple of the dimension {dimension}")]
    RaggedCoordinates {
        /// Number of scalars given.
        len: usize,
        /// The declared dimension.
        dimension: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {point} coordinate {axis} is not finite ({value:?})")]
    NonFiniteCoordinate {
        /// Index of the offending point.
        point: usize,
        /// Axis (0 = x, 1 = y, ...).
        axis: usize,
        /// The value found.
        value: f64,
    },
    /// A weight is NaN or infinite.
    #[error("weight {point} is not finite ({value:?})")]
    NonFiniteWeight {
        /// Index of the offending point.
        point: usize,
        /// The value found.
        value: f64,
    },
    /// A weight is zero or negative (rational curves need `w_i > 0`).
    #[error("weight {point} is {value:?}; weights must be positive")]
    NonPositiveWeight {
        /// Index of the offending point.
        point: usize,
        /// The value found.
        value: f64,
    },
    /// The number of weights differs from the number of points.
    #[error("has {points} points but {weights} weights")]
    WeightCountMismatch {
        /// Number of control points.
        points: usize,
        /// Number of weights.
        weights: usize,
    },
    /// The degree exceeds what the evaluator supports.
    #[error("has degree {degree}, over the limit of {max} for {evaluator}")]
    DegreeTooHigh {
        /// The curve's degree.
        degree: usize,
        /// The largest supported degree.
        max: usize,
        /// Which evaluator has the limit (`"the CPU reference"`, `"the GPU kernels"`).
        evaluator: &'static str,
    },
    /// An explicit parameter is outside `[0, 1]` or not finite.
    #[error("parameter {index} is {value:?}; parameters must be finite and in [0, 1]")]
    ParameterOutOfRange {
        /// Index of the parameter in the curve's list.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// A sample count outside `1..=4294967295`, or an empty parameter list.
    #[error(
        "asks for {samples} samples; the count must be from 1 to 4294967295 (1 sample means t = 0)"
    )]
    InvalidSampleCount {
        /// The count given.
        samples: i64,
    },
    /// A rational curve whose speed peaks in a stretch of `t` too narrow
    /// for the adaptive quadrature to resolve (see
    /// [`crate::curve::arclength::ArcLengthTable::new`]).
    #[error("its arc length cannot be integrated to the accuracy asked: between t = {from:e} and t = {to:e} the speed peaks too narrowly for f64 parameters to resolve (the integral found there is {integral:e}, the chord {chord:e}); weights spanning a very large ratio do this")]
    ArcLengthUnresolved {
        /// Start of the unresolved interval.
        from: f64,
        /// Its end.
        to: f64,
        /// The quadrature's value on it.
        integral: f64,
        /// The chord, a lower bound of the true length on it.
        chord: f64,
    },
    /// Explicit parameters given as an empty list: no sample to evaluate.
    #[error("has an empty list of parameters; give at least one t in [0, 1], or a sample count")]
    EmptyParams,
    /// A coordinate that rounds to infinity in f32 (|x| of about 3.4e38
    /// or more): the GPU's f32 output could not hold the curve's end
    /// points (see `gpu::GPU_MAX_MAGNITUDE`). The f64 kernels take any
    /// finite coordinate, and so does the CPU backend.
    #[error("point {point} has coordinate {value:?}, which rounds to infinity in f32, the output type of the GPU's f32 kernels; use f64 output (the GPU's f64 kernels, where the adapter has SHADER_F64, or the CPU backend)")]
    OutOfGpuRange {
        /// Index of the offending point.
        point: usize,
        /// The value found.
        value: f64,
    },
    /// A coordinate that rounds to infinity in f32, the output precision
    /// asked of the fast CPU backend.
    #[error("point {point} has coordinate {value:?}, which rounds to infinity in f32, the output precision asked for; use f64 output")]
    OutOfF32Range {
        /// Index of the offending point.
        point: usize,
        /// The value found.
        value: f64,
    },
    /// The largest weight over the smallest exceeds what an evaluator
    /// resolves: `2^40` for the f32 GPU kernels
    /// (`gpu::GPU_MAX_WEIGHT_RATIO`), `2^960` for the f64 CPU reference
    /// (`cpu::MAX_WEIGHT_RATIO`).
    #[error(
        "has weights from {min:?} to {max:?}, a ratio over the limit of {limit} for {evaluator}"
    )]
    WeightRatioTooLarge {
        /// The smallest weight.
        min: f64,
        /// The largest weight.
        max: f64,
        /// The limit, in words.
        limit: &'static str,
        /// Which evaluator has the limit.
        evaluator: &'static str,
    },
    /// A per-curve result (an arc length, a curvature) outside the range
    /// of the output type: it would overflow, or a nonzero value would
    /// round to zero.
    #[error("its {quantity} ({value:e}) is outside the range of {output}{hint}")]
    ResultOutOfRange {
        /// `"arc length"`, `"curvature"`.
        quantity: &'static str,
        /// The value in f64 (infinite when it overflowed f64 itself).
        value: f64,
        /// `"f32"` or `"f64"`.
        output: &'static str,
        /// Advice, e.g. `"; use the CPU backend"`.
        hint: &'static str,
    },
    /// A result that the output type cannot represent: a position or
    /// derivative whose magnitude exceeds the largest f32 (GPU) or f64
    /// (CPU).
    #[error("sample {sample} (t = {t:?}): the {quantity} overflows {output}")]
    ResultOverflow {
        /// Index of the sample within the curve.
        sample: usize,
        /// Its parameter.
        t: f64,
        /// `"position"` or `"derivative"`.
        quantity: &'static str,
        /// `"f32"` or `"f64"`.
        output: &'static str,
    },
    /// A curve in a JSON document has neither `params` nor `samples`, and
    /// no default count was given.
    #[error(
        "has no sampling: give `samples` or `params` (or a top-level `samples`, or --samples)"
    )]
    NoSampling,
    /// A curve in a JSON document has both `params` and `samples`.
    #[error("gives both `params` and `samples`; use one")]
    ParamsAndSamples,
    /// A `type` the batch format does not know
    /// ([`crate::TypedCurve::TYPE_NAMES`] lists the valid ones).
    #[error("has type {found:?}; the valid types are bezier, hermite, catmull_rom, circle, arc, ellipse, conic")]
    UnknownType {
        /// The type given.
        found: String,
    },
    /// Catmull-Rom `ends` the batch format does not know.
    #[error("has ends {found:?}; the valid ends are reflect, duplicate, closed")]
    UnknownEnds {
        /// The value given.
        found: String,
    },
    /// A field that this type of curve does not take (`tangents` on a
    /// circle, `weights` on anything but a Bézier curve).
    #[error("has a field `{field}`, which a `{kind}` curve does not take (its fields: {allowed})")]
    UnexpectedField {
        /// The field given.
        field: String,
        /// The curve's type name.
        kind: &'static str,
        /// The fields the type takes, in words.
        allowed: &'static str,
    },
    /// A field that this type of curve needs is missing.
    #[error("is a `{kind}` curve without `{field}`")]
    MissingField {
        /// The missing field.
        field: &'static str,
        /// The curve's type name.
        kind: &'static str,
    },
    /// A field of fixed length (a centre, the semi-axes) with another.
    #[error("`{field}` has {found} numbers; it needs {expected}")]
    WrongLength {
        /// The field.
        field: &'static str,
        /// The length it needs.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A Hermite spline whose tangents do not pair up with its points.
    #[error(
        "has {points} points but {tangents} tangents; a Hermite spline needs one tangent per point"
    )]
    TangentCount {
        /// Number of points.
        points: usize,
        /// Number of tangents.
        tangents: usize,
    },
    /// A tangent whose dimension differs from the points'.
    #[error("tangent {tangent} has {found} coordinates but the points have {expected}")]
    TangentDimension {
        /// Index of the offending tangent.
        tangent: usize,
        /// The points' dimension.
        expected: usize,
        /// This tangent's dimension.
        found: usize,
    },
    /// A tangent coordinate is NaN or infinite.
    #[error("tangent {tangent} coordinate {axis} is not finite ({value:?})")]
    NonFiniteTangent {
        /// Index of the offending tangent.
        tangent: usize,
        /// Axis (0 = x).
        axis: usize,
        /// The value found.
        value: f64,
    },
    /// A spline with fewer points than it needs.
    #[error("has {found} points; a {kind} needs at least {needed}")]
    TooFewPoints {
        /// What the curve is, in words (`"Catmull-Rom spline"`).
        kind: &'static str,
        /// Points given.
        found: usize,
        /// The least it needs.
        needed: usize,
    },
    /// A conic (rational quadratic) given other than three points.
    #[error("has {found} points; a conic needs exactly 3 (start, control point, end)")]
    ConicPointCount {
        /// Points given.
        found: usize,
    },
    /// A Catmull-Rom parameterisation exponent outside `[0, 1]`.
    #[error("has alpha {value:?}; alpha must be finite and in [0, 1] (0 uniform, 0.5 centripetal, 1 chordal)")]
    InvalidAlpha {
        /// The value given.
        value: f64,
    },
    /// Two consecutive points of a Catmull-Rom spline coincide, which with
    /// `alpha > 0` makes a knot interval `|P_{i+1} - P_i|^alpha` zero.
    #[error("points {point} and {next} coincide; a Catmull-Rom spline with alpha > 0 needs distinct consecutive points (alpha = 0 allows them)")]
    CoincidentPoints {
        /// Index of the first of the two.
        point: usize,
        /// Index of the second (0 where a closed spline wraps around).
        next: usize,
    },
    /// A circle, arc or ellipse radius that is not finite and positive.
    #[error("has radius {value:?}; the radius must be finite and positive")]
    InvalidRadius {
        /// The value given.
        value: f64,
    },
    /// An ellipse semi-axis that is not finite and positive.
    #[error("semi-axis {axis} is {value:?}; semi-axes must be finite and positive")]
    InvalidSemiAxis {
        /// 0 for the first (along the rotated x axis), 1 for the second.
        axis: usize,
        /// The value given.
        value: f64,
    },
    /// An arc's sweep that is zero, not finite, or more than a full turn.
    #[error("has sweep {value:?}; the sweep must be finite, non-zero and at most 2 pi (6.283185307179586) in magnitude")]
    InvalidSweep {
        /// The value given.
        value: f64,
    },
    /// A conic's weight that is not finite and positive.
    #[error("has weight {value:?}; a conic's weight must be finite and positive (below 1 an ellipse, 1 a parabola, above 1 a hyperbola)")]
    InvalidConicWeight {
        /// The value given.
        value: f64,
    },
    /// A scalar parameter (a centre coordinate, an angle) that is NaN or
    /// infinite.
    #[error("`{field}` is {value:?}; it must be finite")]
    NonFiniteValue {
        /// The field, e.g. `"center"`, `"start"`, `"rotation"`.
        field: &'static str,
        /// The value found.
        value: f64,
    },
    /// `params` on a curve made of several pieces, whose parameter is not
    /// one `t` in `[0, 1]`.
    #[error("is made of {pieces} pieces and so takes `samples` (per piece), not `params`")]
    ParamsOnPieces {
        /// Number of pieces.
        pieces: usize,
    },
    /// Fewer than 2 samples per piece on a curve of several pieces (each
    /// piece needs both of its ends).
    #[error("asks for {samples} samples per piece of {pieces} pieces; a curve of several pieces needs at least 2 per piece")]
    TooFewSamplesPerPiece {
        /// The count given.
        samples: i64,
        /// Number of pieces.
        pieces: usize,
    },
    /// A problem of one piece of a curve made of several pieces (an
    /// evaluator's error mapped back to the file's curve).
    #[error("piece {piece}: {problem}")]
    InPiece {
        /// Index of the piece within its curve.
        piece: usize,
        /// What is wrong with it.
        problem: Box<CurveError>,
    },
}

/// What is wrong with one patch's data (or its tessellation), independent
/// of where it sits in a file. [`Error::InvalidPatch`] adds its index.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PatchError {
    /// The patch has no control points.
    #[error("has no control points")]
    NoPoints,
    /// A row of the net has a different number of points than row 0.
    #[error("row {row} has {found} points but row 0 has {expected}")]
    RaggedRows {
        /// Index of the offending row.
        row: usize,
        /// Points in row 0.
        expected: usize,
        /// Points in this row.
        found: usize,
    },
    /// The number of points does not match the degrees.
    #[error("has {found} control points; its degrees need {expected}")]
    PointCount {
        /// `(n + 1) (m + 1)`.
        expected: usize,
        /// The number given.
        found: usize,
    },
    /// A degree exceeds the limit.
    #[error("has degree {degree}, over the limit of {max}")]
    DegreeTooHigh {
        /// The degree.
        degree: usize,
        /// The largest supported.
        max: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {column} of row {row}: coordinate {axis} is not finite ({value:?})")]
    NonFiniteCoordinate {
        /// Row (`v` index) of the point.
        row: usize,
        /// Column (`u` index) of the point.
        column: usize,
        /// Axis (0 = x).
        axis: usize,
        /// The value found.
        value: f64,
    },
    /// The number of weights differs from the number of points.
    #[error("has {expected} points but {found} weights")]
    WeightCount {
        /// Number of points.
        expected: usize,
        /// Number of weights.
        found: usize,
    },
    /// A weight that is not finite and positive.
    #[error(
        "weight of point {column} of row {row} is {value:?}; weights must be finite and positive"
    )]
    InvalidWeight {
        /// Row (`v` index).
        row: usize,
        /// Column (`u` index).
        column: usize,
        /// The value found.
        value: f64,
    },
    /// A coordinate that rounds to infinity in f32 (the GPU's output).
    #[error("point {column} of row {row} has coordinate {value:?}, which rounds to infinity in f32, the GPU's output type; use the CPU backend")]
    OutOfGpuRange {
        /// Row (`v` index).
        row: usize,
        /// Column (`u` index).
        column: usize,
        /// The value found.
        value: f64,
    },
    /// A patch whose coordinates are all below f32's normal range (the
    /// GPU's output would be zeros).
    #[error("has coordinates no larger than {largest:?}, below f32's smallest normal number (the GPU's output type); use the CPU backend")]
    BelowGpuRange {
        /// The largest magnitude among its coordinates.
        largest: f64,
    },
    /// Weights spanning more than the GPU tessellation resolves
    /// ([`crate::gpu::PATCH_MAX_WEIGHT_RATIO`]): beyond it f32 cannot
    /// resolve the partials, and so the normals, near the light corners.
    #[error("has weights from {min:?} to {max:?}, a ratio over the GPU tessellation's limit of 2^20 (about 1.05e6, where f32 still resolves the normals); use the CPU backend")]
    WeightRatioTooLarge {
        /// The smallest weight.
        min: f64,
        /// The largest weight.
        max: f64,
    },
    /// One patch's vertices, indices or control net exceed a device buffer
    /// binding (or the engine's chunk limit).
    #[error("needs {bytes} bytes of {what}, over the device's binding limit of {limit} bytes; use a coarser grid (a lower degree for the net) or the CPU backend")]
    TooLargeForDevice {
        /// `"vertices"`, `"indices"` or `"control net"`.
        what: &'static str,
        /// The bytes asked for.
        bytes: u64,
        /// The binding limit.
        limit: u64,
    },
    /// A point of a JSON net that is not `[x, y, z]`.
    #[error("point {column} of row {row} has {found} coordinates; patch points are [x, y, z]")]
    PointDimension {
        /// Row (`v` index).
        row: usize,
        /// Column (`u` index).
        column: usize,
        /// Coordinates found.
        found: usize,
    },
    /// JSON weights with another number of rows than the net.
    #[error("the weights have {found} row(s) but the net has {expected}")]
    WeightRows {
        /// Rows of the net.
        expected: usize,
        /// Rows of weights.
        found: usize,
    },
    /// A row of JSON weights that does not match its row of points.
    #[error("weights row {row} has {found} weights but the net's row has {expected} points")]
    WeightRow {
        /// The row.
        row: usize,
        /// Points in that row of the net.
        expected: usize,
        /// Weights in that row.
        found: usize,
    },
    /// A tolerance that needs more segments than a patch may have.
    #[error("needs {needed:.3e} segments along {direction} to hold the tolerance, over the limit of {max}; use a larger tolerance")]
    RateTooHigh {
        /// `"u"` or `"v"`.
        direction: &'static str,
        /// The segment count the bound asks for.
        needed: f64,
        /// The most segments a patch may have per direction.
        max: u32,
    },
    /// A tolerance finer than the GPU's f32 vertices resolve at this
    /// patch's coordinates.
    #[error("a tolerance of {tolerance:?} is below twice the GPU's vertex accuracy here ({precision:.3e}, f32 at these coordinates); use the CPU backend or a larger tolerance")]
    ToleranceBelowGpuPrecision {
        /// The tolerance asked for.
        tolerance: f64,
        /// The bound on the GPU's vertex error for this patch.
        precision: f64,
    },
    /// A tessellation grid with no segments in a direction.
    #[error("a grid of {u} x {v} segments; both counts must be at least 1")]
    InvalidGrid {
        /// Segments along `u`.
        u: u32,
        /// Segments along `v`.
        v: u32,
    },
}

/// The crate's error type.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// One curve of a batch or input file is invalid.
    #[error("curve {curve}: {problem}")]
    InvalidCurve {
        /// Index of the curve in its batch or file.
        curve: usize,
        /// What is wrong with it.
        problem: CurveError,
    },
    /// One patch of a batch or input file is invalid.
    #[error("patch {patch}: {problem}")]
    InvalidPatch {
        /// Index of the patch in its file or list.
        patch: usize,
        /// What is wrong with it.
        problem: PatchError,
    },
    /// A mesh with more vertices, or index entries, than 32-bit indices
    /// count (`u32::MAX`), whatever memory the host has: a limit of the
    /// mesh format, so the grid asked for is unusable.
    #[error("patch {patch}: the mesh reaches {count} {what} at this patch, more than 32-bit indices count ({max}); use a coarser grid")]
    MeshIndexOverflow {
        /// The first patch whose vertices (or entries) cross the limit.
        patch: usize,
        /// The count up to and including that patch.
        count: u64,
        /// `"vertices"` or `"index entries"`.
        what: &'static str,
        /// The limit, `u32::MAX`.
        max: u64,
    },
    /// A mesh would exceed its size cap (or `u32` vertex indices).
    #[error(
        "patch {patch}: the mesh reaches {bytes} bytes at this patch, over the cap of {cap} bytes"
    )]
    MeshTooLarge {
        /// The first patch whose vertices cross the cap.
        patch: usize,
        /// The mesh's size up to and including that patch.
        bytes: u64,
        /// The cap.
        cap: u64,
    },
    /// A text file (BPT) could not be parsed.
    #[error("{format} line {line}: {message}")]
    Parse {
        /// The format, e.g. `"BPT"`.
        format: &'static str,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A JSON document could not be parsed.
    #[error("malformed JSON at line {line}, column {column}: {message}")]
    Json {
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file (or `-` for standard input/output).
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The requested output format cannot hold this result.
    #[error("cannot write {format}: {reason}")]
    Format {
        /// The output format, e.g. `"NPY"`.
        format: &'static str,
        /// Why not.
        reason: String,
    },
    /// An implicit-curve job is invalid (expression, bounds, resolution).
    #[error("{0}")]
    Implicit(#[from] crate::implicit::ImplicitError),
    /// No GPU adapter could be found.
    #[error("no GPU adapter found ({requested}). {hint}")]
    NoAdapter {
        /// The backends that were tried.
        requested: String,
        /// How to get one.
        hint: &'static str,
    },
    /// The device refused an operation (a validation error, an internal
    /// error of the driver).
    #[error("GPU device error: {0}")]
    Device(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    DeviceOutOfMemory(String),
    /// The device was lost (driver reset, crash); the engine cannot be used
    /// any more.
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// A batch is larger than this build can index, or its output cannot be
    /// allocated.
    #[error("batch too large: {0}")]
    TooLarge(String),
    /// The output of an evaluation would exceed the cap of
    /// [`crate::EvalOptions::max_output_bytes`]; nothing was allocated.
    #[error("curve {curve}: the output reaches {bytes} bytes at this curve, over the cap of {cap} bytes (raise it with --max-output or EvalOptions::with_max_output_bytes)")]
    OutputTooLarge {
        /// The first curve whose output crosses the cap.
        curve: usize,
        /// The output size up to and including that curve.
        bytes: u64,
        /// The cap.
        cap: u64,
    },
    /// One item of a scene to render is unusable.
    #[error("scene {item}: {reason}")]
    InvalidScene {
        /// The item, e.g. `curves[2]` or `view`.
        item: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An image size the renderer cannot make.
    #[error("image size {width}x{height}: each side must be 1 to {max} pixels")]
    ImageSize {
        /// The width asked for.
        width: u32,
        /// The height asked for.
        height: u32,
        /// The largest side ([`crate::render::MAX_IMAGE_SIDE`]).
        max: u32,
    },
    /// A flattening would write more segments than its cap.
    #[error("curve {curve}: flattening needs {segments} or more segments here, over the cap of {cap} (raise the tolerance or the cap)")]
    TooManySegments {
        /// The first curve whose segments cross the cap.
        curve: usize,
        /// The batch's segment count up to and including that curve.
        segments: u64,
        /// The cap.
        cap: u64,
    },
    /// The adapter's compiler does not keep the error-free
    /// transformations of compensated evaluation exact (see
    /// [`crate::gpu::Engine::compensated_arithmetic`]).
    #[error("compensated evaluation is not available on {adapter}: its compiler does not keep TwoSum and TwoProduct exact ({detail}); use the CPU backend (--backend cpu), which does")]
    CompensationUnavailable {
        /// The adapter, as [`crate::gpu::Engine::describe`] puts it.
        adapter: String,
        /// What the self-test found.
        detail: String,
    },
    /// f64 evaluation on the GPU was asked for where the device has no
    /// `SHADER_F64` (see [`crate::gpu::Engine::has_f64`]).
    #[error("f64 evaluation on the GPU needs SHADER_F64, which {adapter} does not offer; use the CPU backend (--backend cpu), which computes in f64")]
    F64Unavailable {
        /// The adapter, as [`crate::gpu::Engine::describe`] puts it.
        adapter: String,
    },
    /// A command-line or API option has an unusable value.
    #[error("invalid {option}: {reason}")]
    InvalidOption {
        /// The option, e.g. `"--curves"`.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl Error {
    /// Wraps a [`CurveError`] with the index of the curve it concerns.
    pub fn curve(curve: usize, problem: CurveError) -> Self {
        Error::InvalidCurve { curve, problem }
    }

    /// The error of a one-curve function, reported for curve `curve` of a
    /// batch (other errors unchanged).
    pub(crate) fn at_curve(self, curve: usize) -> Self {
        match self {
            Error::InvalidCurve { problem, .. } => Error::curve(curve, problem),
            other => other,
        }
    }

    pub(crate) fn io(path: impl fmt::Display, err: impl fmt::Display) -> Self {
        Error::Io {
            path: path.to_string(),
            message: err.to_string(),
        }
    }

    /// This error as found in the file `path`: an [`Error::Io`] naming
    /// the file and saying what was wrong in it (`teapot.json: malformed
    /// JSON at line 3, ...`); an I/O error names its file already and is
    /// kept as it is.
    ///
    /// ```
    /// use gputess::Error;
    /// let e = Error::Json { line: 1, column: 2, message: "expected value".into() };
    /// assert_eq!(e.in_file("a.json").to_string(), "a.json: malformed JSON at line 1, column 2: expected value");
    /// ```
    #[must_use]
    pub fn in_file(self, path: impl fmt::Display) -> Self {
        match self {
            Error::Io { .. } => self,
            other => Error::io(path, other),
        }
    }
}

/// How to get a software Vulkan adapter, shown with [`Error::NoAdapter`].
pub const INSTALL_HINT: &str = "Install Mesa's software Vulkan driver (lavapipe): \
`apt-get install mesa-vulkan-drivers libvulkan1` on Debian/Ubuntu, \
then run with WGPU_BACKEND=vulkan (or WGPU_BACKEND=gl to use Mesa's llvmpipe OpenGL), \
or use the CPU backend (`--backend cpu`).";

/// How to get an adapter for rendering, which has no CPU fallback.
pub const RENDER_INSTALL_HINT: &str = "Rendering needs a GPU adapter; install Mesa's software \
Vulkan driver (lavapipe): `apt-get install mesa-vulkan-drivers libvulkan1` on Debian/Ubuntu, \
then run with WGPU_BACKEND=vulkan (or WGPU_BACKEND=gl to use Mesa's llvmpipe OpenGL).";

impl From<crate::implicit::ExprError> for Error {
    fn from(e: crate::implicit::ExprError) -> Self {
        Error::Implicit(e.into())
    }
}
