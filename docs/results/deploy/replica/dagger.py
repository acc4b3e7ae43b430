#!/usr/bin/env python3
"""A statistical replica of the task in numpy, to decide what to build next (not the project's
harness: its noise comes from numpy's generator, not the ChaCha8 profiles of docs/SEMANTICS.md
§2, so its figures match the harness's in distribution, not bit for bit).

It asks one question: can a 64x64 MLP, the deployed actor's size, *learn* to beat CTH when it
is given the exponential filters of `cth-predicted` as inputs and a low-variance learner, the
regression of the oracle's commands on the states it visits (DAgger: Ross et al. 2011)?

    python3 docs/results/deploy/replica/dagger.py > docs/results/deploy/replica/OUTPUT.txt
                                                      # about a minute; needs numpy

Each seed trains on its own profiles (profile seed = run seed) and is scored on profile seeds
1001-1005 (overall reward per step, jerk variance), beside CTH and `cth-predicted`'s law in the
same replica.
"""
import numpy as np

LEVELS = [(0.2, 0.01, 0.1), (1.0, 0.05, 0.5), (3.0, 0.1, 1.0)]  # amplitude, omega, sigma (§2)
SMOOTHING = np.array([0.5, 0.25, 0.125])  # the filters of acc_core::classical::PredictedCth


def profiles(seed):
    """The test sequence (easy | medium | difficult) and its noise-free lead speed."""
    rng = np.random.default_rng(seed)
    t = np.arange(1200)
    mean = np.concatenate([10 + a * np.sin(w * t) for a, w, _ in LEVELS])
    noisy = np.concatenate([np.maximum(0, 10 + a * np.sin(w * t) + rng.normal(0, s, 1200)) for a, w, s in LEVELS])
    return noisy, mean


def gap_penalty(d):
    return 100 if d <= 0 else (3 * (5 - d) if d < 5 else (d - 30 if d > 30 else 0))


def rollout(lead, mean, policy, expert=False):
    """Closed loop over the sequence (docs/SEMANTICS.md §4-5). Returns the visited inputs, the
    oracle's command at each, the reward per step and the jerk variance."""
    v, d, a_prev, f = lead[0], 17.5, 0.0, None
    xs, labels, total, jerks = [], [], 0.0, []
    for k in range(1, len(lead)):
        reading = lead[k - 1]
        f = np.full(3, reading) if f is None else f + SMOOTHING * (reading - f)
        x = np.r_[v, reading, d, f, a_prev]
        oracle = min(2, max(-2, 0.05 * (d - 7.5 - 1.0 * v) + 1.0 * (mean[k] - v)))  # OracleCth
        xs.append(x)
        labels.append(oracle)
        a = min(2, max(-2, oracle if expert else policy(x)))
        jerk = a - a_prev
        v = max(0, v + a)
        d += lead[k] - v
        total -= abs(v - lead[k]) + 3 * gap_penalty(d) + 0.1 * abs(jerk) + 0.05 * abs(a)
        jerks.append(jerk)
        a_prev = a
    return np.array(xs), np.array(labels), total / (len(lead) - 1), np.var(jerks)


def cth(x):  # acc_core::classical::Cth::default on the reading
    v, reading, d = x[0], x[1], x[2]
    return 0.1 * (d - 2.5 - 1.5 * v) + 0.1 * (reading - v)


PREDICTOR = np.array([0.22748505, -1.6997906, 4.4096584, -2.3546746])  # PredictedCth::default


def cth_predicted(x):
    v, d = x[0], x[2]
    p = 4.1780634 + PREDICTOR @ np.r_[x[1], x[3:6]]
    return 0.05 * (d - 7.5 - 1.0 * v) + 0.6 * (p - v)


class Mlp:
    """7 -> 64 -> 64 -> 1, ReLU, inputs scaled, trained by Adam on the squared error."""

    SHIFT = np.array([10, 10, 17.5, 10, 10, 10, 0])
    SCALE = np.array([3, 3, 10, 3, 3, 3, 2])

    def __init__(self, rng, hidden=64):
        self.params = [rng.normal(0, 1 / np.sqrt(7), (7, hidden)), np.zeros(hidden),
                       rng.normal(0, 1 / np.sqrt(hidden), (hidden, hidden)), np.zeros(hidden),
                       rng.normal(0, 1 / np.sqrt(hidden), (hidden, 1)), np.zeros(1)]
        self.m = [np.zeros_like(p) for p in self.params]
        self.v = [np.zeros_like(p) for p in self.params]
        self.t = 0

    def forward(self, x):
        w0, b0, w1, b1, w2, b2 = self.params
        x = (x - self.SHIFT) / self.SCALE
        h1 = np.maximum(0, x @ w0 + b0)
        h2 = np.maximum(0, h1 @ w1 + b1)
        return x, h1, h2, (h2 @ w2 + b2)[:, 0]

    def __call__(self, x):
        return float(self.forward(x[None])[3][0])

    def fit(self, xs, labels, rng, epochs=20, lr=1e-3, batch=256):
        w0, b0, w1, b1, w2, b2 = self.params
        for _ in range(epochs):
            order = rng.permutation(len(xs))
            for i in range(0, len(xs), batch):
                j = order[i:i + batch]
                x, h1, h2, out = self.forward(xs[j])
                g = 2 * (out - labels[j])[:, None] / len(j)
                g2 = (g @ w2.T) * (h2 > 0)
                g1 = (g2 @ w1.T) * (h1 > 0)
                grads = [x.T @ g1, g1.sum(0), h1.T @ g2, g2.sum(0), h2.T @ g, g.sum(0)]
                self.t += 1
                for k, (p, gr) in enumerate(zip(self.params, grads)):
                    self.m[k] = 0.9 * self.m[k] + 0.1 * gr
                    self.v[k] = 0.999 * self.v[k] + 0.001 * gr * gr
                    p -= lr * (self.m[k] / (1 - 0.9 ** self.t)) / (np.sqrt(self.v[k] / (1 - 0.999 ** self.t)) + 1e-8)


HELD_OUT = [1001, 1002, 1003, 1004, 1005]


def held_out(policy):
    return np.mean([rollout(*profiles(s), policy)[2:] for s in HELD_OUT], axis=0)


def main():
    print(f"numpy {np.__version__}; figures of a replica, not of the project's harness")
    reference = {name: held_out(p) for name, p in [("CTH", cth), ("cth-predicted", cth_predicted)]}
    for name, (r, j) in reference.items():
        print(f"{name:>14}: held-out reward {r:.4f}, jerk variance {j:.4f}")
    rng = np.random.default_rng(0)
    for seed in range(6):
        net = Mlp(np.random.default_rng(seed))
        lead, mean = profiles(seed)
        xs, labels = [], []
        for it in range(10):  # DAgger: the expert drives first, then the learner, always labelled by the oracle
            x, y, _, _ = rollout(lead, mean, net, expert=(it == 0))
            xs.append(x)
            labels.append(y)
            net.fit(np.vstack(xs), np.concatenate(labels), rng)
        r, j = held_out(net)
        cth_r, cth_j = reference["CTH"]
        print(f"seed {seed}: DAgger MLP held-out reward {r:.4f} ({r - cth_r:+.4f} against CTH), "
              f"jerk variance {j:.4f} ({j / cth_j:.1f}x CTH's)")


if __name__ == "__main__":
    main()
