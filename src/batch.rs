//! The batch of trajectories: the one plain struct shared by `rollout` (which fills it),
//! `trpo` (which learns from it) and `metafeatures` (which describes it).
//!
//! Samples are stored row-major in flat vectors, trajectory after trajectory. Actions are the
//! *raw* Gaussian draws, before the environment clips them: ∇ log π and the p(a|s)
//! metafeatures both need the sampled value, not the applied one.

/// N trajectories of one policy in one task.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Observation size d_s.
    pub obs_dim: usize,
    /// Action size d_a.
    pub act_dim: usize,
    /// The horizon T the trajectories were cut at (for time features t/T).
    pub horizon: usize,
    /// The discount γ used in `returns`.
    pub gamma: f64,
    /// Observations, n × obs_dim.
    pub obs: Vec<f64>,
    /// Raw sampled actions (before clipping), n × act_dim.
    pub actions: Vec<f64>,
    /// Next observations, n × obs_dim.
    pub next_obs: Vec<f64>,
    /// Rewards, n.
    pub rewards: Vec<f64>,
    /// Time index of each sample inside its trajectory, n.
    pub timesteps: Vec<usize>,
    /// Whether the sample's transition terminated the episode (not a horizon cut), n.
    pub terminal: Vec<bool>,
    /// Offsets of the trajectories: trajectory i is samples `traj_starts[i]..traj_starts[i+1]`
    /// (length = trajectories + 1, first 0, last n).
    pub traj_starts: Vec<usize>,
    /// Discounted return Σ_t γ^t r_t of each trajectory.
    pub returns: Vec<f64>,
}

impl Batch {
    /// Number of samples n.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the batch has no sample.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Number of trajectories.
    pub fn trajectories(&self) -> usize {
        self.returns.len()
    }

    /// Observation of sample i.
    pub fn obs_row(&self, i: usize) -> &[f64] {
        &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// Raw action of sample i.
    pub fn action_row(&self, i: usize) -> &[f64] {
        &self.actions[i * self.act_dim..(i + 1) * self.act_dim]
    }

    /// Next observation of sample i.
    pub fn next_obs_row(&self, i: usize) -> &[f64] {
        &self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// Ĵ: the sample mean of the trajectory returns (0 for an empty batch).
    pub fn return_mean(&self) -> f64 {
        if self.returns.is_empty() {
            return 0.0;
        }
        self.returns.iter().sum::<f64>() / self.returns.len() as f64
    }

    /// The unbiased sample variance of the trajectory returns (0 with fewer than two).
    pub fn return_var(&self) -> f64 {
        let n = self.returns.len();
        if n < 2 {
            return 0.0;
        }
        let m = self.return_mean();
        self.returns.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / (n - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn return_statistics_match_hand_values() {
        let b = Batch {
            returns: vec![1.0, 2.0, 6.0],
            ..Batch::default()
        };
        assert_eq!(b.return_mean(), 3.0);
        assert_eq!(b.return_var(), 7.0); // ((−2)² + (−1)² + 3²) / 2
    }
}
