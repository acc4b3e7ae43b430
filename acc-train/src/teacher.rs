//! The `adaptive` schedule's teacher: Teacher-Student Curriculum Learning (Matiisen et al.,
//! 2017, the "online" algorithm with ε-greedy choice), a bandit over the three levels rewarded by
//! the absolute learning progress on each (docs/SEMANTICS.md §6).
//!
//! After an episode on level `i` with score `x` (the episode's mean reward per step), the
//! progress on `i` is `x − x_prev(i)`, the change since the last episode on `i`, and its value
//! `Q(i) ← α·progress + (1 − α)·Q(i)`. The next episode's level: first every level once, in the
//! order easy, medium, difficult; then, with two uniform draws `u₁, u₂` from the run's episode
//! stream each episode, a uniformly drawn level `⌊3·u₂⌋` when `u₁ < ε`, else the level of the
//! largest `|Q|` (the lowest level on ties). The teacher learns where the student's score moves
//! fastest, up or down (forgetting counts as much as learning).
//!
//! Its state is a function of the episodes so far (their levels and scores), so a resumed run
//! rebuilds it by replaying the training log that the checkpoint holds: resume stays
//! bit-identical without a new checkpoint field.

use acc_core::profile::Level;

/// The teacher's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Teacher {
    /// Smoothing `α` of the progress values, in `(0, 1]`.
    pub alpha: f64,
    /// Exploration probability `ε`, in `[0, 1]`.
    pub epsilon: f64,
    /// `Q(level)`: the smoothed progress of each level (easy, medium, difficult).
    pub value: [f64; 3],
    /// The score of each level's latest episode, if it had one.
    pub last_score: [Option<f64>; 3],
}

impl Teacher {
    /// A teacher that has seen no episode.
    pub fn new(alpha: f64, epsilon: f64) -> Self {
        Teacher { alpha, epsilon, value: [0.0; 3], last_score: [None; 3] }
    }

    /// The level of the next episode, from two uniform draws in `[0, 1)`.
    pub fn choose(&self, u1: f64, u2: f64) -> Level {
        if let Some(i) = self.last_score.iter().position(Option::is_none) {
            return Level::ALL[i];
        }
        if u1 < self.epsilon {
            return Level::ALL[((u2 * 3.0) as usize).min(2)];
        }
        let mut best = 0;
        for i in 1..3 {
            if self.value[i].abs() > self.value[best].abs() {
                best = i;
            }
        }
        Level::ALL[best]
    }

    /// Takes in an episode on `level` that scored `score`.
    pub fn observe(&mut self, level: Level, score: f64) {
        let i = level.index();
        if let Some(prev) = self.last_score[i] {
            self.value[i] = self.alpha * (score - prev) + (1.0 - self.alpha) * self.value[i];
        }
        self.last_score[i] = Some(score);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Level::*;

    #[test]
    fn every_level_once_then_the_largest_absolute_progress() {
        let mut t = Teacher::new(0.5, 0.1);
        for (expected, score) in [(Easy, -5.0), (Medium, -8.0), (Difficult, -20.0)] {
            assert_eq!(t.choose(0.0, 0.0), expected, "warm-up goes in level order, whatever the draws");
            t.observe(expected, score);
        }
        // No progress measured yet: all |Q| = 0, the lowest level wins the tie.
        assert_eq!(t.choose(0.5, 0.9), Easy);
        // Difficult improves by 4 (Q = 0.5·4 = 2), easy worsens by 1 (Q = -0.5): difficult.
        t.observe(Difficult, -16.0);
        t.observe(Easy, -6.0);
        assert_eq!(t.value, [-0.5, 0.0, 2.0]);
        assert_eq!(t.choose(0.5, 0.0), Difficult);
        // Easy forgets fast (Q = 0.5·(-6) + 0.5·(-0.5) = -3.25): |Q| beats difficult's 2.
        t.observe(Easy, -12.0);
        assert_eq!(t.value[0], -3.25);
        assert_eq!(t.choose(0.5, 0.0), Easy);
        // Exploration: u₁ < ε picks ⌊3·u₂⌋.
        assert_eq!(t.choose(0.05, 0.5), Medium);
        assert_eq!(t.choose(0.05, 0.999), Difficult);
    }
}
