#!/usr/bin/env python3
"""stable-baselines3's SAC on this project's environment, for a side-by-side throughput figure.

The environment is docs/SEMANTICS.md §3–5 (SPEC sections 3–5): dt = 1 s, the ego starts 17.5 m
behind at the lead's first speed, a = clamp(u, -2, 2), the gap integrates v_lead - v, the reward
is -(|v - v_lead| + 3 DE(d) + 0.1 |jerk| + 0.05 |a|), episodes are 100-sample chunks of a level's
profile drawn uniformly, the end of a chunk is a truncation. The config is the project's default
(SB3's SAC defaults with a 200,000-transition buffer and 256x256 networks). Profiles are read from
a directory of profile_{easy,medium,difficult}.csv as `acc-reproduce` writes it (DIR/profiles).

Needs `pip install torch stable-baselines3 gymnasium`; the Rust tests never use it.

    python3 bench/sb3_sac.py --profiles runs/paper/profiles --steps 5000 --threads 1

It prints the CPU model, the versions and steps/s over the whole run (as `acc-train train`'s
closing line does), so run `acc-train train --schedule baseline --steps 5000` beside it.
"""
import argparse
import csv
import os
import platform
import time

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import SAC

CHUNK = 100


def read_profile(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["speed"]) for r in rows], dtype=np.float32)


def distance_error(d):
    if d <= 0.0:
        return 100.0
    if d < 5.0:
        return 3.0 * (5.0 - d)
    if d > 30.0:
        return d - 30.0
    return 0.0


class AccEnv(gym.Env):
    """One episode = one uniformly drawn 100-sample chunk of the given levels' profiles."""

    def __init__(self, profiles, levels):
        self.profiles = profiles
        self.levels = levels
        self.action_space = gym.spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        p = self.profiles[self.levels[self.np_random.integers(len(self.levels))]]
        chunks = (len(p) + CHUNK - 1) // CHUNK
        i = self.np_random.integers(chunks)
        self.lead = p[i * CHUNK:(i + 1) * CHUNK]
        self.v, self.d, self.a_prev, self.k = float(self.lead[0]), 17.5, 0.0, 0
        return np.array([self.v, self.lead[0], self.d], dtype=np.float32), {}

    def step(self, action):
        a = float(np.clip(action[0], -2.0, 2.0))
        jerk = a - self.a_prev
        self.a_prev = a
        self.v = max(0.0, self.v + a)
        v_lead = float(self.lead[self.k])
        self.d += v_lead - self.v
        r = -(abs(self.v - v_lead) + 3.0 * distance_error(self.d) + 0.1 * abs(jerk) + 0.05 * abs(a))
        self.k += 1
        obs = np.array([self.v, v_lead, self.d], dtype=np.float32)
        return obs, r, False, self.k == len(self.lead), {}


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", required=True, help="directory of profile_{easy,medium,difficult}.csv")
    ap.add_argument("--steps", type=int, default=5000, help="environment steps (default 5000)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    ap.add_argument("--level", default="difficult", help="level trained on, as the baseline schedule (default difficult)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    profiles = {lv: read_profile(os.path.join(args.profiles, f"profile_{lv}.csv")) for lv in ("easy", "medium", "difficult")}
    env = AccEnv(profiles, [args.level])
    model = SAC(
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        buffer_size=200_000,
        learning_starts=100,
        batch_size=256,
        tau=0.005,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        ent_coef="auto",
        policy_kwargs=dict(net_arch=[256, 256]),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    secs = time.perf_counter() - start
    print(f"CPU: {cpu_model()}")
    print(f"stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__}, {args.threads} thread(s)")
    print(f"trained {args.steps} steps in {secs:.1f} s ({args.steps / secs:.0f} steps/s)")


if __name__ == "__main__":
    main()
