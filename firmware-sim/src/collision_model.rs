//! The geometric self-collision model of `spm-kinematics.md`, Sec. 8 (a calibrated proposal, not
//! from the paper).
//!
//! It works on the unit sphere, on the radial projections of the links:
//!
//! * distal link `D_i`: the minor great-circle arc from `w_i` to `v_i`, half-width `h_D`;
//! * elbow housing `E_i`: a disc of radius `rho_E` about `w_i`;
//! * elbow hinge: the spherical angle `phi_i` at `w_i` between the proximal and the distal link,
//!   `cos(phi_i) = (u_i . v_i - c(alpha1) c(alpha2)) / (s(alpha1) s(alpha2))`, with stops.
//!
//! A configuration collides if any rule holds (`i != j`, `c_l` the clearance; a value within
//! [`Real::ANGLE_TIE`] (`1e-9` rad in `f64`) of its limit counts as reaching it, a collision):
//!
//! | rule | test |
//! | --- | --- |
//! | C1 elbow vs distal | `dist(w_j, D_i) < rho_E + h_D + c_l` |
//! | C2 distal vs distal | `dist(D_i, D_j) < 2 h_D + c_l` |
//! | C3 hinge stops | `phi_i < phi_min` or `phi_i > phi_max` |
//!
//! The proximal links are assumed to sit on separate nested shells and are not checked. The model
//! is symmetric under cyclic permutation of the legs. All angles are radians.

use nalgebra::{UnitQuaternion, Vector3};

use crate::kinematics::geometry::{zip3, Spm};
use crate::real::Real;

/// Sizes of the collision model (radians). [`CollisionParams::agile_wrist`] gives the spec's
/// calibrated values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionParams<T> {
    /// Angular radius `rho_E` of the elbow housing about `w_i` (spec: 12 deg).
    pub rho_e: T,
    /// Angular half-width `h_D` of a distal link (spec: 7 deg).
    pub h_d: T,
    /// Clearance `c_l` added to every distance limit (spec: 6 deg).
    pub clearance: T,
    /// Lower hinge stop on `phi_i` (spec: 20 deg).
    pub phi_min: T,
    /// Upper hinge stop on `phi_i` (spec: 140 deg).
    pub phi_max: T,
}

impl<T: Real> CollisionParams<T> {
    /// Builds the parameters from angles in degrees.
    pub fn from_degrees(rho_e: T, h_d: T, clearance: T, phi_min: T, phi_max: T) -> Self {
        Self {
            rho_e: rho_e.deg(),
            h_d: h_d.deg(),
            clearance: clearance.deg(),
            phi_min: phi_min.deg(),
            phi_max: phi_max.deg(),
        }
    }

    /// The spec's values: `rho_E = 12`, `h_D = 7`, `c_l = 6`, stops `[20, 140]` deg.
    pub fn agile_wrist() -> Self {
        Self::from_degrees(
            T::lit(12.0),
            T::lit(7.0),
            T::lit(6.0),
            T::lit(20.0),
            T::lit(140.0),
        )
    }

    /// The C1 limit `rho_E + h_D + c_l` (25 deg by default).
    pub fn elbow_distal_limit(&self) -> T {
        self.rho_e + self.h_d + self.clearance
    }

    /// The C2 limit `2 h_D + c_l` (20 deg by default).
    pub fn distal_distal_limit(&self) -> T {
        self.h_d + self.h_d + self.clearance
    }
}

impl<T: Real> Default for CollisionParams<T> {
    /// [`CollisionParams::agile_wrist`].
    fn default() -> Self {
        Self::agile_wrist()
    }
}

/// One rule of the collision model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionRule {
    /// C1: an elbow housing touches another leg's distal link.
    ElbowDistal,
    /// C2: two distal links touch.
    DistalDistal,
    /// C3: an elbow hinge is beyond a stop (`phi_i < phi_min` or `phi_i > phi_max`).
    HingeStop,
}

impl core::fmt::Display for CollisionRule {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::ElbowDistal => "C1 (elbow vs distal link)",
            Self::DistalDistal => "C2 (distal vs distal link)",
            Self::HingeStop => "C3 (hinge stop)",
        })
    }
}

/// The distances and angles of the collision model at one pose, and which rules fire.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionCheck<T> {
    /// `d_ED = min_{i != j} dist(w_j, D_i)`, radians.
    pub d_ed: T,
    /// `d_DD = min_{i < j} dist(D_i, D_j)`, radians.
    pub d_dd: T,
    /// Hinge angles `phi_1..3`, radians.
    pub phi: [T; 3],
    /// C1 fires: `d_ED < rho_E + h_D + c_l` (ties included, see [`Real::ANGLE_TIE`]).
    pub elbow_distal: bool,
    /// C2 fires: `d_DD < 2 h_D + c_l`.
    pub distal_distal: bool,
    /// C3 fires on the upper stop: some `phi_i > phi_max`.
    pub hinge_above_max: bool,
    /// C3 fires on the lower stop: some `phi_i < phi_min`.
    pub hinge_below_min: bool,
}

impl<T> CollisionCheck<T> {
    /// C3 fires (either stop).
    pub fn hinge_stop(&self) -> bool {
        self.hinge_above_max || self.hinge_below_min
    }

    /// Whether any rule fires.
    pub fn collides(&self) -> bool {
        self.elbow_distal || self.distal_distal || self.hinge_stop()
    }

    /// The first rule that fires, in the order C1, C2, C3, or `None` if the pose is collision-free.
    pub fn rule(&self) -> Option<CollisionRule> {
        if self.elbow_distal {
            Some(CollisionRule::ElbowDistal)
        } else if self.distal_distal {
            Some(CollisionRule::DistalDistal)
        } else if self.hinge_stop() {
            Some(CollisionRule::HingeStop)
        } else {
            None
        }
    }
}

/// Evaluates the collision model at joint angles `theta` (radians) and orientation `q` (an FK
/// solution of `theta`).
pub fn check_pose<T: Real>(
    spm: &Spm<T>,
    theta: &[T; 3],
    q: &UnitQuaternion<T>,
    params: &CollisionParams<T>,
) -> CollisionCheck<T> {
    check_axes(spm, &spm.elbow_axes(theta), &spm.platform_axes(q), params)
}

/// Evaluates the collision model from the elbow axes `w_i` and the platform axes `v_i`.
pub fn check_axes<T: Real>(
    spm: &Spm<T>,
    w: &[Vector3<T>; 3],
    v: &[Vector3<T>; 3],
    params: &CollisionParams<T>,
) -> CollisionCheck<T> {
    let [w1, w2, w3] = w;
    let [v1, v2, v3] = v;
    // Elbow j against the distal links i != j.
    let d_ed = [
        point_to_arc(w2, w1, v1),
        point_to_arc(w3, w1, v1),
        point_to_arc(w1, w2, v2),
        point_to_arc(w3, w2, v2),
        point_to_arc(w1, w3, v3),
        point_to_arc(w2, w3, v3),
    ]
    .into_iter()
    .fold(T::pi(), |m, d| m.min(d));
    let d_dd = [
        arc_to_arc(w1, v1, w2, v2),
        arc_to_arc(w2, v2, w3, v3),
        arc_to_arc(w3, v3, w1, v1),
    ]
    .into_iter()
    .fold(T::pi(), |m, d| m.min(d));
    let phi = zip3(&spm.legs, v, |leg, v| hinge_angle(spm, &leg.u, v));
    CollisionCheck {
        d_ed,
        d_dd,
        phi,
        elbow_distal: d_ed < params.elbow_distal_limit() + T::ANGLE_TIE,
        distal_distal: d_dd < params.distal_distal_limit() + T::ANGLE_TIE,
        hinge_above_max: phi.iter().any(|p| *p > params.phi_max - T::ANGLE_TIE),
        hinge_below_min: phi.iter().any(|p| *p < params.phi_min + T::ANGLE_TIE),
    }
}

/// The elbow hinge angle `phi_i` of a leg with base axis `u` and platform axis `v`:
/// `acos((u . v - c(alpha1) c(alpha2)) / (s(alpha1) s(alpha2)))`, radians.
pub fn hinge_angle<T: Real>(spm: &Spm<T>, u: &Vector3<T>, v: &Vector3<T>) -> T {
    ((u.dot(v) - spm.c1 * spm.c2) / (spm.s1 * spm.s2))
        .clamp(-T::one(), T::one())
        .acos()
}

/// The angle between two unit vectors, `atan2(|a x b|, a . b)` (the same as `acos(a . b)`,
/// accurate near 0 and 180 deg).
pub fn angle<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Whether a point `x` of the great circle with normal `n` lies on the arc from `a` to `b`.
fn on_arc<T: Real>(x: &Vector3<T>, a: &Vector3<T>, b: &Vector3<T>, n: &Vector3<T>) -> bool {
    a.cross(x).dot(n) >= T::zero() && x.cross(b).dot(n) >= T::zero()
}

/// The spherical distance (radians) from the unit vector `p` to the minor arc from `a` to `b`.
///
/// Projects `p` onto the arc's great circle; if the projection lies on the arc the distance is
/// `asin(|p . n|)`, otherwise it is the distance to the nearer endpoint.
pub fn point_to_arc<T: Real>(p: &Vector3<T>, a: &Vector3<T>, b: &Vector3<T>) -> T {
    let ends = angle(p, a).min(angle(p, b));
    let normal = a.cross(b);
    let len = normal.norm();
    if !(len > T::zero()) {
        return ends; // a and b coincide (or are opposite): no unique arc
    }
    let n = normal / len;
    let pn = p.dot(&n);
    let in_plane = p - n * pn;
    let radius = in_plane.norm();
    if !(radius > T::zero()) {
        return T::frac_pi_2(); // p is a pole of the circle: every arc point is 90 deg away
    }
    if on_arc(&(in_plane / radius), a, b, &n) {
        pn.abs().atan2(radius)
    } else {
        ends
    }
}

/// The spherical distance (radians) between the minor arcs `a1 -> b1` and `a2 -> b2`: zero if
/// they cross, otherwise the least endpoint-to-arc distance (valid for arcs below 180 deg).
pub fn arc_to_arc<T: Real>(
    a1: &Vector3<T>,
    b1: &Vector3<T>,
    a2: &Vector3<T>,
    b2: &Vector3<T>,
) -> T {
    let (n1, n2) = (a1.cross(b1), a2.cross(b2));
    let (l1, l2) = (n1.norm(), n2.norm());
    if l1 > T::zero() && l2 > T::zero() {
        let (n1, n2) = (n1 / l1, n2 / l2);
        let c = n1.cross(&n2);
        let lc = c.norm();
        if lc > T::zero() {
            let x = c / lc;
            for x in [x, -x] {
                if on_arc(&x, a1, b1, &n1) && on_arc(&x, a2, b2, &n2) {
                    return T::zero();
                }
            }
        }
    }
    point_to_arc(a1, a2, b2)
        .min(point_to_arc(b1, a2, b2))
        .min(point_to_arc(a2, a1, b1))
        .min(point_to_arc(b2, a1, b1))
}
