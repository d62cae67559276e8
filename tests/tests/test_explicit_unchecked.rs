//! The explicit `f32` solver answers inputs within `UNCHECKED_NORM` of its safe point without a
//! row scan (`qpgen-runtime/src/explicit.rs`, `Tree::unchecked_norm`): its outputs must still
//! satisfy every row within `FEAS_TOL` in the solver's own arithmetic. This test samples the
//! committed firmware solver densely around and beyond that norm, near the facets and the
//! vertices, where rounding is largest relative to the tolerance.

use generated::agile_wrist_f32_explicit as s;

/// Inputs sampled (deterministic generator).
const SAMPLES: usize = 400_000;

/// A xorshift generator: the same points on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        // 24 random bits in [0, 1).
        #[allow(clippy::cast_precision_loss)]
        let v = (self.0 >> 40) as f32 / (1u64 << 24) as f32;
        v
    }
}

/// The largest row violation of `x` as the solver computes it: centred on `SAFE_POINT`,
/// `-offset + a . z` in `f32`.
fn violation(x: &[f32; 3]) -> f32 {
    let z = [
        x[0] - s::SAFE_POINT[0],
        x[1] - s::SAFE_POINT[1],
        x[2] - s::SAFE_POINT[2],
    ];
    s::A.iter()
        .zip(s::OFFSETS)
        .map(|(a, o)| -o + a[0] * z[0] + a[1] * z[1] + a[2] * z[2])
        .fold(f32::NEG_INFINITY, f32::max)
}

#[test]
fn unchecked_answers_are_feasible() {
    const { assert!(s::UNCHECKED_NORM > 0.0, "the f32 solver trusts some inputs") };
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let (mut unchecked, mut inside) = (0usize, 0usize);
    let mut worst = f32::NEG_INFINITY;
    for k in 0..SAMPLES {
        // Directions from the safe point; radii (max norm) up to 1.5 UNCHECKED_NORM, half of
        // them on the tree's own boundaries: points of the facets moved by at most 1e-3.
        let d = [rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5];
        let dmax = d.iter().fold(0.0_f32, |a, v| a.max(v.abs())).max(1e-6);
        let r = if k % 2 == 0 {
            1.5 * s::UNCHECKED_NORM * rng.next()
        } else {
            // The distance to the boundary along d (the nearest facet), jittered.
            let t = s::A
                .iter()
                .zip(s::OFFSETS)
                .filter_map(|(a, o)| {
                    let ad = (a[0] * d[0] + a[1] * d[1] + a[2] * d[2]) / dmax;
                    (ad > 0.0).then(|| o / ad)
                })
                .fold(f32::INFINITY, f32::min);
            t * (1.0 + 1e-3 * (rng.next() - 0.5))
        };
        let y = [
            s::SAFE_POINT[0] + r * d[0] / dmax,
            s::SAFE_POINT[1] + r * d[1] / dmax,
            s::SAFE_POINT[2] + r * d[2] / dmax,
        ];
        let sol = s::project(&y);
        assert!(
            matches!(sol.status, s::Status::Inside | s::Status::Solved),
            "{y:?}: {:?}",
            sol.status
        );
        let v = violation(&sol.x);
        assert!(v <= s::FEAS_TOL, "{y:?} -> {:?}: violation {v:e}", sol.x);
        worst = worst.max(v);
        if sol.status == s::Status::Inside {
            assert_eq!(
                sol.x.map(f32::to_bits),
                y.map(f32::to_bits),
                "Inside, bit for bit"
            );
            inside += 1;
        }
        unchecked += usize::from(r <= s::UNCHECKED_NORM);
    }
    println!(
        "{SAMPLES} inputs, {unchecked} within UNCHECKED_NORM = {}, {inside} Inside; largest violation {worst:e} (FEAS_TOL {:e})",
        s::UNCHECKED_NORM,
        s::FEAS_TOL
    );
    assert!(unchecked > SAMPLES / 4 && inside > SAMPLES / 10);
}

#[test]
fn only_the_f32_solver_skips_the_scans() {
    // In f64 the feasibility tolerance (1e-11 of the scale) is below the point location's
    // accuracy, so every input is checked.
    const { assert!(generated::hull28_explicit::UNCHECKED_NORM < 0.0) };
}
