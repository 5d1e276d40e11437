//! The replay buffer: a ring of transitions (scaled observation, action,
//! reward, next scaled observation, terminal flag) with seeded uniform
//! sampling into feature-major minibatches.
//!
//! Observations are stored as the network sees them (obs / c, in f32), so a
//! sample needs no further arithmetic and the stored value is exactly the
//! actor's input at acting time.

use crate::kernel::Scalar;
use rand::Rng;

/// A fixed-capacity ring buffer of transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    /// Next slot to write once full.
    pos: usize,
    obs: Vec<f32>,
    act: Vec<f32>,
    rew: Vec<f32>,
    next_obs: Vec<f32>,
    done: Vec<f32>,
}

/// A feature-major minibatch, written by [`ReplayBuffer::sample_into`].
#[derive(Debug, Clone)]
pub struct Batch<T> {
    /// Batch size B.
    pub size: usize,
    /// (obs_dim + act_dim) × B: observations, then actions (the critic input).
    pub obs_act: Vec<T>,
    /// obs_dim × B next observations, followed by act_dim × B room for the
    /// target actions (the target critic input).
    pub next_obs_act: Vec<T>,
    /// B rewards.
    pub reward: Vec<T>,
    /// B values 1 − done (1 for every time-limit transition).
    pub not_done: Vec<T>,
}

impl<T: Scalar> Batch<T> {
    /// Zeroed buffers.
    pub fn new(size: usize, obs_dim: usize, act_dim: usize) -> Self {
        Batch {
            size,
            obs_act: vec![T::ZERO; (obs_dim + act_dim) * size],
            next_obs_act: vec![T::ZERO; (obs_dim + act_dim) * size],
            reward: vec![T::ZERO; size],
            not_done: vec![T::ONE; size],
        }
    }
}

impl ReplayBuffer {
    /// An empty buffer (memory is reserved up front, filled as it goes).
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Self {
        ReplayBuffer {
            capacity,
            obs_dim,
            act_dim,
            pos: 0,
            obs: Vec::with_capacity(capacity * obs_dim),
            act: Vec::with_capacity(capacity * act_dim),
            rew: Vec::with_capacity(capacity),
            next_obs: Vec::with_capacity(capacity * obs_dim),
            done: Vec::with_capacity(capacity),
        }
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.rew.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.rew.is_empty()
    }

    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Stores one transition, overwriting the oldest when full. `done` is
    /// true only for a true terminal state, never for a time limit.
    pub fn push(&mut self, obs: &[f32], act: &[f32], rew: f32, next_obs: &[f32], done: bool) {
        assert!(
            obs.len() == self.obs_dim
                && next_obs.len() == self.obs_dim
                && act.len() == self.act_dim
        );
        let d = if done { 1.0 } else { 0.0 };
        if self.len() < self.capacity {
            self.obs.extend_from_slice(obs);
            self.act.extend_from_slice(act);
            self.rew.push(rew);
            self.next_obs.extend_from_slice(next_obs);
            self.done.push(d);
        } else {
            let i = self.pos;
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(obs);
            self.act[i * self.act_dim..(i + 1) * self.act_dim].copy_from_slice(act);
            self.rew[i] = rew;
            self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(next_obs);
            self.done[i] = d;
            self.pos = (self.pos + 1) % self.capacity;
        }
    }

    /// Draws `batch.size` indices uniformly (with replacement) and gathers
    /// them feature-major into `batch`.
    pub fn sample_into<T: Scalar>(&self, rng: &mut impl Rng, batch: &mut Batch<T>) {
        assert!(!self.is_empty(), "sample from an empty replay buffer");
        let (od, ad, b) = (self.obs_dim, self.act_dim, batch.size);
        let n = self.len();
        for j in 0..b {
            let i = rng.gen_range(0..n);
            for f in 0..od {
                batch.obs_act[f * b + j] = T::from_f64(f64::from(self.obs[i * od + f]));
                batch.next_obs_act[f * b + j] = T::from_f64(f64::from(self.next_obs[i * od + f]));
            }
            for f in 0..ad {
                batch.obs_act[(od + f) * b + j] = T::from_f64(f64::from(self.act[i * ad + f]));
            }
            batch.reward[j] = T::from_f64(f64::from(self.rew[i]));
            batch.not_done[j] = T::from_f64(1.0 - f64::from(self.done[i]));
        }
    }

    /// (pos, obs, act, rew, next_obs, done) for checkpoints.
    pub(crate) fn parts(&self) -> (usize, [&[f32]; 5]) {
        (
            self.pos,
            [&self.obs, &self.act, &self.rew, &self.next_obs, &self.done],
        )
    }

    /// Rebuilds a buffer from [`ReplayBuffer::parts`].
    pub(crate) fn from_parts(
        capacity: usize,
        obs_dim: usize,
        act_dim: usize,
        pos: usize,
        parts: [Vec<f32>; 5],
    ) -> Option<Self> {
        let [o, a, r, no, d] = parts;
        let n = r.len();
        let ok = n <= capacity
            && o.len() == n * obs_dim
            && no.len() == n * obs_dim
            && a.len() == n * act_dim
            && d.len() == n
            && (pos == 0 || (n == capacity && pos < capacity));
        if !ok {
            return None;
        }
        let mut buf = ReplayBuffer::new(capacity, obs_dim, act_dim);
        buf.pos = pos;
        buf.obs.extend_from_slice(&o);
        buf.act.extend_from_slice(&a);
        buf.rew.extend_from_slice(&r);
        buf.next_obs.extend_from_slice(&no);
        buf.done.extend_from_slice(&d);
        Some(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ring_overwrites_oldest_and_samples_feature_major() {
        let mut rb = ReplayBuffer::new(3, 2, 1);
        for k in 0..5 {
            let x = k as f32;
            rb.push(&[x, -x], &[x / 10.0], x, &[x + 1.0, 0.0], false);
        }
        assert_eq!(rb.len(), 3);
        // Slots hold transitions 3, 4, 2.
        let mut rewards: Vec<f32> = rb.rew.clone();
        rewards.sort_by(f32::total_cmp);
        assert_eq!(rewards, vec![2.0, 3.0, 4.0]);
        let mut b = Batch::<f32>::new(4, 2, 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        rb.sample_into(&mut rng, &mut b);
        for j in 0..4 {
            let r = b.reward[j];
            assert_eq!(b.obs_act[j], r);
            assert_eq!(b.obs_act[4 + j], -r);
            assert_eq!(b.obs_act[8 + j], r / 10.0);
            assert_eq!(b.next_obs_act[j], r + 1.0);
            assert_eq!(b.not_done[j], 1.0);
        }
    }
}
