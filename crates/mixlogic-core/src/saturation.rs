//! What Kmix does with a given demand once effector limits are taken into account.

use super::effectiveness::Output;
use super::mixing::Mixing;
use super::tolerances::{SATURATION_SLACK, is_round_off};

/// The saturation check of one demand vector.
#[derive(Debug, Clone, PartialEq)]
pub struct SaturationCheck {
    /// The demand, per DOF in canonical order.
    pub demand: Vec<f64>,
    /// Kmix·demand: the linear commands, rad or fraction, before any clipping.
    pub commands: Vec<f64>,
    /// Per output, the command as a share of the limit on its side: u/upper for u > 0,
    /// u/lower for u < 0 (|Kn·demand| for symmetric limits; 1 = at the limit); +∞ for a
    /// command toward a limit of 0 (a jet asked to pull); 0 for a command of round-off size
    /// beside the largest ([`crate::tolerances::is_round_off`]).
    pub utilization: Vec<f64>,
    /// Outputs (row indices) whose utilization exceeds 1 (by more than [`SATURATION_SLACK`]).
    pub saturated: Vec<usize>,
    /// Per saturated output (in the order of `saturated`), whether it passed its lower limit
    /// (otherwise its upper one).
    pub saturated_low: Vec<bool>,
    /// The factor by which the demand can be scaled before the first output reaches its
    /// limit, 1 / max utilization; `None` for a zero demand (no limit is ever reached).
    pub scale_to_first_saturation: Option<f64>,
    /// A·clip(Kn·demand, lower, upper): the accelerations actually achieved once every
    /// command is held at its limit, per DOF in canonical order.
    pub achieved: Vec<f64>,
}

impl Mixing {
    /// Checks `demand` as the linear law u = base + Kn·demand serves it after a
    /// reconfiguration: `base` holds one normalized command per output
    /// ([`Reconfiguration::base_command`](crate::allocation::Reconfiguration::base_command):
    /// failed outputs at their held position, free ones at the offset cancelling the stuck
    /// outputs' disturbance). The commands are δscale·u, the achieved accelerations
    /// A·clip(u, lower, upper) (the stuck outputs' disturbance included), and the scale to
    /// the first saturation is the largest s ≥ 0 with every base_i + s·(Kn·demand)_i within
    /// [lower_i, upper_i]: 0 when the base itself lies outside some output's limits (by more
    /// than [`SATURATION_SLACK`]), as the offset that cancels a stuck output's disturbance
    /// can, whatever the demand.
    pub fn saturation_about(&self, demand: &[f64], base: &[f64]) -> SaturationCheck {
        let kn = &self.normalized;
        let (n, m) = kn.shape();
        debug_assert_eq!(demand.len(), m);
        debug_assert_eq!(base.len(), n);
        let linear: Vec<f64> = (0..n)
            .map(|i| (0..m).map(|j| kn[(i, j)] * demand[j]).sum())
            .collect();
        let normalized: Vec<f64> = linear.iter().zip(base).map(|(v, b)| b + v).collect();
        let utilization = self.utilization(&normalized);
        let outputs: &[Output] = &self.effectiveness.outputs;
        let peak = linear.iter().fold(0.0_f64, |peak, v| peak.max(v.abs()));
        let base_outside = base.iter().zip(outputs).any(|(b, output)| {
            *b < output.bounds.lower - SATURATION_SLACK
                || *b > output.bounds.upper + SATURATION_SLACK
        });
        if base_outside {
            return self.check(demand, normalized, utilization, Some(0.0));
        }
        let scale = linear
            .iter()
            .zip(base.iter().zip(outputs))
            .filter(|(v, _)| **v != 0.0 && !is_round_off(**v, peak, n))
            .map(|(v, (b, output))| {
                let bound = if *v > 0.0 {
                    output.bounds.upper
                } else {
                    output.bounds.lower
                };
                ((bound - b) / v).max(0.0)
            })
            .fold(None, |least: Option<f64>, s| {
                Some(least.map_or(s, |known| known.min(s)))
            });
        self.check(demand, normalized, utilization, scale)
    }

    /// Checks `demand` (per DOF, canonical order; its length is the number of DOFs).
    pub fn saturation(&self, demand: &[f64]) -> SaturationCheck {
        let kn = &self.normalized;
        let (n, m) = kn.shape();
        debug_assert_eq!(demand.len(), m);
        let normalized: Vec<f64> = (0..n)
            .map(|i| (0..m).map(|j| kn[(i, j)] * demand[j]).sum())
            .collect();
        let utilization = self.utilization(&normalized);
        let peak = utilization.iter().copied().fold(0.0, f64::max);
        self.check(
            demand,
            normalized,
            utilization,
            (peak > 0.0).then(|| 1.0 / peak),
        )
    }

    /// Per output, u as a share of the limit on its side (see
    /// [`SaturationCheck::utilization`]); a command that is round-off beside the largest
    /// heads for neither limit.
    fn utilization(&self, normalized: &[f64]) -> Vec<f64> {
        let peak = normalized.iter().fold(0.0_f64, |peak, u| peak.max(u.abs()));
        normalized
            .iter()
            .zip(self.effectiveness.outputs.iter())
            .map(|(&u, output)| {
                if is_round_off(u, peak, normalized.len()) {
                    return 0.0;
                }
                let bounds = output.bounds;
                // Both quotients are ≥ 0; abs() makes a limit of 0 of either sign give +∞
                // (−0.2 / +0.0 is −∞), so that 0 and −0.0, one cache key, are one answer.
                if u > 0.0 {
                    (u / bounds.upper).abs()
                } else if u < 0.0 {
                    (u / bounds.lower).abs()
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The check of `demand` from its normalized commands.
    fn check(
        &self,
        demand: &[f64],
        normalized: Vec<f64>,
        utilization: Vec<f64>,
        scale_to_first_saturation: Option<f64>,
    ) -> SaturationCheck {
        let a = &self.effectiveness.matrix;
        let (n, m) = self.normalized.shape();
        let commands = normalized
            .iter()
            .zip(self.effectiveness.outputs.iter())
            .map(|(u, output)| u * output.max)
            .collect();
        let outputs: &[Output] = &self.effectiveness.outputs;
        let saturated: Vec<usize> = (0..n)
            .filter(|&i| utilization[i] > 1.0 + SATURATION_SLACK)
            .collect();
        let saturated_low = saturated.iter().map(|&i| normalized[i] < 0.0).collect();
        let achieved = (0..m)
            .map(|row| {
                (0..n)
                    .map(|i| {
                        let bounds = outputs[i].bounds;
                        a[(row, i)] * normalized[i].clamp(bounds.lower, bounds.upper)
                    })
                    .sum()
            })
            .collect();
        SaturationCheck {
            demand: demand.to_vec(),
            commands,
            utilization,
            saturated,
            saturated_low,
            scale_to_first_saturation,
            achieved,
        }
    }
}
