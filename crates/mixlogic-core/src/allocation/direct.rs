//! Direction-preserving direct allocation (Durham, "Constrained control allocation", JGCD
//! 1993), as a linear program: maximize λ subject to A_F·u = λ·r, −1 ≤ u ≤ 1, λ ≥ 0, with
//! r = d − disturbance the demand on the free outputs F.

use super::allocator::Progress;
use super::tolerances::ATTAINABLE_SCALE_SLACK;
use super::{Allocation, AllocationError, Allocator, Method};

impl Allocator {
    /// Direct allocation of `demand`.
    ///
    /// - λ* < 1: the demand is beyond the attainable set; the answer is the linear
    ///   program's u*, which achieves λ*·r, the boundary point of the attainable set along r
    ///   (the achieved acceleration is disturbance + λ*·r: the direction of r is kept).
    /// - λ* ≥ 1: r is attainable and met exactly. Among the exact commands the answer is the
    ///   weighted pseudo-inverse's u_p = Kn_w·r when it is admissible (so that `direct` agrees
    ///   with Kmix wherever Kmix works); otherwise the point of the segment from u_p to the
    ///   admissible u_e = u*/λ* nearest u_p, u = (1 − t)·u_p + t·u_e with the least t ∈ [0, 1]
    ///   inside the box. Both ends achieve r, so every point between does.
    ///
    /// `demand_scale` reports λ* (+∞ for r = 0); one iteration (the linear program).
    pub fn direct(&self, demand: &[f64]) -> Result<Allocation, AllocationError> {
        let remaining = self.remaining_demand(demand)?;
        let (scale, optimal) = self.largest_multiple(&remaining)?;
        let attainable = scale >= 1.0 - ATTAINABLE_SCALE_SLACK;
        let commands = if attainable {
            let linear = self.linear_commands(&remaining);
            let exact: Vec<f64> = if scale.is_finite() {
                optimal.iter().map(|u| u / scale.max(1.0)).collect()
            } else {
                vec![0.0; optimal.len()]
            };
            let blend = linear
                .iter()
                .zip(&exact)
                .map(|(&p, &e)| segment_entry(p, e))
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
            &commands,
            Progress {
                iterations: 1,
                converged: true,
                attainable: Some(attainable),
                demand_scale: Some(scale),
                warm_start: None,
            },
        )
    }
}

/// The least t ∈ [0, 1] with |(1 − t)·p + t·e| ≤ 1, given |e| ≤ 1.
fn segment_entry(p: f64, e: f64) -> f64 {
    if p > 1.0 {
        ((p - 1.0) / (p - e)).clamp(0.0, 1.0)
    } else if p < -1.0 {
        ((-1.0 - p) / (e - p)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::segment_entry;

    #[test]
    fn segment_entry_finds_the_crossing() {
        assert!((segment_entry(3.0, 0.0) - 2.0 / 3.0).abs() < 1e-15);
        assert!((segment_entry(-2.0, 1.0) - 1.0 / 3.0).abs() < 1e-15);
        assert!(segment_entry(0.5, -1.0).abs() < 1e-15);
    }
}
