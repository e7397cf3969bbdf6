"""mvrl.make: the same env as C++, Gymnasium's shape, errors as exceptions."""
import csv
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np

import mvrl
from mvrl_test import BIN_DIR, TWO_VIEWS, main


def cpp_rollout(env, seed, steps, directory):
    """mvrl_env rollout's trajectory (its own random actions) as rows of dicts."""
    out = os.path.join(directory, f"{env}.csv")
    subprocess.run([os.path.join(BIN_DIR, "mvrl_env"), "rollout", "--env", env, "--seed", str(seed),
                    "--steps", str(steps), "--out", out], check=True, capture_output=True)
    with open(out) as f:
        return list(csv.DictReader(f))


def columns(row, prefix):
    keys = [k for k in row if k.startswith(prefix)]
    keys.sort(key=lambda k: int(k.rsplit("_", 1)[1]))
    return [row[k] for k in keys]


class RolloutEqualsCpp(unittest.TestCase):
    def check(self, name, steps):
        with tempfile.TemporaryDirectory() as d:
            rows = cpp_rollout(name, 3, steps, d)
        env = mvrl.make(name, views=TWO_VIEWS)
        obs, _ = env.reset(seed=3)
        episodes = 0
        for t, row in enumerate(rows):
            for view in env.view_names:
                # mvrl_env prints floats with 9 significant digits and doubles with 17: both round-trip exactly.
                want = np.array(columns(row, f"obs_{view}_"), dtype=np.float32)
                np.testing.assert_array_equal(obs[view], want, err_msg=f"{name} step {t} view {view}")
            np.testing.assert_array_equal(env.state(), np.array(columns(row, "state_"), dtype=np.float64),
                                          err_msg=f"{name} step {t} state")
            action = np.array(columns(row, "action_"), dtype=np.float32)
            if isinstance(env.action_space, mvrl.Discrete):
                action = int(action[0])
            obs, reward, terminated, truncated, info = env.step(action)
            self.assertEqual(reward, float(row["reward"]), f"{name} step {t}")
            self.assertEqual((terminated, truncated), (row["terminated"] == "1", row["truncated"] == "1"))
            if terminated or truncated:
                episodes += 1
                obs, _ = env.reset()
        return episodes

    def test_cartpole_bit_for_bit(self):
        self.assertGreater(self.check("cartpole", 400), 3)  # resets without a seed continue the same stream

    def test_pendulum_bit_for_bit(self):
        self.check("pendulum", 250)

    def test_hopper_bit_for_bit(self):
        self.check("hopper", 150)


class Spaces(unittest.TestCase):
    def test_cartpole_two_views(self):
        env = mvrl.make("cartpole", views=TWO_VIEWS)
        self.assertIsInstance(env.observation_space, mvrl.Dict)
        self.assertEqual(list(env.observation_space.keys()), ["original", "noisy"])
        self.assertEqual(env.observation_space["original"].shape, (4,))
        self.assertEqual(env.observation_space["noisy"].shape, (6,))  # two dummy dimensions
        self.assertEqual(env.action_space, mvrl.Discrete(2))
        obs, info = env.reset(seed=0)
        self.assertEqual(set(obs), {"original", "noisy"})
        self.assertEqual(obs["noisy"].dtype, np.float32)
        # The noisy view's noise may leave its bounds; the original view stays inside them.
        self.assertTrue(env.observation_space["original"].contains(obs["original"]))
        self.assertEqual(obs["noisy"].shape, env.observation_space["noisy"].shape)
        self.assertEqual(info["present"].tolist(), [1, 1])
        self.assertEqual(info["active"], -1)
        self.assertEqual(env.spec["max_episode_steps"], 200)

    def test_one_view_is_an_array(self):
        env = mvrl.make("hopper")
        self.assertIsInstance(env.observation_space, mvrl.Box)
        obs, _ = env.reset(seed=1)
        self.assertEqual(obs.shape, env.observation_space.shape)
        self.assertEqual(env.action_space.shape, (3,))
        np.testing.assert_array_equal(env.action_space.low, -np.ones(3, np.float32))
        np.testing.assert_array_equal(env.action_space.high, np.ones(3, np.float32))
        self.assertEqual(env.state().dtype, np.float64)

    def test_pong_image_views(self):
        env = mvrl.make("pong", views=[{"name": "original", "type": "pong_preprocess"},
                                       {"name": "mirror", "type": "pong_mirror"}])
        obs, _ = env.reset(seed=0)
        for name, space in env.observation_space.items():
            self.assertEqual(obs[name].shape, space.shape)
            self.assertEqual(len(space.shape), 3)

    def test_schedule_marks_the_active_view(self):
        env = mvrl.make("cartpole", views=TWO_VIEWS, schedule={"mode": "fixed", "view": 1})
        obs, info = env.reset(seed=0)
        self.assertEqual(info["active"], 1)
        self.assertEqual(info["present"].tolist(), [0, 1])
        self.assertFalse(obs["original"].any())  # unobserved views are zeros

    def test_render_and_state_round_trip(self):
        env = mvrl.make("cartpole")
        env.reset(seed=4)
        frame = env.render()
        self.assertEqual(frame.dtype, np.uint8)
        self.assertEqual(frame.ndim, 3)
        self.assertEqual(frame.shape[2], 3)
        saved = env.save_state()
        actions = [0, 1, 1, 0, 1]
        first = [env.step(a)[0] for a in actions]
        env.load_state(saved)
        again = [env.step(a)[0] for a in actions]
        for a, b in zip(first, again):
            np.testing.assert_array_equal(a, b)

    def test_config_file_and_resolved_config(self):
        env = mvrl.make(config=os.path.join(os.path.dirname(__file__), "..", "..", "experiments", "configs",
                                            "hopper_mvpt.json"))
        self.assertEqual(env.view_names, ["original", "noisy"])
        self.assertEqual(env.config["views"][1]["noise_std"], 0.1)

    def test_load_config_resolves_extends(self):
        # The quickstart's three PPO sections come from one part file.
        c = mvrl.load_config(os.path.join(os.path.dirname(__file__), "..", "..", "experiments", "configs",
                                          "quickstart.json"))
        self.assertNotIn("extends", json.dumps(c))
        self.assertEqual(c["ppo"], c["mv-mf"])
        self.assertEqual(c["ppo"], c["mv-pt"]["ppo"])
        self.assertEqual(c["ppo"]["horizon"], 512)
        self.assertEqual(c["env"]["views"][1]["type"], "paper_noisy")
        with self.assertRaisesRegex(ValueError, "nowhere.json"):
            mvrl.load_config("nowhere.json")


class Errors(unittest.TestCase):
    def test_bad_discrete_action_names_the_problem(self):
        env = mvrl.make("cartpole")
        env.reset(seed=0)
        with self.assertRaisesRegex(ValueError, r"bad action: expected an integer action in \[0, 2\), got 2"):
            env.step(2)
        with self.assertRaisesRegex(ValueError, "got 0.5"):
            env.step(0.5)

    def test_bad_box_action(self):
        env = mvrl.make("hopper")
        env.reset(seed=0)
        with self.assertRaisesRegex(ValueError, "expected 3 values"):
            env.step(np.zeros(2))
        with self.assertRaisesRegex(ValueError, "not finite"):
            env.step(np.array([0.0, np.nan, 0.0]))

    def test_step_before_reset(self):
        env = mvrl.make("cartpole")
        with self.assertRaisesRegex(RuntimeError, "before reset"):
            env.step(0)

    def test_config_errors_name_the_json_path(self):
        with self.assertRaisesRegex(mvrl.ConfigError, "env.name"):
            mvrl.make("no_such_env")
        with self.assertRaisesRegex(mvrl.ConfigError, r"env.views\[1\]"):
            mvrl.make("cartpole", views=[{"name": "a"}, {"name": "b", "type": "no_such_view"}])
        with self.assertRaisesRegex(mvrl.ConfigError, "env.options"):
            mvrl.make("cartpole", options={"no_such_option": 1})
        with self.assertRaises(ValueError):  # ConfigError is a ValueError
            mvrl.make("cartpole", schedule={"mode": "sometimes"})


if __name__ == "__main__":
    main()
