//! The explicit solvers answer inputs within `UNCHECKED_NORM` of their safe point without a
//! row scan (`qpgen-runtime/src/explicit.rs`, `Tree::unchecked_norm`): the `f32` firmware
//! solver, and the `f64` ones whose tree was built with the tight tolerances. Their outputs
//! must still satisfy every row within `FEAS_TOL` in the solver's own arithmetic. This test
//! samples each committed explicit solver densely around and beyond that norm, near the facets
//! and the vertices, where rounding is largest relative to the tolerance.

/// Inputs sampled per solver (deterministic generator).
const SAMPLES: usize = 400_000;

/// A xorshift generator: the same points on every run.
struct Rng(u64);

impl Rng {
    /// In `[0, 1)`, 24 random bits.
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        #[allow(clippy::cast_precision_loss)]
        let v = (self.0 >> 40) as f64 / (1u64 << 24) as f64;
        v
    }
}

/// One test per committed explicit module `$s` of scalar `$real`.
macro_rules! unchecked_answers_are_feasible {
    ($name:ident, $s:path, $real:ty) => {
        #[test]
        #[allow(clippy::cast_possible_truncation)]
        fn $name() {
            use $s as s;
            /// The largest row violation of `x` as the solver computes it: centred on
            /// `SAFE_POINT`, `-offset + a . z` in the solver's scalar.
            fn violation(x: &[$real; 3]) -> $real {
                let z = [
                    x[0] - s::SAFE_POINT[0],
                    x[1] - s::SAFE_POINT[1],
                    x[2] - s::SAFE_POINT[2],
                ];
                s::A.iter()
                    .zip(s::OFFSETS)
                    .map(|(a, o)| -o + a[0] * z[0] + a[1] * z[1] + a[2] * z[2])
                    .fold(<$real>::NEG_INFINITY, <$real>::max)
            }
            const { assert!(s::UNCHECKED_NORM > 0.0, "the solver trusts some inputs") };
            let mut rng = Rng(0x5eed_1234_abcd_0001);
            let mut next = || rng.next() as $real;
            let (mut unchecked, mut inside) = (0usize, 0usize);
            let mut worst = <$real>::NEG_INFINITY;
            for k in 0..SAMPLES {
                // Directions from the safe point; radii (max norm) up to 1.5 UNCHECKED_NORM,
                // half of them on the tree's own boundaries: points of the facets moved by at
                // most 1e-3.
                let d = [next() - 0.5, next() - 0.5, next() - 0.5];
                let dmax = d.iter().fold(0.0, |a: $real, v| a.max(v.abs())).max(1e-6);
                let r = if k % 2 == 0 {
                    1.5 * s::UNCHECKED_NORM * next()
                } else {
                    // The distance to the boundary along d (the nearest facet), jittered.
                    let t = s::A
                        .iter()
                        .zip(s::OFFSETS)
                        .filter_map(|(a, o)| {
                            let ad = (a[0] * d[0] + a[1] * d[1] + a[2] * d[2]) / dmax;
                            (ad > 0.0).then(|| o / ad)
                        })
                        .fold(<$real>::INFINITY, <$real>::min);
                    t * (1.0 + 1e-3 * (next() - 0.5))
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
                        sol.x.map(<$real>::to_bits),
                        y.map(<$real>::to_bits),
                        "Inside, bit for bit"
                    );
                    inside += 1;
                }
                unchecked += usize::from(r <= s::UNCHECKED_NORM);
            }
            println!(
                "{}: {SAMPLES} inputs, {unchecked} within UNCHECKED_NORM = {}, {inside} Inside; largest violation {worst:e} (FEAS_TOL {:e})",
                stringify!($s),
                s::UNCHECKED_NORM,
                s::FEAS_TOL
            );
            assert!(unchecked > SAMPLES / 4 && inside > SAMPLES / 10);
        }
    };
}

unchecked_answers_are_feasible!(
    f32_firmware_solver,
    generated::agile_wrist_f32_explicit,
    f32
);
unchecked_answers_are_feasible!(f64_hull28, generated::hull28_explicit, f64);
