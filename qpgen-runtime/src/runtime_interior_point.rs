// The interior-point method's part of `project_with` (see `runtime_rows.rs`): the Newton
// steps and the crossover on the call's offsets. Its tables (`Ipm::products`, the start
// factors of `I + N^T N`, `1 / m`) depend on the rows' normals only, not on their offsets, so
// they are computed once for every row; nothing is kept between calls.
//
// Part of the algorithm source that qpgen embeds in generated interior-point modules with
// runtime rows; it uses `interior_point.rs` and `runtime_rows.rs`.

/// The interior-point method as `solve_with` runs it.
struct IpmRows<'s, 'a> {
    /// The method's tables and constants for every row.
    ipm: &'s Ipm<'a>,
    /// One entry per row.
    rows: &'s mut [RowState],
}

impl SolveRows for IpmRows<'_, '_> {
    fn solve_rows(
        &mut self,
        problem: &Problem<'_>,
        z0: &[Real; N_VARS],
        mag_first: (Real, Violation),
        _first_try: bool,
    ) -> (Status, u32, [Real; N_VARS], Option<Real>) {
        solve_outside(problem, self.ipm, self.rows, z0, mag_first)
    }

    fn keep(&mut self) {}

    fn forget(&mut self) {}
}

/// Projects `y` onto the rows of `base` with the runtime offsets of `parameters` (written into
/// `offsets`, which holds the fixed offsets first) with the interior-point method `ipm`, whose
/// tables cover every row; `rows` holds one `RowState` per row. See `Status::Infeasible` for
/// when the runtime rows cannot hold.
fn solve_with_ipm(
    base: &Problem<'_>,
    ipm: &Ipm<'_>,
    rows: &mut [RowState],
    runtime: &Runtime<'_>,
    y: &[Real; N_VARS],
    parameters: Parameters<'_>,
    offsets: &mut [Real],
) -> Solution {
    let mut method = IpmRows { ipm, rows };
    solve_with(&mut method, base, runtime, y, parameters, offsets)
}
