//! The explicit solvers check only the rows of their leaf's list (`Leaf::checks` in
//! `qpgen-runtime/src/explicit.rs`): their outputs must still satisfy every row within
//! `FEAS_TOL`, as the solver computes a violation, on every kind of input. This test samples
//! every committed explicit module: random points of radii from inside to beyond
//! `INPUT_LIMIT`, points of each facet's plane and near each vertex, moved by tiny steps,
//! far points along the vertices' normal cones, and the `HARD_INPUTS` where there are some.
//! (`qpgen`'s `math::explicit::lists` test checks the lists themselves, row by row, in the
//! solvers' arithmetic.)

/// Inputs per module (deterministic generator).
const SAMPLES: usize = 300_000;

/// A xorshift generator in `[-1, 1)`: the same points on every run.
struct Rng(u64);

impl Rng {
    #[allow(clippy::cast_precision_loss)]
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

macro_rules! check_module {
    ($name:ident, $module:path) => {
        #[test]
        #[allow(clippy::cast_possible_truncation, clippy::float_cmp)]
        fn $name() {
            use $module as s;
            type R = s::Real;
            // The largest row violation of `x` as the solver computes it: centred on
            // `SAFE_POINT`, `-offset + a . z`.
            let violation = |x: &[R; 3]| -> R {
                let z = [
                    x[0] - s::SAFE_POINT[0],
                    x[1] - s::SAFE_POINT[1],
                    x[2] - s::SAFE_POINT[2],
                ];
                s::A.iter()
                    .zip(s::OFFSETS)
                    .map(|(a, o)| -o + a[0] * z[0] + a[1] * z[1] + a[2] * z[2])
                    .fold(R::NEG_INFINITY, R::max)
            };
            let scale = f64::from(s::SCALE);
            let limit = f64::from(s::INPUT_LIMIT);
            let a: Vec<[f64; 3]> = s::A.iter().map(|r| r.map(f64::from)).collect();
            let b: Vec<f64> = s::OFFSETS.iter().map(|&v| f64::from(v)).collect();
            // The vertices: every three rows whose solution is feasible.
            let mut vertices: Vec<[f64; 3]> = Vec::new();
            for i in 0..a.len() {
                for j in i + 1..a.len() {
                    for k in j + 1..a.len() {
                        if let Some(v) = solve3([a[i], a[j], a[k]], [b[i], b[j], b[k]]) {
                            let inside = a.iter().zip(&b).all(|(r, o)| dot(r, &v) <= o + 1e-9 * scale);
                            if inside {
                                vertices.push(v);
                            }
                        }
                    }
                }
            }
            assert!(vertices.len() > 3);
            let mut rng = Rng(0x5eed_1234_abcd_0002);
            let radii = [0.3, 0.9, 1.0, 1.1, 2.0, 5.0, 30.0, 1e3, 1e5, 1e8];
            let mut inputs: Vec<[f64; 3]> = Vec::with_capacity(SAMPLES + 64);
            inputs.extend(
                HARD.iter()
                    .map(|h: &[R; 3]| [0, 1, 2].map(|k| f64::from(h[k] - s::SAFE_POINT[k]))),
            );
            for i in 0..SAMPLES {
                let d = [rng.next(), rng.next(), rng.next()];
                let r = (scale * radii[i % radii.len()]).min(2.0 * limit);
                let z = d.map(|v| v * r);
                let z = match i % 5 {
                    0 | 1 => z,
                    2 => {
                        // Onto a facet's plane, then a tiny step (either side).
                        let j = (i / 5) % a.len();
                        let t = dot(&a[j], &z) - b[j] + 1e-6 * scale * rng.next();
                        [0, 1, 2].map(|k| z[k] - t * a[j][k])
                    }
                    3 => {
                        // Near a vertex.
                        let v = vertices[(i / 5) % vertices.len()];
                        let step = scale * [1e-7, 1e-5, 1e-3, 0.1][(i / 7) % 4];
                        [0, 1, 2].map(|k| v[k] + step * d[k])
                    }
                    _ => {
                        // Far along the normal cone of a vertex (a mix of its rows).
                        let v = vertices[(i / 5) % vertices.len()];
                        let tight: Vec<&[f64; 3]> = a
                            .iter()
                            .zip(&b)
                            .filter(|(r, o)| (dot(r, &v) - *o).abs() <= 1e-9 * scale)
                            .map(|(r, _)| r)
                            .collect();
                        let mut n = [0.0; 3];
                        for r in &tight {
                            let w = rng.next().abs();
                            for k in 0..3 {
                                n[k] += w * r[k];
                            }
                        }
                        let far = scale * [1.0, 1e2, 1e4, 1e6, 1e9][(i / 5) % 5];
                        [0, 1, 2].map(|k| v[k] + far * n[k])
                    }
                };
                inputs.push(z);
            }
            let (mut inside, mut far, mut worst) = (0usize, 0usize, R::NEG_INFINITY);
            for z in &inputs {
                let y: [R; 3] = [0, 1, 2].map(|k| s::SAFE_POINT[k] + z[k] as R);
                let sol = s::project(&y);
                assert!(
                    matches!(sol.status, s::Status::Inside | s::Status::Solved),
                    "{y:?}: {:?}",
                    sol.status
                );
                let v = violation(&sol.x);
                assert!(v <= s::FEAS_TOL, "{y:?} -> {:?}: violation {v:e} (FEAS_TOL {:e})", sol.x, s::FEAS_TOL);
                worst = worst.max(v);
                if sol.status == s::Status::Inside {
                    assert_eq!(sol.x.map(R::to_bits), y.map(R::to_bits), "Inside, bit for bit");
                    inside += 1;
                }
                far += usize::from(z.iter().any(|v| v.abs() > f64::from(s::NEAR_NORM)));
            }
            let nan = s::project(&[R::NAN, 0.0, 0.0]);
            assert_eq!((nan.x, nan.status), (s::SAFE_POINT, s::Status::InvalidInput));
            println!(
                "{}: {} inputs ({inside} Inside, {far} beyond NEAR_NORM = {}), largest violation {worst:e} (FEAS_TOL {:e})",
                stringify!($module),
                inputs.len(),
                s::NEAR_NORM,
                s::FEAS_TOL
            );
            assert!(inside > SAMPLES / 20 && far > SAMPLES / 10);
        }
    };
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The solution of three equations, if well conditioned (Cramer's rule).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-9 {
        return None;
    }
    Some([0, 1, 2].map(|c| {
        let mut mc = m;
        for (row, v) in mc.iter_mut().zip(r) {
            row[c] = v;
        }
        det(mc) / d
    }))
}

mod f32_agile_wrist {
    use super::*;
    const HARD: &[[f32; 3]] = &generated::agile_wrist_f32_explicit::HARD_INPUTS;
    check_module!(every_row_holds, generated::agile_wrist_f32_explicit);
}

mod f64_hull28 {
    use super::*;
    const HARD: &[[f64; 3]] = &[];
    check_module!(every_row_holds, generated::hull28_explicit);
}
