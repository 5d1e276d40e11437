//! The replay buffer: a ring of transitions (scaled observation, action,
//! reward, next scaled observation, bootstrap factor) with seeded uniform
//! sampling into feature-major minibatches, and the n-step accumulator
//! ([`NStep`]) that turns single steps into n-step transitions.
//!
//! The bootstrap factor multiplies γ·Q′ in the TD target: 1 for a
//! one-step transition that does not end in a terminal state (time limits
//! included), 0 for a terminal one, γ^(m−1) for an m-step transition (so
//! the target is Σ γ^i r_i + γ^m Q′).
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
    boot: Vec<f32>,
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
    /// B bootstrap factors: 1 − done for one-step transitions (1 for every
    /// time-limit transition), γ^(m−1) for m-step ones.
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
            boot: Vec::with_capacity(capacity),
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
        self.push_boot(obs, act, rew, next_obs, if done { 0.0 } else { 1.0 });
    }

    /// Stores one transition with an explicit bootstrap factor (see the
    /// module docs).
    pub fn push_boot(&mut self, obs: &[f32], act: &[f32], rew: f32, next_obs: &[f32], boot: f32) {
        assert!(
            obs.len() == self.obs_dim
                && next_obs.len() == self.obs_dim
                && act.len() == self.act_dim
        );
        let d = boot;
        if self.len() < self.capacity {
            self.obs.extend_from_slice(obs);
            self.act.extend_from_slice(act);
            self.rew.push(rew);
            self.next_obs.extend_from_slice(next_obs);
            self.boot.push(d);
        } else {
            let i = self.pos;
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(obs);
            self.act[i * self.act_dim..(i + 1) * self.act_dim].copy_from_slice(act);
            self.rew[i] = rew;
            self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(next_obs);
            self.boot[i] = d;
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
            batch.not_done[j] = T::from_f64(f64::from(self.boot[i]));
        }
    }

    /// (pos, obs, act, rew, next_obs, boot) for checkpoints.
    pub(crate) fn parts(&self) -> (usize, [&[f32]; 5]) {
        (
            self.pos,
            [&self.obs, &self.act, &self.rew, &self.next_obs, &self.boot],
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
        buf.boot.extend_from_slice(&d);
        Some(buf)
    }
}

/// Turns single steps into n-step transitions (s_t, a_t, Σ_{i<m} γ^i r_{t+i},
/// s_{t+m}, γ^(m−1)), m = n, or fewer at an episode's end (a time limit:
/// the shorter tail transitions still bootstrap from the last state).
/// With n = 1 every step is stored as it comes, with factor 1.
///
/// Holds at most n pending steps; allocates nothing after construction.
#[derive(Debug, Clone)]
pub struct NStep {
    n: usize,
    gamma: f64,
    obs_dim: usize,
    act_dim: usize,
    /// Pending steps, oldest first from `head` (a ring of n slots).
    obs: Vec<f32>,
    act: Vec<f32>,
    rew: Vec<f64>,
    head: usize,
    len: usize,
}

impl NStep {
    /// An empty accumulator for n ≥ 1 steps.
    pub fn new(n: usize, gamma: f64, obs_dim: usize, act_dim: usize) -> Self {
        assert!(n >= 1, "n-step: n ≥ 1");
        NStep {
            n,
            gamma,
            obs_dim,
            act_dim,
            obs: vec![0.0; n * obs_dim],
            act: vec![0.0; n * act_dim],
            rew: vec![0.0; n],
            head: 0,
            len: 0,
        }
    }

    /// Adds the step (s, a, r, s′); stores the oldest pending transition
    /// once n steps are pending.
    pub fn push(
        &mut self,
        obs: &[f32],
        act: &[f32],
        rew: f32,
        next_obs: &[f32],
        rb: &mut ReplayBuffer,
    ) {
        if self.n == 1 {
            rb.push(obs, act, rew, next_obs, false);
            return;
        }
        self.stage(obs, act, rew);
        if self.len == self.n {
            self.emit(next_obs, rb);
        }
    }

    /// Adds the step (s, a, r, s′) that ended the episode in a true
    /// terminal state s′: stores it and every pending transition with
    /// bootstrap factor 0 (their returns end at the terminal state).
    pub fn push_terminal(
        &mut self,
        obs: &[f32],
        act: &[f32],
        rew: f32,
        next_obs: &[f32],
        rb: &mut ReplayBuffer,
    ) {
        if self.n == 1 {
            rb.push(obs, act, rew, next_obs, true);
            return;
        }
        self.stage(obs, act, rew);
        while self.len > 0 {
            self.emit_as(next_obs, true, rb);
        }
    }

    /// At an episode's end: stores every pending transition, each
    /// bootstrapping from `last_obs` (the episode's last state).
    pub fn flush(&mut self, last_obs: &[f32], rb: &mut ReplayBuffer) {
        while self.len > 0 {
            self.emit(last_obs, rb);
        }
    }

    /// Appends (s, a, r) as the newest pending step (n > 1, fewer than n
    /// pending).
    fn stage(&mut self, obs: &[f32], act: &[f32], rew: f32) {
        let slot = (self.head + self.len) % self.n;
        let (od, ad) = (self.obs_dim, self.act_dim);
        self.obs[slot * od..(slot + 1) * od].copy_from_slice(obs);
        self.act[slot * ad..(slot + 1) * ad].copy_from_slice(act);
        self.rew[slot] = f64::from(rew);
        self.len += 1;
    }

    /// Pending steps (0 after a flush).
    pub fn pending(&self) -> usize {
        self.len
    }

    fn emit(&mut self, next_obs: &[f32], rb: &mut ReplayBuffer) {
        self.emit_as(next_obs, false, rb);
    }

    /// Stores the oldest pending transition; `terminal`: with factor 0.
    fn emit_as(&mut self, next_obs: &[f32], terminal: bool, rb: &mut ReplayBuffer) {
        let (od, ad) = (self.obs_dim, self.act_dim);
        let (mut ret, mut disc) = (0.0, 1.0);
        for i in 0..self.len {
            ret += disc * self.rew[(self.head + i) % self.n];
            if i + 1 < self.len {
                disc *= self.gamma;
            }
        }
        let h = self.head;
        rb.push_boot(
            &self.obs[h * od..(h + 1) * od],
            &self.act[h * ad..(h + 1) * ad],
            ret as f32,
            next_obs,
            if terminal { 0.0 } else { disc as f32 },
        );
        self.head = (self.head + 1) % self.n;
        self.len -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_terminal_step_stores_every_pending_transition_without_bootstrap() {
        // n = 3, γ = 0.5: three steps r = 1, 2, 4, the third terminal.
        let mut rb = ReplayBuffer::new(8, 1, 1);
        let mut ns = NStep::new(3, 0.5, 1, 1);
        ns.push(&[0.0], &[0.0], 1.0, &[1.0], &mut rb);
        ns.push(&[1.0], &[0.0], 2.0, &[2.0], &mut rb);
        ns.push_terminal(&[2.0], &[0.0], 4.0, &[3.0], &mut rb);
        assert_eq!((rb.len(), ns.pending()), (3, 0));
        // (R, boot): 1 + 0.5·2 + 0.25·4, then 2 + 0.5·4, then 4; all 0.
        let want = [(3.0f32, 0.0f32), (4.0, 0.0), (4.0, 0.0)];
        for (i, (r, b)) in want.iter().enumerate() {
            assert_eq!((rb.rew[i], rb.boot[i]), (*r, *b), "transition {i}");
            assert_eq!(rb.next_obs[i], 3.0, "s' is the terminal state");
        }
        // n = 1: the step is stored as done.
        let mut rb1 = ReplayBuffer::new(4, 1, 1);
        let mut ns1 = NStep::new(1, 0.5, 1, 1);
        ns1.push(&[0.0], &[0.0], 1.0, &[1.0], &mut rb1);
        ns1.push_terminal(&[1.0], &[0.0], 2.0, &[2.0], &mut rb1);
        assert_eq!((rb1.boot[0], rb1.boot[1]), (1.0, 0.0));
    }

    #[test]
    fn n_step_targets_on_a_hand_made_trajectory_with_truncation() {
        // 5 steps of a 1-D trajectory s_k = k, a_k = −k, r_k = 10^k, then a
        // time limit; n = 3, γ = 0.5.
        let mut rb = ReplayBuffer::new(16, 1, 1);
        let mut ns = NStep::new(3, 0.5, 1, 1);
        for k in 0..5 {
            let x = k as f32;
            ns.push(&[x], &[-x], 10f32.powi(k), &[x + 1.0], &mut rb);
        }
        assert_eq!((rb.len(), ns.pending()), (3, 2));
        ns.flush(&[5.0], &mut rb);
        assert_eq!((rb.len(), ns.pending()), (5, 0));
        // (s, a, R, s′, boot): full 3-step ones, then the truncated tail.
        let want: [(f32, f32, f64, f32, f32); 5] = [
            (0.0, 0.0, 1.0 + 0.5 * 10.0 + 0.25 * 100.0, 3.0, 0.25),
            (1.0, -1.0, 10.0 + 0.5 * 100.0 + 0.25 * 1000.0, 4.0, 0.25),
            (2.0, -2.0, 100.0 + 0.5 * 1000.0 + 0.25 * 10000.0, 5.0, 0.25),
            (3.0, -3.0, 1000.0 + 0.5 * 10000.0, 5.0, 0.5),
            (4.0, -4.0, 10000.0, 5.0, 1.0),
        ];
        for (i, w) in want.iter().enumerate() {
            let got = (
                rb.obs[i],
                rb.act[i],
                f64::from(rb.rew[i]),
                rb.next_obs[i],
                rb.boot[i],
            );
            assert_eq!(
                got,
                (w.0, w.1, w.2 as f32 as f64, w.3, w.4),
                "transition {i}"
            );
        }
        // The TD target an agent forms from it: R + γ·boot·Q′ = R + γ^m·Q′.
        let mut b = Batch::<f64>::new(1, 1, 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        rb.sample_into(&mut rng, &mut b);
        assert!([0.25, 0.5, 1.0].contains(&b.not_done[0]));
        // n = 1 stores every step as it comes, bootstrapping with 1.
        let mut rb1 = ReplayBuffer::new(4, 1, 1);
        let mut n1 = NStep::new(1, 0.5, 1, 1);
        n1.push(&[1.0], &[0.0], 2.0, &[2.0], &mut rb1);
        assert_eq!((rb1.len(), rb1.boot[0], rb1.rew[0]), (1, 1.0, 2.0));
    }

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
