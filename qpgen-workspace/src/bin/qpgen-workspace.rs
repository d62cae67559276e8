//! `qpgen-workspace`: estimate a workspace polytope from a labelled grid (Algorithm 1), or
//! verify a polytope file against a grid.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};
use qpgen::math::geometry;
use qpgen_workspace::{facet_reduce, grid, inner_approx, plot};

/// Estimate a convex workspace polytope from a labelled grid of configurations, or verify one.
///
/// `qpgen-workspace inner-approx grid.json -o polytope.json` writes a polytope file that `qpgen`
/// turns into a solver; `qpgen-workspace verify polytope.json --forbidden grid.json` checks a
/// polytope file against the grid.
#[derive(Parser, Debug)]
#[command(name = "qpgen-workspace", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Build a convex polytope free of the forbidden cells of a labelled grid (Algorithm 1).
    InnerApprox(InnerApproxArgs),
    /// Verify a polytope file against a labelled grid; optionally plot both.
    Verify(VerifyArgs),
}

#[derive(Args, Debug)]
struct VerifyArgs {
    /// The polytope file (JSON).
    polytope: PathBuf,
    /// The labelled grid: no forbidden cell may meet the polytope, it must lie in the grid box
    /// and the grid's home point must be inside; exit with status 1 otherwise.
    #[arg(long, value_name = "GRID")]
    forbidden: PathBuf,
    /// With three variables: also draw the boundary points of the grid's feasible and
    /// forbidden sets and the polytope, as an SVG file.
    #[arg(long, value_name = "SVG")]
    plot: Option<PathBuf>,
}

/// Default of `--reduce-trials`.
const DEFAULT_REDUCE_TRIALS: usize = 20_000;

/// `qpgen-workspace inner-approx`: the paper's Algorithm 1 on a labelled grid.
///
/// Grows a convex polytope from the home point by the nearest feasible grid points, dropping
/// every point whose hull with it would meet a forbidden cell (a box of edge step around a
/// forbidden point). The grid is a JSON grid file (`lower`, `upper`, `step`, `labels`), JSON with
/// explicit `points` and `feasible`, or CSV rows `theta1,...,thetan,label`.
#[derive(Args, Debug)]
struct InnerApproxArgs {
    /// The labelled grid (JSON or CSV).
    grid: PathBuf,
    /// Write the polytope file to FILE instead of stdout (written whole or not at all).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Home point, e.g. 135,135,135 [default: the grid's `home`, else the feasible grid point
    /// nearest to the box centre].
    #[arg(
        long,
        value_name = "X,..",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    home: Option<Vec<f64>>,
    /// Grid step of a CSV grid, one per variable [default: the smallest gap in the data].
    #[arg(long, value_name = "S,..", value_delimiter = ',')]
    step: Option<Vec<f64>>,
    /// Name of the polytope [default: the output file stem, else the grid file stem].
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Trade volume for fewer facets: at most N facets (still verified free of forbidden cells).
    #[arg(long, value_name = "N")]
    max_facets: Option<usize>,
    /// With --max-facets: try at most N tilts of facet normals (a deterministic budget).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 20_000,
        requires = "max_facets"
    )]
    reduce_trials: usize,
    /// With --max-facets: also stop after this many seconds (a safety stop; reported, and the
    /// result then depends on the machine's speed).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 300.0,
        requires = "max_facets"
    )]
    reduce_seconds: f64,
    /// With --max-facets: also write the full polytope (before the reduction) to FILE.
    #[arg(long, value_name = "FILE", requires = "max_facets")]
    full_output: Option<PathBuf>,
    /// Record the run time in the provenance (then the output is not byte-for-byte reproducible).
    #[arg(long)]
    record_runtime: bool,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::InnerApprox(args) => inner_approx(&args),
        Command::Verify(args) => verify(&args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// `qpgen-workspace verify`: a one-line summary of the polytope, the verification against the
/// grid and the optional plot; status 1 when the verification fails.
fn verify(args: &VerifyArgs) -> anyhow::Result<ExitCode> {
    let file = qpgen::read(&args.polytope)?;
    let poly = qpgen::validate(&file, &args.polytope)?;
    let normals: Vec<Vec<f64>> = poly.rows.iter().map(|r| r.normal.clone()).collect();
    let offsets: Vec<f64> = poly.rows.iter().map(|r| r.offset).collect();
    println!(
        "{}: polytope `{}` is valid, n = {}, m = {}",
        args.polytope.display(),
        poly.name,
        poly.dim,
        poly.num_rows()
    );
    if let Some(vertices) = geometry::vertices(&normals, &offsets, &poly.center) {
        println!("  vertices        {}", vertices.len());
        if let Some(volume) = geometry::volume(&normals, &offsets, &poly.center, &vertices) {
            let unit = poly.unit.clone().unwrap_or_default();
            let u = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}^{}", poly.dim)
            };
            let what = ["length ", "area   ", "volume "][poly.dim.clamp(1, 3) - 1];
            println!("  {what}         {volume:.6e}{u}");
        }
    }
    verify_against(
        &args.forbidden,
        args.plot.as_deref(),
        &poly,
        &normals,
        &offsets,
    )
}

/// Prints the verification against the grid; status 1 when it fails.
fn verify_against(
    grid_path: &Path,
    plot: Option<&Path>,
    poly: &qpgen::Polytope,
    normals: &[Vec<f64>],
    offsets: &[f64],
) -> anyhow::Result<ExitCode> {
    let grid = grid::read(grid_path)?;
    if grid.dim() != poly.dim {
        bail!(
            "{}: the grid has {} variables, the polytope {}",
            grid_path.display(),
            grid.dim(),
            poly.dim
        );
    }
    let Some(v) = inner_approx::verify(normals, offsets, &poly.center, &poly.bounds, &grid) else {
        bail!(
            "{}: verification supports 2 or 3 variables",
            grid_path.display()
        );
    };
    if let Some(svg_path) = plot {
        let vertices = geometry::vertices(normals, offsets, &poly.center)
            .context("--plot: the vertices of the polytope")?;
        let title = format!(
            "{} and the grid {}",
            poly.name,
            qpgen::display_path(grid_path)
        );
        let svg = plot::grid_polytope_svg(&grid, normals, offsets, &vertices, &title)
            .context("--plot supports grids of 3 variables")?;
        qpgen::write_atomically(svg_path, svg.as_bytes())?;
        println!("  plot            {}", svg_path.display());
    }
    println!("verification against {}", grid_path.display());
    println!("{v}");
    if !v.passed() {
        println!("  FAILED");
        return Ok(ExitCode::FAILURE);
    }
    println!("  passed");
    Ok(ExitCode::SUCCESS)
}

/// A progress bar on stderr, drawn only on a terminal.
struct Bar {
    on: bool,
    last: usize,
}

impl Bar {
    fn update(&mut self, p: inner_approx::Progress) {
        if !self.on || p.total == 0 {
            return;
        }
        let pct = p.done * 100 / p.total;
        if pct == self.last && p.done != p.total {
            return;
        }
        self.last = pct;
        let filled = pct * 30 / 100;
        eprint!(
            "\r  inner-approx [{}{}] {pct:3}% {}/{} points, {} facets ",
            "#".repeat(filled),
            ".".repeat(30 - filled),
            p.done,
            p.total,
            p.facets
        );
    }

    fn finish(&mut self) {
        if self.on {
            eprintln!();
        }
    }
}

/// Numbers as `a,b,c`.
fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// The command line that reproduces a run (paths relative, `/`-separated).
fn inner_approx_command(args: &InnerApproxArgs) -> String {
    let mut command = vec![
        "qpgen-workspace".to_string(),
        "inner-approx".into(),
        qpgen::display_path(&args.grid),
    ];
    if let Some(h) = &args.home {
        command.extend(["--home".into(), list(h)]);
    }
    if let Some(st) = &args.step {
        command.extend(["--step".into(), list(st)]);
    }
    if let Some(n) = &args.name {
        command.extend(["--name".into(), n.clone()]);
    }
    if let Some(m) = args.max_facets {
        command.extend(["--max-facets".into(), m.to_string()]);
        if args.reduce_trials != DEFAULT_REDUCE_TRIALS {
            command.extend(["--reduce-trials".into(), args.reduce_trials.to_string()]);
        }
    }
    if let Some(f) = &args.full_output {
        command.extend(["--full-output".into(), qpgen::display_path(f)]);
    }
    if let Some(o) = &args.output {
        command.extend(["-o".into(), qpgen::display_path(o)]);
    }
    command.join(" ")
}

/// `--max-facets`: the reduced polytope and its run time; records it in `provenance`.
fn reduce_facets(
    args: &InnerApproxArgs,
    grid: &grid::Grid,
    result: &inner_approx::InnerApprox,
    provenance: &mut serde_json::Value,
) -> anyhow::Result<Option<(facet_reduce::Reduced, f64)>> {
    let Some(max) = args.max_facets else {
        return Ok(None);
    };
    let t0 = Instant::now();
    let opts = facet_reduce::Options {
        max_facets: max,
        max_trials: args.reduce_trials,
        time_limit: std::time::Duration::from_secs_f64(args.reduce_seconds),
    };
    let r = facet_reduce::reduce(grid, &result.rows, &result.home, &opts)
        .with_context(|| args.grid.display().to_string())?;
    let fv = result.feasible_volume(grid);
    provenance["full"] = provenance["result"].clone();
    provenance["result"] = serde_json::json!({
        "facets": r.rows.len(),
        "vertices": r.vertices.len(),
        "volume": r.volume,
        "feasible_volume": fv,
        "volume_ratio": r.volume / fv,
    });
    provenance["reduction"] = serde_json::json!({
        "max_facets": max,
        "method": "local search from the Algorithm 1 polytope: push each facet until it touches a forbidden cell (exact), merge neighbouring facets down to max_facets, tilt normals while the volume grows",
        "merges": r.merges,
        "tilts_kept": r.turns,
        "tilts_tried": r.trials,
        "sweeps": r.sweeps,
        "stopped_by_time_limit": r.timed_out,
    });
    let t = t0.elapsed().as_secs_f64();
    if args.record_runtime {
        provenance["runtime_s"]["reduction"] = serde_json::json!(t);
    }
    Ok(Some((r, t)))
}

/// Parses and validates the text to be written and verifies it against the grid: the output
/// is what `qpgen` accepts and meets no forbidden cell.
fn check_output(
    text: &str,
    out_path: &Path,
    grid: &grid::Grid,
) -> anyhow::Result<(qpgen::Polytope, inner_approx::Verification)> {
    let parsed = qpgen::parse_str(text, out_path)?;
    let poly = qpgen::validate(&parsed, out_path)?;
    let normals: Vec<Vec<f64>> = poly.rows.iter().map(|r| r.normal.clone()).collect();
    let offsets: Vec<f64> = poly.rows.iter().map(|r| r.offset).collect();
    let verification = inner_approx::verify(&normals, &offsets, &poly.center, &poly.bounds, grid)
        .context("verification")?;
    if !verification.passed() {
        eprintln!("{verification}");
        bail!("internal error: the polytope fails its verification; nothing written");
    }
    Ok((poly, verification))
}

fn inner_approx(args: &InnerApproxArgs) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let options = grid::ReadOptions {
        step: args.step.clone(),
    };
    let mut grid = grid::read_with(&args.grid, &options)?;
    if let Some(h) = &args.home {
        grid.set_home(h.clone())
            .map_err(|p| anyhow::anyhow!("--home: {p}"))?;
    }
    let t_read = started.elapsed().as_secs_f64();
    let mut bar = Bar {
        on: !args.quiet && std::io::stderr().is_terminal(),
        last: usize::MAX,
    };
    let result = inner_approx::inner_approx(&grid, &mut |p| bar.update(p))
        .with_context(|| args.grid.display().to_string())?;
    bar.finish();
    let t_alg = started.elapsed().as_secs_f64() - t_read;

    let name = args.name.clone().unwrap_or_else(|| {
        args.output
            .as_deref()
            .unwrap_or(&args.grid)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("polytope")
            .to_string()
    });
    let command = inner_approx_command(args);
    let mut provenance = result.provenance(&grid, &qpgen::display_path(&args.grid), &command);
    if args.record_runtime {
        provenance["runtime_s"] = serde_json::json!({
            "read": t_read,
            "algorithm": t_alg,
        });
    }
    let full_text = inner_approx::polytope_json(&result.to_file(&grid, &name, provenance.clone()));
    let reduced = reduce_facets(args, &grid, &result, &mut provenance)?;
    let file = match &reduced {
        Some((r, _)) => {
            inner_approx::polytope_file(&grid, &name, &r.rows, &result.home, provenance)
        }
        None => result.to_file(&grid, &name, provenance),
    };
    let text = inner_approx::polytope_json(&file);
    let t0 = Instant::now();
    let out_path = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from("<stdout>"));
    let (poly, verification) = check_output(&text, &out_path, &grid)?;
    let t_verify = t0.elapsed().as_secs_f64();
    if let Some(path) = &args.full_output {
        qpgen::write_atomically(path, full_text.as_bytes())?;
    }
    match &args.output {
        Some(path) => qpgen::write_atomically(path, text.as_bytes())?,
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .context("writing to stdout")?,
    }
    let mut out: Box<dyn Write> = if args.output.is_some() {
        Box::new(std::io::stdout())
    } else {
        Box::new(std::io::stderr())
    };
    let summary = Summary {
        grid: &grid,
        result: &result,
        reduced: reduced.as_ref(),
        verification: &verification,
        written_rows: file.a.as_ref().map_or(0, Vec::len),
        kept_rows: poly.num_rows(),
        times: [t_read, t_alg, t_verify],
    };
    summary
        .print(&mut out, args)
        .context("writing the summary")?;
    Ok(ExitCode::SUCCESS)
}

/// What `qpgen-workspace inner-approx` prints.
struct Summary<'a> {
    grid: &'a grid::Grid,
    result: &'a inner_approx::InnerApprox,
    reduced: Option<&'a (facet_reduce::Reduced, f64)>,
    verification: &'a inner_approx::Verification,
    written_rows: usize,
    kept_rows: usize,
    /// Reading, Algorithm 1, validation and verification, in seconds.
    times: [f64; 3],
}

impl Summary<'_> {
    fn print(&self, out: &mut dyn Write, args: &InnerApproxArgs) -> std::io::Result<()> {
        let (grid, result) = (self.grid, self.result);
        let unit = grid.unit.clone().unwrap_or_default();
        let vu = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}^{}", grid.dim())
        };
        let s = &result.stats;
        let shape: Vec<String> = grid.dims.iter().map(ToString::to_string).collect();
        writeln!(
            out,
            "{}: {} grid, {} feasible, {} forbidden{}, epsilon {}",
            args.grid.display(),
            shape.join(" x "),
            s.feasible,
            s.forbidden,
            if s.unknown > 0 {
                format!(", {} unknown", s.unknown)
            } else {
                String::new()
            },
            list(&grid.step)
        )?;
        let fv = result.feasible_volume(grid);
        writeln!(
            out,
            "  Algorithm 1     {} facets, {} vertices, volume {:.5e}{vu} = {:.1}% of the feasible volume {:.5e}{vu} (|V| epsilon^n)",
            result.rows.len(),
            result.vertices.len(),
            result.volume,
            100.0 * result.volume / fv,
            fv
        )?;
        if let Some((r, t)) = self.reduced {
            writeln!(
                out,
                "  reduced         {} facets, {} vertices, volume {:.5e}{vu} = {:.1}% ({} merges, {} of {} tilts kept, {t:.2} s{})",
                r.rows.len(),
                r.vertices.len(),
                r.volume,
                100.0 * r.volume / fv,
                r.merges,
                r.turns,
                r.trials,
                if r.timed_out { ", stopped by the time limit" } else { "" }
            )?;
        }
        writeln!(
            out,
            "  points          {} added, {} absorbed, {} dropped, in {} rounds ({} cell tests)",
            s.added, s.absorbed, s.rejected, s.rounds, s.cell_tests
        )?;
        writeln!(
            out,
            "  verification    passed: none of the {} forbidden cells near it is met, inside the box, home interior",
            self.verification.tested
        )?;
        let [t_read, t_alg, t_verify] = self.times;
        writeln!(
            out,
            "  time            read {t_read:.2} s, Algorithm 1 {t_alg:.2} s, validation and verification {t_verify:.2} s"
        )?;
        let written = args
            .output
            .as_deref()
            .map_or_else(|| "stdout".to_string(), qpgen::display_path);
        writeln!(
            out,
            "  written         {written}: {} facets ({} kept by validation)",
            self.written_rows, self.kept_rows
        )?;
        if let Some(f) = &args.full_output {
            writeln!(out, "  full polytope   {}", qpgen::display_path(f))?;
        }
        Ok(())
    }
}
