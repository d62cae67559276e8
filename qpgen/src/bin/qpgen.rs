//! `qpgen`: generate a projection solver from a polytope file, or check the file.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use qpgen::math::geometry;
use qpgen::validate::{Removal, RemovedRow};
use qpgen::{Method, Num, NumVec, Options, Scalar};

/// Generate an exact, allocation-free, `no_std` projection solver for a convex polytope.
///
/// `qpgen polytope.json` prints the solver for `argmin |x - y|^2 s.t. A x <= b` as Rust
/// source; `qpgen check polytope.json` validates the file and prints a summary.
#[derive(Parser, Debug)]
#[command(name = "qpgen", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    generate: Option<GenerateArgs>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Generate the solver (the default when no subcommand is given).
    Generate(GenerateArgs),
    /// Validate a polytope file and print a summary (rows removed, centre, vertices, volume).
    ///
    /// To verify a polytope against a labelled grid (no forbidden cell met) and plot both, use
    /// `qpgen-workspace verify POLYTOPE --forbidden GRID [--plot SVG]`.
    Check(CheckArgs),
}

#[derive(Args, Debug)]
struct GenerateArgs {
    /// The polytope file (JSON).
    polytope: PathBuf,
    /// Write the solver to FILE instead of stdout (written whole or not at all).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Floating-point type of the solver.
    #[arg(long, value_enum, default_value_t = Scalar::F64)]
    scalar: Scalar,
    /// Name of the generated module [default: the polytope's name].
    #[arg(long, value_name = "NAME")]
    module: Option<String>,
    /// Solution method.
    #[arg(long, value_enum, default_value_t = Method::ActiveSet)]
    method: Method,
    /// Iteration limit [default: 4 (m + n), at least 20, for active-set; for interior-point, the Newton steps before the crossover, default 1].
    #[arg(long, value_name = "N")]
    max_iterations: Option<u32>,
    /// Explicit method: most regions (faces of the polytope) allowed; generation fails with an
    /// error beyond it [default: 2000].
    #[arg(long, value_name = "N")]
    max_regions: Option<usize>,
    /// Explicit method: levels of the binary point-location tree that one node tests at once,
    /// 1 to 5 (its tests independent: faster on a superscalar host, slower on an in-order
    /// core) [default: 1 for f32, 3 for f64].
    #[arg(long, value_name = "N")]
    node_levels: Option<u32>,
    /// Points of the worst-case search written into the header, e.g. 1000000 (opt-in: the
    /// header then says that no search ran) [default: 0].
    #[arg(long, value_name = "N")]
    worst_case_points: Option<u64>,
    /// The safe point, e.g. `0,0,0`: the point returned for invalid input and the anchor of
    /// every fallback, in place of the file's `interior_point` [default: the file's, else the
    /// origin if well inside, else the Chebyshev centre, with a warning].
    #[arg(
        long,
        value_name = "X1,X2,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    safe_point: Option<Vec<f64>>,
    /// Do not write: exit with status 1 if FILE (from -o) differs from what would be written.
    #[arg(long, requires = "output")]
    check: bool,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// The polytope file (JSON).
    polytope: PathBuf,
    /// Report the worst case of this method only [default: every method].
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// Floating-point type of the solvers whose worst case is reported.
    #[arg(long, value_enum, default_value_t = Scalar::F64)]
    scalar: Scalar,
    /// Points of the worst-case search, e.g. 1000000 (opt-in) [default: 0].
    #[arg(long, value_name = "N")]
    worst_case_points: Option<u64>,
    /// List every removed row (by default more than ten are summarised as index ranges).
    #[arg(short, long)]
    verbose: bool,
    /// Write the hard query set of the worst-case search to FILE (JSON, the input's
    /// coordinates, for the `--scalar` solvers): the 200 points with the most active-set
    /// iterations among the search's points (`--worst-case-points`, else 100000), 200 far
    /// points and 200 near the vertices closest to degenerate.
    #[arg(long, value_name = "FILE")]
    export_hard: Option<PathBuf>,
}

impl CheckArgs {
    fn scalar_name(&self) -> &'static str {
        self.scalar.name()
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match (cli.command, cli.generate) {
        (Some(Command::Generate(args)), _) | (None, Some(args)) => generate(&args),
        (Some(Command::Check(args)), _) => check(&args),
        (None, None) => {
            eprintln!(
                "error: no polytope file given\n\nUsage: qpgen <POLYTOPE> (see qpgen --help)"
            );
            return ExitCode::FAILURE;
        }
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs `work` under a spinner on stderr naming the step and its elapsed time, drawn only when
/// stderr is a terminal (and only after the first tick, so quick steps show nothing).
fn step<T>(name: &str, work: impl FnOnce() -> T) -> T {
    let spinner = ProgressBar::new_spinner().with_message(name.to_string());
    if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
        spinner.set_style(style);
    }
    spinner.enable_steady_tick(Duration::from_millis(250));
    let out = work();
    spinner.finish_and_clear();
    out
}

fn generate(args: &GenerateArgs) -> anyhow::Result<ExitCode> {
    let mut options = Options::default().scalar(args.scalar).method(args.method);
    if let Some(name) = &args.module {
        options = options.module_name(name.clone());
    }
    if let Some(limit) = args.max_iterations {
        options = options.max_iterations(limit);
    }
    if let Some(limit) = args.max_regions {
        options = options.max_regions(limit);
    }
    if let Some(levels) = args.node_levels {
        options = options.node_levels(levels);
    }
    if let Some(points) = args.worst_case_points {
        options = options.worst_case_points(points);
    }
    if let Some(point) = &args.safe_point {
        options = options.safe_point(point.clone());
    }
    let source = qpgen::display_path(&args.polytope);
    let poly = step("validating", || {
        qpgen::read_and_validate(&args.polytope, &options)
    })?;
    if let Some(warning) = poly.safe_point_warning() {
        eprintln!("warning: {}: {warning}", args.polytope.display());
    }
    let output = args.output.as_deref().map(qpgen::display_path);
    let code = step("generating", || {
        qpgen::generate_source(&poly, &source, output.as_deref(), &options)
    })?;
    match &args.output {
        None => write_stdout(&code),
        Some(path) if args.check => {
            let old = std::fs::read_to_string(path).unwrap_or_default();
            if old.replace("\r\n", "\n") != code {
                eprintln!(
                    "{} is out of date; regenerate it with: {}",
                    path.display(),
                    qpgen::regenerate_command(&source, output.as_deref(), &options)
                );
                return Ok(ExitCode::FAILURE);
            }
        }
        Some(path) => qpgen::write_atomically(path, code.as_bytes())?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints one line to stdout: `out!("{x}")`. See [`write_stdout`].
macro_rules! out {
    ($($arg:tt)*) => {
        write_stdout(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// Writes to stdout. A closed pipe (`qpgen check f.json | head -1`) ends the program quietly
/// with status 0, as `head` asked for no more; any other write error ends it with status 1.
fn write_stdout(text: &str) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// More removed rows than this are summarised as index ranges unless `--verbose` is given.
const LISTED_REMOVALS: usize = 10;

/// The `rows removed` count of `qpgen check` and the lines below it: every row, or counts and
/// index ranges per reason.
fn removed_rows(removed: &[RemovedRow], verbose: bool) -> (String, Vec<String>) {
    if removed.is_empty() {
        return ("none".into(), Vec::new());
    }
    let count = removed.len().to_string();
    if verbose || removed.len() <= LISTED_REMOVALS {
        return (count, removed.iter().map(ToString::to_string).collect());
    }
    let kind = |r: &Removal| match r {
        Removal::ZeroRow => "all-zero",
        Removal::Duplicate { .. } => "duplicate",
        Removal::Redundant => "redundant",
    };
    let mut lines = Vec::new();
    for name in ["all-zero", "duplicate", "redundant"] {
        let rows: Vec<usize> = removed
            .iter()
            .filter(|r| kind(&r.reason) == name)
            .map(|r| r.index)
            .collect();
        if !rows.is_empty() {
            lines.push(format!("{} {name}: {}", rows.len(), index_ranges(&rows, 8)));
        }
    }
    lines.push("(--verbose lists every row and why)".into());
    (count, lines)
}

/// `A[0..=4], A[7], ...`: sorted indices as runs, at most `most` of them, then how many more.
fn index_ranges(rows: &[usize], most: usize) -> String {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &i in rows {
        match runs.last_mut() {
            Some((_, end)) if *end + 1 == i => *end = i,
            _ => runs.push((i, i)),
        }
    }
    let mut items: Vec<String> = runs
        .iter()
        .take(most)
        .map(|&(a, b)| {
            if a == b {
                format!("A[{a}]")
            } else {
                format!("A[{a}..={b}]")
            }
        })
        .collect();
    if runs.len() > most {
        items.push(format!("and {} more runs", runs.len() - most));
    }
    items.join(", ")
}

fn check(args: &CheckArgs) -> anyhow::Result<ExitCode> {
    let poly = step("validating", || {
        qpgen::read_and_validate(&args.polytope, &Options::default())
    })?;
    if let Some(warning) = poly.safe_point_warning() {
        eprintln!("warning: {}: {warning}", args.polytope.display());
    }
    let unit = poly.unit.clone().unwrap_or_default();
    out!(
        "{}: polytope `{}` is valid",
        args.polytope.display(),
        poly.name
    );
    out!(
        "  variables       n = {} [{}]{}",
        poly.dim,
        poly.variables.join(", "),
        if unit.is_empty() {
            String::new()
        } else {
            format!(" in {unit}")
        }
    );
    out!(
        "  inequalities    m = {} kept of {} {}",
        poly.num_rows(),
        poly.input_rows,
        if poly.from_vertices {
            "hull facets"
        } else {
            "rows"
        }
    );
    let (count, details) = removed_rows(&poly.removed, args.verbose);
    out!("  rows removed    {count}");
    for line in details {
        out!("    {line}");
    }
    out!(
        "  Chebyshev ball  centre {} radius {}",
        NumVec(&poly.chebyshev_center),
        Num(poly.chebyshev_radius)
    );
    out!(
        "  safe point      {} ({})",
        NumVec(&poly.center),
        poly.center_source.describe()
    );
    for (name, &(lo, hi)) in poly.variables.iter().zip(&poly.bounds) {
        // The bounds come from LPs solved to about 1e-11: a bound that close to zero is zero.
        let snap = |v: f64| if v.abs() <= 1e-9 * (hi - lo) { 0.0 } else { v };
        out!(
            "  bounds          {name} in [{}, {}]",
            Num(snap(lo)),
            Num(snap(hi))
        );
    }
    if let Some(w) = &poly.weights {
        out!("  weights         {}", NumVec(w));
    }
    print_runtime_rows(&poly);
    let normals: Vec<Vec<f64>> = poly.rows.iter().map(|r| r.normal.clone()).collect();
    let offsets: Vec<f64> = poly.rows.iter().map(|r| r.offset).collect();
    match step("enumerating vertices", || {
        geometry::vertices(&normals, &offsets, &poly.center)
    }) {
        Some(vertices) => {
            let counts = geometry::active_counts(&normals, &offsets, &poly.center, &vertices);
            let degenerate = counts.iter().filter(|&&c| c > poly.dim).count();
            let most = counts.iter().copied().max().unwrap_or(0);
            out!(
                "  vertices        {} ({degenerate} degenerate: more than {} rows active; at most {most})",
                vertices.len(),
                poly.dim
            );
            if let Some(volume) = geometry::volume(&normals, &offsets, &poly.center, &vertices) {
                let u = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}^{}", poly.dim)
                };
                let what = ["length ", "area   ", "volume "][poly.dim.clamp(1, 3) - 1];
                out!("  {what}         {}{u}", Num(volume));
            }
        }
        None => out!("  vertices        not enumerated (unbounded, flat, or more than 2e8 point-plane tests)"),
    }
    if poly.dim <= 3 {
        let explicit = step("building the explicit solution", || {
            explicit_worst_case(&poly)
        });
        out!("  explicit        {explicit}");
    }
    print_worst_cases(args, &poly)?;
    if let Some(path) = &args.export_hard {
        export_hard(args, &poly, path)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `qpgen check`'s lines on the rows given at each call, if any.
fn print_runtime_rows(poly: &qpgen::Polytope) {
    if !poly.runtime.is_empty() {
        let rows: Vec<String> = poly
            .runtime
            .iter()
            .map(|r| format!("A[{}]", r.row.source))
            .collect();
        out!(
            "  runtime rows    {} given at each call ({}); active-set and interior-point methods",
            rows.len(),
            rows.join(", ")
        );
    }
    if let Some(delta) = &poly.rate_box {
        out!(
            "  rate box        |x - center| <= delta, default delta {}; active-set and interior-point methods",
            NumVec(delta)
        );
    }
}

/// Writes the hard query set (`--export-hard`) to `path`.
fn export_hard(
    args: &CheckArgs,
    poly: &qpgen::Polytope,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    use qpgen::math::worst_case::{hard_inputs, HARD_KEEP, HARD_SEARCH_POINTS};
    let points = args.worst_case_points.unwrap_or(HARD_SEARCH_POINTS);
    let data = qpgen::codegen::method_data(poly, &Options::default().scalar(args.scalar))?;
    let set = step("searching the hard set", || {
        hard_inputs(&data, points, HARD_KEEP)
    });
    let json = serde_json::json!({
        "polytope": poly.name,
        "scalar": args.scalar_name(),
        "points_searched": points,
        "most_iterations": set.most_iterations,
        "far": set.far,
        "near_degenerate": set.near_degenerate,
    });
    let mut text = serde_json::to_string_pretty(&json)?;
    text.push('\n');
    qpgen::write_atomically(path, text.as_bytes())?;
    out!(
        "  hard set        {} + {} + {} points (most active-set iterations of {points}, far, near degenerate vertices) written to {}",
        set.most_iterations.len(),
        set.far.len(),
        set.near_degenerate.len(),
        path.display()
    );
    Ok(())
}

/// The worst case of `--method explicit` (f64, default region limit), or why there is none.
fn explicit_worst_case(poly: &qpgen::Polytope) -> String {
    let options = Options::default().method(Method::Explicit);
    match qpgen::codegen::method_data(poly, &options).and_then(|data| {
        qpgen::codegen::explicit_regions(poly, &data, &options).map(|e| {
            format!(
                "{}; f64 {}",
                e.summary(),
                accuracy_line(&data.for_tree(&e), Method::Explicit)
            )
        })
    }) {
        Ok(line) => line,
        Err(e) => format!("not available: {e}"),
    }
}

/// The worst-case report of each method (or of `--method`) for `qpgen check`.
fn print_worst_cases(args: &CheckArgs, poly: &qpgen::Polytope) -> anyhow::Result<()> {
    let methods = match args.method {
        Some(m) => vec![m],
        None => vec![Method::ActiveSet, Method::InteriorPoint],
    };
    for m in methods {
        let mut options = Options::default().scalar(args.scalar).method(m);
        if let Some(points) = args.worst_case_points {
            options = options.worst_case_points(points);
        }
        let report = step(&format!("worst case of {}", m.name()), || {
            qpgen::worst_case(poly, &options)
        })?;
        for line in report.lines() {
            out!(
                "  worst case      {} {}: {line}",
                m.name(),
                args.scalar_name()
            );
        }
        let data = qpgen::codegen::method_data(poly, &options)?;
        out!(
            "  accuracy        {} {}: {}",
            m.name(),
            args.scalar_name(),
            accuracy_line(&data, m)
        );
    }
    Ok(())
}

/// The contract's accuracy bound of one solver, as `check` prints it.
fn accuracy_line(data: &qpgen::math::solver_data::SolverData, m: Method) -> String {
    match (data.accuracy(m), data.conditioning) {
        (Some(a), Some(k)) if m != Method::Explicit => format!(
            "ACCURACY = {} (distance to the exact projection / (SCALE + |z0|)); conditioning K = {}",
            Num(a),
            Num(k)
        ),
        (Some(a), _) => format!(
            "ACCURACY = {} (distance to the exact projection / (SCALE + |z0|))",
            Num(a)
        ),
        (None, _) => "no bound: the vertices could not be enumerated".into(),
    }
}
