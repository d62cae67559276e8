//! The worst-case report: the bound a generated solver guarantees on its work per call, and the
//! most work found by an adversarial search.
//!
//! The search runs the generated solvers' own algorithms, compiled into the generator
//! ([`super::run`]: the same source on the same constants), on seeded points concentrated where iterative solvers work hardest: in the
//! normal cones of vertices with some multipliers zero or tiny (the boundaries between regions
//! of the piecewise-affine solution map), near vertices, just inside and outside facets, and far
//! away (up to and beyond the input limit). The same seed and count give the same report on
//! every machine and with any number of threads.

use super::geometry;
use super::rng::SplitMix64;
use super::run::{Runner, Status};
use super::solver_data::SolverData;
use crate::options::Method;

/// Seed of the search (fixed, so that generated headers are reproducible).
pub const SEED: u64 = 0x5155_4750_4745_4E31;

/// Points per chunk: the unit of work of one thread and of the random streams.
const CHUNK: u64 = 4096;

/// The worst-case report of one generated solver.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WorstCase {
    /// The method of the solver.
    pub method: Method,
    /// What is counted, e.g. `"iterations"`.
    pub unit: &'static str,
    /// A bound that holds for every input.
    pub bound: u32,
    /// Where the bound comes from, e.g. `"MAX_ITERATIONS"`.
    pub bound_source: &'static str,
    /// Whether `bound` is the exact worst case (attained), not only an upper bound.
    pub exact: bool,
    /// The most found by the search (`None` when no search ran).
    pub found: Option<u32>,
    /// Number of points searched.
    pub points_searched: u64,
    /// Points of the search that ended with `MaxIterations` or `NumericalError`.
    pub not_optimal: u64,
    /// The most instructions of one call on a Cortex-M4F, where the generator can state it
    /// (the explicit method in `f32`, `n = 3`).
    pub instructions_m4f: Option<u32>,
}

impl WorstCase {
    /// The report as text lines (no comment markers), for the generated header and for
    /// `qpgen check`.
    #[must_use]
    pub fn lines(&self) -> Vec<String> {
        let bound = if self.exact {
            format!(
                "Worst case: exactly {} {} ({})",
                self.bound, self.unit, self.bound_source
            )
        } else {
            format!(
                "Worst case: at most {} {} ({})",
                self.bound, self.unit, self.bound_source
            )
        };
        let mut lines = vec![match self.found {
            Some(found) => format!(
                "{bound}; the most found in a search of {} points: {found}.",
                self.points_searched
            ),
            None if self.exact => format!("{bound}, computed at generation."),
            None => format!("{bound}; no search run (`--worst-case-points N` runs one)."),
        }];
        if let Some(i) = self.instructions_m4f {
            lines.push(format!(
                "Worst case on a Cortex-M4F: at most {i} instructions per call (WORST_CASE_INSTRUCTIONS_CORTEX_M4F, from the tree's paths and the measured cost of each step)."
            ));
        }
        if self.not_optimal > 0 {
            lines.push(format!(
                "The search ended {} of its points with MaxIterations or NumericalError.",
                self.not_optimal
            ));
        }
        lines
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// A vertex of the polytope in solver coordinates with its active rows.
struct Vertex {
    z: Vec<f64>,
    active: Vec<usize>,
}

/// Parameters of one `project_with` call: the runtime rows' right-hand sides and the rate
/// box's centre and half-widths, if any.
type Params = (Vec<f64>, Option<(Vec<f64>, Vec<f64>)>);

/// The geometry the points are drawn from (solver coordinates).
struct Sampler<'a> {
    data: &'a SolverData,
    vertices: Vec<Vertex>,
}

impl<'a> Sampler<'a> {
    fn new(data: &'a SolverData) -> Self {
        let origin = vec![0.0; data.n];
        let vertices = geometry::vertices(&data.normals, &data.offsets, &origin)
            .unwrap_or_default()
            .into_iter()
            .map(|z| {
                let active = (0..data.m)
                    .filter(|&i| {
                        (dot(&data.normals[i], &z) - data.offsets[i]).abs() <= 1e-9 * data.scale
                    })
                    .collect();
                Vertex { z, active }
            })
            .collect();
        Sampler { data, vertices }
    }

    /// A direction in the normal cone of `v`: its active normals with random weights, some
    /// zero or tiny.
    fn cone(&self, v: &Vertex, rng: &mut SplitMix64) -> Vec<f64> {
        let mut dir = vec![0.0; self.data.n];
        for &i in &v.active {
            let l = match rng.below(3) {
                0 => 0.0,
                1 => rng.log_uniform(-12.0, -3.0),
                _ => rng.unit(),
            };
            for (d, a) in dir.iter_mut().zip(&self.data.normals[i]) {
                *d += l * a;
            }
        }
        dir
    }

    /// Where the ray from the safe point along `d` leaves the polytope, and the row.
    fn boundary(&self, d: &[f64]) -> (Vec<f64>, usize) {
        let mut best = (f64::INFINITY, 0);
        for (i, (a, o)) in self.data.normals.iter().zip(&self.data.offsets).enumerate() {
            let ad = dot(a, d);
            if ad > 0.0 && o / ad < best.0 {
                best = (o / ad, i);
            }
        }
        (d.iter().map(|v| v * best.0).collect(), best.1)
    }

    /// Parameters of `project_with`: right-hand sides of the runtime rows (as the file writes
    /// them) and the rate box, if any. Offsets are the defaults, scaled, or anywhere from
    /// excluding the safe point to far away (so that some draws cannot hold with the fixed
    /// rows); box centres inside the fixed polytope, half-widths from a hundredth to three
    /// times the default.
    fn params(&self, rng: &mut SplitMix64) -> Params {
        let scale = self.data.scale;
        let b = self
            .data
            .runtime
            .iter()
            .map(|r| {
                let default = r.b * r.scale - r.shift;
                let offset = match rng.below(3) {
                    0 => default,
                    1 => default * rng.uniform(0.5, 2.0),
                    _ => scale * rng.uniform(-1.2, 1.5),
                };
                (offset + r.shift) / r.scale
            })
            .collect();
        let rate = self.data.rate_box.as_ref().map(|delta| {
            let (edge, _) = self.boundary(&rng.direction(self.data.n));
            let t = rng.uniform(0.0, 0.999);
            let z: Vec<f64> = edge.iter().map(|v| v * t).collect();
            let factor = rng.uniform(0.01, 3.0);
            (self.to_y(&z), delta.iter().map(|d| d * factor).collect())
        });
        (b, rate)
    }

    /// One point in solver coordinates.
    fn point(&self, rng: &mut SplitMix64) -> Vec<f64> {
        let (n, scale) = (self.data.n, self.data.scale);
        let kind = rng.below(100);
        let have_vertices = !self.vertices.is_empty();
        if kind < 35 && have_vertices {
            // The normal cone of a vertex, some multipliers zero or tiny: region boundaries.
            let v = &self.vertices[rng.below(self.vertices.len())];
            let dir = self.cone(v, rng);
            let r = scale * rng.log_uniform(-9.0, 6.0);
            let jitter = scale * rng.log_uniform(-14.0, -6.0);
            let e = rng.direction(n);
            return (0..n)
                .map(|k| v.z[k] + r * dir[k] + jitter * e[k])
                .collect();
        }
        if kind < 50 && have_vertices {
            // Near a vertex, any direction.
            let v = &self.vertices[rng.below(self.vertices.len())];
            let r = scale * rng.log_uniform(-12.0, -1.0);
            let e = rng.direction(n);
            return v.z.iter().zip(&e).map(|(a, b)| a + r * b).collect();
        }
        let d = rng.direction(n);
        let (b, row) = self.boundary(&d);
        if kind < 80 {
            // Just inside or outside a facet, moved along it a little.
            let eps = scale * rng.log_uniform(-13.0, -1.0);
            let sign = if rng.below(2) == 0 { -1.0 } else { 1.0 };
            let t = rng.direction(n);
            let normal = &self.data.normals[row];
            return (0..n)
                .map(|k| b[k] + sign * eps * normal[k] + 0.3 * eps * t[k])
                .collect();
        }
        if kind < 92 {
            // Outside, up to ten times as far as the boundary.
            let f = 1.0 + rng.log_uniform(-3.0, 1.0);
            return b.iter().map(|v| v * f).collect();
        }
        // Far away, up to beyond the input limit.
        let r = scale * rng.log_uniform(1.0, 16.0);
        d.iter().map(|v| v * r).collect()
    }

    /// The input `y` (original coordinates) of a point `z` in solver coordinates.
    fn to_y(&self, z: &[f64]) -> Vec<f64> {
        match &self.data.inv_sqrt_w {
            Some(inv) => (0..self.data.n)
                .map(|k| self.data.center[k] + z[k] * inv[k])
                .collect(),
            None => (0..self.data.n)
                .map(|k| self.data.center[k] + z[k])
                .collect(),
        }
    }
}

/// The bound of `method` for the solver built from `data`. With runtime rows, `project_with`
/// solves twice on the infeasible path (the second time on the loosened rows), each solve
/// within the method's limits for every row; the LP's iterations are not counted.
#[must_use]
pub fn bound(data: &SolverData, method: Method) -> WorstCase {
    let with = data.has_runtime_rows();
    let (bound, bound_source) = match method {
        // Newton steps, then the crossover's active-set iterations.
        Method::InteriorPoint if with => {
            let fixed = data
                .max_iterations
                .saturating_add(super::solver_data::active_set_iterations(data.n, data.m));
            let per_solve = data
                .max_iterations
                .saturating_add(super::run::crossover_with_iterations(data));
            (
                fixed.max(per_solve.saturating_mul(2)),
                "2 (MAX_ITERATIONS Newton steps + CROSSOVER_ITERATIONS_WITH): project_with solves twice when the runtime rows cannot hold",
            )
        }
        Method::InteriorPoint => (
            data.max_iterations
                .saturating_add(super::solver_data::active_set_iterations(data.n, data.m)),
            "MAX_ITERATIONS Newton steps + CROSSOVER_ITERATIONS",
        ),
        Method::ActiveSet if with => (
            data.max_iterations.saturating_mul(2),
            "2 MAX_ITERATIONS: project_with solves twice when the runtime rows cannot hold",
        ),
        Method::ActiveSet | Method::Explicit => (data.max_iterations, "MAX_ITERATIONS"),
    };
    WorstCase {
        method,
        unit: "iterations",
        bound,
        bound_source,
        exact: false,
        found: None,
        points_searched: 0,
        not_optimal: 0,
        instructions_m4f: None,
    }
}

/// Runs the search of `points` points for the solver of `method` built from `data`, with up
/// to `threads` threads. A solver with runtime rows runs each point twice: `project`, and
/// `project_with` on parameters drawn for it (`Sampler::params`).
#[must_use]
pub fn search(data: &SolverData, method: Method, points: u64, threads: usize) -> WorstCase {
    let mut report = bound(data, method);
    if points == 0 {
        return report;
    }
    let Some(runner) = Runner::new(data) else {
        // No in-process instance beyond `qpgen_runtime::MAX_DIM` variables: no search.
        return report;
    };
    let sampler = Sampler::new(data);
    let chunks = points.div_ceil(CHUNK);
    let threads = u64::try_from(threads.max(1)).unwrap_or(1).min(chunks);
    let run_chunk = |c: u64| -> (u32, u64) {
        let mut rng = chunk_rng(c);
        let mut most = 0;
        let mut bad = 0;
        let count = CHUNK.min(points - c * CHUNK);
        for _ in 0..count {
            let z = sampler.point(&mut rng);
            let y = sampler.to_y(&z);
            let with = if data.has_runtime_rows() {
                let (b, rate) = sampler.params(&mut rng);
                runner.run_with_method(method, &y, &b, rate.as_ref().map(|(c, d)| (&c[..], &d[..])))
            } else {
                None
            };
            for run in runner.run(method, &y).into_iter().chain(with) {
                most = most.max(run.iterations);
                if matches!(run.status, Status::MaxIterations | Status::NumericalError) {
                    bad += 1;
                }
            }
        }
        (most, bad)
    };
    let results: Vec<(u32, u64)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let run_chunk = &run_chunk;
                scope.spawn(move || {
                    let mut acc = (0, 0);
                    let mut c = t;
                    while c < chunks {
                        let (most, bad) = run_chunk(c);
                        acc = (acc.0.max(most), acc.1 + bad);
                        c += threads;
                    }
                    acc
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or((u32::MAX, u64::MAX)))
            .collect()
    });
    report.found = Some(results.iter().map(|r| r.0).max().unwrap_or(0));
    report.not_optimal = results.iter().map(|r| r.1).sum();
    report.points_searched = points;
    report
}

/// The random stream of chunk `c` of a search.
fn chunk_rng(c: u64) -> SplitMix64 {
    SplitMix64::new(SEED ^ c.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// Points of the search the hard set is taken from by default (`qpgen check --export-hard`,
/// the QEMU benchmark).
pub const HARD_SEARCH_POINTS: u64 = 100_000;

/// Points of each part of the hard set by default.
pub const HARD_KEEP: usize = 200;

/// Vertices the points of [`HardInputs::near_degenerate`] are drawn around.
pub const NEAR_DEGENERATE_VERTICES: usize = 8;

/// A query set that is hard for projection solvers, in the input's coordinates (as the
/// generated `project` takes them), exported from the search ([`hard_inputs`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HardInputs {
    /// The points of the search that took the active-set method the most iterations, most
    /// first (ties in the search's order).
    pub most_iterations: Vec<Vec<f64>>,
    /// Far outside: 10 to 10^6 times `SCALE` from the safe point, half of them in the normal
    /// cones of vertices (the projection is the vertex), half along random directions.
    pub far: Vec<Vec<f64>>,
    /// Near the [`NEAR_DEGENERATE_VERTICES`] vertices closest to degenerate (the smallest
    /// slack of an `(n+1)`-th row; zero where more than `n` rows are tight): in the cones of
    /// their nearly tight rows' normals with some multipliers zero or tiny, 1e-9 to 1 times
    /// `SCALE` out, jittered to either side of the facets.
    pub near_degenerate: Vec<Vec<f64>>,
}

/// The hard query set of the solver built from `data`: the `keep` points with the most
/// active-set iterations among the `points` points of the search ([`search`] with the same
/// count draws the same points), `keep` far points and `keep` points near the vertices closest
/// to degenerate.
/// Deterministic: the same arguments give the same set on every machine.
#[must_use]
#[allow(clippy::many_single_char_names)]
pub fn hard_inputs(data: &SolverData, points: u64, keep: usize) -> HardInputs {
    let mut set = HardInputs::default();
    let sampler = Sampler::new(data);
    if let Some(runner) = Runner::new(data) {
        let mut found: Vec<(u32, Vec<f64>)> = Vec::new();
        for c in 0..points.div_ceil(CHUNK) {
            let mut rng = chunk_rng(c);
            for _ in 0..CHUNK.min(points - c * CHUNK) {
                let y = sampler.to_y(&sampler.point(&mut rng));
                if let Some(run) = runner.run(Method::ActiveSet, &y) {
                    found.push((run.iterations, y));
                }
            }
        }
        // Stable: equal counts stay in the search's order.
        found.sort_by_key(|f| std::cmp::Reverse(f.0));
        set.most_iterations = found.into_iter().take(keep).map(|(_, y)| y).collect();
    }
    let (n, scale) = (data.n, data.scale);
    let mut rng = SplitMix64::new(SEED ^ 0x4841_5244);
    for k in 0..keep {
        let r = scale * rng.log_uniform(1.0, 6.0);
        let z: Vec<f64> = if k % 2 == 0 && !sampler.vertices.is_empty() {
            let v = &sampler.vertices[rng.below(sampler.vertices.len())];
            let mut dir = sampler.cone(v, &mut rng);
            if let (true, Some(&i)) = (dir.iter().all(|d| *d == 0.0), v.active.first()) {
                // Every weight drawn zero: along the first active normal instead.
                dir.clone_from(&data.normals[i]);
            }
            let len = dot(&dir, &dir).sqrt();
            (0..n).map(|i| v.z[i] + r * dir[i] / len).collect()
        } else {
            rng.direction(n).iter().map(|d| r * d).collect()
        };
        set.far.push(sampler.to_y(&z));
    }
    // The vertices closest to degenerate: ranked by the slack of their (n+1)-th row (zero at
    // a degenerate vertex), each with the rows at most that slack from tight.
    let slacks = |z: &[f64]| -> Vec<f64> {
        data.normals
            .iter()
            .zip(&data.offsets)
            .map(|(a, o)| o - dot(a, z))
            .collect()
    };
    let mut ranked: Vec<(f64, Vertex)> = sampler
        .vertices
        .iter()
        .filter_map(|v| {
            let s = slacks(&v.z);
            let mut sorted = s.clone();
            sorted.sort_by(f64::total_cmp);
            let next = *sorted.get(n)?;
            let active = (0..data.m).filter(|&i| s[i] <= next).collect();
            Some((
                next,
                Vertex {
                    z: v.z.clone(),
                    active,
                },
            ))
        })
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    ranked.truncate(NEAR_DEGENERATE_VERTICES);
    for k in 0..if ranked.is_empty() { 0 } else { keep } {
        let v = &ranked[k % ranked.len()].1;
        let dir = sampler.cone(v, &mut rng);
        let r = scale * rng.log_uniform(-9.0, 0.0);
        let jitter = scale * rng.log_uniform(-12.0, -6.0);
        let e = rng.direction(n);
        let z: Vec<f64> = (0..n)
            .map(|i| v.z[i] + r * dir[i] + jitter * e[i])
            .collect();
        set.near_degenerate.push(sampler.to_y(&z));
    }
    set
}

/// The number of threads the search uses by default: the machine's parallelism.
#[must_use]
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::options::Options;

    fn square() -> crate::Polytope {
        let text = r#"{"A": [[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]], "b": [1, 1, 1, 1, 1.5]}"#;
        let file = crate::parse_str(text, Path::new("square.json")).unwrap();
        crate::validate(&file, Path::new("square.json")).unwrap()
    }

    #[test]
    fn report_lines() {
        let mut w = WorstCase {
            method: Method::ActiveSet,
            unit: "iterations",
            bound: 24,
            bound_source: "MAX_ITERATIONS",
            exact: false,
            found: Some(3),
            points_searched: 1000,
            not_optimal: 0,
            instructions_m4f: None,
        };
        assert_eq!(
            w.lines(),
            ["Worst case: at most 24 iterations (MAX_ITERATIONS); the most found in a search of 1000 points: 3."]
        );
        w.not_optimal = 2;
        w.found = None;
        w.exact = true;
        assert_eq!(
            w.lines(),
            [
                "Worst case: exactly 24 iterations (MAX_ITERATIONS), computed at generation.",
                "The search ended 2 of its points with MaxIterations or NumericalError."
            ]
        );
    }

    #[test]
    fn search_is_deterministic_and_thread_independent() {
        let poly = square();
        for method in [Method::ActiveSet, Method::InteriorPoint] {
            let options = Options::default().method(method);
            let data = crate::codegen::method_data(&poly, &options).unwrap();
            let one = search(&data, method, 10_000, 1);
            let two = search(&data, method, 10_000, 3);
            assert_eq!(one, two);
            assert_eq!(one.points_searched, 10_000);
            let found = one.found.unwrap();
            assert!(found >= 1 && found <= one.bound, "{one:?}");
            assert_eq!(one.not_optimal, 0, "{one:?}");
            assert_eq!(search(&data, method, 0, 2).found, None);
        }
    }
    #[test]
    fn hard_inputs_are_the_hardest_found() {
        let poly = square();
        let data = crate::codegen::method_data(&poly, &Options::default()).unwrap();
        let set = hard_inputs(&data, 5_000, 20);
        assert_eq!(set, hard_inputs(&data, 5_000, 20));
        assert_eq!(set.most_iterations.len(), 20);
        assert_eq!(set.far.len(), 20);
        assert_eq!(set.near_degenerate.len(), 20);
        let runner = Runner::new(&data).unwrap();
        let iterations = |y: &[f64]| runner.run(Method::ActiveSet, y).unwrap().iterations;
        let kept: Vec<u32> = set.most_iterations.iter().map(|y| iterations(y)).collect();
        assert!(kept.windows(2).all(|w| w[0] >= w[1]), "{kept:?}");
        let most = search(&data, Method::ActiveSet, 5_000, 1).found.unwrap();
        assert_eq!(kept[0], most);
        for y in &set.far {
            let d = dot(y, y).sqrt();
            // 10 times SCALE from the safe point (the origin), less a vertex's distance.
            assert!(d >= 8.0 * data.scale, "{y:?}");
        }
        // A square pyramid: four rows tight at the apex (0, 0, 1), the one degenerate vertex,
        // ranked first.
        let text = r#"{"A": [[0, 0, -1], [1, 0, 1], [-1, 0, 1], [0, 1, 1], [0, -1, 1]],
                       "b": [0.5, 1, 1, 1, 1]}"#;
        let file = crate::parse_str(text, Path::new("pyramid.json")).unwrap();
        let pyramid = crate::validate(&file, Path::new("pyramid.json")).unwrap();
        let data = crate::codegen::method_data(&pyramid, &Options::default()).unwrap();
        let set = hard_inputs(&data, 1_000, 10);
        assert_eq!(set.near_degenerate.len(), 10);
        // Five vertices, the apex first: points 0 and 5 are drawn around it, at 1e-9 to 1
        // times SCALE in directions of norm at most 4 (four normals).
        for y in set.near_degenerate.iter().step_by(5) {
            let apex = [y[0], y[1], y[2] - 1.0];
            assert!(dot(&apex, &apex).sqrt() <= 4.0 * data.scale, "{y:?}");
        }
        let close = set
            .near_degenerate
            .iter()
            .filter(|y| {
                let d = [y[0], y[1], y[2] - 1.0];
                dot(&d, &d).sqrt() <= 0.1 * data.scale
            })
            .count();
        assert!(close >= 2, "{:?}", set.near_degenerate);
    }
}
