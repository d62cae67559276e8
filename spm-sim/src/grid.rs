//! Classification of a joint-space grid into feasible and forbidden points, in parallel (std).
//!
//! Every point is evaluated with [`feasibility::evaluate`](firmware_sim::feasibility::evaluate): FK from
//! home by continuation, both conditioning indices, the collision model. When all three axes are
//! the same, the cyclic symmetry of the legs is used: `theta -> (theta3, theta1, theta2)` maps a
//! configuration to an equivalent one (a 120 deg turn of the whole robot about `+z`), so only one
//! representative per orbit is evaluated, about a third of the grid. The work is spread over
//! threads with [`std::thread::scope`].

use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use firmware_sim::feasibility::{evaluate, Feasibility, FeasibilityOptions};
use firmware_sim::kinematics::{ConditionNorm, FkError, Spm};
use firmware_sim::real::Real;

/// Largest number of points per axis accepted (keeps every index product far from overflow).
pub const MAX_AXIS_POINTS: usize = 10_000;
/// Largest number of grid points accepted.
pub const MAX_POINTS: usize = 100_000_000;

/// A grid axis: `count` values `lower + k step`, `k = 0..count`, in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// The first value.
    pub lower: f64,
    /// The spacing (positive).
    pub step: f64,
    /// The number of values.
    pub count: usize,
}

/// Why a grid could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GridError {
    /// A bound or the step is NaN or infinite.
    NonFinite,
    /// The step is not positive.
    NonPositiveStep(f64),
    /// `upper < lower`.
    EmptyAxis {
        /// The lower bound.
        lower: f64,
        /// The upper bound.
        upper: f64,
    },
    /// More than [`MAX_AXIS_POINTS`] per axis or [`MAX_POINTS`] in all.
    TooLarge(f64),
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite => f.write_str("grid bounds and step must be finite"),
            Self::NonPositiveStep(s) => write!(f, "grid step must be positive, got {s}"),
            Self::EmptyAxis { lower, upper } => {
                write!(f, "grid upper bound {upper} is below the lower bound {lower}")
            }
            Self::TooLarge(n) => write!(
                f,
                "grid too large ({n} points; at most {MAX_AXIS_POINTS} per axis, {MAX_POINTS} in all)"
            ),
        }
    }
}

impl std::error::Error for GridError {}

impl Axis {
    /// The axis from `lower` to `upper` (included when it is on the grid, up to `1e-9` steps).
    pub fn new(lower: f64, upper: f64, step: f64) -> Result<Self, GridError> {
        if !(lower.is_finite() && upper.is_finite() && step.is_finite()) {
            return Err(GridError::NonFinite);
        }
        if !(step > 0.0) {
            return Err(GridError::NonPositiveStep(step));
        }
        if upper < lower {
            return Err(GridError::EmptyAxis { lower, upper });
        }
        let intervals = ((upper - lower) / step + 1e-9).floor();
        if !(intervals < MAX_AXIS_POINTS as f64) {
            return Err(GridError::TooLarge(intervals + 1.0));
        }
        // In range [0, MAX_AXIS_POINTS): the conversion is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let count = intervals as usize + 1;
        Ok(Self { lower, step, count })
    }

    /// The `k`-th value, degrees.
    pub fn value(&self, k: usize) -> f64 {
        self.lower + self.step * k as f64
    }

    /// The last value, degrees (the upper bound, or the grid value just below it).
    pub fn upper(&self) -> f64 {
        self.value(self.count.saturating_sub(1))
    }

    /// The index of a value that lies on the axis (within `1e-6` steps), if any.
    pub fn index_of(&self, value: f64) -> Option<usize> {
        let k = ((value - self.lower) / self.step).round();
        if !(k >= 0.0 && k < self.count as f64)
            || (self.value(k as usize) - value).abs() > 1e-6 * self.step
        {
            return None;
        }
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        Some(k as usize)
    }
}

/// A 3D grid of joint configurations in degrees. Points are numbered in row-major order with the
/// last variable fastest: `index = ((i1 n2) + i2) n3 + i3`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The axes of `theta1`, `theta2`, `theta3` (private: [`Grid::new`] bounds the size).
    axes: [Axis; 3],
}

impl Grid {
    /// A grid from per-axis axes; fails if it has more than [`MAX_POINTS`] points.
    pub fn new(axes: [Axis; 3]) -> Result<Self, GridError> {
        let [a, b, c] = axes;
        let n = a.count as f64 * b.count as f64 * c.count as f64;
        if n > MAX_POINTS as f64 {
            return Err(GridError::TooLarge(n));
        }
        Ok(Self { axes })
    }

    /// The axes of `theta1`, `theta2`, `theta3`.
    pub fn axes(&self) -> [Axis; 3] {
        self.axes
    }

    /// The same axis three times.
    pub fn cube(lower: f64, upper: f64, step: f64) -> Result<Self, GridError> {
        let axis = Axis::new(lower, upper, step)?;
        Self::new([axis; 3])
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        let [a, b, c] = self.axes;
        a.count * b.count * c.count
    }

    /// Whether the grid has no points (never, for a grid built by [`Grid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The linear index of `[i1, i2, i3]`.
    pub fn index(&self, [i1, i2, i3]: [usize; 3]) -> usize {
        let [_, b, c] = self.axes;
        (i1 * b.count + i2) * c.count + i3
    }

    /// The axis indices `[i1, i2, i3]` of a linear index.
    pub fn indices(&self, index: usize) -> [usize; 3] {
        let [_, b, c] = self.axes;
        let (rest, i3) = (index / c.count.max(1), index % c.count.max(1));
        let (i1, i2) = (rest / b.count.max(1), rest % b.count.max(1));
        [i1, i2, i3]
    }

    /// The configuration (degrees) at axis indices `[i1, i2, i3]`.
    pub fn point(&self, [i1, i2, i3]: [usize; 3]) -> [f64; 3] {
        let [a, b, c] = self.axes;
        [a.value(i1), b.value(i2), c.value(i3)]
    }

    /// Whether the cyclic symmetry can be used: all three axes identical.
    pub fn is_cyclic(&self) -> bool {
        let [a, b, c] = self.axes;
        a == b && b == c
    }

    /// The representative of a point's orbit under `[i1, i2, i3] -> [i3, i1, i2]`: the smallest
    /// linear index of the three (the grid must be cyclic).
    pub fn representative(&self, index: usize) -> usize {
        let [i1, i2, i3] = self.indices(index);
        index
            .min(self.index([i3, i1, i2]))
            .min(self.index([i2, i3, i1]))
    }
}

/// What was found at one grid point, as bit flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PointFlags(pub u16);

impl PointFlags {
    /// Feasible (under the chosen norm and `zeta_min`).
    pub const FEASIBLE: u16 = 1 << 0;
    /// FK from home failed (no convergence).
    pub const NO_FK: u16 = 1 << 1;
    /// FK converged onto a pose rejected by the singularity guards (zeta set to 0).
    pub const SINGULAR_POSE: u16 = 1 << 2;
    /// `zeta_F < zeta_min`.
    pub const ZETA_F_LOW: u16 = 1 << 3;
    /// `zeta_2 < zeta_min`.
    pub const ZETA_2_LOW: u16 = 1 << 4;
    /// C1 fires (elbow vs distal).
    pub const C1: u16 = 1 << 5;
    /// C2 fires (distal vs distal).
    pub const C2: u16 = 1 << 6;
    /// C3 fires on the upper stop (`phi > phi_max`).
    pub const C3_ABOVE_MAX: u16 = 1 << 7;
    /// C3 fires on the lower stop (`phi < phi_min`).
    pub const C3_BELOW_MIN: u16 = 1 << 8;
    /// Measures taken at the last Newton iterate of a failed FK (diagnostic only).
    pub const FROM_LAST_ITERATE: u16 = 1 << 9;

    /// Whether all bits of `mask` are set.
    pub fn has(self, mask: u16) -> bool {
        self.0 & mask == mask
    }

    /// Whether any bit of `mask` is set.
    pub fn any(self, mask: u16) -> bool {
        self.0 & mask != 0
    }

    /// Whether the point is feasible.
    pub fn feasible(self) -> bool {
        self.has(Self::FEASIBLE)
    }
}

/// Evaluates one configuration (degrees) into flags.
pub fn classify_point(
    spm: &Spm<f64>,
    theta_deg: [f64; 3],
    options: &FeasibilityOptions<f64>,
) -> PointFlags {
    let theta = theta_deg.map(f64::deg);
    let evaluation = evaluate(spm, &theta, options);
    let mut bits = 0u16;
    let mut set = |cond: bool, bit: u16| {
        if cond {
            bits |= bit;
        }
    };
    set(
        evaluation.feasibility(options) == Feasibility::Feasible,
        PointFlags::FEASIBLE,
    );
    match &evaluation.fk {
        Ok(_) => {}
        Err(FkError::Singular { .. }) => set(true, PointFlags::SINGULAR_POSE),
        Err(_) => set(true, PointFlags::NO_FK | PointFlags::FROM_LAST_ITERATE),
    }
    let singular_pose = matches!(evaluation.fk, Err(FkError::Singular { .. }));
    match &evaluation.pose {
        Some(pose) => {
            let low = |norm| singular_pose || !(pose.zeta(norm) >= options.zeta_min);
            set(low(ConditionNorm::Frobenius), PointFlags::ZETA_F_LOW);
            set(low(ConditionNorm::Spectral), PointFlags::ZETA_2_LOW);
            let c = &pose.collision;
            set(c.elbow_distal, PointFlags::C1);
            set(c.distal_distal, PointFlags::C2);
            set(c.hinge_above_max, PointFlags::C3_ABOVE_MAX);
            set(c.hinge_below_min, PointFlags::C3_BELOW_MIN);
        }
        None => set(true, PointFlags::ZETA_F_LOW | PointFlags::ZETA_2_LOW),
    }
    PointFlags(bits)
}

/// How to classify a grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// The feasibility criteria.
    pub feasibility: FeasibilityOptions<f64>,
    /// Worker threads; 0 = one per available core.
    pub threads: usize,
    /// Use the cyclic symmetry when the grid allows it.
    pub use_symmetry: bool,
}

impl Default for GridOptions {
    fn default() -> Self {
        Self {
            feasibility: FeasibilityOptions::default(),
            threads: 0,
            use_symmetry: true,
        }
    }
}

/// Progress of a running classification, shared with a display thread.
#[derive(Debug, Default)]
pub struct Progress {
    /// Points evaluated so far.
    pub done: AtomicUsize,
    /// Points to evaluate (set when the classification starts).
    pub total: AtomicUsize,
}

/// Counts over all grid points (orbits expanded).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counts {
    /// Grid points.
    pub points: usize,
    /// `zeta_F < zeta_min` (pointwise; 0 at guarded singular poses and failed FKs).
    pub zeta_f_low: usize,
    /// `zeta_2 < zeta_min`.
    pub zeta_2_low: usize,
    /// C1: elbow vs distal.
    pub c1: usize,
    /// C2: distal vs distal.
    pub c2: usize,
    /// C3 upper stop: `phi > phi_max`.
    pub c3_above_max: usize,
    /// C3 lower stop: `phi < phi_min`.
    pub c3_below_min: usize,
    /// C3 either stop.
    pub c3: usize,
    /// Any collision (C1, C2 or C3).
    pub collision: usize,
    /// FK from home did not converge.
    pub no_fk: usize,
    /// FK converged onto a guarded singular pose.
    pub singular_pose: usize,
    /// Infeasible points whose only reason is C3.
    pub only_c3: usize,
    /// Infeasible points whose only reason is C1.
    pub only_c1: usize,
    /// Forbidden points.
    pub infeasible: usize,
    /// Feasible points.
    pub feasible: usize,
}

impl Counts {
    /// Adds one point's flags; `norm` decides which index counts as singular.
    fn add(&mut self, f: PointFlags, norm: ConditionNorm) {
        let inc = |c: &mut usize, cond: bool| *c += usize::from(cond);
        let c1 = f.has(PointFlags::C1);
        let c2 = f.has(PointFlags::C2);
        let c3 = f.any(PointFlags::C3_ABOVE_MAX | PointFlags::C3_BELOW_MIN);
        let singular = f.has(match norm {
            ConditionNorm::Frobenius => PointFlags::ZETA_F_LOW,
            ConditionNorm::Spectral => PointFlags::ZETA_2_LOW,
        });
        let no_fk = f.has(PointFlags::NO_FK);
        let other = singular || no_fk;
        self.points += 1;
        inc(&mut self.zeta_f_low, f.has(PointFlags::ZETA_F_LOW));
        inc(&mut self.zeta_2_low, f.has(PointFlags::ZETA_2_LOW));
        inc(&mut self.c1, c1);
        inc(&mut self.c2, c2);
        inc(&mut self.c3_above_max, f.has(PointFlags::C3_ABOVE_MAX));
        inc(&mut self.c3_below_min, f.has(PointFlags::C3_BELOW_MIN));
        inc(&mut self.c3, c3);
        inc(&mut self.collision, c1 || c2 || c3);
        inc(&mut self.no_fk, no_fk);
        inc(&mut self.singular_pose, f.has(PointFlags::SINGULAR_POSE));
        inc(&mut self.only_c3, c3 && !c1 && !c2 && !other);
        inc(&mut self.only_c1, c1 && !c3 && !other);
        inc(&mut self.infeasible, !f.feasible());
        inc(&mut self.feasible, f.feasible());
    }
}

/// The result of [`classify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Classification {
    /// The grid.
    pub grid: Grid,
    /// One entry per grid point, in the grid's order.
    pub flags: Vec<PointFlags>,
    /// Counts over all points.
    pub counts: Counts,
    /// Points actually evaluated (orbit representatives when the symmetry was used).
    pub evaluated: usize,
    /// Whether the cyclic symmetry was used.
    pub used_symmetry: bool,
}

impl Classification {
    /// The labels, one character per point: `1` feasible, `0` forbidden.
    pub fn labels(&self) -> String {
        self.flags
            .iter()
            .map(|f| if f.feasible() { '1' } else { '0' })
            .collect()
    }
}

/// Points handed to a worker at a time.
const CHUNK: usize = 64;

/// Classifies every point of `grid` (see the module docs). `progress`, if given, is updated as
/// points are evaluated.
pub fn classify(
    spm: &Spm<f64>,
    grid: &Grid,
    options: &GridOptions,
    progress: Option<&Progress>,
) -> Classification {
    let n = grid.len();
    let used_symmetry = options.use_symmetry && grid.is_cyclic();
    let work: Vec<usize> = if used_symmetry {
        (0..n).filter(|&p| grid.representative(p) == p).collect()
    } else {
        (0..n).collect()
    };
    if let Some(p) = progress {
        p.total.store(work.len(), Ordering::Relaxed);
        p.done.store(0, Ordering::Relaxed);
    }
    let threads = match options.threads {
        0 => std::thread::available_parallelism().map_or(1, usize::from),
        t => t,
    };
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, PointFlags)>> = Mutex::new(Vec::with_capacity(work.len()));
    let worker = || {
        let mut local = Vec::new();
        loop {
            let start = next.fetch_add(CHUNK, Ordering::Relaxed);
            let Some(chunk) = work.get(start..(start + CHUNK).min(work.len())) else {
                break;
            };
            if chunk.is_empty() {
                break;
            }
            for &p in chunk {
                let theta = grid.point(grid.indices(p));
                local.push((p, classify_point(spm, theta, &options.feasibility)));
            }
            if let Some(progress) = progress {
                progress.done.fetch_add(chunk.len(), Ordering::Relaxed);
            }
        }
        match results.lock() {
            Ok(mut all) => all.extend(local),
            Err(poisoned) => poisoned.into_inner().extend(local),
        }
    };
    std::thread::scope(|s| {
        for _ in 1..threads {
            s.spawn(worker);
        }
        worker();
    });
    let results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut flags = vec![PointFlags::default(); n];
    for (p, f) in results {
        if let Some(slot) = flags.get_mut(p) {
            *slot = f;
        }
    }
    if used_symmetry {
        for p in 0..n {
            let r = grid.representative(p);
            if r != p {
                if let Some(f) = flags.get(r).copied() {
                    if let Some(slot) = flags.get_mut(p) {
                        *slot = f;
                    }
                }
            }
        }
    }
    let mut counts = Counts::default();
    for f in &flags {
        counts.add(*f, options.feasibility.norm);
    }
    Classification {
        grid: *grid,
        flags,
        counts,
        evaluated: work.len(),
        used_symmetry,
    }
}

/// The counts of `spm-kinematics.md`, Sec. 9, for the Agile Wrist on `[60, 170]^3`, step 2, with
/// the default options (`zeta_F >= 0.3`, the calibrated collision model).
pub const SPEC_COUNTS: [(&str, usize); 12] = [
    ("zeta_f_low", 33_045),
    ("zeta_2_low", 88_443),
    ("c1", 50_229),
    ("c2", 30_354),
    ("c3_above_max", 37_872),
    ("c3_below_min", 36_420),
    ("c3", 44_859),
    ("collision", 67_759),
    ("only_c3", 8_700),
    ("only_c1", 22_660),
    ("infeasible", 67_759),
    ("feasible", 107_857),
];

/// The spec's tolerance on its grid counts (Sec. 10: about +-0.1%).
pub const SPEC_COUNT_TOLERANCE: f64 = 1e-3;

impl Counts {
    /// A count by its field name (the names of [`SPEC_COUNTS`]).
    pub fn get(&self, name: &str) -> Option<usize> {
        Some(match name {
            "points" => self.points,
            "zeta_f_low" => self.zeta_f_low,
            "zeta_2_low" => self.zeta_2_low,
            "c1" => self.c1,
            "c2" => self.c2,
            "c3_above_max" => self.c3_above_max,
            "c3_below_min" => self.c3_below_min,
            "c3" => self.c3,
            "collision" => self.collision,
            "no_fk" => self.no_fk,
            "singular_pose" => self.singular_pose,
            "only_c3" => self.only_c3,
            "only_c1" => self.only_c1,
            "infeasible" => self.infeasible,
            "feasible" => self.feasible,
            _ => return None,
        })
    }

    /// The counts of [`SPEC_COUNTS`] that differ from the spec by more than
    /// [`SPEC_COUNT_TOLERANCE`] (relative): `(name, got, spec)`.
    pub fn spec_mismatches(&self) -> Vec<(&'static str, usize, usize)> {
        SPEC_COUNTS
            .iter()
            .filter_map(|&(name, want)| {
                let got = self.get(name).unwrap_or(0);
                let off = (got as f64 - want as f64).abs() > SPEC_COUNT_TOLERANCE * want as f64;
                off.then_some((name, got, want))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spm() -> Spm<f64> {
        Spm::agile_wrist()
    }

    fn feasible(theta: [f64; 3]) -> bool {
        classify_point(&spm(), theta, &FeasibilityOptions::default()).feasible()
    }

    /// The full grid of the spec's Sec. 9. About 0.6 s optimised on 2 cores, about 3 min
    /// unoptimised (nalgebra's generic code is slow without inlining): the workspace's dev
    /// profile optimises spm-sim and firmware-sim for it. The `spm-grid --check-spec` binary
    /// checks the same counts.
    #[test]
    fn full_grid_reproduces_the_spec_counts() {
        let grid = Grid::cube(60.0, 170.0, 2.0).unwrap();
        let c = classify(&spm(), &grid, &GridOptions::default(), None);
        let counts = c.counts;
        assert_eq!(counts.points, 175_616);
        assert_eq!(c.evaluated, (56 * 56 * 56 + 2 * 56) / 3);
        assert_eq!(counts.feasible + counts.infeasible, counts.points);
        assert!(
            counts.spec_mismatches().is_empty(),
            "{:?}",
            counts.spec_mismatches()
        );
        // All zeta_F-singular points are also collision points (spec Sec. 9).
        assert!(c
            .flags
            .iter()
            .filter(|f| f.has(PointFlags::ZETA_F_LOW))
            .all(|f| f.any(
                PointFlags::C1
                    | PointFlags::C2
                    | PointFlags::C3_ABOVE_MAX
                    | PointFlags::C3_BELOW_MIN
            )));
        assert_eq!(c.labels().len(), counts.points);
        assert_eq!(
            c.labels().bytes().filter(|b| *b == b'1').count(),
            counts.feasible
        );
    }

    #[test]
    fn symmetry_gives_the_same_labels_as_evaluating_every_point() {
        let grid = Grid::cube(60.0, 170.0, 10.0).unwrap();
        let all = GridOptions {
            use_symmetry: false,
            ..GridOptions::default()
        };
        let brute = classify(&spm(), &grid, &all, None);
        let sym = classify(&spm(), &grid, &GridOptions::default(), None);
        assert!(sym.used_symmetry && !brute.used_symmetry);
        assert_eq!(sym.evaluated, (12 * 12 * 12 + 2 * 12) / 3);
        for (p, (a, b)) in sym.flags.iter().zip(&brute.flags).enumerate() {
            if a != b {
                eprintln!(
                    "{:?}: sym {:010b} brute {:010b}",
                    grid.point(grid.indices(p)),
                    a.0,
                    b.0
                );
            }
        }
        assert_eq!(sym.flags, brute.flags);
        assert_eq!(sym.counts, brute.counts);
        assert!(sym.counts.feasible > 0 && sym.counts.infeasible > 0);
    }

    #[test]
    fn index_order_is_row_major_with_the_last_variable_fastest() {
        let grid = Grid::new([
            Axis::new(60.0, 64.0, 2.0).unwrap(),
            Axis::new(0.0, 30.0, 10.0).unwrap(),
            Axis::new(1.0, 2.0, 0.5).unwrap(),
        ])
        .unwrap();
        assert_eq!(grid.len(), 3 * 4 * 3);
        assert_eq!(grid.point(grid.indices(1)), [60.0, 0.0, 1.5]);
        assert_eq!(grid.point(grid.indices(3)), [60.0, 10.0, 1.0]);
        assert_eq!(grid.point(grid.indices(12)), [62.0, 0.0, 1.0]);
        for p in 0..grid.len() {
            assert_eq!(grid.index(grid.indices(p)), p);
        }
        assert!(!grid.is_cyclic());
    }

    #[test]
    fn orbit_representatives() {
        let grid = Grid::cube(60.0, 170.0, 2.0).unwrap();
        let p = grid.index([3, 40, 7]);
        let r = grid.representative(p);
        assert_eq!(r, grid.index([3, 40, 7]));
        assert_eq!(grid.representative(grid.index([7, 3, 40])), r);
        assert_eq!(grid.representative(grid.index([40, 7, 3])), r);
        assert_ne!(grid.representative(grid.index([40, 3, 7])), r); // not a cyclic shift
        let reps = (0..grid.len())
            .filter(|&p| grid.representative(p) == p)
            .count();
        assert_eq!(reps, (56 * 56 * 56 + 2 * 56) / 3);
    }

    #[test]
    fn axes() {
        let a = Axis::new(60.0, 170.0, 2.0).unwrap();
        assert_eq!((a.count, a.upper()), (56, 170.0));
        assert_eq!(a.index_of(136.0), Some(38));
        assert_eq!(a.index_of(137.0), None);
        assert_eq!(Axis::new(0.0, 1.0, 0.3).unwrap().count, 4);
        assert_eq!(Axis::new(0.0, 0.9, 0.3).unwrap().count, 4); // 0.9 / 0.3 = 2.9999999999999996
        assert_eq!(
            Axis::new(0.0, 1.0, 0.0),
            Err(GridError::NonPositiveStep(0.0))
        );
        assert_eq!(Axis::new(0.0, f64::NAN, 1.0), Err(GridError::NonFinite));
        assert!(matches!(
            Axis::new(1.0, 0.0, 1.0),
            Err(GridError::EmptyAxis { .. })
        ));
        assert!(matches!(
            Axis::new(0.0, 1e9, 1.0),
            Err(GridError::TooLarge(_))
        ));
    }

    /// Spec Sec. 9: on the diagonal the feasible range is 72-164 deg; moving one joint with the
    /// others at 136 deg, it is 72-170 deg.
    #[test]
    fn feasible_ranges_on_the_diagonal_and_along_the_axes() {
        let axis = Axis::new(60.0, 170.0, 2.0).unwrap();
        for k in 0..axis.count {
            let t = axis.value(k);
            assert_eq!(
                feasible([t, t, t]),
                (72.0..=164.0).contains(&t),
                "diagonal {t}"
            );
            let along = (72.0..=170.0).contains(&t);
            assert_eq!(feasible([t, 136.0, 136.0]), along, "theta1 = {t}");
            assert_eq!(feasible([136.0, t, 136.0]), along, "theta2 = {t}");
            assert_eq!(feasible([136.0, 136.0, t]), along, "theta3 = {t}");
        }
    }

    /// Spec Sec. 8: the cube S = [110, 150]^3 is entirely feasible (here on a 4 deg grid).
    #[test]
    fn the_cube_s_is_feasible() {
        let grid = Grid::cube(110.0, 150.0, 4.0).unwrap();
        let c = classify(&spm(), &grid, &GridOptions::default(), None);
        assert_eq!(c.counts.feasible, grid.len());
    }

    /// Spec Sec. 9: the feasible set is not convex.
    #[test]
    fn a_midpoint_of_two_feasible_points_is_infeasible() {
        assert!(feasible([150.0, 78.0, 108.0]));
        assert!(feasible([110.0, 62.0, 108.0]));
        let mid = classify_point(&spm(), [130.0, 70.0, 108.0], &FeasibilityOptions::default());
        assert!(!mid.feasible() && mid.has(PointFlags::C1));
    }

    #[test]
    fn spec_comparison() {
        let mut counts = Counts::default();
        for (name, value) in SPEC_COUNTS {
            let slot = match name {
                "zeta_f_low" => &mut counts.zeta_f_low,
                "zeta_2_low" => &mut counts.zeta_2_low,
                "c1" => &mut counts.c1,
                "c2" => &mut counts.c2,
                "c3_above_max" => &mut counts.c3_above_max,
                "c3_below_min" => &mut counts.c3_below_min,
                "c3" => &mut counts.c3,
                "collision" => &mut counts.collision,
                "only_c3" => &mut counts.only_c3,
                "only_c1" => &mut counts.only_c1,
                "infeasible" => &mut counts.infeasible,
                "feasible" => &mut counts.feasible,
                other => panic!("{other}"),
            };
            *slot = value;
        }
        assert!(counts.spec_mismatches().is_empty());
        counts.feasible += 108; // 0.1% of 107 857 is 107.9
        assert_eq!(
            counts.spec_mismatches(),
            vec![("feasible", 107_965, 107_857)]
        );
    }
}
