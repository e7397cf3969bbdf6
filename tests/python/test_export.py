"""mvrl_export's TorchScript file in Python: torch.jit.load gives a module
that acts as mvrl.load_policy's policy does, for whole batches."""
import os
import subprocess

import numpy as np
import torch

import mvrl
from mvrl_test import BIN_DIR, TrainedCartpoleTest, main, train_cartpole



class ExportInPython(TrainedCartpoleTest):
    def export(self, method, view):
        out = os.path.join(self.tmp.name, f"{method}_{view}.pt")
        run = subprocess.run([os.path.join(BIN_DIR, "mvrl_export"), self.root, "--method", method, "--view", view,
                              "--out", out], capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stderr)
        return torch.jit.load(out)

    def test_acts_as_the_policy(self):
        for method in ("ppo", "mv-mf"):
            for view in ("original", "noisy"):
                script = self.export(method, view)
                self.assertEqual(list(script.view_names), ["original", "noisy"])
                self.assertTrue(script.discrete_actions)
                policy = mvrl.load_policy(self.root, method, view=view)
                section = dict(policy.config["env"])
                section["schedule"] = policy.schedule
                vec = mvrl.VecEnv(mvrl.env_section(config=section), 4)
                obs, info = vec.reset(seed=3)
                for t in range(50):
                    want = policy.act(obs, info)
                    views = [torch.from_numpy(np.ascontiguousarray(obs[v])) for v in policy.view_names]
                    got = script(views, torch.from_numpy(info["present"]))
                    np.testing.assert_array_equal(got.numpy(), want, err_msg=f"{method} {view} step {t}")
                    obs, _, _, _, info = vec.step(want)

    def test_stateful_policy_carries_its_state(self):
        # Recurrent PPO: forward takes and returns the LSTM state; zeros at each episode's start.
        root = os.path.join(self.tmp.name, "recurrent")
        train_cartpole(root, methods=("ppo",), interactions=2048, sets=("ppo.recurrent=true",))
        out = os.path.join(self.tmp.name, "recurrent.pt")
        run = subprocess.run([os.path.join(BIN_DIR, "mvrl_export"), root, "--method", "ppo", "--view", "noisy",
                              "--out", out], capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stderr)
        script = torch.jit.load(out)
        self.assertTrue(script.stateful)
        policy = mvrl.load_policy(root, "ppo", view="noisy")
        env = policy.make_env()
        steps = 0
        for episode in range(3):
            obs, info = env.reset(seed=20 + episode)
            policy.reset()
            state = script.initial_state(1)
            for t in range(100):
                want = policy.act(obs, info)
                views = [torch.from_numpy(np.ascontiguousarray(obs[v]))[None] for v in policy.view_names]
                got, state = script(views, torch.from_numpy(np.asarray(info["present"], np.uint8))[None], state)
                self.assertEqual(int(got[0]), want, f"episode {episode} step {t}")
                obs, _, terminated, truncated, info = env.step(want)
                steps += 1
                if terminated or truncated:
                    break
        self.assertGreater(steps, 3 * 8)

    def test_bad_export_requests(self):
        out = os.path.join(self.tmp.name, "x.pt")
        for args, message in ((["--view", "sideways"], "not one of the run's views"),
                              (["--method", "dqn"], "no seed_<s> runs"),
                              ([], "--out FILE is required")):
            cmd = [os.path.join(BIN_DIR, "mvrl_export"), self.root] + (args if "--method" in args else
                                                                       ["--method", "ppo"] + args)
            if message != "--out FILE is required":
                cmd += ["--out", out]
            run = subprocess.run(cmd, capture_output=True, text=True)
            self.assertIn(run.returncode, (1, 2))
            self.assertIn(message, run.stderr)
            self.assertEqual(run.stderr.count("\n"), 1)  # one line


if __name__ == "__main__":
    main()
