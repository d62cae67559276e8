//! Build script of the firmware: writes the embedded scenario and, for the bare-metal target,
//! puts `memory.x` on the linker's search path and links with cortex-m-rt's `link.x`.
//!
//! The scenario is a fixed sequence of controller inputs, [`STEPS`] records of 11 little-endian
//! `f32`: the base attitude `[w, x, y, z]`, the reference `[w, x, y, z]` and three motor
//! currents in mA (the inputs of `firmware_sim::controller::Controller::step`). It is computed from closed-form trajectories with libm (pure Rust), so its
//! bytes are the same on every host; the library decodes it (`spm_firmware::scenario`).

use std::env;
use std::fs;
use std::path::PathBuf;

/// Number of control steps (25 ms each: 7.5 s).
const STEPS: usize = 300;
/// Control period, seconds.
const TS: f64 = 0.025;

type Quat = [f64; 4];

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut bytes = Vec::with_capacity(STEPS * 44);
    for k in 0..STEPS {
        let (base, reference, currents) = step(k);
        for value in base.iter().chain(&reference).chain(&currents) {
            // Rounding to f32 is the point: the controller's inputs are f32.
            #[allow(clippy::cast_possible_truncation)]
            bytes.extend_from_slice(&(*value as f32).to_le_bytes());
        }
    }
    fs::write(out.join("scenario.bin"), bytes).expect("write scenario.bin");

    let target = env::var("TARGET").unwrap_or_default();
    if target.starts_with("thumb") && target.contains("-none-") {
        fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
        println!("cargo:rustc-link-search={}", out.display());
        println!("cargo:rustc-link-arg-bins=-Tlink.x");
        println!("cargo:rustc-link-arg-examples=-Tlink.x");
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=memory.x");
    #[cfg(feature = "qemu-bench")]
    if let Err(e) = bench::write(&out) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// The inputs of the QEMU benchmark (`examples/bench.rs`, feature `qemu-bench`), for
/// `agile_wrist` in `f32`: the random and the hard query set, the interior-point solver, and
/// DAQP in single precision.
#[cfg(feature = "qemu-bench")]
mod bench {
    use std::path::Path;

    use qpgen::math::rng::SplitMix64;
    use qpgen::math::worst_case::{hard_inputs, HARD_KEEP, HARD_SEARCH_POINTS};
    use qpgen::{Builder, Method, Options, Scalar};

    /// The polytope, relative to this crate.
    const POLYTOPE: &str = "../polytopes/agile_wrist.json";
    /// Points of the random set.
    const RANDOM_POINTS: usize = 500;
    /// Seed of the random set.
    const RANDOM_SEED: u64 = 0x5155_4542_454e_4348;

    /// Writes `bench_random.bin`, `bench_hard.bin` (`f32` triples, little-endian, degrees) and
    /// `agile_wrist_f32_ipm.rs` to `out`, and builds DAQP.
    pub fn write(out: &Path) -> Result<(), String> {
        println!("cargo:rerun-if-changed={POLYTOPE}");
        let options = Options::default().scalar(Scalar::F32);
        let poly =
            qpgen::read_and_validate(Path::new(POLYTOPE), &options).map_err(|e| e.to_string())?;
        let data = qpgen::codegen::method_data(&poly, &options).map_err(|e| e.to_string())?;
        let hard = hard_inputs(&data, HARD_SEARCH_POINTS, HARD_KEEP);
        let hard: Vec<Vec<f64>> = [hard.most_iterations, hard.far, hard.near_degenerate]
            .into_iter()
            .flatten()
            .collect();
        save(&out.join("bench_hard.bin"), &hard)?;
        save(&out.join("bench_random.bin"), &random_set(&data))?;
        Builder::new(POLYTOPE)
            .scalar(Scalar::F32)
            .method(Method::InteriorPoint)
            .module_name("agile_wrist_f32_ipm")
            .worst_case_points(0)
            .out_file(out.join("agile_wrist_f32_ipm.rs"))
            .compile()
            .map_err(|e| e.to_string())?;
        qpgen_daqp_build::configure(qpgen_daqp_build::Options {
            single_precision: true,
        });
        Ok(())
    }

    /// [`RANDOM_POINTS`] points around the safe point along random directions, at a multiple
    /// of the distance `t` from the safe point to the boundary along the direction: 30 % inside
    /// (`0..1 t`), 50 % just outside (`1..1.5 t`), 20 % far (`5..10 t`), shuffled.
    fn random_set(data: &qpgen::math::solver_data::SolverData) -> Vec<Vec<f64>> {
        let mut rng = SplitMix64::new(RANDOM_SEED);
        let mut set: Vec<Vec<f64>> = (0..RANDOM_POINTS)
            .map(|k| {
                let d = rng.direction(data.n);
                let t = data
                    .normals
                    .iter()
                    .zip(&data.offsets)
                    .filter_map(|(a, o)| {
                        let ad: f64 = a.iter().zip(&d).map(|(a, d)| a * d).sum();
                        (ad > 0.0).then(|| o / ad)
                    })
                    .fold(f64::INFINITY, f64::min);
                let (lo, hi) = match k * 10 / RANDOM_POINTS {
                    0..=2 => (0.0, 1.0),
                    3..=7 => (1.0, 1.5),
                    _ => (5.0, 10.0),
                };
                let f = rng.uniform(lo, hi);
                data.center
                    .iter()
                    .zip(&d)
                    .map(|(c, d)| c + f * t * d)
                    .collect()
            })
            .collect();
        rng.shuffle(&mut set);
        set
    }

    /// Writes `points` as little-endian `f32` triples.
    fn save(path: &Path, points: &[Vec<f64>]) -> Result<(), String> {
        // Rounding to f32 is the point: the solvers' inputs are f32.
        #[allow(clippy::cast_possible_truncation)]
        let bytes: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|v| (*v as f32).to_le_bytes())
            .collect();
        std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// The inputs of step `k`: phases of inside points, projected points, unreachable references,
/// bad sensor data and current spikes. The controller composes `q = q_att* q_ref` (the
/// platform orientation in the base frame, `firmware_sim::orientation`): with a level base the
/// platform follows the reference, a tilted base is compensated.
fn step(k: usize) -> (Quat, Quat, [f64; 3]) {
    #[allow(clippy::cast_precision_loss)]
    let t = k as f64 * TS;
    let deg = core::f64::consts::PI / 180.0;
    let wave = |period: f64| libm::sin(2.0 * core::f64::consts::PI * t / period);
    let (base, reference) = match k {
        // Base level, the reference tilts a little about a turning axis: inside P.
        0..=59 => (
            IDENTITY,
            tilt(
                12.0 * deg * wave(1.5),
                2.0 * core::f64::consts::PI * t / 1.5,
            ),
        ),
        // The base rolls up to 60 deg, the reference holds a small pitch: inside P at small
        // rolls, projected at large ones (the paper's Fig. 7).
        60..=139 => (
            axis_angle([1.0, 0.0, 0.0], 60.0 * deg * wave(2.0)),
            axis_angle([0.0, 1.0, 0.0], 8.0 * deg),
        ),
        // A joystick profile up to 45 deg with yaw while the base pitches.
        140..=219 => (
            axis_angle([0.0, 1.0, 0.0], 15.0 * deg * wave(1.0)),
            mul(
                axis_angle([0.0, 0.0, 1.0], 30.0 * deg * wave(1.7)),
                tilt(45.0 * deg * wave(2.0).abs(), 0.8 * t),
            ),
        ),
        // Far references, tilts from 60 to 170 deg: reachable (alpha1 = alpha2 = 90 deg puts
        // every orientation in reach of the IK except the degenerate ones below), far outside P.
        220..=269 => (
            IDENTITY,
            tilt((60.0 + 110.0 * (t - 5.5) / 1.25) * deg, 0.3 + t),
        ),
        // Back towards home.
        _ => (IDENTITY, tilt(20.0 * deg * (7.5 - t) / 0.75, 1.0)),
    };
    let mut base = base;
    let mut reference = reference;
    let mut currents = [40.0 * wave(0.9), 35.0 * wave(1.1) + 5.0, -30.0 * wave(1.3)];
    match k {
        // An IMU sample with a NaN.
        50 => base[0] = f64::NAN,
        // A reference that is not a rotation (all zero).
        120 => reference = [0.0; 4],
        // A base attitude 0.5 % off unit norm: accepted and normalised by the controller.
        130 => base = base.map(|c| 1.005 * c),
        // A base attitude of norm 1.5: not a rotation, rejected.
        135 => base = base.map(|c| 1.5 * c),
        // Degenerate orientations, the only unreachable ones of this geometry: the platform
        // orientation in the base frame, q = q_att* q_ref, is a yaw of -120 deg (= 240 deg)
        // from home, which puts every platform axis v_i on a motor axis u_i; three ways.
        230 => (base, reference) = (IDENTITY, axis_angle([0.0, 0.0, 1.0], 240.0 * deg)),
        240 => {
            // The base yawed by 60 deg, the reference by -60 deg in the world.
            (base, reference) = (
                axis_angle([0.0, 0.0, 1.0], 60.0 * deg),
                axis_angle([0.0, 0.0, 1.0], -60.0 * deg),
            );
        }
        250 => (base, reference) = (IDENTITY, axis_angle([0.0, 0.0, 1.0], -120.0 * deg)),
        // Stall spikes: motor 2, motor 1, motor 3, then all three at once.
        150 => currents[1] = 400.0,
        180 => currents[0] = -350.0,
        260 => currents[2] = 300.0,
        285 => currents = [420.0, 380.0, -400.0],
        // An infinite reference component.
        200 => reference[2] = f64::INFINITY,
        // A NaN current sample.
        210 => currents[0] = f64::NAN,
        _ => {}
    }
    (base, reference, currents)
}

const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Rotation by `angle` about the unit `axis`, scalar first.
fn axis_angle(axis: [f64; 3], angle: f64) -> Quat {
    let (s, c) = (libm::sin(angle / 2.0), libm::cos(angle / 2.0));
    [c, s * axis[0], s * axis[1], s * axis[2]]
}

/// Tilt by `angle` about the horizontal axis at azimuth `azimuth`.
fn tilt(angle: f64, azimuth: f64) -> Quat {
    axis_angle([libm::cos(azimuth), libm::sin(azimuth), 0.0], angle)
}

/// Hamilton product `a b`.
fn mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}
