//! Direction-preserving direct allocation (Durham, "Constrained control allocation", JGCD
//! 1993), as a linear program: maximize λ subject to A_F·u = A_F·u₀ + λ·(r − A_F·u₀) inside
//! the box, λ ≥ 0, with r = d − disturbance the demand on the free outputs F and u₀ the
//! reference command of the setting (0; the previous command under rate limits, which makes
//! it Durham's allocation of the demand's change from the previous frame).

use super::allocator::SolverOutcome;
use super::limits::Setting;
use super::tolerances::ATTAINABLE_SCALE_SLACK;
use super::{Allocation, AllocationError, Allocator, Method};

impl Allocator {
    /// Direct allocation of `demand` within `setting`.
    ///
    /// - λ* < 1: the demand is beyond the attainable set; the answer is the linear
    ///   program's u*, which achieves A_F·u₀ + λ*·(r − A_F·u₀), the boundary point of the
    ///   attainable set on the segment from the reference's accelerations towards r (for
    ///   u₀ = 0 the direction of r is kept).
    /// - λ* ≥ 1: r is attainable and met exactly. Among the exact commands the answer is the
    ///   minimum-effort one about the preferred command, u_l = u_p + Kn_w·(r − A_F·u_p), when
    ///   it lies in the box (so that `direct` agrees with Kmix wherever Kmix works);
    ///   otherwise the point of the segment from u_l to the admissible
    ///   u_e = u₀ + (u* − u₀)/λ* nearest u_l, u = (1 − t)·u_l + t·u_e with the least
    ///   t ∈ [0, 1] inside the box. Both ends achieve r, so every point between does.
    ///
    /// `demand_scale` reports λ* (+∞ when r = A_F·u₀); one iteration (the linear program).
    pub fn direct(&self, demand: &[f64], setting: &Setting) -> Result<Allocation, AllocationError> {
        let remaining = self.remaining_demand(demand)?;
        let (scale, optimal) = self.largest_multiple(&remaining, setting)?;
        let attainable = scale >= 1.0 - ATTAINABLE_SCALE_SLACK;
        let commands = if attainable {
            let linear = self.linear_commands_about(&remaining, &setting.preferred);
            let reference: Vec<f64> = self.free.iter().map(|&i| setting.reference[i]).collect();
            let exact: Vec<f64> = if scale.is_finite() {
                optimal
                    .iter()
                    .zip(&reference)
                    .map(|(u, u0)| u0 + (u - u0) / scale.max(1.0))
                    .collect()
            } else {
                reference
            };
            let blend = self
                .free
                .iter()
                .zip(linear.iter().zip(&exact))
                .map(|(&i, (&p, &e))| {
                    segment_entry(p, e, setting.limits.lower[i], setting.limits.upper[i])
                })
                .fold(0.0, f64::max);
            linear
                .iter()
                .zip(&exact)
                .map(|(p, e)| (1.0 - blend) * p + blend * e)
                .collect()
        } else {
            optimal
        };
        self.answer(
            Method::Direct,
            demand,
            setting,
            &commands,
            SolverOutcome {
                iterations: 1,
                converged: true,
                kkt_residual: None,
                demand_scale: Some(scale),
                warm_start: None,
            },
        )
    }
}

/// The least t ∈ [0, 1] with (1 − t)·p + t·e within [lower, upper], given e within it.
fn segment_entry(p: f64, e: f64, lower: f64, upper: f64) -> f64 {
    if p > upper {
        ((p - upper) / (p - e)).clamp(0.0, 1.0)
    } else if p < lower {
        ((lower - p) / (e - p)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::segment_entry;

    #[test]
    fn segment_entry_finds_the_crossing() {
        assert!((segment_entry(3.0, 0.0, -1.0, 1.0) - 2.0 / 3.0).abs() < 1e-15);
        assert!((segment_entry(-2.0, 1.0, -1.0, 1.0) - 1.0 / 3.0).abs() < 1e-15);
        assert!(segment_entry(0.5, -1.0, -1.0, 1.0).abs() < 1e-15);
        // A one-sided output (a jet): p = −0.5 below its lower bound 0, e = 0.5.
        assert!((segment_entry(-0.5, 0.5, 0.0, 1.0) - 0.5).abs() < 1e-15);
    }
}
