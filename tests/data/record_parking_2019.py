#!/usr/bin/python3
"""Records parking trajectories of highway-env as the paper used it.

Replays fixed action sequences through highway-env's own ParkingEnv.step
(hence Vehicle.step of highway_env/vehicle/dynamics.py) at commit 7eb0d2bc
(2019-06-05) and writes tests/data/parking_2019_trajectories.json, which
tests/test_parking.cpp replays through mvrl's parking env with
"dynamics": "2019". Not run in CI.

    git --git-dir=<highway-env.git> archive 7eb0d2bc highway_env | tar x -C /tmp/hw2019
    /usr/bin/python3 tests/data/record_parking_2019.py --highway-env /tmp/hw2019 \
        --out tests/data/parking_2019_trajectories.json

Needs numpy only (Debian's python3-numpy); gym, pandas and pygame, which
that version imports, are replaced by the minimal stand-ins below (nothing
of them is on the stepping path except gym's seeding and pandas'
DataFrame.from_records(...)[features] in the observation).
"""
import argparse
import json
import sys
import types

import numpy as np


def install_stubs():
    gym = types.ModuleType("gym")

    class Env:
        pass

    class GoalEnv(Env):
        pass

    class Box:
        def __init__(self, low, high, shape=None, dtype=np.float32):
            self.low, self.high, self.shape, self.dtype = low, high, shape, dtype

    class Dict:
        def __init__(self, spaces):
            self.spaces = spaces

    class Discrete:
        def __init__(self, n):
            self.n = n

    spaces = types.ModuleType("gym.spaces")
    spaces.Box, spaces.Dict, spaces.Discrete = Box, Dict, Discrete
    utils = types.ModuleType("gym.utils")
    seeding = types.ModuleType("gym.utils.seeding")
    seeding.np_random = lambda seed=None: (np.random.RandomState(seed), seed)
    utils.seeding = seeding
    envs = types.ModuleType("gym.envs")
    registration = types.ModuleType("gym.envs.registration")
    registration.register = lambda **kwargs: None
    envs.registration = registration
    gym.Env, gym.GoalEnv, gym.spaces, gym.utils, gym.envs = Env, GoalEnv, spaces, utils, envs

    pandas = types.ModuleType("pandas")

    class Frame:
        def __init__(self, records):
            self.records = records

        def __getitem__(self, features):
            return np.array([[r[f] for f in features] for r in self.records])

    class DataFrame:
        @staticmethod
        def from_records(records):
            return Frame(records)

    pandas.DataFrame = DataFrame
    pygame = types.ModuleType("pygame")
    pygame.Surface = type("Surface", (), {})  # a base class in highway_env/road/graphics.py
    for name, module in [("gym", gym), ("gym.spaces", spaces), ("gym.utils", utils),
                         ("gym.utils.seeding", seeding), ("gym.envs", envs),
                         ("gym.envs.registration", registration), ("pandas", pandas),
                         ("pygame", pygame)]:
        sys.modules[name] = module


def sequences():
    """(name, initial heading, goal lane index, actions); actions are float32 values."""
    rng = np.random.RandomState(2019)
    out = []
    out.append(("random", 0.7, 3, rng.uniform(-1, 1, size=(100, 2))))
    turn = np.zeros((100, 2))
    turn[:15, 0] = 0.6
    turn[:, 1] = 0.8
    turn[60:, 1] = -0.5
    out.append(("turning", 2.0, 20, turn))
    # Full reverse past -40 m/s (after 40 steps): the 2019 speed clamp.
    reverse = np.zeros((100, 2))
    reverse[:, 0] = -1.0
    reverse[:, 1] = 0.05
    out.append(("reverse", 4.0, 12, reverse))
    # Outside [-1, 1]: the 2019 env did not clip.
    unclipped = np.tile([1.5, -1.2], (30, 1))
    out.append(("unclipped", 5.5, 29, unclipped))
    # Drives through spot 7 (x = -2, y = 14) and ends there with success.
    parks = np.zeros((30, 2))
    parks[:5, 0] = 1.0
    out.append(("parks", np.pi / 2 + np.arctan(2 / 14), 7, parks))
    return [(n, h, g, a.astype(np.float32).astype(np.float64)) for n, h, g, a in out]


def short(x):
    """12 significant digits: far below the tests' 1e-6, and half the file."""
    return float("%.12g" % x)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--highway-env", required=True, help="a directory holding highway_env/ at commit 7eb0d2bc")
    p.add_argument("--out", required=True)
    args = p.parse_args()
    install_stubs()
    sys.path.insert(0, args.highway_env)
    from highway_env.envs.parking_env import ParkingEnv

    records = []
    for name, heading, goal, actions in sequences():
        env = ParkingEnv()
        env.reset()
        # The start state and goal spot of the sequence (reset draws them from np_random).
        env.vehicle.heading = heading
        lane = env.road.network.lanes_list()[goal]
        env.goal.position = np.array(lane.position(lane.length / 2, 0), dtype=float)
        env.goal.heading = lane.heading
        steps = []
        for a in actions:
            obs, reward, terminal, info = env.step(a)
            v = env.vehicle
            steps.append({"action": [float(a[0]), float(a[1])],  # float32 values, kept exact
                          "x": short(v.position[0]), "y": short(v.position[1]),
                          "heading": short(v.heading), "speed": short(v.velocity),
                          "reward": short(reward), "success": bool(info["is_success"])})
            if terminal:
                break
        records.append({"name": name, "heading": heading, "goal_spot": goal,
                        "goal": [float(env.goal.position[0]), float(env.goal.position[1]), float(env.goal.heading)],
                        "steps": steps})
    commit = "7eb0d2bc81c17462aa552d7baa671897977230ff"
    doc = {"source": "eleurent/highway-env " + commit + " (2019-06-05), ParkingEnv.step / Vehicle.step",
           "script": "tests/data/record_parking_2019.py",
           "numpy": np.__version__,
           "sequences": records}
    with open(args.out, "w") as f:
        json.dump(doc, f, indent=None, separators=(",", ":"))
        f.write("\n")


if __name__ == "__main__":
    main()
