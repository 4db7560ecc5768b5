//! Rest-to-rest time scaling of a move under velocity and acceleration limits: how far along
//! its path a move is at each instant.
//!
//! The speed rises along a half cosine for `ramp` seconds, cruises at the top speed and falls
//! the same way, so the acceleration is continuous and is zero at both ends (a bounded jerk).
//! At the same top speed, min-jerk (whose peak speed is 1.875 × its mean) takes 1.875 × the
//! distance over the speed; this takes the distance over the speed plus one ramp.

use std::f64::consts::PI;

/// A move's time scaling: [`Scaling::at`] maps time to the fraction of the path covered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    /// Duration of the move (s).
    pub duration: f64,
    /// Duration of each of the speed-up and the slow-down (s), at most half of `duration`.
    pub ramp: f64,
}

/// One axis of a move: its distance (m or rad, any sign), top speed and top acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    pub distance: f64,
    pub speed: f64,
    pub accel: f64,
}

impl Scaling {
    /// The fastest common scaling that moves every axis its distance within its speed and
    /// acceleration, lasting at least `min` seconds. Axes that do not move (or have no
    /// positive limit) set nothing.
    pub fn fastest(axes: &[Axis], min: f64) -> Scaling {
        let moving: Vec<(f64, f64, f64)> = axes
            .iter()
            .map(|a| (a.distance.abs(), a.speed, a.accel))
            .filter(|(d, v, a)| *d > 1e-12 && *v > 0.0 && *a > 0.0)
            .collect();
        let min = min.max(0.0);
        if moving.is_empty() {
            return Scaling { duration: min, ramp: min / 2.0 };
        }
        // Every axis at its top speed: the longest ramp any axis needs, then the slowest
        // axis's cruise. An axis moving `d` in `(T, Ta)` peaks at `d / (T - Ta)` in speed and
        // at `d π / (2 Ta (T - Ta))` in acceleration, both within its limits here.
        let ramp = moving.iter().map(|(_, v, a)| PI * v / (2.0 * a)).fold(0.0, f64::max);
        let cruise = moving.iter().map(|(d, v, _)| d / v).fold(0.0, f64::max);
        let (mut duration, mut ramp) = if cruise >= ramp {
            (cruise + ramp, ramp)
        } else {
            // Too short to reach the top speed: two ramps, each long enough for every axis.
            let r = moving
                .iter()
                .map(|(d, v, a)| (PI * d / (2.0 * a)).sqrt().max(d / v))
                .fold(0.0, f64::max);
            (2.0 * r, r)
        };
        if duration < min {
            ramp *= min / duration;
            duration = min;
        }
        Scaling { duration, ramp }
    }

    /// The fraction of the path covered at time `t` (clamped to `[0, duration]`): 0 at the
    /// start, 1 at the end, non-decreasing.
    pub fn at(&self, t: f64) -> f64 {
        let (total, ramp) = (self.duration, self.ramp.min(self.duration / 2.0));
        if total <= 0.0 {
            return 1.0;
        }
        if ramp <= 0.0 {
            return (t / total).clamp(0.0, 1.0);
        }
        let t = t.clamp(0.0, total);
        // Normalised cruise speed: the path is 1 long.
        let v = 1.0 / (total - ramp);
        let rising = |t: f64| v * (t / 2.0 - ramp / (2.0 * PI) * (PI * t / ramp).sin());
        let s = if t <= ramp {
            rising(t)
        } else if t < total - ramp {
            v * (ramp / 2.0 + t - ramp)
        } else {
            1.0 - rising(total - t)
        };
        s.clamp(0.0, 1.0)
    }

    /// The path fractions at `n + 1` evenly spaced instants from the start to the end.
    pub fn samples(&self, n: usize) -> impl Iterator<Item = f64> + '_ {
        let n = n.max(1);
        (0..=n).map(move |k| self.at(self.duration * k as f64 / n as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(distance: f64, speed: f64, accel: f64) -> Axis {
        Axis { distance, speed, accel }
    }

    /// Peak speed and acceleration of `d · s(t)`, by finite differences.
    fn peaks(s: &Scaling, d: f64) -> (f64, f64) {
        let h = 1e-4;
        let n = (s.duration / h) as usize;
        let x: Vec<f64> = (0..=n).map(|k| d * s.at(k as f64 * h)).collect();
        let v: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]) / h).collect();
        let a: Vec<f64> = v.windows(2).map(|w| (w[1] - w[0]) / h).collect();
        let max = |xs: &[f64]| xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        (max(&v), max(&a))
    }

    #[test]
    fn a_long_move_cruises_at_its_top_speed_within_its_acceleration() {
        let s = Scaling::fastest(&[axis(2.0, 1.0, 5.0)], 0.3);
        let ramp = PI * 1.0 / 10.0;
        assert!((s.ramp - ramp).abs() < 1e-12);
        assert!((s.duration - (2.0 + ramp)).abs() < 1e-12);
        let (v, a) = peaks(&s, 2.0);
        assert!((v - 1.0).abs() < 1e-3, "peak speed {v}");
        assert!(a <= 5.0 + 1e-2 && a > 4.9, "peak acceleration {a}");
        // Against min-jerk at the same top speed: 1.875 × 2 s.
        assert!(s.duration < 0.65 * 1.875 * 2.0);
    }

    #[test]
    fn a_short_move_stays_within_both_limits_and_ends_at_rest() {
        for d in [1e-3, 0.01, 0.05, 0.2] {
            let s = Scaling::fastest(&[axis(d, 1.0, 5.0)], 0.0);
            let (v, a) = peaks(&s, d);
            assert!(v <= 1.0 + 1e-3, "d {d}: peak speed {v}");
            assert!(a <= 5.0 + 1e-2, "d {d}: peak acceleration {a}");
            assert_eq!(s.at(0.0), 0.0);
            assert!((s.at(s.duration) - 1.0).abs() < 1e-12);
            let end_speed = (s.at(s.duration) - s.at(s.duration - 1e-5)) / 1e-5;
            assert!(end_speed.abs() < 1e-2 * v.max(1e-9) + 1e-6, "d {d}: end speed {end_speed}");
        }
    }

    #[test]
    fn every_axis_keeps_its_own_limits_on_the_common_scaling() {
        let axes = [axis(2.0, 1.0, 7.5), axis(-0.5, 1.0, 3.75), axis(1.5, 1.3, 10.0)];
        let s = Scaling::fastest(&axes, 0.3);
        for a in axes {
            let (v, acc) = peaks(&s, a.distance);
            assert!(v <= a.speed + 1e-3, "{a:?}: peak speed {v}");
            assert!(acc <= a.accel + 1e-2, "{a:?}: peak acceleration {acc}");
        }
    }

    #[test]
    fn the_path_fraction_is_monotone_and_the_minimum_duration_holds() {
        let s = Scaling::fastest(&[axis(0.001, 1.0, 5.0)], 0.3);
        assert!((s.duration - 0.3).abs() < 1e-12);
        let xs: Vec<f64> = s.samples(300).collect();
        assert_eq!(xs.len(), 301);
        assert!(xs.windows(2).all(|w| w[1] >= w[0]));
        assert_eq!(xs[0], 0.0);
        assert!((xs[300] - 1.0).abs() < 1e-12);
        let still = Scaling::fastest(&[axis(0.0, 1.0, 5.0)], 0.5);
        assert_eq!(still.duration, 0.5);
        assert_eq!(still.at(0.5), 1.0);
    }
}
