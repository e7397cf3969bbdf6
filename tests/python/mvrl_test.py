"""What the Python tests share: where the build is, and a runner that fails
when no test ran (a test file that collects nothing must not pass)."""
import os
import subprocess
import sys
import tempfile
import unittest

BIN_DIR = os.environ.get("MVRL_BIN_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "build", "bin"))

TWO_VIEWS = [{"name": "original", "type": "identity"}, {"name": "noisy", "type": "paper_noisy"}]


CARTPOLE_PPO = os.path.join(os.path.dirname(__file__), "..", "..", "experiments", "configs", "cartpole_ppo.json")


def train_cartpole(root, methods=("ppo", "mv-mf"), interactions=4096, episodes=4, sets=()):
    """A short mvrl_policy_learning run of cartpole_ppo.json's methods, seed 0, into `root`
    (`sets`: more KEY=VALUE overrides)."""
    methods_json = "[" + ",".join(f'"{m}"' for m in methods) + "]"
    extra = [a for kv in sets for a in ("--set", kv)]
    subprocess.run([os.path.join(BIN_DIR, "mvrl_policy_learning"), CARTPOLE_PPO, "--set", f"methods={methods_json}",
                    "--set", "seeds=[0]", "--set", f"total_interactions={interactions}",
                    "--set", f"eval.every={interactions // 2}", "--set", f"eval.episodes={episodes}",
                    *extra, "--out", root], check=True, capture_output=True)


class TrainedCartpoleTest(unittest.TestCase):
    """Tests on one short cartpole run (PPO and MV-MF, seed 0) in cls.root, made once per class."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = os.path.join(cls.tmp.name, "run")
        train_cartpole(cls.root)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()


def main():
    result = unittest.main(exit=False, verbosity=2).result
    if result.testsRun == 0:
        print("no tests ran", file=sys.stderr)
    sys.exit(0 if result.wasSuccessful() and result.testsRun > 0 else 1)
