//! Code generation: [`SolverData`] to a [`TokenStream`] with `quote!`. No IO here.

mod active_set;
mod explicit;
pub use explicit::{m4f_worst_case, unchecked_norm, M4fCosts, M4F_COSTS};
mod interior_point;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote, ToTokens};

use crate::error::Error;
use crate::error::{Num, NumVec};
use crate::math::solver_data::{solver_data, SolverData};
use crate::math::worst_case::WorstCase;
use crate::options::{Method, Options, Scalar};
use crate::validate::Polytope;

/// Generates the solver module for `poly`.
///
/// # Errors
/// [`Error::Options`] when the module name is not a Rust identifier or the polytope cannot be
/// represented in the chosen scalar type.
pub fn generate(poly: &Polytope, options: &Options) -> Result<TokenStream, Error> {
    let module = module_name(poly, options)?;
    let data = method_data(poly, options)?;
    // Set by `lit` on a non-finite value; the tree's construction below emits no literal.
    NON_FINITE_LITERAL.with(|flag| flag.set(false));
    let (data, method_doc, body) = match options.method_kind() {
        Method::ActiveSet => {
            let mut doc = active_set::method_doc(&data, &module);
            doc.extend(runtime_doc(
                &data,
                &module,
                &active_set::runtime_iterations(&data),
            ));
            let body = active_set::solver(&data);
            (data, doc, body)
        }
        Method::Explicit => {
            // The tree, and the data with its location accuracy.
            let tree = explicit_regions(poly, &data, options)?;
            let data = data.for_tree(&tree);
            let doc = explicit::doc(&data, &tree, &module);
            let body = explicit::solver(&data, &tree);
            (data, doc, body)
        }
        Method::InteriorPoint => {
            let tables = crate::math::run::ipm_tables(&data).map_err(Error::Options)?;
            let with = crate::math::run::ipm_tables_with(&data).map_err(Error::Options)?;
            let mut doc = interior_point::method_doc(&data, &module);
            doc.extend(runtime_doc(
                &data,
                &module,
                &interior_point::runtime_iterations(&data, &module),
            ));
            let body = interior_point::solver(&data, &tables, with.as_ref());
            (data, doc, body)
        }
    };
    let mut method_doc = method_doc;
    method_doc.extend(accuracy_doc(&data, options.method_kind(), &module));
    let doc = module_doc(poly, &data, &module, method_doc);
    let common = common_items(poly, &data, options.method_kind());
    let ident = format_ident!("{}", module);
    if NON_FINITE_LITERAL.with(std::cell::Cell::get) {
        return Err(Error::Options(format!(
            "a constant of the solver is not finite in {} (an internal error: qpgen checks every \
             constant and should have named the field)",
            options.scalar_type().name()
        )));
    }
    Ok(quote! {
        #(#[doc = #doc])*
        // The tables are printed with every digit of their values (`excessive_precision`,
        // `unreadable_literal`; a value may be close to a named constant, `approx_constant`), and
        // the algorithms keep the names of their maths (`z`, `d`, `h`, `r`, `t`, `u`).
        #[allow(
            clippy::excessive_precision,
            clippy::unreadable_literal,
            clippy::approx_constant,
            clippy::many_single_char_names
        )]
        pub mod #ident {
            #common
            #body
        }
    })
}

/// The constants of the solver `options` asks for (with the method's default iteration limit).
///
/// # Errors
/// [`Error::Options`] when the polytope cannot be represented in the chosen scalar type.
pub fn method_data(poly: &Polytope, options: &Options) -> Result<SolverData, Error> {
    if poly.has_runtime_rows() && options.method_kind() == Method::Explicit {
        let rows: Vec<String> = poly
            .runtime
            .iter()
            .map(|r| format!("A[{}]", r.row.source))
            .chain(poly.rate_box.as_ref().map(|_| "the rate box".to_string()))
            .collect();
        return Err(Error::Options(format!(
            "the explicit method does not support rows given at each call ({}): its regions \
             are computed at generation for fixed right-hand sides; generate with the \
             active-set or interior-point method, or remove `runtime_rows` and `rate_box` \
             from the file",
            rows.join(", ")
        )));
    }
    let limit = match options.method_kind() {
        Method::ActiveSet | Method::Explicit => options.max_iterations_override(),
        Method::InteriorPoint => Some(
            options
                .max_iterations_override()
                .unwrap_or(crate::math::solver_data::IPM_DEFAULT_ITERATIONS),
        ),
    };
    solver_data(poly, options.scalar_type(), limit).map_err(Error::Options)
}

/// The worst-case report of the solver `options` asks for: its bound, and the most found by a
/// search of `options.worst_case_points_count()` points (see [`crate::math::worst_case`]).
///
/// # Errors
/// As [`generate`].
pub fn worst_case(poly: &Polytope, options: &Options) -> Result<WorstCase, Error> {
    let data = method_data(poly, options)?;
    if options.method_kind() == Method::Explicit {
        // Exact: the depth of the point-location tree, no search needed.
        let e = explicit_regions(poly, &data, options)?;
        return Ok(WorstCase {
            method: Method::Explicit,
            unit: "hyperplane tests",
            bound: u32::try_from(e.depth).unwrap_or(u32::MAX),
            bound_source: "MAX_ITERATIONS, the depth of the point-location tree",
            exact: true,
            found: None,
            points_searched: 0,
            not_optimal: 0,
            instructions_m4f: explicit::m4f_worst_case(&data, &e).map(|(bound, _)| bound),
        });
    }
    Ok(crate::math::worst_case::search(
        &data,
        options.method_kind(),
        options.worst_case_points_count(),
        crate::math::worst_case::default_threads(),
    ))
}

/// The regions and point-location tree of the explicit method for the solver constants `data`.
///
/// # Errors
/// [`Error::Options`] beyond `options`' region limit, or where the tree cannot separate the
/// regions.
pub fn explicit_regions(
    poly: &Polytope,
    data: &SolverData,
    options: &Options,
) -> Result<crate::math::explicit::Explicit, Error> {
    use crate::math::explicit::{build, Tolerances};
    let (normals, offsets) = crate::math::explicit::solver_rows(poly, data);
    let limits = (data.input_limit, options.max_regions_limit());
    // `f64`: the tight tolerances first (a location accurate enough that most inputs skip
    // every row scan) where the rows' conditioning allows them, the loose ones otherwise and
    // when that build fails (rows meeting at tiny angles need the larger merge budget);
    // `f32`: the loose ones, its own rounding dominating.
    let tight = match data.scalar {
        Scalar::F64
            if data
                .conditioning
                .is_some_and(|k| Tolerances::tight_fits(data.n, k)) =>
        {
            build(&normals, &offsets, limits.0, limits.1, Tolerances::TIGHT).ok()
        }
        Scalar::F64 | Scalar::F32 => None,
    };
    let mut e = match tight {
        Some(e) => e,
        None => build(&normals, &offsets, limits.0, limits.1, Tolerances::LOOSE)
            .map_err(Error::Options)?,
    };
    check_explicit(data.scalar, &e).map_err(Error::Options)?;
    if u16::try_from(data.m).is_err() {
        return Err(Error::Options(format!(
            "--method explicit: {} rows, more than the {} its check lists can name; use --method active-set",
            data.m,
            u16::MAX
        )));
    }
    let levels = options.node_levels_count();
    if !(1..=crate::options::MAX_NODE_LEVELS).contains(&levels) {
        return Err(Error::Options(format!(
            "--node-levels {levels}: the levels per node of the explicit solver's tree are 1 to {}",
            crate::options::MAX_NODE_LEVELS
        )));
    }
    e.packed = e.pack(levels as usize);
    crate::math::explicit::check_lists(
        &mut e,
        &data.normals,
        &data.offsets,
        data.scalar,
        data.input_limit,
    );
    Ok(e)
}

/// Checks that every constant of the explicit solver's tables is finite in `scalar`.
fn check_explicit(scalar: Scalar, e: &crate::math::explicit::Explicit) -> Result<(), String> {
    use crate::math::solver_data::{check_finite, check_table};
    let why = "the explicit solution is not representable in this scalar type";
    for (i, node) in e.nodes.iter().enumerate() {
        check_table(
            scalar,
            &format!("NODES[{i}].normal"),
            std::slice::from_ref(&node.normal),
            why,
        )?;
        check_finite(scalar, &format!("NODES[{i}].offset"), node.offset, why)?;
    }
    for (i, region) in e.regions.iter().enumerate() {
        check_table(scalar, &format!("REGIONS[{i}].map"), &region.map, why)?;
        check_table(
            scalar,
            &format!("REGIONS[{i}].offset"),
            std::slice::from_ref(&region.offset),
            why,
        )?;
    }
    Ok(())
}

/// The module name: the option, else the polytope name made into a snake-case identifier.
fn module_name(poly: &Polytope, options: &Options) -> Result<String, Error> {
    if let Some(name) = options.module_name_override() {
        return if is_identifier(name) {
            Ok(name.to_string())
        } else {
            Err(Error::Options(format!(
                "module name {name:?} is not a Rust identifier (use letters, digits and _, not starting with a digit)"
            )))
        };
    }
    let mut s: String = poly
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert_str(0, "polytope_");
    }
    if is_identifier(&s) {
        Ok(s)
    } else {
        Ok(format!("{s}_"))
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && s != "_"
        && syn::parse_str::<syn::Ident>(s).is_ok()
}

thread_local! {
    /// Set by [`lit`] when it was given a value that is not finite in its scalar type; checked
    /// by [`generate`], which then fails instead of returning the tokens.
    static NON_FINITE_LITERAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// A literal of the target scalar type, e.g. `0.5f64`.
///
/// The digits are the shortest that round-trip (`{:?}`), with an exponent for very small or
/// large magnitudes, so `1e-20f64` rather than twenty zeros.
///
/// Never panics. Every constant is checked finite in its scalar type where it is computed
/// ([`crate::math::solver_data::check_finite`]), so the text always parses; should a value
/// slip through, the literal is a string (which could not compile) and [`generate`] returns an
/// error instead of the tokens. `Literal::f64_suffixed`, which panics on NaN and infinities, is
/// never called.
pub(crate) fn lit(scalar: Scalar, v: f64) -> Literal {
    #[allow(clippy::cast_possible_truncation)]
    let text = match scalar {
        Scalar::F32 => format!("{:?}f32", v as f32),
        Scalar::F64 => format!("{v:?}f64"),
    };
    text.parse().unwrap_or_else(|_| {
        NON_FINITE_LITERAL.with(|flag| flag.set(true));
        Literal::string(&text)
    })
}

/// How a constant of the target type reads in docs: its shortest round-trip digits.
pub(crate) fn show(scalar: Scalar, v: f64) -> String {
    match scalar {
        #[allow(clippy::cast_possible_truncation)]
        Scalar::F32 => format!("{:?}", v as f32),
        Scalar::F64 => format!("{v:?}"),
    }
}

pub(crate) fn vector(scalar: Scalar, v: &[f64]) -> TokenStream {
    let items = v.iter().map(|&x| lit(scalar, x));
    quote! { [#(#items),*] }
}

pub(crate) fn matrix(scalar: Scalar, rows: &[Vec<f64>]) -> TokenStream {
    let items = rows.iter().map(|r| vector(scalar, r));
    quote! { [#(#items),*] }
}

/// The module's doc lines: what it projects onto, then `method` (its first line names the
/// method, the rest states the contract) around the safe point's line.
fn module_doc(
    poly: &Polytope,
    data: &SolverData,
    module: &str,
    method: Vec<String>,
) -> Vec<String> {
    let unit = poly
        .unit
        .as_deref()
        .map_or(String::new(), |u| format!(" ({u})"));
    let mut method = method.into_iter();
    let mut doc = vec![
        format!(
            " Projection onto the polytope `{}`: `x* = argmin |x - y|{} subject to A x <= B`.",
            poly.name,
            if data.sqrt_w.is_some() { "_W^2" } else { "^2" }
        ),
        String::new(),
        format!(
            " {} variables{unit} [{}], {} inequalities ({} in the file; {} removed as zero, duplicate or redundant rows).",
            data.n,
            poly.variables.join(", "),
            data.m,
            poly.input_rows,
            poly.removed.len()
        ),
    ];
    doc.extend(method.next());
    doc.push(format!(
        " Safe point [`SAFE_POINT`]({}::SAFE_POINT) = {}{}: {}. It is the point returned for invalid input and the anchor of every fallback.",
        module,
        NumVec(&poly.center),
        poly.unit.as_deref().map(|u| format!(" {u}")).unwrap_or_default(),
        poly.center_source.describe()
    ));
    doc.extend(method);
    doc
}

/// Items every method shares: sizes, data, status and solution types.
fn common_items(poly: &Polytope, data: &SolverData, method: Method) -> TokenStream {
    let scalar = data.scalar;
    let real = format_ident!("{}", scalar.name());
    let n = Literal::usize_unsuffixed(data.n);
    let m = Literal::usize_unsuffixed(data.m);
    let a = matrix(scalar, &data.a);
    let b = vector(scalar, &data.b);
    let center = vector(scalar, &data.center);
    let names = &poly.variables;
    let feas_tol = lit(scalar, data.feas_tol);
    let accuracy = data.accuracy(method).map_or_else(
        || quote! { None },
        |v| {
            let bound = lit(scalar, v);
            quote! { Some(#bound) }
        },
    );
    let status = embed(qpgen_runtime::source::STATUS);
    let types = embed(qpgen_runtime::source::TYPES);
    let rows_doc = format!(
        " Row `i` of the file's `A` for each row here: {:?}.",
        data.source_rows
    );
    quote! {
        /// The floating-point type of this solver.
        pub type Real = #real;
        /// Number of variables `n`.
        pub const N_VARS: usize = #n;
        /// Number of inequalities `m` (after validation).
        pub const N_CONSTRAINTS: usize = #m;
        /// Variable names, in order.
        pub const VARIABLES: [&str; N_VARS] = [#(#names),*];
        /// Constraint normals: row `i` of `A x <= B`, scaled to unit length.
        #[doc = #rows_doc]
        pub const A: [[Real; N_VARS]; N_CONSTRAINTS] = #a;
        /// Right-hand sides of `A x <= B`, scaled with their rows.
        pub const B: [Real; N_CONSTRAINTS] = #b;
        /// A point strictly inside the polytope. It is returned for invalid input, and the
        /// solver works in coordinates centred on it.
        pub const SAFE_POINT: [Real; N_VARS] = #center;
        /// Feasibility guarantee: every returned `x` satisfies every row of the solver's table
        /// (`OFFSETS`) within this, as the module doc states.
        pub const FEAS_TOL: Real = #feas_tol;
        /// Accuracy guarantee: with status `Solved`, the returned point is within this times
        /// `SCALE + |z0|` of the exact projection, as the module doc states (`None`: no bound
        /// could be computed).
        pub const ACCURACY: Option<Real> = #accuracy;

        #status
        #types
    }
}

/// The items of one of `qpgen-runtime`'s algorithm source files ([`qpgen_runtime::source`]),
/// parsed: the algorithm is written once there and embedded as it is.
///
/// # Panics
/// Never for the sources of this version of `qpgen-runtime`, which its own build compiles.
pub(crate) fn embed(source: &str) -> TokenStream {
    let file = syn::parse_file(source).expect("qpgen-runtime's sources are Rust");
    let items = file.items;
    quote! { #(#items)* }
}

/// The constant `PROBLEM`: the runtime's view of this module's tables and constants.
/// `normals` names the table of rows in solver coordinates; `dual` tells whether the module
/// runs the dual active-set iterations, whose tolerances `NOISE_REL` and `TOL_DEP_SQ` it then
/// defines (they are 0 otherwise, unused).
pub(crate) fn problem_const(
    data: &SolverData,
    normals: &proc_macro2::Ident,
    dual: bool,
) -> TokenStream {
    let weights = if data.sqrt_w.is_some() {
        quote! { Some(Weights { sqrt: SQRT_W, inv_sqrt: INV_SQRT_W }) }
    } else {
        quote! { None }
    };
    let (noise_rel, tol_dep_sq, doc) = if dual {
        (
            quote! { NOISE_REL },
            quote! { TOL_DEP_SQ },
            " This module's polytope and constants, as the algorithms take them.",
        )
    } else {
        let zero = lit(data.scalar, 0.0);
        (
            zero.to_token_stream(),
            zero.to_token_stream(),
            " This module's polytope and constants, as the algorithm takes them (the tolerances \
             of the dual active-set iterations, `noise_rel` and `tol_dep_sq`, are unused).",
        )
    };
    quote! {
        #[doc = #doc]
        const PROBLEM: Problem<'static> = Problem {
            safe_point: SAFE_POINT,
            weights: #weights,
            normals: &#normals,
            offsets: &OFFSETS,
            scale: SCALE,
            tol_rel: TOL_REL,
            noise_rel: #noise_rel,
            tol_dep_sq: #tol_dep_sq,
            input_limit: INPUT_LIMIT,
            feas_tol: FEAS_TOL,
            pullback: PULLBACK,
            axis_box: false,
        };
    }
}

/// The accuracy half of the contract, for every method: the bound of
/// [`SolverData::accuracy`] and what it is relative to.
fn accuracy_doc(data: &SolverData, method: Method, module: &str) -> Vec<String> {
    let s = data.scalar;
    let head = " Accuracy: with status `Solved`, the 2-norm distance in solver coordinates from `x` to the exact projection of the input onto the validated rows (`f64`)".to_string();
    let bound = match data.accuracy(method) {
        Some(v) => vec![
            head,
            format!(
                " is at most [`ACCURACY`]({module}::ACCURACY) `(SCALE + |z0|)` = {} `(SCALE + |z0|)`, plus the rounding of `x` to `Real`; `Inside` returns the input itself.",
                show(s, v)
            ),
        ],
        None => vec![
            head,
            format!(
                " has no stated bound ([`ACCURACY`]({module}::ACCURACY) is `None`): the polytope's vertices, which the bound is computed from, could not be enumerated."
            ),
        ],
    };
    let why = match (method, data.conditioning) {
        (Method::Explicit, _) => " It is twice the point location's tolerance plus rounding: each region's affine map is computed in `f64` and moves no point farther than the point moved.".to_string(),
        (_, Some(k)) => format!(
            " It is `sqrt(n) K (NOISE_REL + 4 n eps)`: the result is the exact projection onto the rows loosened by at most `NOISE_REL (SCALE + |z0|)` (the stopping test) and rounded to `Real`, and `K` = {} bounds how far that moves the projection (the largest `|N_T^-1|_F` over the regular sets `T` of `n` rows tight at a vertex).",
            Num(k)
        ),
        (_, None) => String::new(),
    };
    let mut doc = vec![String::new()];
    doc.extend(bound);
    if !why.is_empty() {
        doc.push(why);
    }
    doc
}

/// Doc lines of a module with runtime rows: what `project_with` adds to the contract.
/// `iterations` is the method's sentence on the iterations of a call.
fn runtime_doc(data: &SolverData, module: &str, iterations: &str) -> Vec<String> {
    if !data.has_runtime_rows() {
        return Vec::new();
    }
    let rows: Vec<String> = data
        .runtime
        .iter()
        .map(|r| format!("`A[{}]`", r.source))
        .collect();
    let what = match (rows.is_empty(), data.rate_box.is_some()) {
        (false, true) => format!("the rows {} of the file with right-hand sides [`Params::b`]({module}::Params::b), and the rate box `|x - center| <= delta`", rows.join(", ")),
        (false, false) => format!("the rows {} of the file with right-hand sides [`Params::b`]({module}::Params::b)", rows.join(", ")),
        (true, _) => "the rate box `|x - center| <= delta`".to_string(),
    };
    vec![
        String::new(),
        " # Rows given at each call".into(),
        String::new(),
        format!(" [`Solver::project_with`]({module}::Solver::project_with) projects onto the fixed rows above (`P0`) and {what}, from [`Params`]({module}::Params); `Params::DEFAULT` holds the file's defaults."),
        " The fixed rows always hold within `FEAS_TOL`, whatever the parameters. With status `Inside` or `Solved` the result is the projection onto all rows, and the runtime rows hold within `FEAS_TOL` too (the accuracy bound above counts the fixed rows' conditioning only).".into(),
        " When the runtime rows cannot hold together with `P0`, the status is `Infeasible`: `t`, the least amount by which some point of `P0` violates every runtime row (a distance in solver coordinates, the same for all of them), is found by an LP of at most [`LP_ITERATIONS`](Self::LP_ITERATIONS) iterations, and the result is the projection onto `P0` with the runtime rows loosened by `t` (plus `NOISE_REL (SCALE + t)`, so that they have an interior).".replace("(Self::LP_ITERATIONS)", &format!("({module}::LP_ITERATIONS)")),
        " A NaN or infinite parameter, or a negative half-width, gives `InvalidInput` and the safe point. Offsets beyond `INPUT_LIMIT` (solver coordinates) are limited to it.".into(),
        format!(" Every fallback pulls back towards a point known to satisfy every row: the box centre (without a box, the safe point) when it does, else the LP's point.{iterations}"),
    ]
}

/// The method-specific part of a module's `project_with` (see [`runtime_items`]).
pub(crate) struct WithMethod {
    /// Doc line of `Solver::project_with`.
    pub doc: &'static str,
    /// The body of `Solver::project_with` after `let mut offsets = DEFAULT_OFFSETS;` and
    /// `let parameters = Parameters { .. };`, with `y` the input.
    pub call: TokenStream,
    /// The method's items: its tables of every row and its embedded source.
    pub items: TokenStream,
}

/// The items of `project_with`, for every method that has one: the tables of every row, the
/// parameters, the calls (`method.call`), the shared source `runtime_rows.rs` and
/// `method.items`.
pub(crate) fn runtime_items(data: &SolverData, method: &WithMethod) -> TokenStream {
    let s = data.scalar;
    let (normals, offsets) = data.all_rows();
    let n_rows = Literal::usize_unsuffixed(normals.len());
    let k = Literal::usize_unsuffixed(data.runtime.len());
    let sources = data
        .runtime
        .iter()
        .map(|r| Literal::usize_unsuffixed(r.source));
    let runtime_a = matrix(
        s,
        &data.runtime.iter().map(|r| r.a.clone()).collect::<Vec<_>>(),
    );
    let inv_norm = vector(
        s,
        &data.runtime.iter().map(|r| r.inv_norm).collect::<Vec<_>>(),
    );
    let scale = vector(s, &data.runtime.iter().map(|r| r.scale).collect::<Vec<_>>());
    let shift = vector(s, &data.runtime.iter().map(|r| r.shift).collect::<Vec<_>>());
    let b_default = vector(s, &data.runtime.iter().map(|r| r.b).collect::<Vec<_>>());
    let rows = matrix(s, &normals);
    let offsets = vector(s, &offsets);
    let lp_iterations = data.lp_iterations;
    let (box_fields, box_default, rate) = match &data.rate_box {
        Some(delta) => {
            let delta = vector(s, delta);
            (
                quote! {
                    /// Centre of the rate box, e.g. the previous command.
                    pub center: [Real; N_VARS],
                    /// Half-widths of the rate box, per variable, non-negative (e.g. the
                    /// largest speed times the control period).
                    pub delta: [Real; N_VARS],
                },
                quote! { center: SAFE_POINT, delta: #delta, },
                quote! { Some((&params.center, &params.delta)) },
            )
        }
        None => (TokenStream::new(), TokenStream::new(), quote! { None }),
    };
    let source = embed(qpgen_runtime::source::RUNTIME_ROWS);
    let (doc, call, items) = (method.doc, &method.call, &method.items);
    quote! {
        /// Number of rows whose right-hand side is given at each call ([`Params::b`]).
        pub const N_RUNTIME: usize = #k;
        /// Row of the file's `A` of each runtime row.
        pub const RUNTIME_ROWS: [usize; N_RUNTIME] = [#(#sources),*];
        /// The runtime rows, unit normals: row `k` is `RUNTIME_A[k] . x <= b[k] * RUNTIME_INV_NORM[k]`
        /// for the right-hand side `b[k]` of the file's row `RUNTIME_ROWS[k]` as the file writes it.
        pub const RUNTIME_A: [[Real; N_VARS]; N_RUNTIME] = #runtime_a;
        /// `1 / |A[RUNTIME_ROWS[k]]|` of the file's rows.
        pub const RUNTIME_INV_NORM: [Real; N_RUNTIME] = #inv_norm;
        /// Runtime row `k` in solver coordinates: `ROWS[N_CONSTRAINTS + k] . z <= b[k] * RUNTIME_SCALE[k] - RUNTIME_SHIFT[k]`.
        const RUNTIME_SCALE: [Real; N_RUNTIME] = #scale;
        /// See [`RUNTIME_SCALE`].
        const RUNTIME_SHIFT: [Real; N_RUNTIME] = #shift;
        /// Number of rows of `project_with`: the fixed rows, the runtime rows and the rate box's.
        pub const N_ROWS: usize = #n_rows;
        /// Every row of `project_with` in solver coordinates: the fixed rows, the runtime rows,
        /// then the rate box (`z_k <= ..` and `-z_k <= ..` for each variable `k`).
        const ROWS: [[Real; N_VARS]; N_ROWS] = #rows;
        /// Offsets of [`ROWS`] for [`Params::DEFAULT`] (the rate box around the safe point).
        const DEFAULT_OFFSETS: [Real; N_ROWS] = #offsets;
        /// Iteration limit of the least-violation LP (see the module doc).
        pub const LP_ITERATIONS: u32 = #lp_iterations;
        /// The runtime rows as the algorithm takes them.
        const RUNTIME: Runtime<'static> = Runtime {
            fixed: N_CONSTRAINTS,
            scale: &RUNTIME_SCALE,
            shift: &RUNTIME_SHIFT,
            lp_limit: LP_ITERATIONS,
        };
        /// [`PROBLEM`] with every row of `project_with`.
        const PROBLEM_WITH: Problem<'static> = Problem {
            normals: &ROWS,
            offsets: &DEFAULT_OFFSETS,
            ..PROBLEM
        };

        /// The parameters of [`Solver::project_with`].
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            /// Right-hand sides of the runtime rows, as the file writes the rows
            /// ([`RUNTIME_ROWS`]).
            pub b: [Real; N_RUNTIME],
            #box_fields
        }

        impl Params {
            /// The file's defaults (the rate box around the safe point).
            pub const DEFAULT: Params = Params { b: #b_default, #box_default };
        }

        impl Default for Params {
            fn default() -> Self {
                Self::DEFAULT
            }
        }

        impl Solver {
            #[doc = #doc]
            pub fn project_with(&mut self, y: &[Real; N_VARS], params: &Params) -> Solution {
                let mut offsets = DEFAULT_OFFSETS;
                let parameters = Parameters { b: &params.b, rate: #rate };
                #call
            }
        }

        /// [`Solver::project_with`] from a cold start.
        #[must_use]
        pub fn project_with(y: &[Real; N_VARS], params: &Params) -> Solution {
            Solver::new().project_with(y, params)
        }

        #source
        #items
    }
}

/// The feasibility half of the contract of the methods that share `qpgen-runtime`'s final
/// check: which table the bound refers to, and how it is evaluated.
pub(crate) fn feasibility_doc(data: &SolverData, module: &str) -> Vec<String> {
    let row = if data.sqrt_w.is_some() {
        format!("`NORMALS[i] . z - OFFSETS[i] <= FEAS_TOL` with `z = SQRT_W * (x - SAFE_POINT)` (entrywise), the rows of [`NORMALS`]({module}::NORMALS)")
    } else {
        format!("`A[i] . (x - SAFE_POINT) - OFFSETS[i] <= FEAS_TOL`, the rows of [`A`]({module}::A) and [`OFFSETS`]({module}::OFFSETS)")
    };
    vec![
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a [`Status`]({module}::Status) and a point `x`"),
        format!(" with {row},"),
        format!(" for every row `i`, evaluated in `Real` arithmetic in the order written ([`FEAS_TOL`]({module}::FEAS_TOL) = {}).", show(data.scalar, data.feas_tol)),
        " `B` is the same right-hand side in the original coordinates, for reference.".into(),
    ]
}
