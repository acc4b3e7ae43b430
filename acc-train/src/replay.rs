//! The replay buffer: flat, preallocated arrays, sampled uniformly with the run's generator.

use acc_core::random;
use rand_core::Rng;
use serde::{Deserialize, Serialize};

/// A minibatch, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// `[n, w]` observations (`w` the observation layout's width).
    pub obs: Vec<f32>,
    /// `[n, 1]` actions in `[-1, 1]`.
    pub actions: Vec<f32>,
    /// `[n, 1]` rewards.
    pub rewards: Vec<f32>,
    /// `[n, w]` next observations.
    pub next_obs: Vec<f32>,
    /// `[n, 1]`: 1 where the transition ended in a terminal state (never, in this task).
    pub terminated: Vec<f32>,
}

impl Batch {
    /// Transitions in the batch.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// A ring buffer of transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
}

impl ReplayBuffer {
    /// An empty buffer with room for `capacity` transitions of observations `width` wide,
    /// allocated up front.
    pub fn new(capacity: usize, width: usize) -> Self {
        ReplayBuffer {
            capacity,
            len: 0,
            next: 0,
            obs: vec![0.0; width * capacity],
            actions: vec![0.0; capacity],
            rewards: vec![0.0; capacity],
            next_obs: vec![0.0; width * capacity],
            terminated: vec![0; capacity],
            truncated: vec![0; capacity],
        }
    }

    /// The width of an observation.
    pub fn width(&self) -> usize {
        self.obs.len() / self.capacity.max(1)
    }

    /// The capacity in transitions.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition, overwriting the oldest when full. `terminated` and `truncated`
    /// are kept apart: only `terminated` stops bootstrapping.
    ///
    /// # Panics
    /// If an observation is not [`ReplayBuffer::width`] wide.
    pub fn push(&mut self, obs: &[f32], action: f32, reward: f32, next_obs: &[f32], terminated: bool, truncated: bool) {
        let (i, w) = (self.next, self.width());
        self.obs[w * i..w * i + w].copy_from_slice(obs);
        self.actions[i] = action;
        self.rewards[i] = reward;
        self.next_obs[w * i..w * i + w].copy_from_slice(next_obs);
        self.terminated[i] = u8::from(terminated);
        self.truncated[i] = u8::from(truncated);
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Fills `batch` with `n` transitions drawn uniformly with replacement.
    ///
    /// # Panics
    /// If the buffer is empty.
    pub fn sample_into(&self, n: usize, rng: &mut impl Rng, batch: &mut Batch) {
        assert!(self.len > 0, "sampling from an empty replay buffer");
        for v in [&mut batch.obs, &mut batch.actions, &mut batch.rewards, &mut batch.next_obs, &mut batch.terminated] {
            v.clear();
        }
        let w = self.width();
        for _ in 0..n {
            let i = random::index(rng, self.len);
            batch.obs.extend_from_slice(&self.obs[w * i..w * i + w]);
            batch.actions.push(self.actions[i]);
            batch.rewards.push(self.rewards[i]);
            batch.next_obs.extend_from_slice(&self.next_obs[w * i..w * i + w]);
            batch.terminated.push(f32::from(self.terminated[i]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_and_sampling() {
        let mut b = ReplayBuffer::new(3, 3);
        for k in 0..5 {
            let x = k as f32;
            b.push(&[x; 3], x, -x, &[x + 1.0; 3], false, k == 4);
        }
        assert_eq!(b.len(), 3);
        let mut rng = random::stream(0, 0);
        let mut batch = Batch::default();
        b.sample_into(64, &mut rng, &mut batch);
        assert_eq!(batch.len(), 64);
        // only the three newest transitions (2, 3, 4) remain
        assert!(batch.actions.iter().all(|&a| (2.0..=4.0).contains(&a)));
        for i in 0..64 {
            assert_eq!(batch.rewards[i], -batch.actions[i]);
            assert_eq!(batch.next_obs[3 * i], batch.obs[3 * i] + 1.0);
            assert_eq!(batch.terminated[i], 0.0);
        }
        assert_eq!(b.truncated.iter().filter(|&&t| t == 1).count(), 1);
    }
}
