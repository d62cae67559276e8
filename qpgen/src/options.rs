//! Generator options, built with a small builder.

/// Floating-point type of the generated solver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Scalar {
    /// Single precision, for MCUs with a single-precision FPU (Cortex-M4F).
    F32,
    /// Double precision.
    #[default]
    F64,
}

impl Scalar {
    /// The Rust type name, `f32` or `f64`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Scalar::F32 => "f32",
            Scalar::F64 => "f64",
        }
    }

    /// Parses `f32` or `f64`.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "f32" => Some(Scalar::F32),
            "f64" => Some(Scalar::F64),
            _ => None,
        }
    }
}

/// Solution method of the generated solver. With the `cli` feature it is also the values of
/// `qpgen --method` (the variants' first doc lines are their help).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// Dual active-set method (Goldfarb-Idnani, specialised to the identity Hessian): exact,
    /// warm-started.
    #[default]
    ActiveSet,
    /// Explicit (piecewise-affine) solution with a point-location tree, for small `n`.
    Explicit,
    /// Primal-dual interior-point method (Mehrotra predictor-corrector): a fixed number of Newton steps, then an active-set crossover.
    InteriorPoint,
}

impl Method {
    /// The name used on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::ActiveSet => "active-set",
            Method::Explicit => "explicit",
            Method::InteriorPoint => "interior-point",
        }
    }

    /// Parses a method name as written on the command line.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "active-set" => Some(Method::ActiveSet),
            "explicit" => Some(Method::Explicit),
            "interior-point" => Some(Method::InteriorPoint),
            _ => None,
        }
    }
}

/// Default number of points of the worst-case search: none. The search is opt-in
/// ([`Options::worst_case_points`], `--worst-case-points N`): it runs the solver on every point,
/// which takes seconds in an optimised generator but much longer in a build script's
/// unoptimised one. Without it the header states the iteration bound and that no search ran.
/// The committed solvers of this repository are generated with
/// [`RECOMMENDED_WORST_CASE_POINTS`].
pub const DEFAULT_WORST_CASE_POINTS: u64 = 0;

/// A search size that finds the hard inputs of the example polytopes: about 2 s for the
/// active-set method in an optimised generator.
pub const RECOMMENDED_WORST_CASE_POINTS: u64 = 1_000_000;

/// Default levels per node of the explicit solver's tree for `f32`: the binary tree. `f32`
/// is the type of microcontrollers (the Cortex-M4F's FPU), whose in-order core makes a wider
/// node's tests one after the other and would only make more of them.
pub const DEFAULT_NODE_LEVELS_F32: u32 = 1;
/// Default levels per node for `f64`, the type of hosts: superscalar cores make a node's
/// tests in parallel (measured: `docs/methods.md`, explicit method).
pub const DEFAULT_NODE_LEVELS_F64: u32 = 3;
/// Most levels per node (`2^5 - 1` tests: the solver keeps their outcomes in a `u32`).
pub const MAX_NODE_LEVELS: u32 = 5;

/// What to generate. Start from [`Options::default`] and chain the setters.
///
/// ```
/// use qpgen::{Options, Scalar};
/// let opts = Options::default().scalar(Scalar::F32).module_name("wrist");
/// assert_eq!(opts.scalar_type(), Scalar::F32);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    scalar: Scalar,
    method: Method,
    module_name: Option<String>,
    max_iterations: Option<u32>,
    max_regions: Option<usize>,
    node_levels: Option<u32>,
    worst_case_points: Option<u64>,
    safe_point: Option<Vec<f64>>,
}

impl Options {
    /// Sets the scalar type (default `f64`).
    #[must_use]
    pub fn scalar(mut self, scalar: Scalar) -> Self {
        self.scalar = scalar;
        self
    }

    /// Sets the method (default active set).
    #[must_use]
    pub fn method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// Sets the name of the generated module (default: the polytope's name).
    #[must_use]
    pub fn module_name(mut self, name: impl Into<String>) -> Self {
        self.module_name = Some(name.into());
        self
    }

    /// Sets the number of points of the worst-case search (default
    /// [`DEFAULT_WORST_CASE_POINTS`], no search; see [`RECOMMENDED_WORST_CASE_POINTS`]).
    #[must_use]
    pub fn worst_case_points(mut self, points: u64) -> Self {
        self.worst_case_points = Some(points);
        self
    }

    /// Sets the safe point, in place of the file's `interior_point`: the point the solver
    /// returns for invalid input and the anchor of every fallback. It must be strictly inside.
    #[must_use]
    pub fn safe_point(mut self, point: impl Into<Vec<f64>>) -> Self {
        self.safe_point = Some(point.into());
        self
    }

    /// The safe point, if set.
    #[must_use]
    pub fn safe_point_override(&self) -> Option<&[f64]> {
        self.safe_point.as_deref()
    }

    /// The number of points of the worst-case search.
    #[must_use]
    pub fn worst_case_points_count(&self) -> u64 {
        self.worst_case_points.unwrap_or(DEFAULT_WORST_CASE_POINTS)
    }

    /// The number of points of the worst-case search, if set.
    #[must_use]
    pub fn worst_case_points_override(&self) -> Option<u64> {
        self.worst_case_points
    }

    /// Sets the iteration limit (default `4 (m + n)`, at least 20, for the active-set method;
    /// 30 for the interior-point method).
    #[must_use]
    pub fn max_iterations(mut self, limit: u32) -> Self {
        self.max_iterations = Some(limit);
        self
    }

    /// Sets the most regions of an explicit solver (default
    /// [`DEFAULT_MAX_REGIONS`](crate::math::explicit::DEFAULT_MAX_REGIONS)); generation fails beyond it.
    #[must_use]
    pub fn max_regions(mut self, limit: usize) -> Self {
        self.max_regions = Some(limit);
        self
    }

    /// Sets the levels of the explicit solver's binary point-location tree that one node tests
    /// at once, 1 to [`MAX_NODE_LEVELS`] (default [`DEFAULT_NODE_LEVELS_F32`] for `f32`,
    /// [`DEFAULT_NODE_LEVELS_F64`] for `f64`). The same tests on every path, so the same leaf
    /// for every input; a node of `k` levels makes its `2^k - 1` tests (padded below leaves)
    /// independently of each other, which shortens the walk's chain of dependent steps on a
    /// superscalar core, at `(2^k - 1) / k` times the tests and more table space.
    #[must_use]
    pub fn node_levels(mut self, levels: u32) -> Self {
        self.node_levels = Some(levels);
        self
    }

    /// The levels per node, if set.
    #[must_use]
    pub fn node_levels_override(&self) -> Option<u32> {
        self.node_levels
    }

    /// The levels per node in force: the option, else the default for the scalar type.
    #[must_use]
    pub fn node_levels_count(&self) -> u32 {
        self.node_levels.unwrap_or(match self.scalar {
            Scalar::F32 => DEFAULT_NODE_LEVELS_F32,
            Scalar::F64 => DEFAULT_NODE_LEVELS_F64,
        })
    }

    /// The region limit, if set.
    #[must_use]
    pub fn max_regions_override(&self) -> Option<usize> {
        self.max_regions
    }

    /// The region limit in force.
    #[must_use]
    pub fn max_regions_limit(&self) -> usize {
        self.max_regions
            .unwrap_or(crate::math::explicit::DEFAULT_MAX_REGIONS)
    }

    /// The scalar type.
    #[must_use]
    pub fn scalar_type(&self) -> Scalar {
        self.scalar
    }

    /// The method.
    #[must_use]
    pub fn method_kind(&self) -> Method {
        self.method
    }

    /// The module name, if set.
    #[must_use]
    pub fn module_name_override(&self) -> Option<&str> {
        self.module_name.as_deref()
    }

    /// The iteration limit, if set.
    #[must_use]
    pub fn max_iterations_override(&self) -> Option<u32> {
        self.max_iterations
    }
}
