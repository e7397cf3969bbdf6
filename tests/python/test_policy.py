"""mvrl.load_policy: a trained run's policy acts from Python as it does in
the experiment (its test episodes give the run's own final test returns)."""
import json
import os

import numpy as np

import mvrl
from mvrl_test import TrainedCartpoleTest, main

EVAL_ENVS = 7777  # RngStream::kEvalEnvs (core/rng.h): view v's test envs are seeded derive_seed(seed, 7777 + v)


def python_evaluation(policy, episodes, num_envs):
    """The experiment's test protocol (algorithms/evaluation.cpp) from Python:
    env i runs test episodes i, i + num_envs, ...; the first `episodes` count."""
    section = dict(policy.config["env"])
    section["schedule"] = policy.schedule
    num_envs = max(1, min(num_envs, episodes))
    vec = mvrl.VecEnv(mvrl.env_section(config=section), num_envs)
    obs, info = vec.reset(seed=mvrl.derive_seed(policy.seed, EVAL_ENVS + policy.view))
    policy.reset()
    episode_of, assigned, done = list(range(num_envs)), num_envs, {}
    while len(done) < episodes:
        obs, _, _, _, info = vec.step(policy.act(obs, info))
        ended = np.flatnonzero(info["episode"]["ended"])
        for i in ended:
            if episode_of[i] < episodes:
                done[episode_of[i]] = info["episode"]["return"][i]
            episode_of[i] = assigned
            assigned += 1
        if len(ended):
            policy._policy.episode_start(policy.view, info["episode"]["ended"])
    return float(np.mean([done[k] for k in range(episodes)]))


class LoadPolicy(TrainedCartpoleTest):
    def summary(self, method):
        with open(os.path.join(self.root, method, "seed_0", "summary.json")) as f:
            return json.load(f)

    def test_test_returns_equal_the_runs_own(self):
        for method in ("ppo", "mv-mf"):
            final = self.summary(method)["final_eval_return"]
            for view in ("original", "noisy"):
                policy = mvrl.load_policy(self.root, method=method, seed=0, view=view)
                self.assertEqual(policy.method, method)
                got = python_evaluation(policy, policy.config["eval"]["episodes"], policy.config["eval"]["num_envs"])
                self.assertAlmostEqual(got, final[view], places=6, msg=f"{method} in view {view}")

    def test_schedules_follow_the_method(self):
        self.assertEqual(mvrl.load_policy(self.root, "ppo", view="noisy").schedule, {"mode": "fixed", "view": 1})
        self.assertEqual(mvrl.load_policy(self.root, "mv-mf", view="noisy").schedule, {"mode": "all"})

    def test_one_episode_in_its_env(self):
        policy = mvrl.load_policy(os.path.join(self.root, "ppo", "seed_0"), view=0)
        env = policy.make_env()
        obs, info = env.reset(seed=3)
        steps, ret = 0, 0.0
        while True:
            action = policy.act(obs, info)
            self.assertIsInstance(action, int)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += reward
            steps += 1
            if terminated or truncated:
                break
        self.assertEqual(ret, steps)  # cartpole pays 1 per step

    def test_act_in_another_view(self):
        # One loaded policy acts as each view's: act(obs, view=...) gives what
        # the policy loaded for that view gives, on the same observations.
        for method in ("ppo", "mv-mf"):
            both = mvrl.load_policy(self.root, method, view="original")
            noisy = mvrl.load_policy(self.root, method, view="noisy")
            env = noisy.make_env()
            obs, info = env.reset(seed=5)
            for _ in range(30):
                a = noisy.act(obs)
                self.assertEqual(both.act(obs, view="noisy"), a)
                self.assertEqual(both.act(obs, view=1), a)
                obs, _, terminated, truncated, info = env.step(a)
                if terminated or truncated:
                    break
            with self.assertRaisesRegex(ValueError, "not one of the run's views"):
                both.act(obs, view="sideways")
            with self.assertRaisesRegex(ValueError, "not one of the run's views"):
                both.act(obs, view=2)

    def test_errors_name_the_problem(self):
        with self.assertRaisesRegex(ValueError, "name the method, one of mv-mf, ppo"):
            mvrl.load_policy(self.root)
        with self.assertRaisesRegex(ValueError, "no seed_7"):
            mvrl.load_policy(self.root, "ppo", seed=7)
        with self.assertRaisesRegex(ValueError, "not one of the run's views"):
            mvrl.load_policy(self.root, "ppo", view="sideways")
        with self.assertRaisesRegex(ValueError, "no such run directory"):
            mvrl.load_policy(os.path.join(self.root, "nowhere"))


if __name__ == "__main__":
    main()
