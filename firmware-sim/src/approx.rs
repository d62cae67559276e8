//! Fast `f32` square root, `hypot`, `atan2` and `acos` for the control step's inverse kinematics.
//!
//! The Cortex-M4F's FPU has no transcendental instructions, and `no_std` Rust on stable reaches
//! neither its `vsqrt.f32` (`f32::sqrt` is `std`-only; `libm::sqrtf` is integer code) nor a
//! fast `atan2f`, `acosf` or `hypotf`: libm's are accurate to about half an ulp, and slow
//! (`hypotf` works in software `f64`). These cost a few dozen instructions each (about 1,240
//! fewer per control step in all) and are accurate to within an ulp of their largest results,
//! in absolute terms; each function states its bound, which the tests below check on exhaustive
//! or dense sweeps of the function's whole domain (`tests::*_bound`).
//!
//! They are used by the `f32` inverse kinematics only, through
//! [`Real::ik_atan2`](crate::real::Real::ik_atan2), [`Real::ik_acos`](crate::real::Real::ik_acos)
//! and [`Real::ik_hypot`](crate::real::Real::ik_hypot) ([`sqrt`] inside `hypot` and `acos`); the
//! `f64` kinematics (the grid, the simulator's judgement) keep libm's functions, whose results do
//! not change. (The orientation input's and the rate limit's square roots stay libm's: there
//! the fast one saved no instructions.)
//!
//! Everything is plain `f32` arithmetic (`+`, `-`, `*`, `/`, comparisons, bit moves), with no
//! `mul_add`: Rust does not contract a product and a sum into a fused multiply-add, so the
//! results are the same bits on the host and on the target (the firmware's QEMU test compares
//! them).
//!
//! The polynomials' coefficients are Chebyshev fits (close to minimax) on the reduced intervals,
//! computed by `firmware-sim/tools/fit_approx.py` (mpmath), which prints them and the fits'
//! errors.

use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// `atan(u) = u + u^3 r(u^2)` for `|u| <= tan(pi/8)`: `r` of degree 4 (fit error of `atan`
/// `1.1e-9`).
const ATAN: [f32; 5] = [
    -0.333_333_3,
    0.199_995_4,
    -0.142_639_56,
    0.107_437_31,
    -0.064_519_28,
];

/// `asin(z) = z + z^3 r(z^2)` for `|z| <= 1/2`: `r` of degree 5 (fit error of `asin` `5.2e-10`).
const ASIN: [f32; 6] = [
    0.166_666_66,
    0.075_000_94,
    0.044_599_403,
    0.031_100_662,
    0.017_149_238,
    0.033_690_847,
];

/// `tan(pi/8)`: above this ratio `atan` is evaluated about `pi/4`.
const TAN_PI_8: f32 = 0.414_213_57;

/// `k pi/4` for `k = 0..=4` as the `f32` nearest to it and what that lacks of the exact value
/// (`k pi/4 = high + low`, `low` rounded): adding `low` to a small term before the rounded
/// `high` keeps a sum `k pi/4 +- atan(u)` to one rounding of its result.
const QUARTER_TURNS: [(f32, f32); 5] = [
    (0.0, 0.0),
    (FRAC_PI_4, -2.185_569_4e-8),
    (FRAC_PI_2, -4.371_139e-8),
    (2.356_194_5, -5.962_440_2e-9),
    (PI, -8.742_278e-8),
];

/// The bits of a first guess of `1 / sqrt(x)` are this minus half the bits of `x`: halving
/// the biased exponent and negating it, `3 2^22 (127 - 0.0450466)`, where `0.0450466` shifts
/// the linear approximation `log2(1 + m) ~ m + 0.0450466` of the mantissa to balance its error.
/// The guess is within 3.5 % of `1 / sqrt(x)` for every normal `x`.
const RSQRT_SEED: u32 = 0x5f37_59df;

/// `2^24`, which moves a subnormal into the normal range (and `2^-12`, its square root back).
const SUBNORMAL_SCALE: f32 = 16_777_216.0;

/// The square root, within 1 ulp of the exact root for every `x >= 0` (relative error at most
/// `2^-23`; checked for every `f32` in `[1, 4)`, where the algorithm's relative error repeats
/// for every pair of binades, and on subnormals).
///
/// `sqrt(+-0) = +-0`, `sqrt(inf) = inf`, NaN for a NaN and for `x < 0`, as `f32::sqrt`.
/// Two Newton steps on `1 / sqrt(x)` from a guess made of the bits of `x`, then one on the root
/// itself.
pub fn sqrt(x: f32) -> f32 {
    if (f32::MIN_POSITIVE..f32::INFINITY).contains(&x) {
        normal_sqrt(x)
    } else if x > 0.0 && x < f32::MIN_POSITIVE {
        normal_sqrt(x * SUBNORMAL_SCALE) / 4096.0
    } else if x < 0.0 {
        f32::NAN
    } else {
        // +-0, +inf, NaN.
        x
    }
}

/// [`sqrt`] of a normal, finite, positive `x`.
fn normal_sqrt(x: f32) -> f32 {
    let half = 0.5 * x;
    let mut r = f32::from_bits(RSQRT_SEED - (x.to_bits() >> 1));
    r *= 1.5 - half * r * r;
    r *= 1.5 - half * r * r;
    let s = x * r;
    // s + (x - s^2) / (2 s), with r ~ 1 / s.
    s + r * (half - 0.5 * s * s)
}

/// `sqrt(x^2 + y^2)`, within 2 ulps of the exact value (relative error at most `2.5 2^-23`)
/// while the squares neither overflow nor underflow: `|x|, |y| < 1.8e19` and
/// `hypot(x, y) > 1.1e-19` (the IK's `P_i`, `Q_i` are at most `sin(alpha1)`, and a leg with
/// `hypot(P_i, Q_i)` below `1e-6` is degenerate anyway). Below that the absolute error is at
/// most `1.1e-19`; a NaN or an infinite argument gives a NaN or `inf`, never a finite number.
pub fn hypot(x: f32, y: f32) -> f32 {
    sqrt(x * x + y * y)
}

/// `t + t^3 r(t^2)` with the coefficients `r` (the odd functions `atan` and `asin` near 0).
fn odd(r: &[f32], t: f32) -> f32 {
    let s = t * t;
    t + t * s * horner(r, s)
}

/// The four-quadrant arctangent of `y / x`, in `[-pi, pi]`, within `1.8e-7` (absolute) of the
/// exact angle for all finite `x`, `y` (the spacing of `f32` values near `pi` is `2.4e-7`;
/// checked on a dense sweep of directions in every quadrant at radii from `1e-30` to `1e20`,
/// and at the axes). The error is the rounding of the result (at most `1.2e-7`) plus that of
/// the ratio and of the polynomial's terms; the polynomial's own error is `1.1e-9`.
///
/// As libm's: `atan2(+-0, +0) = +-0`, `atan2(+-0, -0) = +-pi`, a NaN argument gives NaN, an
/// infinite one beside a finite one gives the limit angle. Unlike libm's, two infinite
/// arguments give NaN.
///
/// The ratio `t` of the smaller to the larger of `|x|`, `|y|` is in `[0, 1]`; above
/// `tan(pi/8)`, `atan(t) = pi/4 + atan((t - 1) / (t + 1))`, so the polynomial only sees
/// `|u| <= tan(pi/8)`, with one division either way.
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (small, large) = if steep { (ax, ay) } else { (ay, ax) };
    let wide = small > TAN_PI_8 * large;
    let (num, den) = if wide {
        (small - large, small + large)
    } else {
        (small, large)
    };
    // `den` is zero only when `num` is zero too (x = y = 0) or a NaN (x = 0, y NaN); else a
    // NaN fails `== 0` and the division passes it on.
    let u = if den == 0.0 { num } else { num / den };
    // atan(small / large) = wide pi/4 + atan(u); then pi/2 minus it if steep, pi minus that
    // for x < 0 (or -0): k pi/4 plus or minus atan(u).
    let behind = x.is_sign_negative();
    let (k, minus) = match (steep, behind) {
        (false, false) => (usize::from(wide), false),
        (true, false) => (2 - usize::from(wide), true),
        (false, true) => (4 - usize::from(wide), true),
        (true, true) => (2 + usize::from(wide), false),
    };
    let (high, low) = QUARTER_TURNS.get(k).copied().unwrap_or((0.0, 0.0));
    let p = odd(&ATAN, u);
    let angle = high + if minus { low - p } else { low + p };
    angle.copysign(y)
}

/// `acos(x)` for `x` in `[-1, 1]`, within `2.7e-7` (absolute) of the exact angle (checked for
/// every `f32` in `[0.25, 1]` and `[-1, -0.25]` and on a dense sweep of the rest, with
/// `acos(+-1)`, `acos(+-0)` and the ends of the domain). The worst case is just beyond
/// `x = -1/2`: the rounding of a result near `2.1` (`1.2e-7`), of `2 asin(z)` (`6e-8`) and
/// [`sqrt`]'s error in `z` (`4.3e-8`, doubled and more by `asin`'s slope); the polynomial's own
/// error is `5.2e-10`.
///
/// `acos(1) = 0`, `acos(-1) = pi` (rounded, as `f32::acos`); NaN for a NaN and for `|x| > 1`.
///
/// `acos(x) = pi/2 - asin(x)` for `|x| <= 1/2`, else `2 asin(sqrt((1 - |x|) / 2))` (`pi` minus
/// it for `x < 0`), where `1 - |x|` is exact: the polynomial only sees `|z| <= 1/2`.
pub fn acos(x: f32) -> f32 {
    let [_, _, (half_pi, half_pi_low), _, (pi, pi_low)] = QUARTER_TURNS;
    let a = x.abs();
    if a <= 0.5 {
        return half_pi + (half_pi_low - odd(&ASIN, x));
    }
    let angle = 2.0 * odd(&ASIN, sqrt(0.5 * (1.0 - a)));
    if x < 0.0 {
        pi + (pi_low - angle)
    } else {
        angle
    }
}

/// `c[0] + c[1] x + ... + c[n-1] x^(n-1)` by Horner's rule.
fn horner(c: &[f32], x: f32) -> f32 {
    match c.split_last() {
        Some((last, rest)) => rest.iter().rev().fold(*last, |acc, &ci| acc * x + ci),
        None => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `f32` from `lo` to `hi` (both included; same sign), by bit pattern.
    fn every(lo: f32, hi: f32) -> impl Iterator<Item = f32> {
        let (a, b) = (
            lo.to_bits().min(hi.to_bits()),
            lo.to_bits().max(hi.to_bits()),
        );
        (a..=b).map(f32::from_bits)
    }

    /// `n + 1` evenly spaced points from `lo` to `hi`, computed in `f64`.
    fn sweep(lo: f64, hi: f64, n: u32) -> impl Iterator<Item = f64> {
        (0..=n).map(move |k| lo + (hi - lo) * f64::from(k) / f64::from(n))
    }

    /// The distance between `got` and the exact `want`, in ulps of `want` (as an `f32`).
    fn ulps(got: f32, want: f64) -> f64 {
        #[allow(clippy::cast_possible_truncation)]
        let w = want as f32;
        let ulp = f64::from(f32::from_bits(w.abs().to_bits() + 1) - w.abs());
        (f64::from(got) - want).abs() / ulp
    }

    #[test]
    fn sqrt_bound() {
        // The seed, the Newton steps and their rounding are the same for x and 4 x (the bits
        // move by one in the exponent, and 4 is exact), so [1, 4) covers every normal x.
        let seed = every(1.0, 4.0)
            .map(|x| {
                let guess = f32::from_bits(RSQRT_SEED - (x.to_bits() >> 1));
                (f64::from(guess) * f64::from(x).sqrt() - 1.0).abs()
            })
            .fold(0.0, f64::max);
        assert!(seed <= 0.035, "{seed}");
        let worst = every(1.0, 4.0)
            .filter(|&x| x < 4.0)
            .map(|x| ulps(sqrt(x), f64::from(x).sqrt()))
            .fold(0.0, f64::max);
        assert!(worst <= 1.0, "{worst}");
        let relative = every(1.0, 4.0)
            .map(|x| {
                let want = f64::from(x).sqrt();
                (f64::from(sqrt(x)) - want).abs() / want
            })
            .fold(0.0, f64::max);
        assert!(relative <= 2f64.powi(-23), "{relative}");
        // Other binades, the subnormals and the ends of the range.
        for x in every(f32::from_bits(1), f32::MIN_POSITIVE)
            .step_by(997)
            .chain(every(1e-30, 1e30).step_by(4099))
            .chain([f32::from_bits(1), f32::MIN_POSITIVE, f32::MAX, 0.25, 2.0])
        {
            let want = f64::from(x).sqrt();
            let error = (f64::from(sqrt(x)) - want).abs() / want;
            assert!(error <= 2f64.powi(-23), "{x}: {error}");
        }
        assert_eq!(sqrt(0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(sqrt(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(sqrt(1.0), 1.0);
        assert_eq!(sqrt(4.0), 2.0);
        assert_eq!(sqrt(f32::INFINITY), f32::INFINITY);
        for bad in [
            f32::NAN,
            -f32::NAN,
            -1.0,
            -f32::MIN_POSITIVE,
            f32::NEG_INFINITY,
        ] {
            assert!(sqrt(bad).is_nan(), "{bad}");
        }
    }

    #[test]
    fn hypot_bound() {
        let mut worst = 0.0_f64;
        for x in sweep(-2.0, 2.0, 800) {
            for y in sweep(-2.0, 2.0, 800) {
                #[allow(clippy::cast_possible_truncation)]
                let (x, y) = (x as f32, y as f32);
                let want = f64::from(x).hypot(f64::from(y));
                if want > 0.0 {
                    worst = worst.max((f64::from(hypot(x, y)) - want).abs() / want);
                }
            }
        }
        // Far from 1, while the squares stay normal.
        for x in [1e-18_f32, 3e-10, 7e5, 1e18] {
            let want = f64::from(x).hypot(f64::from(0.3 * x));
            worst = worst.max((f64::from(hypot(x, 0.3 * x)) - want).abs() / want);
        }
        assert!(worst <= 2.5 * 2f64.powi(-23), "{worst}");
        assert_eq!(hypot(0.0, -0.0), 0.0);
        assert!((f64::from(hypot(1e-20, 0.0)) - 1e-20).abs() <= 1.1e-19);
        for (x, y) in [(f32::NAN, 1.0), (1.0, f32::NAN), (f32::INFINITY, 1.0)] {
            assert!(!hypot(x, y).is_finite(), "{x} {y}");
            assert!(!hypot(y, x).is_finite(), "{y} {x}");
        }
    }

    /// The worst absolute error of `atan2` against `f64::atan2` over directions `phi` in
    /// `[lo, hi]` at radius `r`.
    fn atan2_error(lo: f64, hi: f64, n: u32, r: f64) -> f64 {
        sweep(lo, hi, n)
            .map(|phi| {
                #[allow(clippy::cast_possible_truncation)]
                let (y, x) = ((r * phi.sin()) as f32, (r * phi.cos()) as f32);
                let want = f64::from(y).atan2(f64::from(x));
                (f64::from(atan2(y, x)) - want).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn atan2_bound() {
        // The polynomial alone, on a dense sweep of its interval.
        let polynomial = every(0.0, TAN_PI_8)
            .step_by(13)
            .map(|t| (f64::from(odd(&ATAN, t)) - f64::from(t).atan()).abs())
            .fold(0.0, f64::max);
        assert!(polynomial <= 3e-8, "{polynomial}");
        // All directions (every octant and quadrant, both signs of zero) at several radii.
        let mut worst = 0.0_f64;
        for r in [1e-30, 1e-6, 0.7, 1.0, 3.0, 1e20] {
            worst = worst.max(atan2_error(-PI_F64, PI_F64, 400_000, r));
        }
        assert!(worst <= 1.8e-7, "{worst}");
        // The axes and signed zeros, exactly as libm.
        let cases = [
            (0.0, 1.0, 0.0),
            (-0.0, 1.0, -0.0),
            (0.0, 0.0, 0.0),
            (-0.0, 0.0, -0.0),
            (0.0, -0.0, PI),
            (-0.0, -0.0, -PI),
            (0.0, -1.0, PI),
            (-0.0, -1.0, -PI),
            (1.0, 0.0, FRAC_PI_2),
            (-1.0, 0.0, -FRAC_PI_2),
            (1.0, -0.0, FRAC_PI_2),
            (1.0, f32::INFINITY, 0.0),
            (1.0, f32::NEG_INFINITY, PI),
            (f32::NEG_INFINITY, 1.0, -FRAC_PI_2),
        ];
        for (y, x, want) in cases {
            assert_eq!(atan2(y, x).to_bits(), want.to_bits(), "atan2({y}, {x})");
        }
        for (y, x) in [
            (f32::NAN, 1.0),
            (1.0, f32::NAN),
            (f32::NAN, 0.0),
            (0.0, f32::NAN),
            (f32::INFINITY, f32::INFINITY),
        ] {
            assert!(atan2(y, x).is_nan(), "atan2({y}, {x})");
        }
    }

    const PI_F64: f64 = core::f64::consts::PI;

    #[test]
    fn acos_bound() {
        let error = |x: f32| (f64::from(acos(x)) - f64::from(x).acos()).abs();
        let near_ends = every(0.25, 1.0)
            .chain(every(-0.25, -1.0))
            .map(error)
            .fold(0.0, f64::max);
        let middle = every(0.0, 0.25)
            .step_by(101)
            .chain(every(-0.0, -0.25).step_by(101))
            .map(error)
            .fold(0.0, f64::max);
        assert!(
            near_ends <= 2.7e-7 && middle <= 2.7e-7,
            "{near_ends} {middle}"
        );
        assert_eq!(acos(1.0), 0.0);
        assert_eq!(acos(-1.0), PI);
        assert_eq!(acos(0.0), FRAC_PI_2);
        assert_eq!(acos(-0.0), FRAC_PI_2);
        for bad in [
            f32::NAN,
            1.0 + f32::EPSILON,
            -1.0 - f32::EPSILON,
            2.0,
            f32::INFINITY,
        ] {
            assert!(acos(bad).is_nan(), "{bad}");
        }
    }
}
