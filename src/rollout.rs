//! N trajectories of a Gaussian policy in one task → a [`Batch`]; and the inspection CSV of
//! such a batch (the `trmeta rollout` command's output).
//!
//! **Lockstep.** The N environments advance together, one time step at a time, so the policy
//! mean is one batched forward pass (a matrix product) over the still-running environments per
//! step. Finished trajectories drop out of the pass.
//!
//! **Random streams.** Before anything else, one child stream per trajectory is split off the
//! caller's `rng`, in trajectory order. Trajectory i draws only from its own stream: its reset,
//! then per step its action noise z (act_dim normals, a = mean + exp(log_std)·z) followed by
//! the environment's noise. A trajectory therefore does not depend on how lockstep is
//! organised nor on how many trajectories run beside it: the first 4 trajectories of a batch
//! of 8 equal a batch of 4 drawn from the same `rng`.
//!
//! **Raw actions.** The batch stores the raw Gaussian draws; the environment clips them
//! (`Env::clip_action_into`) when it steps. A NaN mean gives NaN raw actions: the environment
//! applies its lower action bound (deterministically, no panic) and the NaN stays in the batch
//! for the learner to detect and report.
//!
//! This room knows nothing of specs or files.

use crate::batch::Batch;
use crate::env::Env;
use crate::policy::Policy;
use crate::rng::Rng;

/// Runs `trajectories` episodes of at most `horizon` steps of `policy` in `env`, in lockstep,
/// and returns them as a batch (see the module doc for the random streams).
///
/// # Panics
/// If the policy was built for another observation or action size than `env`'s (a programming
/// error: policies are built from `env.obs_dim()` / `env.act_dim()`).
pub fn rollout(
    env: &Env,
    policy: &Policy,
    trajectories: usize,
    horizon: usize,
    gamma: f64,
    rng: &mut Rng,
) -> Batch {
    assert_eq!(
        (policy.obs_dim(), policy.act_dim()),
        (env.obs_dim(), env.act_dim()),
        "rollout: policy (obs_dim, act_dim) does not match the {} environment",
        env.name()
    );
    rollout_with_mean(
        env,
        |obs, out| policy.mean(obs, out),
        policy.log_std(),
        trajectories,
        horizon,
        gamma,
        rng,
    )
}

/// [`rollout`] for any batched mean function: `mean_fn(obs, out)` maps k observations
/// (k × obs_dim, row-major) to k action means (k × act_dim); the Gaussian's standard deviation
/// is exp(`log_std`) per action dimension.
pub fn rollout_with_mean<F>(
    env: &Env,
    mut mean_fn: F,
    log_std: &[f64],
    trajectories: usize,
    horizon: usize,
    gamma: f64,
    rng: &mut Rng,
) -> Batch
where
    F: FnMut(&[f64], &mut [f64]),
{
    let (dx, ds, da) = (env.state_dim(), env.obs_dim(), env.act_dim());
    assert_eq!(log_std.len(), da, "rollout: log_std has the wrong size");
    let n = trajectories;
    let mut streams: Vec<Rng> = (0..n).map(|_| rng.split()).collect();
    let std: Vec<f64> = log_std.iter().map(|&l| libm::exp(l)).collect();

    // Sample slot of trajectory i at time t: i·horizon + t. Compacted at the end.
    let slots = n * horizon;
    let mut obs = vec![0.0; slots * ds];
    let mut actions = vec![0.0; slots * da];
    let mut next_obs = vec![0.0; slots * ds];
    let mut rewards = vec![0.0; slots];
    let mut terminal = vec![false; slots];
    let mut lengths = vec![0usize; n];

    // The batch stores observations; the environment steps its state.
    let mut state = vec![0.0; n * dx];
    for (i, stream) in streams.iter_mut().enumerate() {
        env.reset_into(stream, &mut state[i * dx..(i + 1) * dx]);
    }
    let mut next_state = vec![0.0; dx];
    let mut alive: Vec<usize> = if horizon > 0 {
        (0..n).collect()
    } else {
        Vec::new()
    };
    let mut obs_alive = vec![0.0; n * ds];
    let mut mean_alive = vec![0.0; n * da];

    for t in 0..horizon {
        if alive.is_empty() {
            break;
        }
        let k = alive.len();
        for (j, &i) in alive.iter().enumerate() {
            env.observe_into(
                &state[i * dx..(i + 1) * dx],
                &mut obs_alive[j * ds..(j + 1) * ds],
            );
        }
        mean_fn(&obs_alive[..k * ds], &mut mean_alive[..k * da]);
        for (j, &i) in alive.iter().enumerate() {
            let slot = i * horizon + t;
            let stream = &mut streams[i];
            let action = &mut actions[slot * da..(slot + 1) * da];
            for (d, a) in action.iter_mut().enumerate() {
                *a = mean_alive[j * da + d] + std[d] * stream.normal();
            }
            obs[slot * ds..(slot + 1) * ds].copy_from_slice(&obs_alive[j * ds..(j + 1) * ds]);
            let s = &mut state[i * dx..(i + 1) * dx];
            let (reward, done) = env.step_into(s, action, stream, &mut next_state);
            env.observe_into(&next_state, &mut next_obs[slot * ds..(slot + 1) * ds]);
            rewards[slot] = reward;
            terminal[slot] = done;
            lengths[i] = t + 1;
            s.copy_from_slice(&next_state);
        }
        alive.retain(|&i| !terminal[i * horizon + t]);
    }

    // Compact the slots trajectory after trajectory (destinations never pass their sources).
    let mut traj_starts = Vec::with_capacity(n + 1);
    traj_starts.push(0);
    let mut timesteps = Vec::with_capacity(lengths.iter().sum());
    let mut returns = Vec::with_capacity(n);
    for (i, &len) in lengths.iter().enumerate() {
        let (src, dst) = (i * horizon, traj_starts[i]);
        obs.copy_within(src * ds..(src + len) * ds, dst * ds);
        next_obs.copy_within(src * ds..(src + len) * ds, dst * ds);
        actions.copy_within(src * da..(src + len) * da, dst * da);
        rewards.copy_within(src..src + len, dst);
        terminal.copy_within(src..src + len, dst);
        timesteps.extend(0..len);
        let (mut ret, mut discount) = (0.0, 1.0);
        for &r in &rewards[dst..dst + len] {
            ret += discount * r;
            discount *= gamma;
        }
        returns.push(ret);
        traj_starts.push(dst + len);
    }
    let total = traj_starts[n];
    obs.truncate(total * ds);
    next_obs.truncate(total * ds);
    actions.truncate(total * da);
    rewards.truncate(total);
    terminal.truncate(total);

    Batch {
        obs_dim: ds,
        act_dim: da,
        horizon,
        gamma,
        obs,
        actions,
        next_obs,
        rewards,
        timesteps,
        terminal,
        traj_starts,
        returns,
    }
}

/// The inspection CSV of a batch collected in `env` (the `trmeta rollout` output).
///
/// Format (stable; one line each, `\n`-terminated):
/// 1. `# task: kind=<env> <param>=<value> …` — every task parameter, in the env's fixed order;
/// 2. the header `episode,t,<obs…>,action,applied_action,reward,<next_obs…>,done`, where
///    `<obs…>` are the env's observation names (elikoeidis `s`; minigolf `distance`; cartpole
///    `x,x_dot,theta,theta_dot`) and `<next_obs…>` the same names prefixed `next_`; an env with
///    several action components would write `action_0,…` and `applied_action_0,…`;
/// 3. one row per step, trajectories in batch order: `episode` the trajectory index from 0,
///    `t` the time step from 0, `action` the raw sampled action, `applied_action` the clipped
///    one the environment used, `done` `true` when the environment ended the episode on that
///    step (`false` on a horizon cut).
///
/// Floats are written with Rust's `{}` Display, the shortest string that parses back to the
/// same f64 (`NaN`, `inf`, `-inf` for non-finite values).
pub fn inspection_csv(env: &Env, batch: &Batch) -> String {
    let mut out = format!("# task: {}\n", env.describe());
    let names = env.obs_names();
    let mut header: Vec<String> = vec!["episode".into(), "t".into()];
    header.extend(names.iter().map(|s| s.to_string()));
    let action_names = |prefix: &str| -> Vec<String> {
        if batch.act_dim == 1 {
            vec![prefix.to_string()]
        } else {
            (0..batch.act_dim)
                .map(|d| format!("{prefix}_{d}"))
                .collect()
        }
    };
    header.extend(action_names("action"));
    header.extend(action_names("applied_action"));
    header.push("reward".into());
    header.extend(names.iter().map(|s| format!("next_{s}")));
    header.push("done".into());
    out.push_str(&header.join(","));
    out.push('\n');

    for episode in 0..batch.trajectories() {
        for i in batch.traj_starts[episode]..batch.traj_starts[episode + 1] {
            let mut row: Vec<String> = vec![episode.to_string(), batch.timesteps[i].to_string()];
            row.extend(batch.obs_row(i).iter().map(|v| v.to_string()));
            let raw = batch.action_row(i);
            row.extend(raw.iter().map(|v| v.to_string()));
            row.extend(env.clip_action(raw).iter().map(|v| v.to_string()));
            row.push(batch.rewards[i].to_string());
            row.extend(batch.next_obs_row(i).iter().map(|v| v.to_string()));
            row.push(batch.terminal[i].to_string());
            out.push_str(&row.join(","));
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvKind;

    /// A state-dependent linear mean, a_j = w · obs_j + b (a stand-in for a policy).
    fn linear(w: &[f64], b: f64) -> impl Fn(&[f64], &mut [f64]) {
        let w = w.to_vec();
        move |obs: &[f64], out: &mut [f64]| {
            let ds = w.len();
            for (j, a) in out.iter_mut().enumerate() {
                let o = &obs[j * ds..(j + 1) * ds];
                *a = b + o.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>();
            }
        }
    }

    fn cartpole_batch(n: usize, seed: u64) -> (Env, Batch) {
        let env = Env::default_task(EnvKind::Cartpole);
        // A weak, noisy controller so that episodes end at different times.
        let mean = linear(&[0.1, 0.0, 1.0, 0.2], 0.0);
        let batch = rollout_with_mean(&env, mean, &[0.0], n, 200, 0.99, &mut Rng::new(seed));
        (env, batch)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn batch_shapes_and_offsets_are_consistent() {
        for kind in EnvKind::ALL {
            let env = Env::default_task(kind);
            let horizon = 25;
            let b = rollout_with_mean(
                &env,
                linear(&[0.3; 4][..env.obs_dim()], 1.0),
                &[0.0],
                6,
                horizon,
                0.9,
                &mut Rng::new(11),
            );
            let n = b.len();
            assert_eq!(
                (b.obs_dim, b.act_dim, b.horizon, b.gamma),
                (env.obs_dim(), 1, 25, 0.9)
            );
            assert_eq!(b.obs.len(), n * b.obs_dim);
            assert_eq!(b.next_obs.len(), n * b.obs_dim);
            assert_eq!(b.actions.len(), n * b.act_dim);
            assert_eq!((b.timesteps.len(), b.terminal.len()), (n, n));
            assert_eq!(b.traj_starts.len(), 7);
            assert_eq!((b.traj_starts[0], b.traj_starts[6]), (0, n));
            assert_eq!(b.trajectories(), 6);
            for e in 0..6 {
                let (start, end) = (b.traj_starts[e], b.traj_starts[e + 1]);
                let len = end - start;
                assert!((1..=horizon).contains(&len));
                assert_eq!(b.timesteps[start..end], (0..len).collect::<Vec<_>>()[..]);
                // Only the last sample may be terminal, and a short episode must end so.
                assert!(b.terminal[start..end - 1].iter().all(|&d| !d));
                assert!(len == horizon || b.terminal[end - 1]);
                for i in start..end - 1 {
                    assert_eq!(b.next_obs_row(i), b.obs_row(i + 1));
                }
            }
            if kind == EnvKind::Elikoeidis {
                assert!(b.terminal.iter().all(|&d| !d));
                assert_eq!(n, 6 * horizon);
            }
        }
    }

    #[test]
    fn lockstep_equals_episodes_run_one_by_one() {
        let (env, b) = cartpole_batch(8, 3);
        let lens: Vec<usize> = b.traj_starts.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(
            lens.iter().any(|&l| l != lens[0]),
            "episodes should differ: {lens:?}"
        );
        let mean = linear(&[0.1, 0.0, 1.0, 0.2], 0.0);
        let std = libm::exp(0.0);
        let mut rng = Rng::new(3);
        for e in 0..8 {
            // Sequential reference: trajectory e's own stream, one env at a time.
            let mut stream = rng.split();
            let mut s = env.reset(&mut stream);
            let mut i = b.traj_starts[e];
            for t in 0..200 {
                let mut m = [0.0];
                mean(&s, &mut m);
                let a = m[0] + std * stream.normal();
                let (next, r, done) = env.step(&s, &[a], &mut stream);
                assert_eq!(bits(b.obs_row(i)), bits(&s), "episode {e} t {t}");
                assert_eq!(b.actions[i].to_bits(), a.to_bits());
                assert_eq!((b.rewards[i], b.terminal[i]), (r, done));
                s = next;
                i += 1;
                if done {
                    break;
                }
            }
            assert_eq!(i, b.traj_starts[e + 1]);
        }
    }

    #[test]
    fn same_seed_gives_bit_identical_batches() {
        let (_, a) = cartpole_batch(8, 21);
        let (_, b) = cartpole_batch(8, 21);
        assert_eq!(bits(&a.obs), bits(&b.obs));
        assert_eq!(bits(&a.actions), bits(&b.actions));
        assert_eq!(bits(&a.next_obs), bits(&b.next_obs));
        assert_eq!(bits(&a.rewards), bits(&b.rewards));
        assert_eq!(bits(&a.returns), bits(&b.returns));
        assert_eq!(a, b);
        let (_, c) = cartpole_batch(8, 22);
        assert_ne!(bits(&a.actions), bits(&c.actions));
    }

    #[test]
    fn trajectories_do_not_depend_on_the_batch_size() {
        let (_, small) = cartpole_batch(4, 5);
        let (_, large) = cartpole_batch(8, 5);
        let n = small.len();
        assert_eq!(small.traj_starts[..], large.traj_starts[..5]);
        assert_eq!(bits(&small.obs), bits(&large.obs[..n * 4]));
        assert_eq!(bits(&small.actions), bits(&large.actions[..n]));
        assert_eq!(bits(&small.rewards), bits(&large.rewards[..n]));
        assert_eq!(bits(&small.returns), bits(&large.returns[..4]));
    }

    #[test]
    fn returns_are_the_discounted_reward_sums() {
        let env = Env::default_task(EnvKind::Minigolf);
        let gamma = 0.95;
        let b = rollout_with_mean(
            &env,
            linear(&[0.1], 0.5),
            &[0.0],
            10,
            20,
            gamma,
            &mut Rng::new(9),
        );
        for e in 0..10 {
            let (start, end) = (b.traj_starts[e], b.traj_starts[e + 1]);
            let expected: f64 = (start..end)
                .map(|i| libm::pow(gamma, b.timesteps[i] as f64) * b.rewards[i])
                .sum();
            assert!((b.returns[e] - expected).abs() <= 1e-12 * expected.abs().max(1.0));
        }
        // Cartpole: +1 per step, undiscounted return = episode length.
        let c = rollout_with_mean(
            &Env::default_task(EnvKind::Cartpole),
            linear(&[0.5, 0.5, 5.0, 1.0], 0.0),
            &[-0.5],
            4,
            200,
            1.0,
            &mut Rng::new(1),
        );
        for e in 0..4 {
            let len = c.traj_starts[e + 1] - c.traj_starts[e];
            assert_eq!(c.returns[e], len as f64);
        }
    }

    #[test]
    fn raw_actions_are_stored_and_the_env_applies_clipped_ones() {
        // Means far outside the bounds: stored actions stay raw, the dynamics see the clip.
        let env = Env::default_task(EnvKind::Cartpole);
        let b = rollout_with_mean(
            &env,
            linear(&[0.0; 4], 5.0),
            &[-3.0],
            3,
            50,
            1.0,
            &mut Rng::new(2),
        );
        assert!(b.actions.iter().all(|&a| a > 4.0));
        let mut rng = Rng::new(0); // cartpole steps draw nothing
        for i in 0..b.len() {
            let (next, _, _) = env.step(b.obs_row(i), &[1.0], &mut rng);
            assert_eq!(bits(&next), bits(b.next_obs_row(i)));
        }
        let golf = Env::default_task(EnvKind::Minigolf);
        let b = rollout_with_mean(
            &golf,
            linear(&[0.0], 9.0),
            &[-3.0],
            3,
            20,
            1.0,
            &mut Rng::new(2),
        );
        assert!(b.actions.iter().all(|&a| a > 8.0));
        let csv = inspection_csv(&golf, &b);
        let row = csv.lines().nth(2).unwrap();
        assert_eq!(
            row.split(',').nth(4),
            Some("5"),
            "applied action column: {row}"
        );
    }

    #[test]
    fn a_nan_mean_is_stored_and_does_not_crash() {
        for kind in EnvKind::ALL {
            let env = Env::default_task(kind);
            let nan_mean = |_: &[f64], out: &mut [f64]| out.fill(f64::NAN);
            let b = rollout_with_mean(&env, nan_mean, &[0.0], 3, 10, 0.9, &mut Rng::new(1));
            assert!(!b.is_empty());
            assert!(b.actions.iter().all(|a| a.is_nan()));
            assert!(b.rewards.iter().all(|r| r.is_finite()));
        }
    }

    #[test]
    fn policy_rollout_samples_around_the_policy_mean_with_its_std() {
        use crate::policy::{Activation, Architecture};
        let env = Env::default_task(EnvKind::Elikoeidis);
        let arch = Architecture {
            hidden: vec![],
            activation: Activation::Tanh,
        };
        let policy = Policy::init(&arch, &env.obs_scale(), 1, &[3.0], &[0.5], &mut Rng::new(1));
        let b = rollout(&env, &policy, 400, 10, 1.0, &mut Rng::new(2));
        assert_eq!(b.len(), 4000);
        let n = b.len() as f64;
        let mean = b.actions.iter().sum::<f64>() / n;
        let var = b
            .actions
            .iter()
            .map(|a| (a - mean) * (a - mean))
            .sum::<f64>()
            / (n - 1.0);
        // The observation is 0, so the mean is the output bias 3 exactly.
        assert!((mean - 3.0).abs() < 0.03, "mean {mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.02, "std {}", var.sqrt());
        let again = rollout(&env, &policy, 400, 10, 1.0, &mut Rng::new(2));
        assert_eq!(bits(&b.rewards), bits(&again.rewards));
    }

    #[test]
    fn empty_requests_give_empty_batches() {
        let env = Env::default_task(EnvKind::Minigolf);
        let b = rollout_with_mean(
            &env,
            linear(&[0.0], 1.0),
            &[0.0],
            0,
            20,
            0.9,
            &mut Rng::new(1),
        );
        assert_eq!((b.len(), b.traj_starts.clone()), (0, vec![0]));
        let b = rollout_with_mean(
            &env,
            linear(&[0.0], 1.0),
            &[0.0],
            3,
            0,
            0.9,
            &mut Rng::new(1),
        );
        assert_eq!((b.len(), b.returns.clone()), (0, vec![0.0; 3]));
    }

    #[test]
    fn inspection_csv_has_the_documented_layout_and_round_trips() {
        let (env, b) = cartpole_batch(3, 4);
        let csv = inspection_csv(&env, &b);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "# task: kind=cartpole pole_mass=0.1 pole_length=0.5 cart_mass=1 force_mag=10"
        );
        assert_eq!(
            lines[1],
            "episode,t,x,x_dot,theta,theta_dot,action,applied_action,reward,\
             next_x,next_x_dot,next_theta,next_theta_dot,done"
        );
        assert_eq!(lines.len(), 2 + b.len());
        for (i, line) in lines[2..].iter().enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 14);
            let episode: usize = f[0].parse().unwrap();
            assert!(b.traj_starts[episode] <= i && i < b.traj_starts[episode + 1]);
            assert_eq!(f[1].parse::<usize>().unwrap(), b.timesteps[i]);
            let num = |k: usize| f[k].parse::<f64>().unwrap().to_bits();
            for d in 0..4 {
                assert_eq!(num(2 + d), b.obs_row(i)[d].to_bits());
                assert_eq!(num(9 + d), b.next_obs_row(i)[d].to_bits());
            }
            assert_eq!(num(6), b.actions[i].to_bits());
            assert_eq!(num(7), env.clip_action(&[b.actions[i]])[0].to_bits());
            assert_eq!(num(8), b.rewards[i].to_bits());
            assert_eq!(f[13], b.terminal[i].to_string());
        }
    }
}
