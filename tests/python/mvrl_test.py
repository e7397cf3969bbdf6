"""What the Python tests share: where the build is, and a runner that fails
when no test ran (a test file that collects nothing must not pass)."""
import os
import sys
import unittest

BIN_DIR = os.environ.get("MVRL_BIN_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "build", "bin"))

TWO_VIEWS = [{"name": "original", "type": "identity"}, {"name": "noisy", "type": "paper_noisy"}]


def main():
    result = unittest.main(exit=False, verbosity=2).result
    if result.testsRun == 0:
        print("no tests ran", file=sys.stderr)
    sys.exit(0 if result.wasSuccessful() and result.testsRun > 0 else 1)
