//! Properties of the kinematics beyond the spec's table: round trips, the Jacobian against finite
//! differences of the FK, error cases, the `f32` build, the geometry helpers.

use firmware_sim::collision_model::{angle, arc_to_arc, point_to_arc};
use firmware_sim::feasibility::{feasibility, Feasibility, FeasibilityOptions, Infeasible};
use firmware_sim::kinematics::jacobian::{singular_values, symmetric_eigenvalues};
use firmware_sim::kinematics::{
    fk, fk_from_home, ik, ConditionNorm, Continuation, FkError, IkError, Jacobian, Spm, SpmParams,
};
use firmware_sim::real::Real;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// A small deterministic generator (64-bit LCG), uniform in `[0, 1)`.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

fn same_rotation(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

#[test]
fn ik_then_fk_returns_the_orientation() {
    let spm = Spm::<f64>::agile_wrist();
    let mut rng = Lcg(1);
    let mut checked = 0;
    for _ in 0..300 {
        let q = UnitQuaternion::from_scaled_axis(rng.unit_vector() * rng.range(0.0, 40f64.deg()));
        let theta = ik(&spm, &q).expect("every orientation is reachable for the Agile Wrist");
        let jac = Jacobian::new(&spm, &theta, &q);
        if jac.conditioning(ConditionNorm::Frobenius) < 0.3 {
            continue;
        }
        // Warm start from the identity and from a nearby orientation.
        let near = UnitQuaternion::from_scaled_axis(rng.unit_vector() * 0.05) * q;
        for start in [UnitQuaternion::identity(), near] {
            let sol = fk(&spm, &theta, &start).expect("fk");
            assert!(sol.residual < 1e-13 && sol.iterations <= 10, "{sol:?}");
            assert!(same_rotation(&sol.orientation, &q) < 1e-12, "{q:?}");
        }
        let home = fk_from_home(&spm, &theta, &Continuation::DEFAULT).expect("continuation");
        assert!(same_rotation(&home.orientation, &q) < 1e-12, "{q:?}");
        checked += 1;
    }
    assert!(checked > 250, "{checked}");
}

#[test]
fn fk_then_ik_returns_the_joint_angles() {
    let spm = Spm::<f64>::agile_wrist();
    let options = FeasibilityOptions::default();
    let mut rng = Lcg(2);
    let mut feasible = 0;
    for _ in 0..300 {
        let theta = [(); 3].map(|()| rng.range(60.0, 170.0).deg());
        if feasibility(&spm, &theta, &options) != Feasibility::Feasible {
            continue;
        }
        feasible += 1;
        let q = fk_from_home(&spm, &theta, &Continuation::DEFAULT)
            .expect("feasible points have an FK")
            .orientation;
        let back = ik(&spm, &q).expect("ik");
        for (b, t) in back.iter().zip(&theta) {
            assert!((b - t).abs() < 1e-10, "{back:?} vs {theta:?}");
        }
    }
    assert!(feasible > 120, "{feasible}");
}

/// `omega = J theta_dot` against central differences of the FK (the spec reports 1.5e-10).
#[test]
fn jacobian_matches_central_differences_of_the_fk() {
    let spm = Spm::<f64>::agile_wrist();
    let h = 1e-5;
    let configurations = [
        [135.0, 135.0, 135.0],
        [110.0, 150.0, 130.0],
        [90.0, 135.0, 135.0],
        [157.76, 170.0, 162.24],
        [70.0, 150.0, 150.0],
        [150.0, 120.0, 100.0],
    ];
    for t in configurations {
        let theta = t.map(f64::deg);
        let q = fk_from_home(&spm, &theta, &Continuation::DEFAULT)
            .unwrap()
            .orientation;
        let j = Jacobian::new(&spm, &theta, &q).matrix().unwrap();
        for k in 0..3 {
            let shifted = |s: f64| {
                let mut th = theta;
                th[k] += s;
                fk(&spm, &th, &q).unwrap().orientation
            };
            let (plus, minus) = (shifted(h), shifted(-h));
            let omega = (plus * minus.inverse()).scaled_axis() / (2.0 * h);
            let err = (omega - j.column(k)).abs().max();
            assert!(err < 1e-8, "{t:?} column {k}: {err:e}");
        }
    }
}

#[test]
fn ik_wraps_into_the_window_about_home() {
    let spm = Spm::<f64>::agile_wrist();
    let mut rng = Lcg(3);
    for _ in 0..500 {
        let q = UnitQuaternion::from_scaled_axis(rng.unit_vector() * rng.range(0.0, 3.1));
        match ik(&spm, &q) {
            Ok(theta) => {
                for t in theta.map(f64::to_deg) {
                    assert!((-45.0..315.0).contains(&t), "{t}");
                }
            }
            Err(IkError::Degenerate(_)) => {}
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn ik_errors() {
    let spm = Spm::<f64>::agile_wrist();
    // v_1 = u_1: leg 1 is degenerate.
    let [l1, ..] = spm.legs;
    let q = UnitQuaternion::rotation_between(&l1.v_home, &l1.u).unwrap();
    assert_eq!(ik(&spm, &q), Err(IkError::Degenerate(1)));
    // NaN orientation.
    let nan = UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    assert_eq!(ik(&spm, &nan), Err(IkError::NonFinite));
    // A geometry with short links cannot reach every axis: alpha1 = alpha2 = 45 deg, psi0 = 0.
    let short = Spm::new(SpmParams {
        alpha1: 45f64.deg(),
        alpha2: 45f64.deg(),
        psi0: 0.0,
        ..SpmParams::<f64>::AGILE_WRIST
    })
    .unwrap();
    let [s1, ..] = short.legs;
    let away = UnitQuaternion::rotation_between(&s1.v_home, &-Vector3::y()).unwrap();
    assert_eq!(ik(&short, &away), Err(IkError::Unreachable(1)));
    // Its home is the IK of the identity.
    let home = ik(&short, &UnitQuaternion::identity()).unwrap();
    assert_eq!(home, short.theta_home());
}

#[test]
fn fk_errors() {
    let spm = Spm::<f64>::agile_wrist();
    let id = UnitQuaternion::identity();
    assert_eq!(
        fk(&spm, &[f64::NAN, 0.0, 0.0], &id),
        Err(FkError::NonFinite)
    );
    assert_eq!(
        fk_from_home(&spm, &[f64::INFINITY, 0.0, 0.0], &Continuation::DEFAULT),
        Err(FkError::NonFinite)
    );
    // No Newton steps allowed: the residual at home does not fit a far configuration.
    let none = Continuation {
        stages: 1,
        steps_per_stage: 0,
        final_steps: 0,
    };
    let far = [100.0, 150.0, 120.0].map(f64::deg);
    assert!(matches!(
        fk_from_home(&spm, &far, &none),
        Err(FkError::NotConverged { .. })
    ));
    let options = FeasibilityOptions::default();
    assert_eq!(
        feasibility(&spm, &[f64::NAN; 3], &options),
        Feasibility::Infeasible(Infeasible::NoFk)
    );
}

#[test]
fn singular_configurations_are_infeasible() {
    let spm = Spm::<f64>::agile_wrist();
    let options = FeasibilityOptions::default();
    // A point of the zeta_F < 0.3 lobes: two joints low, one high.
    let theta = [62.0, 66.0, 168.0].map(f64::deg);
    match feasibility(&spm, &theta, &options) {
        Feasibility::Infeasible(Infeasible::Singular(z)) => assert!(z < 0.3),
        other => panic!("{other:?}"),
    }
    // The 2-norm variant is stricter: F8 passes zeta_F (0.595) but not zeta_2 (0.265).
    let spectral = FeasibilityOptions {
        norm: ConditionNorm::Spectral,
        ..options
    };
    let f8 = [135.0, 135.0, 80.0].map(f64::deg);
    assert!(feasibility(&spm, &f8, &options).is_feasible());
    assert!(matches!(
        feasibility(&spm, &f8, &spectral),
        Feasibility::Infeasible(Infeasible::Singular(_))
    ));
}

#[test]
fn conditioning_of_singular_jacobians_is_zero() {
    let jac = Jacobian::<f64> {
        a: Matrix3::identity(),
        b: Vector3::new(1.0, 0.0, 1.0),
    };
    assert!(jac.is_singular());
    assert_eq!(jac.conditioning(ConditionNorm::Frobenius), 0.0);
    assert_eq!(jac.conditioning(ConditionNorm::Spectral), 0.0);
    assert_eq!(jac.inverse(), None);
    let flat = Jacobian::<f64> {
        a: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0),
        b: Vector3::new(1.0, 1.0, 1.0),
    };
    assert!(flat.is_singular());
    assert_eq!(flat.matrix(), None);
    assert_eq!(flat.conditioning(ConditionNorm::Frobenius), 0.0);
    // A regular, anisotropic one: J = diag(1, 2, 4).
    let aniso = Jacobian::<f64> {
        a: Matrix3::identity(),
        b: Vector3::new(1.0, 2.0, 4.0),
    };
    let zf = 3.0 / ((1.0f64 + 4.0 + 16.0) * (1.0 + 0.25 + 0.0625)).sqrt();
    assert!((aniso.conditioning(ConditionNorm::Frobenius) - zf).abs() < 1e-15);
    assert!((aniso.conditioning(ConditionNorm::Spectral) - 0.25).abs() < 1e-15);
}

#[test]
fn symmetric_eigenvalues_solve_the_characteristic_polynomial() {
    let mut rng = Lcg(4);
    for _ in 0..200 {
        let m = Matrix3::from_fn(|_, _| rng.range(-2.0, 2.0));
        let s = m.transpose() * m;
        let ev = symmetric_eigenvalues(&s);
        assert!(ev[0] >= ev[1] && ev[1] >= ev[2], "{ev:?}");
        assert!((ev.iter().sum::<f64>() - s.trace()).abs() < 1e-12);
        assert!(
            (ev.iter().product::<f64>() - s.determinant()).abs() < 1e-9 * (1.0 + ev[0].powi(3))
        );
        for l in ev {
            let d = (s - Matrix3::identity() * l).determinant();
            assert!(d.abs() < 1e-9 * (1.0 + ev[0]).powi(3), "{d}");
        }
    }
    assert_eq!(
        symmetric_eigenvalues(&(Matrix3::identity() * 2.0)),
        [2.0; 3]
    );
    let sv = singular_values(&Matrix3::from_diagonal(&Vector3::new(3.0, -1.0, 2.0)));
    for (s, w) in sv.iter().zip([3.0f64, 2.0, 1.0]) {
        assert!((s - w).abs() < 1e-14, "{sv:?}");
    }
}

#[test]
fn spherical_distances() {
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let deg = |r: f64| r.to_deg();
    assert!((deg(angle(&x, &y)) - 90.0).abs() < 1e-12);
    // The quarter of the equator from x to y.
    assert!((deg(point_to_arc(&z, &x, &y)) - 90.0).abs() < 1e-12);
    let diag = Vector3::new(1.0, 1.0, 1.0).normalize();
    let want = (1.0f64 / 3f64.sqrt()).asin().to_deg();
    assert!((deg(point_to_arc(&diag, &x, &y)) - want).abs() < 1e-12);
    assert!((deg(point_to_arc(&-x, &x, &y)) - 90.0).abs() < 1e-12);
    let beyond = Vector3::new(-1.0, 1.0, 0.0).normalize(); // 45 deg past y
    assert!((deg(point_to_arc(&beyond, &x, &y)) - 45.0).abs() < 1e-12);
    // A meridian arc crossing the equator arc, and one that stops short of it.
    let up = Vector3::new(1.0, 1.0, 1.0).normalize();
    let down = Vector3::new(1.0, 1.0, -1.0).normalize();
    assert_eq!(arc_to_arc(&x, &y, &down, &up), 0.0);
    let high = Vector3::new(1.0, 1.0, 0.5).normalize();
    let d = deg(arc_to_arc(&x, &y, &high, &up));
    assert!((d - deg(point_to_arc(&high, &x, &y))).abs() < 1e-12 && d > 0.0);
}

#[test]
fn f32_kinematics_agree_with_f64() {
    let spm32 = Spm::<f32>::agile_wrist();
    let spm64 = Spm::<f64>::agile_wrist();
    assert!(spm32
        .theta_home()
        .iter()
        .all(|t| (t.to_deg() - 135.0).abs() < 1e-4));
    let q64 = UnitQuaternion::from_euler_angles(20f64.deg(), 30f64.deg(), 40f64.deg());
    let q32: UnitQuaternion<f32> = nalgebra::convert(q64);
    let t32 = ik(&spm32, &q32).unwrap();
    let t64 = ik(&spm64, &q64).unwrap();
    for (a, b) in t32.iter().zip(&t64) {
        assert!((f64::from(*a) - b).abs() < 1e-5, "{t32:?} vs {t64:?}");
    }
    let sol = fk(&spm32, &t32, &UnitQuaternion::identity()).unwrap();
    assert!(f64::from(sol.orientation.angle_to(&q32)) < 1e-5);
    let options = FeasibilityOptions::<f32>::default();
    let f2 = [110.0f32, 150.0, 130.0].map(f32::deg);
    assert_eq!(feasibility(&spm32, &f2, &options), Feasibility::Feasible);
    let f9 = [70.0f32, 150.0, 150.0].map(f32::deg);
    assert!(matches!(
        feasibility(&spm32, &f9, &options),
        Feasibility::Infeasible(Infeasible::Collision(_))
    ));
    let zeta = Jacobian::new(
        &spm32,
        &f2,
        &fk_from_home(&spm32, &f2, &Continuation::DEFAULT)
            .unwrap()
            .orientation,
    )
    .conditioning(ConditionNorm::Frobenius);
    assert!((f64::from(zeta) - 0.897990200).abs() < 1e-5, "{zeta}");
}
