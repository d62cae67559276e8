//! Every validation value of `spm-kinematics.md`, Sec. 10 (tolerance `1e-6`, angles in degrees,
//! quaternions `[w, x, y, z]` up to sign).
// The spec's tables are copied digit for digit (0.707106781 rather than FRAC_1_SQRT_2).
#![allow(clippy::approx_constant)]

use firmware_sim::collision_model::{self, CollisionParams, CollisionRule};
use firmware_sim::feasibility::{feasibility, Feasibility, FeasibilityOptions, Infeasible};
use firmware_sim::kinematics::{
    fk_from_home, ik, ik_with_mode, Branch, ConditionNorm, Continuation, Jacobian, Spm,
};
use firmware_sim::real::Real;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// The spec's tolerance for every value of its Sec. 10.
const TOL: f64 = 1e-6;

fn spm() -> Spm<f64> {
    Spm::agile_wrist()
}

fn rad3(t: [f64; 3]) -> [f64; 3] {
    t.map(f64::deg)
}

fn deg3(t: [f64; 3]) -> [f64; 3] {
    t.map(f64::to_deg)
}

fn quat(w: f64, x: f64, y: f64, z: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

fn rot(axis: Vector3<f64>, degrees: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(axis * degrees.deg())
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.12}, want {want:.12} (diff {:.3e})",
        (got - want).abs()
    );
}

fn assert_vec(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_close(&format!("{what}[{k}]"), *g, *w, tol);
    }
}

/// Compares angles modulo 360 deg.
fn assert_angles_deg(what: &str, got: [f64; 3], want: [f64; 3]) {
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let d = (g - w).rem_euclid(360.0);
        let d = d.min(360.0 - d);
        assert!(d <= TOL, "{what}[{k}]: got {g:.12}, want {w:.12}");
    }
}

fn assert_quat(what: &str, got: &UnitQuaternion<f64>, want: [f64; 4]) {
    let c = got.quaternion().coords; // [x, y, z, w]
    let got = [c.w, c.x, c.y, c.z];
    let plus = got
        .iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0, f64::max);
    let minus = got
        .iter()
        .zip(want)
        .map(|(g, w)| (g + w).abs())
        .fold(0.0, f64::max);
    assert!(
        plus.min(minus) <= TOL,
        "{what}: got {got:?}, want +-{want:?}"
    );
}

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

// ---------------------------------------------------------------------------------------------
// Geometry

#[test]
fn g1_base_axes() {
    let spm = spm();
    let want = [
        v(0.0, 0.816496581, -0.577350269),
        v(-0.707106781, -0.408248290, -0.577350269),
        v(0.707106781, -0.408248290, -0.577350269),
    ];
    for (k, (leg, w)) in spm.legs.iter().zip(&want).enumerate() {
        assert_vec(&format!("u_{}", k + 1), leg.u.as_slice(), w.as_slice(), TOL);
    }
    // Mutually orthogonal, left-handed triad: u_1 x u_2 = -u_3.
    let [l1, l2, l3] = &spm.legs;
    assert_vec(
        "u1 x u2",
        l1.u.cross(&l2.u).as_slice(),
        (-l3.u).as_slice(),
        1e-15,
    );
    assert_close("u1.u3", l1.u.dot(&l3.u), 0.0, 1e-15);
}

#[test]
fn g2_platform_axes_at_home() {
    let spm = spm();
    let want = [
        v(0.707106781, 0.408248290, 0.577350269),
        v(-0.707106781, 0.408248290, 0.577350269),
        v(0.0, -0.816496581, 0.577350269),
    ];
    let [l1, l2, l3] = &spm.legs;
    let minus_next = [-l2.u, -l3.u, -l1.u];
    for (k, leg) in spm.legs.iter().enumerate() {
        assert_vec(
            &format!("v_home,{}", k + 1),
            leg.v_home.as_slice(),
            want[k].as_slice(),
            TOL,
        );
        assert_vec(
            "v_home = -u_next",
            leg.v_home.as_slice(),
            minus_next[k].as_slice(),
            1e-15,
        );
    }
}

#[test]
fn g3_elbows_at_home_sit_on_the_neighbouring_motor_axes() {
    let spm = spm();
    let [l1, l2, l3] = &spm.legs;
    let w = spm.elbow_axes(&rad3([135.0; 3]));
    let want = [l3.u, l1.u, l2.u];
    for (k, (w, want)) in w.iter().zip(&want).enumerate() {
        assert_vec(
            &format!("w_{}(135)", k + 1),
            w.as_slice(),
            want.as_slice(),
            1e-15,
        );
    }
}

#[test]
fn g4_a1_b1() {
    let [l1, ..] = spm().legs;
    assert_vec(
        "a_1",
        l1.a.as_slice(),
        &[0.0, 0.577350269, 0.816496581],
        TOL,
    );
    assert_vec("b_1", l1.b.as_slice(), &[1.0, 0.0, 0.0], TOL);
    assert_vec("theta_home", &deg3(spm().theta_home()), &[135.0; 3], 1e-12);
}

// ---------------------------------------------------------------------------------------------
// IK (working mode ---)

struct IkRow {
    id: &'static str,
    q: UnitQuaternion<f64>,
    q_expected: [f64; 4],
    theta: [f64; 3],
    zeta_f: f64,
    zeta_2: f64,
    b: [f64; 3],
}

fn ik_rows() -> Vec<IkRow> {
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    vec![
        IkRow {
            id: "I1",
            q: UnitQuaternion::identity(),
            q_expected: [1.0, 0.0, 0.0, 0.0],
            theta: [135.0; 3],
            zeta_f: 1.0,
            zeta_2: 1.0,
            b: [-1.0; 3],
        },
        IkRow {
            id: "I2",
            q: rot(x, 20.0),
            q_expected: [0.984807753, 0.173648178, 0.0, 0.0],
            theta: [136.780821106, 120.998057834, 149.432755043],
            zeta_f: 0.959989855,
            zeta_2: 0.703434996,
            b: [-0.970315, -0.999545, -0.970315],
        },
        IkRow {
            id: "I3",
            q: rot(y, 30.0),
            q_expected: [0.965925826, 0.0, 0.258819045, 0.0],
            theta: [158.481102786, 124.823383055, 125.523538639],
            zeta_f: 0.909856841,
            zeta_2: 0.592461962,
            b: [-0.968559, -0.902554, -0.968559],
        },
        IkRow {
            id: "I4",
            q: rot(z, 40.0),
            q_expected: [0.939692621, 0.0, 0.0, 0.342020143],
            theta: [106.983053346; 3],
            zeta_f: 0.869993454,
            zeta_2: 0.565645834,
            b: [-0.956073; 3],
        },
        IkRow {
            id: "I5",
            q: rot(z, 40.0) * rot(y, 30.0) * rot(x, 20.0),
            q_expected: [0.909255340, 0.070439338, 0.296882905, 0.283114053],
            theta: [134.116299245, 98.211865450, 105.664096703],
            zeta_f: 0.769307244,
            zeta_2: 0.401291888,
            b: [-0.877330, -0.953729, -0.763919],
        },
        IkRow {
            id: "I6",
            // q = q_base (x) q_ref with q_base = q_att* (the IMU's body-to-world attitude, inverted).
            q: rot(x, 15.0).inverse() * rot(z, 10.0),
            q_expected: [0.987672114, -0.130029501, 0.011376107, 0.086410113],
            theta: [130.847942913, 138.569880431, 118.299669934],
            zeta_f: 0.966562105,
            zeta_2: 0.726640287,
            b: [-0.956302, -0.995836, -0.996313],
        },
        IkRow {
            id: "I7",
            q: rot(x, 60.0),
            q_expected: [0.866025404, 0.5, 0.0, 0.0],
            theta: [153.434948823, 95.768479516, 185.768479516],
            zeta_f: 0.724359273,
            zeta_2: 0.360760118,
            b: [-0.790569, -0.968246, -0.790569],
        },
        IkRow {
            id: "I8",
            q: rot(z, -60.0),
            q_expected: [0.866025404, 0.0, 0.0, -0.5],
            theta: [135.0 + 0.5f64.atan().to_deg(); 3],
            zeta_f: 0.683130051,
            zeta_2: 1.0 / 7f64.sqrt(),
            b: [-0.745356; 3],
        },
    ]
}

#[test]
fn i1_to_i8_ik_conditioning_and_b() {
    let spm = spm();
    for row in ik_rows() {
        assert_quat(&format!("{} q", row.id), &row.q, row.q_expected);
        // The tabulated quaternion (9 digits) gives the same angles.
        let [w, x, y, z] = row.q_expected;
        let from_table = ik(&spm, &quat(w, x, y, z)).unwrap();
        assert_vec(
            &format!("{} theta(q table)", row.id),
            &deg3(from_table),
            &row.theta,
            TOL,
        );
        let theta = ik(&spm, &row.q).unwrap_or_else(|e| panic!("{}: {e}", row.id));
        // Exact wrap: theta in [-45, 315) deg (I7's 185.77 deg checks it), compared exactly.
        assert_vec(&format!("{} theta", row.id), &deg3(theta), &row.theta, TOL);
        for t in deg3(theta) {
            assert!(
                (-45.0..315.0).contains(&t),
                "{}: {t} outside the wrap",
                row.id
            );
        }
        let jac = Jacobian::new(&spm, &theta, &row.q);
        assert_close(
            &format!("{} zeta_F", row.id),
            jac.conditioning(ConditionNorm::Frobenius),
            row.zeta_f,
            TOL,
        );
        assert_close(
            &format!("{} zeta_2", row.id),
            jac.conditioning(ConditionNorm::Spectral),
            row.zeta_2,
            TOL,
        );
        assert_vec(&format!("{} B", row.id), jac.b.as_slice(), &row.b, TOL);
        // The working mode: sign(B_ii) = sigma = -1.
        assert!(
            jac.b.iter().all(|b| *b < 0.0),
            "{}: B = {:?}",
            row.id,
            jac.b
        );
    }
}

#[test]
fn i9_opposite_working_mode_at_home() {
    let spm = spm();
    let q = UnitQuaternion::identity();
    let theta = ik_with_mode(&spm, &q, [Branch::Plus; 3]).unwrap();
    assert_angles_deg("I9 theta", deg3(theta), [-45.0; 3]);
    assert_vec("I9 theta (wrapped)", &deg3(theta), &[-45.0; 3], TOL);
    let jac = Jacobian::new(&spm, &theta, &q);
    assert_close(
        "I9 zeta_F",
        jac.conditioning(ConditionNorm::Frobenius),
        1.0,
        TOL,
    );
    assert_close(
        "I9 zeta_2",
        jac.conditioning(ConditionNorm::Spectral),
        1.0,
        TOL,
    );
    assert_vec("I9 B", jac.b.as_slice(), &[1.0; 3], TOL);
}

// ---------------------------------------------------------------------------------------------
// FK by continuation, conditioning, collision quantities, feasibility

struct FkRow {
    id: &'static str,
    theta: [f64; 3],
    q: [f64; 4],
    zeta_f: f64,
    zeta_2: f64,
    d_ed: f64,
    phi: [f64; 3],
    verdict: Option<CollisionRule>,
}

fn fk_rows() -> Vec<FkRow> {
    vec![
        FkRow {
            id: "F1",
            theta: [135.0, 135.0, 135.0],
            q: [1.0, 0.0, 0.0, 0.0],
            zeta_f: 1.0,
            zeta_2: 1.0,
            d_ed: 90.0,
            phi: [90.0, 90.0, 90.0],
            verdict: None,
        },
        FkRow {
            id: "F2",
            theta: [110.0, 150.0, 130.0],
            q: [0.961434657, -0.150746878, -0.209706157, 0.094562710],
            zeta_f: 0.897990200,
            zeta_2: 0.567517640,
            d_ed: 64.328889,
            phi: [78.025483, 62.933569, 107.382000],
            verdict: None,
        },
        FkRow {
            id: "F3",
            theta: [150.0, 120.0, 100.0],
            q: [0.914004259, -0.090618479, 0.346695622, 0.190227894],
            zeta_f: 0.777805851,
            zeta_2: 0.420116037,
            d_ed: 55.369508,
            phi: [50.094206, 115.776147, 63.149406],
            verdict: None,
        },
        FkRow {
            id: "F4",
            theta: [157.76, 170.0, 162.24],
            q: [0.841921164, -0.036282305, -0.028839199, -0.537606407],
            zeta_f: 0.628553905,
            zeta_2: 0.317542363,
            d_ed: 58.067891,
            phi: [134.331083, 133.570943, 139.092424],
            verdict: None,
        },
        FkRow {
            id: "F5",
            theta: [90.0, 135.0, 135.0],
            q: [0.923879533, 0.0, -0.312459714, 0.220942383],
            zeta_f: 0.75,
            zeta_2: (3.0 - 5f64.sqrt()) / 2.0,
            d_ed: 45.0,
            phi: [90.0, 45.0, 90.0],
            verdict: None,
        },
        FkRow {
            id: "F6",
            theta: [110.0, 110.0, 150.0],
            q: [0.917937782, 0.302866278, -0.183298352, 0.179064122],
            zeta_f: 0.797537076,
            zeta_2: 0.456372666,
            d_ed: 59.813800,
            phi: [117.618702, 56.312900, 57.349034],
            verdict: None,
        },
        FkRow {
            id: "F7",
            theta: [166.0, 166.0, 166.0],
            q: [0.802370224, 0.0, 0.0, -0.596826628],
            zeta_f: 0.549631702,
            zeta_2: 0.284961901,
            d_ed: 63.802047,
            phi: [142.225367; 3],
            verdict: Some(CollisionRule::HingeStop),
        },
        FkRow {
            id: "F8",
            theta: [135.0, 135.0, 80.0],
            q: [0.887010833, -0.326505576, 0.188508082, 0.266590686],
            zeta_f: 0.595284545,
            zeta_2: 0.264922847,
            d_ed: 35.0,
            phi: [35.0, 90.0, 90.0],
            verdict: None,
        },
        FkRow {
            id: "F9",
            theta: [70.0, 150.0, 150.0],
            q: [0.836068718, 0.144672977, -0.480989283, 0.220699203],
            zeta_f: 0.464281530,
            zeta_2: 0.189685268,
            d_ed: 23.430801,
            phi: [108.725857, 28.214819, 76.472097],
            verdict: Some(CollisionRule::ElbowDistal),
        },
    ]
}

#[test]
fn f1_to_f9_fk_conditioning_collisions_feasibility() {
    let spm = spm();
    let options = FeasibilityOptions::default();
    let params = CollisionParams::agile_wrist();
    for row in fk_rows() {
        let theta = rad3(row.theta);
        let fk = fk_from_home(&spm, &theta, &Continuation::DEFAULT)
            .unwrap_or_else(|e| panic!("{}: {e}", row.id));
        assert!(fk.residual < 1e-13, "{}: residual {}", row.id, fk.residual);
        let q = fk.orientation;
        assert_quat(&format!("{} q", row.id), &q, row.q);
        let jac = Jacobian::new(&spm, &theta, &q);
        let zf = jac.conditioning(ConditionNorm::Frobenius);
        assert_close(&format!("{} zeta_F", row.id), zf, row.zeta_f, TOL);
        let z2 = jac.conditioning(ConditionNorm::Spectral);
        assert_close(&format!("{} zeta_2", row.id), z2, row.zeta_2, TOL);
        let check = collision_model::check_pose(&spm, &theta, &q, &params);
        assert_close(
            &format!("{} d_ED", row.id),
            check.d_ed.to_deg(),
            row.d_ed,
            TOL,
        );
        assert_vec(&format!("{} phi", row.id), &deg3(check.phi), &row.phi, TOL);
        // On this geometry the closest approach is always at an elbow: d_DD = d_ED.
        assert_close(&format!("{} d_DD", row.id), check.d_dd, check.d_ed, 1e-9);
        let want = match row.verdict {
            None => Feasibility::Feasible,
            Some(rule) => Feasibility::Infeasible(Infeasible::Collision(rule)),
        };
        assert_eq!(feasibility(&spm, &theta, &options), want, "{}", row.id);
        // IK(q) = theta.
        let back = ik(&spm, &q).unwrap_or_else(|e| panic!("{}: {e}", row.id));
        assert_vec(&format!("{} IK(FK)", row.id), &deg3(back), &row.theta, 1e-9);
    }
}

#[test]
fn cyclic_symmetry_example() {
    let spm = spm();
    let params = CollisionParams::agile_wrist();
    for t in [
        [100.0, 150.0, 125.0],
        [125.0, 100.0, 150.0],
        [150.0, 125.0, 100.0],
    ] {
        let theta = rad3(t);
        let q = fk_from_home(&spm, &theta, &Continuation::DEFAULT)
            .unwrap()
            .orientation;
        let jac = Jacobian::new(&spm, &theta, &q);
        let what = format!("{t:?}");
        let zf = jac.conditioning(ConditionNorm::Frobenius);
        assert_close(&format!("{what} zeta_F"), zf, 0.802793714, TOL);
        let check = collision_model::check_pose(&spm, &theta, &q, &params);
        assert_close(
            &format!("{what} d_ED"),
            check.d_ed.to_deg(),
            54.647597228,
            TOL,
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Jacobians

fn mat(rows: [[f64; 3]; 3]) -> Matrix3<f64> {
    let [r1, r2, r3] = rows;
    Matrix3::new(
        r1[0], r1[1], r1[2], r2[0], r2[1], r2[2], r3[0], r3[1], r3[2],
    )
}

#[test]
fn j1_to_j3_jacobians() {
    let spm = spm();
    let rows = [
        (
            "J1",
            [135.0, 135.0, 135.0],
            mat([
                [0.0, -0.707106781, 0.707106781],
                [0.816496581, -0.408248290, -0.408248290],
                [-0.577350269, -0.577350269, -0.577350269],
            ]),
            [-1.0, -1.0, -1.0],
            1.0,
        ),
        (
            "J2",
            [110.0, 150.0, 130.0],
            mat([
                [0.229745932, -0.722805148, 1.043272542],
                [0.681928783, -0.544798401, -0.200473152],
                [-0.727409391, -0.445501080, -0.292261437],
            ]),
            [-0.978239976, -0.890479553, -0.954334225],
            0.862561598,
        ),
        (
            "J3",
            [90.0, 135.0, 135.0],
            mat([
                [0.0, -0.707106781, 1.414213562],
                [0.816496581, -0.408248290, 0.0],
                [-0.577350269, -0.577350269, 0.0],
            ]),
            [-1.0, -0.707106781, -1.0],
            0.707106781,
        ),
    ];
    for (id, t, j_want, b_want, det_want) in rows {
        let theta = rad3(t);
        let q = fk_from_home(&spm, &theta, &Continuation::DEFAULT)
            .unwrap()
            .orientation;
        let jac = Jacobian::new(&spm, &theta, &q);
        let j = jac.matrix().expect("regular");
        for r in 0..3 {
            for c in 0..3 {
                assert_close(&format!("{id} J[{r}][{c}]"), j[(r, c)], j_want[(r, c)], TOL);
            }
        }
        assert_vec(&format!("{id} B"), jac.b.as_slice(), &b_want, TOL);
        assert_close(&format!("{id} det A"), jac.det_a(), det_want, TOL);
        // J^-1 = B^-1 A really is the inverse.
        let eye = j * jac.inverse().expect("regular");
        assert!((eye - Matrix3::identity()).abs().max() < 1e-12, "{id}");
    }
    // At home J = [u_1 u_2 u_3] (columns).
    let j = Jacobian::new(&spm, &rad3([135.0; 3]), &UnitQuaternion::identity())
        .matrix()
        .unwrap();
    for (k, leg) in spm.legs.iter().enumerate() {
        assert_vec("J1 column", j.column(k).as_slice(), leg.u.as_slice(), 1e-15);
    }
}
