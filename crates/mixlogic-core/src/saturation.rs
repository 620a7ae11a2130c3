//! What Kmix does with a given demand once effector limits are taken into account.

use super::mixing::Mixing;
use super::tolerances::SATURATION_SLACK;

/// The saturation check of one demand vector.
#[derive(Debug, Clone, PartialEq)]
pub struct SaturationCheck {
    /// The demand, per DOF in canonical order.
    pub demand: Vec<f64>,
    /// Kmix·demand: the linear commands, rad or fraction, before any clipping.
    pub commands: Vec<f64>,
    /// |Kn·demand| per output: the command as a share of its limit (1 = at the limit).
    pub utilization: Vec<f64>,
    /// Outputs (row indices) whose utilization exceeds 1 (by more than [`SATURATION_SLACK`]).
    pub saturated: Vec<usize>,
    /// The factor by which the demand can be scaled before the first output reaches its
    /// limit, 1 / max utilization; `None` for a zero demand (no limit is ever reached).
    pub scale_to_first_saturation: Option<f64>,
    /// A·clip(Kn·demand, −1, 1): the accelerations actually achieved once every command is
    /// held at its limit, per DOF in canonical order.
    pub achieved: Vec<f64>,
}

impl Mixing {
    /// Checks `demand` as the linear law u = base + Kn·demand serves it after a
    /// reconfiguration: `base` holds one normalized command per output
    /// ([`Reconfiguration::base_command`](crate::allocation::Reconfiguration::base_command):
    /// failed outputs at their held position, free ones at the offset cancelling the stuck
    /// outputs' disturbance). The commands are δmax·u, the achieved accelerations
    /// A·clip(u, −1, 1) (the stuck outputs' disturbance included), and the scale to the first
    /// saturation is the largest s ≥ 0 with every |base_i + s·(Kn·demand)_i| ≤ 1.
    pub fn saturation_about(&self, demand: &[f64], base: &[f64]) -> SaturationCheck {
        let kn = &self.normalized;
        let (n, m) = kn.shape();
        debug_assert_eq!(demand.len(), m);
        debug_assert_eq!(base.len(), n);
        let linear: Vec<f64> = (0..n)
            .map(|i| (0..m).map(|j| kn[(i, j)] * demand[j]).sum())
            .collect();
        let normalized: Vec<f64> = linear.iter().zip(base).map(|(v, b)| b + v).collect();
        let utilization: Vec<f64> = normalized.iter().map(|u| u.abs()).collect();
        let scale = linear
            .iter()
            .zip(base)
            .filter(|(v, _)| **v != 0.0)
            .map(|(v, b)| ((1.0 - v.signum() * b) / v.abs()).max(0.0))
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
        let utilization: Vec<f64> = normalized.iter().map(|u| u.abs()).collect();
        let peak = utilization.iter().copied().fold(0.0, f64::max);
        self.check(
            demand,
            normalized,
            utilization,
            (peak > 0.0).then(|| 1.0 / peak),
        )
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
            .zip(&self.effectiveness.outputs)
            .map(|(u, output)| u * output.max)
            .collect();
        let saturated = (0..n)
            .filter(|&i| utilization[i] > 1.0 + SATURATION_SLACK)
            .collect();
        let achieved = (0..m)
            .map(|row| {
                (0..n)
                    .map(|i| a[(row, i)] * normalized[i].clamp(-1.0, 1.0))
                    .sum()
            })
            .collect();
        SaturationCheck {
            demand: demand.to_vec(),
            commands,
            utilization,
            saturated,
            scale_to_first_saturation,
            achieved,
        }
    }
}
