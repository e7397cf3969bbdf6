"""examples/python/ppo_cartpole.py, a CleanRL-style PyTorch PPO over
mvrl.make_vec, solves multi-view Cartpole (mean of 20 episodes >= 195)."""
import os
import subprocess
import sys
import tempfile
import unittest

from mvrl_test import main

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python", "ppo_cartpole.py")


class ExamplePpo(unittest.TestCase):
    def test_solves_multi_view_cartpole(self):
        with tempfile.TemporaryDirectory() as d:
            curve = os.path.join(d, "curve.csv")
            run = subprocess.run([sys.executable, EXAMPLE, "--seed", "1", "--csv", curve],
                                 capture_output=True, text=True, timeout=280)
            print(run.stdout[-2000:], run.stderr[-2000:])
            self.assertEqual(run.returncode, 0, "the example did not solve Cartpole")
            self.assertIn("solved: mean return", run.stdout)
            with open(curve) as f:
                rows = f.read().splitlines()
            self.assertGreater(len(rows), 2)  # a learning curve was written
            self.assertGreaterEqual(float(rows[-1].split(",")[1]), 195.0)


if __name__ == "__main__":
    main()
