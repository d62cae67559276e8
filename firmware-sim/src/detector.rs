//! Current-based collision detector (paper Sec. III-A): each motor current is high-pass
//! filtered and compared with a threshold that grows with the joint's speed and acceleration.
//!
//! # Filter
//!
//! The paper's eq. 12, a third-order high-pass IIR filter, with its printed coefficients
//! ([`PAPER_EQ12`]):
//!
//! `H(z) = (0.1782 - 0.5345 z^-1 + 0.5345 z^-2 - 0.1782 z^-3) / (1 - 0.0241 z^-1 - 0.5080 z^-2 + 0.1067 z^-3)`.
//!
//! The numerator is `0.1782 (1 - z^-1)^3` to the printed digits: a triple zero at DC, so any
//! current that is a polynomial of degree 2 or less in time (constant load, constant speed,
//! constant acceleration) is filtered out completely once the transient has died down. The
//! poles are real (about `-0.790`, `0.232` and `0.581`), all inside the unit circle. The paper
//! calls the filter a Chebyshev filter with a 30 Hz cut-off; the printed coefficients do not have
//! a Chebyshev type I response (its poles would include a complex pair, and its passband gain
//! would stay at or below 1, while here the gain rises monotonically to about 3.48 at Nyquist),
//! and a 30 Hz cut-off needs a sampling rate above 60 Hz, so the filter was evidently run at a
//! faster current-sampling rate than the 25 ms control period. We keep the printed
//! coefficients, because the paper's thresholds (below) were tuned with this filter, and run it
//! once per control step; the response in normalised frequency (`f / f_s`) is checked by the
//! tests: |H| = 0 at DC, 0.0475 at 0.1, 0.333 at 0.25, 0.955 at 0.38, 3.48 at 0.5.
//!
//! # Threshold (paper eq. 7)
//!
//! `tau_HPF = tau_Hmin + k_Hv |theta_dot| / v_max + k_Ha |theta_ddot| / a_max`, with the paper's
//! `tau_Hmin = 6.7 mA`, `k_Hv = 2.1 mA`, `k_Ha = 0.65 mA` as defaults. A motor is reported in
//! collision in a step where `|I_HPF| > tau_HPF` (the threshold is symmetric). The speed and
//! acceleration ratios are clamped to `[0, 1]`: the actuator cannot exceed its limits, so a
//! larger estimate (for example from a jump in the command) is an estimation artefact and must
//! not blind the detector.
//!
//! Each motor's filter starts settled at its first sample (as if that current had been flowing
//! for ever), so switching on with a nonzero current is not a collision. A non-finite current
//! resets that motor's filter (a NaN would otherwise stay in the filter's state for ever) and
//! reports no collision for it in that step.

/// Coefficients of a third-order IIR filter
/// `H(z) = (b0 + b1 z^-1 + b2 z^-2 + b3 z^-3) / (1 + a1 z^-1 + a2 z^-2 + a3 z^-3)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iir3 {
    /// Numerator `b0, b1, b2, b3`.
    pub b: [f32; 4],
    /// Denominator `a1, a2, a3` (`a0 = 1`).
    pub a: [f32; 3],
}

/// The paper's eq. 12, as printed.
pub const PAPER_EQ12: Iir3 = Iir3 {
    b: [0.1782, -0.5345, 0.5345, -0.1782],
    a: [-0.0241, -0.5080, 0.1067],
};

/// State of one [`Iir3`] filter (transposed direct form II).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Iir3State {
    s: [f32; 3],
}

impl Iir3State {
    /// A filter at rest.
    pub const ZERO: Self = Self { s: [0.0; 3] };

    /// The state of a filter that has seen the constant input `x` for ever (its output is then
    /// `(b0 + b1 + b2 + b3) x / (1 + a1 + a2 + a3)`, 0 for a high-pass filter): starting from it
    /// avoids the start-up transient of a filter at rest meeting a nonzero current.
    pub fn settled(c: &Iir3, x: f32) -> Self {
        let [b0, b1, b2, _] = c.b;
        let [a1, a2, a3] = c.a;
        let dc = c.b.iter().sum::<f32>() / (1.0 + a1 + a2 + a3);
        let y = dc * x;
        // Transposed direct form II at a fixed point: y = b0 x + s1, s1 = b1 x - a1 y + s2,
        // s2 = b2 x - a2 y + s3, s3 = b3 x - a3 y.
        let s1 = y - b0 * x;
        let s2 = s1 - b1 * x + a1 * y;
        let s3 = s2 - b2 * x + a2 * y;
        Self { s: [s1, s2, s3] }
    }

    /// Filters one sample.
    pub fn update(&mut self, c: &Iir3, x: f32) -> f32 {
        let [b0, b1, b2, b3] = c.b;
        let [a1, a2, a3] = c.a;
        let [s1, s2, s3] = self.s;
        let y = b0 * x + s1;
        self.s = [b1 * x - a1 * y + s2, b2 * x - a2 * y + s3, b3 * x - a3 * y];
        y
    }
}

/// Parameters of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorParams {
    /// The high-pass filter.
    pub filter: Iir3,
    /// `tau_Hmin`: threshold at rest, mA (paper: 6.7).
    pub tau_h_min: f32,
    /// `k_Hv`: threshold increase at full speed, mA (paper: 2.1).
    pub k_hv: f32,
    /// `k_Ha`: threshold increase at full acceleration, mA (paper: 0.65).
    pub k_ha: f32,
    /// `v_max`: the actuator's maximum speed, rad/s.
    pub v_max: f32,
    /// `a_max`: the actuator's maximum acceleration, rad/s^2.
    pub a_max: f32,
}

impl DetectorParams {
    /// The paper's filter and thresholds, with the limits of the simulator's servo model
    /// (`v_max = 3 rad/s`, `a_max = 30 rad/s^2`, a Dynamixel MX-106 class actuator).
    pub const DEFAULT: Self = Self {
        filter: PAPER_EQ12,
        tau_h_min: 6.7,
        k_hv: 2.1,
        k_ha: 0.65,
        v_max: 3.0,
        a_max: 30.0,
    };

    /// The threshold `tau_HPF` of eq. 7 (mA) at joint speed `velocity` and acceleration
    /// `acceleration` (ratios to the limits clamped to `[0, 1]`; NaN counts as 1, the least
    /// sensitive choice that still detects large spikes).
    pub fn threshold(&self, velocity: f32, acceleration: f32) -> f32 {
        self.tau_h_min
            + self.k_hv * ratio(velocity, self.v_max)
            + self.k_ha * ratio(acceleration, self.a_max)
    }
}

impl Default for DetectorParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// `|x| / limit` clamped to `[0, 1]`, 1 for a NaN or a bad limit.
fn ratio(x: f32, limit: f32) -> f32 {
    let r = x.abs() / limit;
    if (0.0..=1.0).contains(&r) {
        r
    } else {
        1.0
    }
}

/// The detector's result for one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Detection {
    /// Per motor: `|I_HPF| > tau_HPF`.
    pub collision: [bool; 3],
    /// Per motor: the filtered current, mA (0 for a non-finite sample).
    pub filtered: [f32; 3],
    /// Per motor: the threshold, mA.
    pub threshold: [f32; 3],
}

/// The collision detector of three motors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detector {
    /// Its parameters.
    pub params: DetectorParams,
    filters: [Iir3State; 3],
    /// Per motor: the filter has seen a finite sample since the last reset.
    primed: [bool; 3],
}

impl Default for Detector {
    fn default() -> Self {
        Self::new(DetectorParams::DEFAULT)
    }
}

impl Detector {
    /// A detector at rest.
    pub const fn new(params: DetectorParams) -> Self {
        Self {
            params,
            filters: [Iir3State::ZERO; 3],
            primed: [false; 3],
        }
    }

    /// Resets the filters: the next sample of each motor starts it settled at that value.
    pub fn reset(&mut self) {
        self.filters = [Iir3State::ZERO; 3];
        self.primed = [false; 3];
    }

    /// Processes one sample of the three motor currents (mA) with the joints' speed (rad/s) and
    /// acceleration (rad/s^2) estimates.
    pub fn update(
        &mut self,
        currents_ma: &[f32; 3],
        velocity: &[f32; 3],
        acceleration: &[f32; 3],
    ) -> Detection {
        let mut out = Detection::default();
        let per_motor = self
            .filters
            .iter_mut()
            .zip(self.primed.iter_mut())
            .zip(currents_ma)
            .zip(velocity.iter().zip(acceleration));
        let results = out
            .collision
            .iter_mut()
            .zip(out.filtered.iter_mut())
            .zip(out.threshold.iter_mut());
        for ((((filter, primed), &current), (&v, &a)), ((collision, filtered), threshold)) in
            per_motor.zip(results)
        {
            *threshold = self.params.threshold(v, a);
            if current.is_finite() {
                if !*primed {
                    *filter = Iir3State::settled(&self.params.filter, current);
                    *primed = true;
                }
                let y = filter.update(&self.params.filter, current);
                *filtered = y;
                *collision = y.abs() > *threshold;
            } else {
                *filter = Iir3State::ZERO;
                *primed = false;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |H(e^{j 2 pi f})| in f64 from the coefficients.
    fn gain(c: &Iir3, f: f64) -> f64 {
        let w = 2.0 * core::f64::consts::PI * f;
        let eval = |coef: &[f64]| {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, c) in coef.iter().enumerate() {
                re += c * (w * k as f64).cos();
                im -= c * (w * k as f64).sin();
            }
            re.hypot(im)
        };
        let b: Vec<f64> = c.b.iter().map(|&x| f64::from(x)).collect();
        let a: Vec<f64> = [1.0]
            .into_iter()
            .chain(c.a.iter().map(|&x| f64::from(x)))
            .collect();
        eval(&b) / eval(&a)
    }

    #[test]
    fn paper_filter_frequency_response() {
        // Values of the printed transfer function, computed independently (Python, complex
        // arithmetic) to 4 digits.
        for (f, expected) in [
            (0.0, 0.0),
            (0.1, 0.0475),
            (0.25, 0.3329),
            (0.38, 0.9553),
            (0.5, 3.4817),
        ] {
            let g = gain(&PAPER_EQ12, f);
            assert!(
                (g - expected).abs() < 2e-4,
                "|H({f})| = {g}, expected {expected}"
            );
        }
        // High-pass: the gain rises monotonically from DC to Nyquist.
        let gains: Vec<f64> = (0..=100)
            .map(|i| gain(&PAPER_EQ12, i as f64 / 200.0))
            .collect();
        assert!(gains.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn filter_implementation_matches_the_transfer_function() {
        // Steady-state amplitude of a filtered sinusoid equals |H| at its frequency: fit
        // sin and cos over a window of whole periods (200 samples).
        for f in [0.05, 0.2, 0.3, 0.45] {
            let mut s = Iir3State::ZERO;
            let (mut sin_part, mut cos_part) = (0.0f64, 0.0f64);
            for k in 0..400 {
                let phase = 2.0 * core::f64::consts::PI * f * k as f64;
                let y = f64::from(s.update(&PAPER_EQ12, phase.sin() as f32));
                if k >= 200 {
                    sin_part += y * phase.sin() / 100.0;
                    cos_part += y * phase.cos() / 100.0;
                }
            }
            let amplitude = sin_part.hypot(cos_part);
            let g = gain(&PAPER_EQ12, f);
            assert!(
                (amplitude - g).abs() < 1e-4 * (1.0 + g),
                "f {f}: {amplitude} vs {g}"
            );
        }
    }

    #[test]
    fn polynomial_currents_of_degree_two_are_filtered_out() {
        // The printed numerator is (1 - z^-1)^3 to 4 digits, so a quadratic leaves a residue
        // proportional to the coefficients' rounding only.
        let mut s = Iir3State::ZERO;
        let mut last = f32::NAN;
        for k in 0..200 {
            let t = k as f32 * 0.025;
            last = s.update(&PAPER_EQ12, 150.0 + 40.0 * t + 8.0 * t * t);
        }
        assert!(last.abs() < 0.2, "{last}");
    }

    /// Deterministic uniform noise in `[-amplitude, amplitude]` (a 32-bit LCG).
    struct Noise(u32, f32);
    impl Noise {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((self.0 >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0) * self.1
        }
    }

    /// A synthetic motor: current = static load + friction/back-EMF term in speed + inertial
    /// term in acceleration + a smooth position-dependent gravity term + sensor noise.
    struct Motor {
        static_ma: f32,
        per_speed_ma: f32,
        per_accel_ma: f32,
        gravity_ma: f32,
        noise: Noise,
    }

    impl Motor {
        fn current(&mut self, p: &DetectorParams, theta: f32, v: f32, a: f32) -> f32 {
            self.static_ma
                + self.per_speed_ma * v / p.v_max
                + self.per_accel_ma * a / p.a_max
                + self.gravity_ma * theta.sin()
                + self.noise.next()
        }
    }

    fn motor(seed: u32) -> Motor {
        // Sizes of a mid-size servo carrying a light platform: 120 mA at rest, +30 mA at full
        // speed, +15 mA at full acceleration, 40 mA gravity swing, +-1.5 mA sensor noise.
        Motor {
            static_ma: 120.0,
            per_speed_ma: 30.0,
            per_accel_ma: 15.0,
            gravity_ma: 40.0,
            noise: Noise(seed, 1.5),
        }
    }

    /// Smooth back-and-forth motion that reaches full speed and full acceleration: `(theta, v,
    /// a)` per 25 ms step. The acceleration is a train of triangular pulses (jerk-limited, peak
    /// `a_max`, 7 steps, area exactly `v_max`), so the speed runs 0 -> v_max, cruises, -> 0,
    /// dwells, -> -v_max, cruises, -> 0, dwells.
    fn smooth_profile(p: &DetectorParams, steps: usize) -> Vec<(f32, f32, f32)> {
        let dt = 0.025;
        let pulse: Vec<f32> = [1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0]
            .iter()
            .map(|k| k / 4.0 * p.a_max)
            .collect();
        let neg: Vec<f32> = pulse.iter().map(|a| -a).collect();
        let cruise = [0.0f32; 10];
        let dwell = [0.0f32; 6];
        let cycle: Vec<f32> = [
            &pulse[..],
            &cruise,
            &neg,
            &dwell,
            &neg,
            &cruise,
            &pulse,
            &dwell,
        ]
        .concat();
        let (mut theta, mut v) = (2.0f32, 0.0f32);
        (0..steps)
            .map(|k| {
                let a = cycle[k % cycle.len()];
                v += a * dt;
                theta += v * dt;
                (theta, v, a)
            })
            .collect()
    }

    #[test]
    fn smooth_motion_at_full_speed_and_acceleration_is_not_a_collision() {
        let p = DetectorParams::DEFAULT;
        let profile = smooth_profile(&p, 800);
        assert!(profile.iter().any(|&(_, v, _)| v.abs() >= p.v_max * 0.999));
        assert!(profile.iter().any(|&(_, _, a)| a.abs() >= p.a_max * 0.999));
        let mut d = Detector::default();
        let mut motors = [motor(1), motor(2), motor(3)];
        let mut worst = 0.0f32;
        for (k, &(theta, v, a)) in profile.iter().enumerate() {
            let mut i = [0.0; 3];
            for (ij, m) in i.iter_mut().zip(&mut motors) {
                *ij = m.current(&p, theta, v, a);
            }
            let out = d.update(&i, &[v; 3], &[a; 3]);
            // Skip the start-up transient of the filter (the current jumps from 0 to 120 mA).
            if k >= 10 {
                assert_eq!(out.collision, [false; 3], "step {k}: {out:?}");
                for (y, t) in out.filtered.iter().zip(&out.threshold) {
                    worst = worst.max(y.abs() / t);
                }
            }
        }
        // Not trivially far below the threshold either: the test would notice a filter that
        // passes the inertial current steps.
        assert!(worst > 0.3 && worst < 1.0, "{worst}");
    }

    #[test]
    fn a_stall_spike_is_detected_within_two_steps() {
        let p = DetectorParams::DEFAULT;
        let profile = smooth_profile(&p, 200);
        let stall_at = 120;
        let mut d = Detector::default();
        let mut motors = [motor(4), motor(5), motor(6)];
        let mut first = None;
        for (k, &(theta, v, a)) in profile.iter().enumerate() {
            let mut i = [0.0; 3];
            for (j, (ij, m)) in i.iter_mut().zip(&mut motors).enumerate() {
                *ij = m.current(&p, theta, v, a);
                // Joint 3 hits an obstacle: the position loop drives the current up by 80 mA a
                // step while the joint stands still.
                if j == 2 && k >= stall_at {
                    *ij = m.current(&p, theta, 0.0, 0.0) + 80.0 * (k - stall_at + 1) as f32;
                }
            }
            // The speed and acceleration estimates still follow the command.
            let out = d.update(&i, &[v; 3], &[a; 3]);
            if k >= 10 && out.collision.iter().any(|&c| c) {
                assert_eq!(out.collision, [false, false, true], "step {k}");
                first.get_or_insert(k);
            }
        }
        let first = first.expect("stall not detected");
        assert!((stall_at..stall_at + 2).contains(&first), "{first}");
    }

    #[test]
    fn threshold_and_bad_samples() {
        let p = DetectorParams::DEFAULT;
        assert_eq!(p.threshold(0.0, 0.0), 6.7);
        assert!((p.threshold(3.0, -30.0) - (6.7 + 2.1 + 0.65)).abs() < 1e-6);
        // Ratios clamp at 1; NaN counts as 1.
        assert_eq!(p.threshold(100.0, 1e4), p.threshold(f32::NAN, f32::NAN));
        let mut d = Detector::default();
        // Switching on at 500 mA is not a collision; a jump of 500 mA is.
        let out = d.update(&[500.0, 500.0, 500.0], &[0.0; 3], &[0.0; 3]);
        assert_eq!(out.collision, [false; 3]);
        assert!(out.filtered.iter().all(|y| y.abs() < 1e-3), "{out:?}");
        let out = d.update(&[f32::NAN, f32::INFINITY, 1e3], &[0.0; 3], &[0.0; 3]);
        assert_eq!(out.collision, [false, false, true]);
        assert_eq!(&out.filtered[..2], &[0.0, 0.0]);
        // The filter of a motor that saw a NaN is clean afterwards.
        let out = d.update(&[0.0, 0.0, 1e3], &[0.0; 3], &[0.0; 3]);
        assert!(out.filtered[0] == 0.0 && out.filtered[1] == 0.0);
    }
}
