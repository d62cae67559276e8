// The interior-point method: Mehrotra's predictor-corrector iterations with a polish before
// every step after the first, then the crossover of `dual.rs`.
//
// In solver coordinates (unit rows `N`, offsets `o > 0`) the projection is
// `min |z - z0|^2 / 2` subject to `N z + s = o`, `s >= 0`. Each call first scales the problem
// by `1 / (scale + |z0|)`, so that every quantity is at most about 1 and the stopping
// tolerances are absolute. The Newton system reduces to `(I + N^T diag(l / s) N) dz = r`, an
// `n x n` positive definite system, formed in one pass over the rows (with the residuals and
// the right-hand side) and factored as `L D L^T` without square roots; its exact pivots are
// at least 1, so smaller computed ones (cancellation) are raised to `pivot_min`. Before every
// step after the first a polish tries the active set the iterate points at and returns its
// KKT point when it passes the checks to a tolerance. After `max_iterations` steps the call
// finishes with a crossover: the active-set solver's dual iterations, warm-started from the
// guessed row with the largest multiplier.
//
// The per-row state of a call (slacks, multipliers, residuals, ...) lives in a slice of
// `RowState`s that the caller provides, one entry per row of the problem: a generated module
// declares an array of `N_CONSTRAINTS` of them, the generator a `Vec`.
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs`
// and `dual.rs`.

/// Number of entries `(j, k)`, `j <= k`, of a symmetric `N_VARS x N_VARS` matrix.
pub const N_PAIRS: usize = N_VARS * (N_VARS + 1) / 2;

/// The interior-point method's tables and constants, besides the polytope's `Problem`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ipm<'a> {
    /// `normals[i][j] * normals[i][k]` of each row `i`, for the pairs `j <= k` in the order
    /// (0, 0), (0, 1), ..., (1, 1), ...: row `i`'s term of `N^T diag(d) N` is `d[i]` times them.
    pub products: &'a [[Real; N_PAIRS]],
    /// The factors of `I + N^T N` (see `factor_pairs`), the matrix of the starting point.
    pub start_factors: [[Real; N_VARS]; N_VARS],
    /// `1 / m`, the factor of the mean complementarity.
    pub inv_m: Real,
    /// Newton steps of one call at most.
    pub max_iterations: u32,
    /// Iteration limit of the crossover; `None` returns the last iterate instead (made
    /// feasible), for accuracy studies of the steps alone.
    pub crossover_iterations: Option<u32>,
    /// Stopping rule (scaled coordinates): primal residual `N z + s - o`, max norm.
    pub tol_primal: Real,
    /// Stopping rule: dual residual `z - q + N^T l`, max norm.
    pub tol_dual: Real,
    /// Stopping rule: duality gap `s . l`.
    pub tol_gap: Real,
    /// Fraction of the step to the boundary of `s, l >= 0` taken.
    pub eta: Real,
    /// `1 / eta`: a step to the boundary longer than this is cut to a full Newton step.
    pub step_limit: Real,
    /// Smallest initial slack and multiplier.
    pub floor: Real,
    /// Smallest pivot of the factorisation (the exact pivots are at least 1).
    pub pivot_min: Real,
    /// Primal tolerance of the polish: every row holds and the rows of its active set are
    /// tight to this.
    pub polish_tol: Real,
    /// Dual tolerance of the polish: multipliers at least `-polish_dual_tol`, stationarity
    /// residual at most this.
    pub polish_dual_tol: Real,
    /// When no row has `l > s`, the polish guesses the rows with `l / s` at least this times
    /// the largest.
    pub guess_ratio: Real,
    /// The polish is tried only when at most this many rows are guessed active.
    pub polish_max_rows: usize,
}

/// The state of one row during a call: one entry per row of the problem, provided by the
/// caller (its contents on entry do not matter).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowState {
    /// Scaled offset `o`.
    o: Real,
    /// Slack `s`.
    s: Real,
    /// Multiplier `l`.
    l: Real,
    /// Primal residual `N z + s - o`.
    r_p: Real,
    /// `l / s`.
    d: Real,
    /// `1 / s`.
    inv_s: Real,
    /// The corrector's term `(ds dl - sigma mu) / s` (zero for the predictor).
    c: Real,
    /// Step of `s`.
    ds: Real,
    /// Step of `l`.
    dl: Real,
    /// The polish's multiplier of the row: `l` if guessed active and not dropped, else 0.
    weight: Real,
    /// The polish's `weight` less the rows already taken.
    key: Real,
    /// Guessed active.
    guess: bool,
    /// Guessed active by the last polish that failed.
    failed: bool,
    /// Taken into the polish's independent rows.
    in_b: bool,
}

impl RowState {
    /// An initial state (every field is set before it is read).
    pub const ZERO: RowState = RowState {
        o: 0.0,
        s: 0.0,
        l: 0.0,
        r_p: 0.0,
        d: 0.0,
        inv_s: 0.0,
        c: 0.0,
        ds: 0.0,
        dl: 0.0,
        weight: 0.0,
        key: 0.0,
        guess: false,
        failed: false,
        in_b: false,
    };
}

/// Projection solver. An interior-point method keeps nothing between calls (no warm start, for
/// `project` and `project_with` alike), so this is the same as `project`; it exists for the
/// same API as the other methods.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Solver {}

impl Solver {
    /// A solver.
    #[must_use]
    pub const fn new() -> Self {
        Solver {}
    }

    /// Does nothing (there is no state to forget).
    pub fn reset(&mut self) {}
}

/// Projects `y` onto `problem` with the interior-point method `ipm`; `rows` holds one
/// `RowState` per row of `problem` (the rows beyond the shorter of the two are ignored).
fn solve(
    problem: &Problem<'_>,
    ipm: &Ipm<'_>,
    rows: &mut [RowState],
    y: &[Real; N_VARS],
) -> Solution {
    let (z0, norm, first) = match problem.start(y) {
        Start::Iterate(z0, norm, first) => (z0, norm, first),
        Start::Done(done) => return done,
    };
    let (status, iterations, mut z, last) =
        solve_outside(problem, ipm, rows, &z0, (problem.scale + norm, first));
    let status = problem.make_feasible(&mut z, status, last);
    Solution {
        x: problem.original_coordinates(&z),
        status,
        iterations,
    }
}

/// The Newton steps and the crossover from `z0` (solver coordinates, outside `problem`), with
/// `mag = scale + |z0|` and `first` the most violated row at `z0`. Returns the status, the
/// iterations, the point (not yet made feasible) and its largest row violation, if known.
#[allow(clippy::inline_always)]
#[inline(always)]
fn solve_outside(
    problem: &Problem<'_>,
    ipm: &Ipm<'_>,
    rows: &mut [RowState],
    z0: &[Real; N_VARS],
    (mag, first): (Real, Violation),
) -> (Status, u32, [Real; N_VARS], Option<Real>) {
    // Scale the problem so that every quantity is at most about 1.
    let inv = 1.0 / mag;
    let mut q = [0.0; N_VARS];
    for (qk, zk) in q.iter_mut().zip(z0) {
        *qk = zk * inv;
    }
    for (row, bi) in rows.iter_mut().zip(problem.offsets) {
        *row = RowState::ZERO;
        row.o = bi * inv;
    }
    let (status, steps, mut z, (active, len), loose) = newton(problem, ipm, rows, &q);
    match ipm.crossover_iterations {
        Some(limit) if status != Status::Solved || loose => {
            // Crossover: the active-set solver, warm-started from the rows the last iterate
            // points at, on the unscaled problem.
            let mut ws = WorkingSet::empty(first.index, z0);
            z = *z0;
            let active = active.get(..len).unwrap_or(&[]);
            let (status, more, last) =
                solve_from(problem, &mut ws, &mut z, (mag, first), active, limit);
            (status, steps.saturating_add(more), z, last)
        }
        _ => {
            for v in &mut z {
                *v *= mag;
            }
            (status, steps, z, None)
        }
    }
}

/// Factors `I + G = L D L^T` into `k` (`L` below the diagonal, `D` on it), where `g` holds
/// `G = N^T diag(d) N` by pairs (see `Ipm::products`), without square roots. The exact pivots
/// are at least 1, so a smaller computed pivot (cancellation when `d` spans many orders of
/// magnitude) is raised to `pivot_min`. NaN gives NaN factors.
#[allow(clippy::needless_range_loop)]
fn factor_pairs(g: &[Real; N_PAIRS], pivot_min: Real, k: &mut [[Real; N_VARS]; N_VARS]) {
    let mut pair = 0usize;
    for j in 0..N_VARS {
        for i in j..N_VARS {
            if let Some(v) = g.get(pair) {
                k[i][j] = if i == j { 1.0 + v } else { *v };
            }
            pair += 1;
        }
    }
    for j in 0..N_VARS {
        let mut dj = k[j][j];
        for p in 0..j {
            dj -= k[j][p] * (k[j][p] * k[p][p]);
        }
        if dj < pivot_min {
            dj = pivot_min;
        }
        k[j][j] = dj;
        let inv = 1.0 / dj;
        for i in j + 1..N_VARS {
            let mut c = k[i][j];
            for p in 0..j {
                c -= k[i][p] * (k[j][p] * k[p][p]);
            }
            k[i][j] = c * inv;
        }
    }
}

/// Solves `L D L^T x = b` in place with the factors of `factor_pairs`.
#[allow(clippy::needless_range_loop)]
fn solve_factored(k: &[[Real; N_VARS]; N_VARS], x: &mut [Real; N_VARS]) {
    for i in 0..N_VARS {
        let mut acc = x[i];
        for p in 0..i {
            acc -= k[i][p] * x[p];
        }
        x[i] = acc;
    }
    for i in 0..N_VARS {
        x[i] /= k[i][i];
    }
    for i in (0..N_VARS).rev() {
        let mut acc = x[i];
        for p in i + 1..N_VARS {
            acc -= k[p][i] * x[p];
        }
        x[i] = acc;
    }
}

/// Largest step `a <= limit` with `s + a ds >= 0` and `l + a dl >= 0` (`s, l > 0`): the
/// smallest `-v / dv` over the entries with `v + limit dv < 0` (so `dv < 0`), else `limit`.
/// The two running minima are independent, so the divisions overlap.
fn max_step(limit: Real, rows: &[RowState]) -> Real {
    let mut a_s = limit;
    let mut a_l = limit;
    for r in rows {
        if r.s + limit * r.ds < 0.0 {
            let t = -r.s / r.ds;
            a_s = if t < a_s { t } else { a_s };
        }
        if r.l + limit * r.dl < 0.0 {
            let t = -r.l / r.dl;
            a_l = if t < a_l { t } else { a_l };
        }
    }
    if a_l < a_s {
        a_l
    } else {
        a_s
    }
}

/// The steps `ds = -r_p - N dz` and `dl = -(rc + l ds) / s` of one Newton direction, with `rc`
/// given as `l + (rc - s l) / s`'s parts: `dl = -l - d ds - c`.
fn steps(normals: &[[Real; N_VARS]], rows: &mut [RowState], dz: &[Real; N_VARS]) {
    for (normal, r) in normals.iter().zip(rows.iter_mut()) {
        r.ds = -r.r_p - dot(normal, dz);
        r.dl = -r.l - r.d * r.ds - r.c;
    }
}

/// Mehrotra's predictor-corrector iterations for `min |z - q|^2 / 2` subject to
/// `N z + s = o`, `s >= 0` (`o` in `rows`), with a polish (see `polish`) before every step
/// after the first, at most `max_iterations` steps. Returns the status, the Newton steps
/// taken, `z` (the polished point or the iterate that met the stopping rule, with status
/// `Solved`), the rows the crossover starts from (for an iterate), and whether `z` is an
/// iterate that met the stopping rule (which the crossover then finishes).
#[allow(clippy::too_many_lines, clippy::similar_names)]
fn newton(
    problem: &Problem<'_>,
    ipm: &Ipm<'_>,
    rows: &mut [RowState],
    q: &[Real; N_VARS],
) -> (Status, u32, [Real; N_VARS], ([usize; N_VARS], usize), bool) {
    let normals = problem.normals;
    let mut k = ipm.start_factors;
    // Start: the least-squares point of |z - q|^2 + |N z - o|^2, then slacks and multipliers
    // shifted to be positive and balanced (Mehrotra's heuristic).
    let mut z = [0.0; N_VARS];
    for (normal, r) in normals.iter().zip(rows.iter()) {
        for (zk, a) in z.iter_mut().zip(normal) {
            *zk += a * r.o;
        }
    }
    for (zk, qk) in z.iter_mut().zip(q) {
        *zk += qk;
    }
    solve_factored(&k, &mut z);
    for (normal, r) in normals.iter().zip(rows.iter_mut()) {
        r.s = r.o - dot(normal, &z);
    }
    let mut lo = Real::INFINITY;
    let mut hi = Real::NEG_INFINITY;
    for r in &*rows {
        lo = if r.s < lo { r.s } else { lo };
        hi = if r.s > hi { r.s } else { hi };
    }
    let shift_s = if lo < 0.0 { -1.5 * lo } else { 0.0 };
    let shift_l = if hi > 0.0 { 1.5 * hi } else { 0.0 };
    for r in &mut *rows {
        r.l = shift_l - r.s;
        r.s += shift_s;
    }
    let mut sl: Real = 0.0;
    let mut sum_s: Real = 0.0;
    let mut sum_l: Real = 0.0;
    for r in &*rows {
        sl += r.s * r.l;
        sum_s += r.s;
        sum_l += r.l;
    }
    let grow_s = 0.5 * sl / sum_l;
    let grow_l = 0.5 * sl / sum_s;
    for r in &mut *rows {
        r.s += grow_s;
        r.l += grow_l;
        if r.s.is_nan() || r.s < ipm.floor {
            r.s = ipm.floor;
        }
        if r.l.is_nan() || r.l < ipm.floor {
            r.l = ipm.floor;
        }
    }
    let mut iterations: u32 = 0;
    // Whether the guessed active set of the last polish that failed (`RowState::failed`) had
    // at most `N_VARS` rows: the same guess again gives the same point (up to rounding), so it
    // is not tried again.
    let mut skip_same = false;
    loop {
        // The last step's guess goes to the crossover, whose warm start does what the polish
        // would.
        if iterations >= ipm.max_iterations {
            return (
                Status::MaxIterations,
                iterations,
                z,
                crossover_rows(rows, ipm.guess_ratio),
                false,
            );
        }
        // The polish runs after the first step: at the start the guess is rarely right.
        if iterations > 0 {
            let count = guess(rows, ipm.guess_ratio);
            if count <= ipm.polish_max_rows
                && !(skip_same && rows.iter().all(|r| r.guess == r.failed))
            {
                if let Some(exact) = polish(problem, ipm, rows, q) {
                    return (Status::Solved, iterations, exact, ([0; N_VARS], 0), false);
                }
                for r in &mut *rows {
                    r.failed = r.guess;
                }
                skip_same = count <= N_VARS;
            }
        }
        // One pass over the rows: r_p = N z + s - o, the gap s . l, N^T l, d = l / s, the
        // entries of N^T diag(d) N and N^T t for the predictor's t = d r_p - l.
        let mut gap: Real = 0.0;
        let mut res_p: Real = 0.0;
        let mut nl = [0.0; N_VARS];
        let mut nt = [0.0; N_VARS];
        let mut g = [0.0; N_PAIRS];
        for ((normal, products), r) in normals.iter().zip(ipm.products).zip(rows.iter_mut()) {
            r.r_p = dot(normal, &z) + r.s - r.o;
            gap += r.s * r.l;
            res_p = res_p.max(abs(r.r_p));
            r.inv_s = 1.0 / r.s;
            r.d = r.l * r.inv_s;
            let t = r.d * r.r_p - r.l;
            for ((nlk, ntk), a) in nl.iter_mut().zip(&mut nt).zip(normal) {
                *nlk += a * r.l;
                *ntk += a * t;
            }
            for (gp, pp) in g.iter_mut().zip(products) {
                *gp += pp * r.d;
            }
        }
        // r_d = z - q + N^T l.
        let mut r_d = [0.0; N_VARS];
        let mut res_d: Real = 0.0;
        for (((rd, zk), qk), nlk) in r_d.iter_mut().zip(&z).zip(q).zip(&nl) {
            *rd = zk - qk + nlk;
            res_d = res_d.max(abs(*rd));
        }
        if res_p <= ipm.tol_primal && res_d <= ipm.tol_dual && gap <= ipm.tol_gap {
            // Converged, but the dual tolerance is loose: the crossover (when there is one)
            // finishes from the rows the iterate points at, as accurate as the active set.
            return (
                Status::Solved,
                iterations,
                z,
                crossover_rows(rows, ipm.guess_ratio),
                true,
            );
        }
        iterations += 1;
        factor_pairs(&g, ipm.pivot_min, &mut k);
        // Predictor: the affine-scaling direction.
        let mut dz = [0.0; N_VARS];
        for ((v, rd), ntk) in dz.iter_mut().zip(&r_d).zip(&nt) {
            *v = -rd - ntk;
        }
        solve_factored(&k, &mut dz);
        for r in &mut *rows {
            r.c = 0.0;
        }
        steps(normals, rows, &dz);
        let a = max_step(1.0, rows);
        let mut gap_aff: Real = 0.0;
        for r in &*rows {
            gap_aff += (r.s + a * r.ds) * (r.l + a * r.dl);
        }
        let mu = gap * ipm.inv_m;
        let ratio = gap_aff / gap;
        let sigma = ratio * ratio * ratio;
        // Corrector: centring plus the second-order term, c = (ds dl - sigma mu) / s.
        let target = sigma * mu;
        let mut nc = [0.0; N_VARS];
        for (normal, r) in normals.iter().zip(rows.iter_mut()) {
            r.c = (r.ds * r.dl - target) * r.inv_s;
            for (nck, a) in nc.iter_mut().zip(normal) {
                *nck += a * r.c;
            }
        }
        for ((v, rd), (ntk, nck)) in dz.iter_mut().zip(&r_d).zip(nt.iter().zip(&nc)) {
            *v = -rd - (ntk - nck);
        }
        solve_factored(&k, &mut dz);
        steps(normals, rows, &dz);
        let a = ipm.eta * max_step(ipm.step_limit, rows);
        let step = if a < 1.0 { a } else { 1.0 };
        if !dz.iter().all(|v| v.is_finite()) {
            return (
                Status::NumericalError,
                iterations,
                z,
                crossover_rows(rows, ipm.guess_ratio),
                false,
            );
        }
        axpy(&mut z, step, &dz);
        for r in &mut *rows {
            r.s += step * r.ds;
            r.l += step * r.dl;
        }
    }
}

/// Marks the active set the iterate points at (`RowState::guess`) and returns its size: the
/// rows with `l > s` or, when there are none (every multiplier below its slack: the input is
/// barely outside `P`, near a face whose multipliers are all about zero), the rows whose
/// `l / s` is within `ratio` of the largest.
fn guess(rows: &mut [RowState], ratio: Real) -> usize {
    let mut count = 0usize;
    for r in &mut *rows {
        r.guess = r.l > r.s;
        count += usize::from(r.guess);
    }
    if count == 0 {
        let mut d_max: Real = 0.0;
        for r in &*rows {
            let d = r.l / r.s;
            d_max = if d > d_max { d } else { d_max };
        }
        let bar = ratio * d_max;
        for r in &mut *rows {
            r.guess = r.l >= bar * r.s;
            count += usize::from(r.guess);
        }
    }
    count
}

/// The working set the crossover starts from: the row of the `guess` with the largest
/// multiplier, if any (one row: the other rows guessed after a step are often wrong, and the
/// dual iterations would spend an iteration dropping each).
fn crossover_rows(rows: &mut [RowState], ratio: Real) -> ([usize; N_VARS], usize) {
    guess(rows, ratio);
    let mut top: Real = 0.0;
    let mut pick = None;
    for (i, r) in rows.iter().enumerate() {
        if r.guess && r.l > top {
            top = r.l;
            pick = Some(i);
        }
    }
    let mut active = [0usize; N_VARS];
    match (pick, active.first_mut()) {
        (Some(i), Some(first)) => {
            *first = i;
            (active, 1)
        }
        _ => (active, 0),
    }
}

/// Tries to finish exactly from an iterate (a one-shot guess of the active set it points at;
/// the crossover after the last step is the full active-set iterations).
///
/// `RowState::guess` marks the guessed active set `W` (the rows with `l > s`). An independent
/// subset `B` of them (largest `l` first) defines `z`, the projection of `q` onto the
/// intersection of their planes, with multipliers `mu`. `z` is returned when it is a KKT point
/// to `polish_tol` and `polish_dual_tol`: every row holds, the rows of `B` are tight, the
/// multipliers are non-negative and `z - q + N^T lambda` vanishes. When `mu` has a negative
/// entry and other rows of `W` are tight at `z` too (a degenerate vertex, where the
/// multipliers are not unique), the multipliers tried are the iterate's `l` on those rows and
/// the rest on `B`. Failing that, the row of the most negative multiplier is dropped and the
/// rest tried again, at most `N_VARS` times. `None` when nothing passes.
#[allow(clippy::needless_range_loop, clippy::too_many_lines)]
fn polish(
    problem: &Problem<'_>,
    ipm: &Ipm<'_>,
    rows: &mut [RowState],
    q: &[Real; N_VARS],
) -> Option<[Real; N_VARS]> {
    let normals = problem.normals;
    let tol = ipm.polish_tol;
    let dual_tol = ipm.polish_dual_tol;
    // A dropped row's `weight` is set to 0.
    for r in &mut *rows {
        r.weight = if r.guess { r.l } else { 0.0 };
    }
    for _ in 0..N_VARS {
        // `key` is `weight` less the rows taken; `in_b` marks the rows of `B`.
        for r in &mut *rows {
            r.key = r.weight;
            r.in_b = false;
        }
        // The rows of `B` (`taken`) and their offsets, an orthogonal basis `v` of their span
        // (squared norms `dd`) and the unit lower triangular `u` with
        // `face[r] = sum_c u[r][c] v[c]` (Gram-Schmidt without square roots). Unused entries
        // stay those of the identity, so the solves below run over every index.
        let mut taken = [0usize; N_VARS];
        let mut face = [[0.0; N_VARS]; N_VARS];
        let mut offsets = [0.0; N_VARS];
        let mut v = [[0.0; N_VARS]; N_VARS];
        let mut dd = [1.0; N_VARS];
        let mut u = [[0.0; N_VARS]; N_VARS];
        for (r, row) in u.iter_mut().enumerate() {
            if let Some(x) = row.get_mut(r) {
                *x = 1.0;
            }
        }
        let mut rank = 0usize;
        while rank < N_VARS {
            let mut pick = None;
            let mut top: Real = 0.0;
            for (i, r) in rows.iter().enumerate() {
                if r.key > top {
                    top = r.key;
                    pick = Some(i);
                }
            }
            let Some(i) = pick else { break };
            let (Some(normal), Some(r)) = (normals.get(i), rows.get_mut(i)) else {
                break;
            };
            r.key = 0.0;
            let mut w = *normal;
            let mut coef = [0.0; N_VARS];
            for ((cc, vc), dc) in coef.iter_mut().zip(&v).zip(&dd).take(rank) {
                *cc = dot(&w, vc) / dc;
                for (wk, vk) in w.iter_mut().zip(vc) {
                    *wk -= *cc * vk;
                }
            }
            let norm = dot(&w, &w);
            if norm <= problem.tol_dep_sq {
                // Dependent on `B`: it may carry a multiplier (see below).
                continue;
            }
            r.in_b = true;
            coef[rank] = 1.0;
            u[rank] = coef;
            v[rank] = w;
            dd[rank] = norm;
            face[rank] = *normal;
            offsets[rank] = r.o;
            taken[rank] = i;
            rank += 1;
        }
        if rank == 0 {
            return None;
        }
        // `h = D^-1 U^-1 (face q - offsets)`, `z = q - sum_r h_r v_r`, `mu = U^-T h`.
        let mut h = [0.0; N_VARS];
        for r in 0..N_VARS {
            let mut acc = dot(&face[r], q) - offsets[r];
            for c in 0..r {
                acc -= u[r][c] * h[c];
            }
            h[r] = acc;
        }
        for r in 0..N_VARS {
            h[r] /= dd[r];
        }
        let mut z = *q;
        for r in 0..N_VARS {
            for k in 0..N_VARS {
                z[k] -= h[r] * v[r][k];
            }
        }
        if !z.iter().all(|x| x.is_finite()) {
            return None;
        }
        // One step of iterative refinement: the rows of `B` miss their offsets at `z` by
        // rounding, amplified where they are nearly parallel.
        let mut dh = [0.0; N_VARS];
        for r in 0..N_VARS {
            let mut acc = dot(&face[r], &z) - offsets[r];
            for c in 0..r {
                acc -= u[r][c] * dh[c];
            }
            dh[r] = acc;
        }
        for r in 0..N_VARS {
            dh[r] /= dd[r];
            h[r] += dh[r];
        }
        for r in 0..N_VARS {
            for k in 0..N_VARS {
                z[k] -= dh[r] * v[r][k];
            }
        }
        let mut mu = h;
        unit_back_substitute(&u, &mut mu);
        let mut extra = [0.0; N_VARS];
        if mu.iter().any(|m| *m < -dual_tol) {
            // `extra` = sum of `l_j a_j` over the rows of `W` neither in `B` nor dropped that
            // are tight at `z`.
            let mut degenerate = false;
            for (normal, r) in normals.iter().zip(rows.iter()) {
                if r.weight > 0.0 && !r.in_b {
                    let violation = dot(normal, &z) - r.o;
                    if abs(violation) <= tol {
                        degenerate = true;
                        for k in 0..N_VARS {
                            extra[k] += r.weight * normal[k];
                        }
                    }
                }
            }
            let mut carried = mu;
            if degenerate {
                // `mu - U^-T D^-1 V extra`: the multipliers of `B` once `extra` is carried.
                let mut e = [0.0; N_VARS];
                for ((er, vr), dr) in e.iter_mut().zip(&v).zip(&dd).take(rank) {
                    *er = dot(vr, &extra) / dr;
                }
                unit_back_substitute(&u, &mut e);
                for r in 0..N_VARS {
                    carried[r] -= e[r];
                }
            }
            if !degenerate || carried.iter().any(|m| *m < -dual_tol) {
                // Drop the row of the most negative multiplier and try again.
                let mut worst = 0;
                let mut lowest = mu[0];
                for (r, m) in mu.iter().enumerate().take(rank).skip(1) {
                    if *m < lowest {
                        lowest = *m;
                        worst = r;
                    }
                }
                if let Some(r) = taken.get(worst).and_then(|i| rows.get_mut(*i)) {
                    r.weight = 0.0;
                }
                continue;
            }
            mu = carried;
        }
        // Every row holds, the rows of `B` are tight, stationarity.
        for (normal, r) in normals.iter().zip(rows.iter()) {
            if dot(normal, &z) - r.o > tol {
                return None;
            }
        }
        let mut station = extra;
        for r in 0..N_VARS {
            if abs(dot(&face[r], &z) - offsets[r]) > tol {
                return None;
            }
            for k in 0..N_VARS {
                station[k] += mu[r] * face[r][k];
            }
        }
        for k in 0..N_VARS {
            if abs(z[k] - q[k] + station[k]) > dual_tol {
                return None;
            }
        }
        return Some(z);
    }
    None
}

/// `x = U^-T x` for the unit lower triangular `u` of `polish`.
#[allow(clippy::needless_range_loop)]
fn unit_back_substitute(u: &[[Real; N_VARS]; N_VARS], x: &mut [Real; N_VARS]) {
    for r in (0..N_VARS).rev() {
        let mut acc = x[r];
        for c in r + 1..N_VARS {
            acc -= u[c][r] * x[c];
        }
        x[r] = acc;
    }
}
