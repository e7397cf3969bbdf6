"""mvrl.make_vec: N envs in C++ threads equal N single envs; autoreset; errors."""
import unittest

import numpy as np

import mvrl
from mvrl_test import TWO_VIEWS, main


class VecEqualsSingles(unittest.TestCase):
    def check(self, name, num_envs, threads, steps, seed=5):
        vec = mvrl.make_vec(name, num_envs=num_envs, threads=threads, views=TWO_VIEWS)
        singles = [mvrl.make(name, views=TWO_VIEWS) for _ in range(num_envs)]
        obs, info = vec.reset(seed=seed)
        single_obs = [e.reset(seed=mvrl.derive_seed(seed, i))[0] for i, e in enumerate(singles)]
        rng = np.random.default_rng(0)
        space = vec.single_action_space
        ended = 0
        for t in range(steps):
            for i in range(num_envs):
                for v in vec.view_names:
                    np.testing.assert_array_equal(obs[v][i], single_obs[i][v], err_msg=f"step {t} env {i} view {v}")
            if isinstance(space, mvrl.Discrete):
                actions = rng.integers(space.n, size=num_envs)
            else:
                actions = rng.uniform(-1, 1, size=(num_envs,) + space.shape).astype(np.float32)
            obs, reward, terminated, truncated, info = vec.step(actions)
            self.assertEqual(reward.shape, (num_envs,))
            self.assertEqual(reward.dtype, np.float32)
            self.assertEqual(terminated.dtype, np.bool_)
            for i, e in enumerate(singles):
                a = int(actions[i]) if isinstance(space, mvrl.Discrete) else actions[i]
                o, r, term, trunc, _ = e.step(a)
                self.assertEqual(np.float32(r), reward[i])
                self.assertEqual((term, trunc), (bool(terminated[i]), bool(truncated[i])))
                self.assertEqual(bool(info["episode"]["ended"][i]), term or trunc)
                if term or trunc:
                    ended += 1
                    for v in vec.view_names:  # the ended episode's last observation
                        np.testing.assert_array_equal(info["final_obs"][v][i], o[v])
                    self.assertEqual(info["episode"]["length"][i], e.elapsed_steps)
                    o, _ = e.reset()
                else:
                    self.assertTrue(np.isnan(info["episode"]["return"][i]))
                single_obs[i] = o
        return ended

    def test_cartpole_four_envs_two_threads(self):
        self.assertGreater(self.check("cartpole", 4, 2, 300), 8)  # autoreset happens, and matches

    def test_hopper_three_envs(self):
        self.check("hopper", 3, 1, 120)

    def test_spaces_are_batched(self):
        vec = mvrl.make_vec("cartpole", num_envs=8, views=TWO_VIEWS)
        self.assertEqual(vec.observation_space["noisy"].shape, (8, 6))
        self.assertEqual(vec.single_observation_space["noisy"].shape, (6,))
        self.assertEqual(vec.single_action_space, mvrl.Discrete(2))
        obs, info = vec.reset(seed=0)
        self.assertEqual(obs["original"].shape, (8, 4))
        self.assertEqual(info["present"].shape, (8, 2))

    def test_reset_without_a_seed_continues_each_envs_streams(self):
        # As Env.reset(): the first seedless reset is reset(seed=0), later ones
        # go on with each env's own streams (new episodes, not a replay).
        vec = mvrl.make_vec("cartpole", num_envs=3, views=TWO_VIEWS)
        ref = mvrl.make_vec("cartpole", num_envs=3, views=TWO_VIEWS)
        first, _ = vec.reset()
        seeded, _ = ref.reset(seed=0)
        np.testing.assert_array_equal(first["noisy"], seeded["noisy"])
        again, _ = vec.reset()
        self.assertFalse(np.array_equal(again["noisy"], first["noisy"]))
        self.assertFalse(np.array_equal(again["original"][0], again["original"][1]))  # envs differ
        # The same as single envs reset without a seed after their first seeded reset.
        singles = [mvrl.make("cartpole", views=TWO_VIEWS) for _ in range(3)]
        for i, e in enumerate(singles):
            e.reset(seed=mvrl.derive_seed(0, i))
            o, _ = e.reset()
            np.testing.assert_array_equal(again["noisy"][i], o["noisy"])

    def test_returns_sum_the_rewards(self):
        vec = mvrl.make_vec("cartpole", num_envs=2)
        vec.reset(seed=1)
        totals = np.zeros(2)
        for _ in range(300):
            _, reward, _, _, info = vec.step(np.ones(2, dtype=np.int64))
            totals += reward
            for i in np.flatnonzero(info["episode"]["ended"]):
                self.assertAlmostEqual(info["episode"]["return"][i], totals[i])
                totals[i] = 0


class VecErrors(unittest.TestCase):
    def test_wrong_shape(self):
        vec = mvrl.make_vec("hopper", num_envs=2)
        vec.reset(seed=0)
        with self.assertRaisesRegex(ValueError, r"expected actions shaped \[2, 3\]"):
            vec.step(np.zeros((3, 3)))

    def test_bad_action_moves_no_env(self):
        vec = mvrl.make_vec("cartpole", num_envs=3)
        ref = mvrl.make_vec("cartpole", num_envs=3)
        vec.reset(seed=2)
        ref.reset(seed=2)
        with self.assertRaisesRegex(ValueError, r"env 2: cartpole-v0: bad action: .*got 7"):
            vec.step(np.array([0, 1, 7]))
        a, *_ = vec.step(np.array([1, 0, 1]))
        b, *_ = ref.step(np.array([1, 0, 1]))
        np.testing.assert_array_equal(a, b)

    def test_num_envs_must_be_positive(self):
        with self.assertRaisesRegex(ValueError, "num_envs"):
            mvrl.make_vec("cartpole", num_envs=0)


if __name__ == "__main__":
    main()
