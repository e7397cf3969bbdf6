#!/usr/bin/env python3
"""Records the upstream PyBullet trajectories that tests/test_bullet_envs.cpp
compares mvrl's Hopper and RACECAR against (tests/data/pybullet_*.json).

Runs pybullet_envs' HopperBulletEnv and RacecarGymEnv unmodified. Not run in
CI. Needs a pybullet build and bullet3's examples/pybullet/gym on the path:

  PYTHONPATH=<bullet3>/build/lib.linux-x86_64-cpython-311:<bullet3>/examples/pybullet/gym \\
    python3 tests/data/record_pybullet_golden.py tests/data

If gym is not installed, a minimal stand-in (spaces.Box/Discrete, Env,
utils.seeding, envs.registration) is put in its place: pybullet_envs only
needs those. The stand-in's seeding is numpy's RandomState(seed), not gym's
hashed seed, so the initial states differ from a real gym's; the files record
every initial state (Hopper: the joint angles; RACECAR: the ball's spawn
point), and the tests start mvrl from those, so the comparison tests the
dynamics, not the RNG.
"""
import json
import math
import os
import random
import sys
import time
import types

import numpy as np


def install_gym_stand_in():
  try:
    import gym  # noqa: F401
    return False
  except ImportError:
    pass
  gym = types.ModuleType("gym")
  gym.__version__ = "0.21.0"

  class Env(object):
    metadata = {}

    def seed(self, seed=None):
      return [seed]

  class Box(object):

    def __init__(self, low, high, shape=None, dtype=np.float32):
      low = np.asarray(low, dtype=dtype)
      high = np.asarray(high, dtype=dtype)
      if shape is not None:
        low = np.broadcast_to(low, shape)
        high = np.broadcast_to(high, shape)
      self.low, self.high, self.shape, self.dtype = low, high, low.shape, dtype

  class Discrete(object):

    def __init__(self, n):
      self.n = n

  spaces = types.ModuleType("gym.spaces")
  spaces.Box, spaces.Discrete = Box, Discrete
  utils = types.ModuleType("gym.utils")
  seeding = types.ModuleType("gym.utils.seeding")

  def np_random(seed=None):
    return np.random.RandomState(seed), seed

  seeding.np_random = np_random
  utils.seeding = seeding
  envs = types.ModuleType("gym.envs")
  registration = types.ModuleType("gym.envs.registration")

  class Registry(object):

    def __init__(self):
      self.env_specs = {}

  registration.registry = Registry()

  def register(id, **kwargs):
    registration.registry.env_specs[id] = kwargs

  registration.register = register
  registration.make = lambda *a, **k: None
  registration.spec = lambda id: registration.registry.env_specs[id]
  envs.registration = registration
  gym.Env, gym.spaces, gym.utils, gym.envs = Env, spaces, utils, envs
  for name, mod in [("gym", gym), ("gym.spaces", spaces), ("gym.utils", utils),
                    ("gym.utils.seeding", seeding), ("gym.envs", envs),
                    ("gym.envs.registration", registration)]:
    sys.modules[name] = mod
  return True


STAND_IN = install_gym_stand_in()

import pybullet  # noqa: E402
from pybullet_envs.gym_locomotion_envs import HopperBulletEnv  # noqa: E402
from pybullet_envs.bullet.racecarGymEnv import RacecarGymEnv  # noqa: E402


def r6(x):
  """Rounds to 6 decimals (far below every tolerance) to keep the files small."""
  if isinstance(x, (list, tuple, np.ndarray)):
    return [r6(v) for v in x]
  return round(float(x), 6)


# ---------------------------------------------------------------- Hopper

# Action scale per episode: full-scale random actions end in 7-20 steps; the
# gentle ones last longer (and fall more slowly).
HOPPER_SCALES = [1.0] * 8 + [0.2, 0.2]
HOPPER_OBS_STEPS = 10


def record_hopper():
  episodes = []
  for k, scale in enumerate(HOPPER_SCALES):
    env = HopperBulletEnv()
    env.seed(k)
    obs0 = env.reset()
    q0 = [j.get_position() for j in env.robot.ordered_joints]  # thigh, leg, foot
    rng = np.random.RandomState(100 + k)
    # float32 actions: what mvrl's Vec holds, so both sides see the same numbers.
    actions, obs, rewards = [], [r6(obs0)], []
    done = False
    while not done and len(actions) < 1000:
      a = (scale * rng.uniform(-1, 1, 3)).astype(np.float32)
      o, r, done, _ = env.step(a.astype(np.float64))
      actions.append([float(v) for v in a])
      if len(obs) <= HOPPER_OBS_STEPS:
        obs.append(r6(o))
      rewards.append(r6(env.rewards[:4]))  # alive, progress, electricity, joints_at_limit
    episodes.append({
        "init_joints": [float(v) for v in q0],
        "actions": actions,
        "obs": obs,
        "rewards": rewards,
        "length": len(actions),
    })
    env.close()
  return {
      "env": "HopperBulletEnv-v0",
      "note": "obs: the reset observation, then the first %d steps; rewards: alive, progress, "
              "electricity, joints_at_limit per step; actions are float32 values" % HOPPER_OBS_STEPS,
      "episodes": episodes,
  }


# ---------------------------------------------------------------- RACECAR


def racecar_actions(kind, rng):
  if kind == "straight":
    return [[1.0, 0.0]] * 21
  if kind == "steer_left":
    return [[1.0, 1.0]] * 21
  if kind == "steer_mixed":
    # Turns both ways, backs up, and coasts: every regime of the drivetrain.
    seq = [[1.0, 0.6]] * 5 + [[0.5, -1.0]] * 5 + [[-1.0, 0.3]] * 4 + [[0.0, 0.0]] * 3 + [[1.0, -0.4]] * 4
    return [[f32(v) for v in a] for a in seq]
  if kind == "random":
    return [[f32(v) for v in rng.uniform(-1, 1, 2)] for _ in range(21)]
  if kind == "chase":
    return None  # full speed, steering at the ball seen in upstream's observation (drives into it)
  raise ValueError(kind)


def f32(v):
  """Every action is a float32 value, what mvrl's Vec holds: both sides see the same numbers."""
  return float(np.float32(v))


def chase_action(obs):
  return [1.0, f32(max(-1.0, min(1.0, math.atan2(obs[1], obs[0]) / 0.5)))]


RACECAR_RUNS = [
    # (sequence, python random seed for the ball)
    ("straight", 0),
    ("straight", 32),  # passes the ball 0.6 m to its right
    ("steer_left", 1),
    ("steer_mixed", 2),
    ("random", 4),
    ("random", 5),
    ("random", 6),
    ("chase", 26),
    ("chase", 7),
]
# Upstream against itself: the same run with the car spawned 1 or 2 nm away
# (forward, back, left, right). The car's dynamics are chaotic (polygonal
# wheels rocking on a vertex, free spider gears), so this spread is the floor
# any other build of the same physics can reach.
RACECAR_SPREAD_SHIFTS = [(1, 0), (0, 1), (-1, 0), (0, -1), (2, 0), (0, 2), (-2, 0), (0, -2)]


def ball_spawn(seed):
  """The two random() draws of RacecarGymEnv.reset, replayed."""
  random.seed(seed)
  dist = 5 + 2. * random.random()
  ang = 2. * 3.1415925438 * random.random()
  return [dist * math.sin(ang), dist * math.cos(ang)]


def play_racecar(env, seed, actions, shift=None):
  """One episode of the unmodified env; shift (dx, dy in m) moves the car's spawn point."""
  if shift:
    load = env._p.loadURDF

    def shifted(path, pos=None, *args, **kwargs):
      if path.endswith("racecar_differential.urdf"):
        pos = [pos[0] + shift[0], pos[1] + shift[1], pos[2]]
      return load(path, pos, *args, **kwargs)

    env._p.loadURDF = shifted
  random.seed(seed)
  obs = [list(env.reset())]
  if shift:
    del env._p.loadURDF
  chase = actions is None
  actions = [] if chase else actions
  rewards, dones, poses = [], [], []
  for t in range(21):
    if chase:
      actions.append(chase_action(obs[-1]))
    o, r, done, _ = env.step(np.array(actions[t]))
    obs.append(list(o))
    rewards.append(r)
    dones.append(bool(done))
    p, q = env._p.getBasePositionAndOrientation(env._racecar.racecarUniqueId)
    poses.append([p[0], p[1], env._p.getEulerFromQuaternion(q)[2]])
    if done:
      break
  return actions, np.array(obs), rewards, dones, poses


def record_racecar():
  runs = []
  env = RacecarGymEnv(renders=False, isDiscrete=False)
  for n, (kind, seed) in enumerate(RACECAR_RUNS):
    rng = np.random.RandomState(200 + n)
    actions, obs, rewards, dones, poses = play_racecar(env, seed, racecar_actions(kind, rng))
    spread = np.zeros(len(obs))
    member_max, member_first = [], []
    for dx, dy in RACECAR_SPREAD_SHIFTS:
      _, o, _, _, _ = play_racecar(env, seed, actions, shift=(dx * 1e-9, dy * 1e-9))
      d = np.hypot(*(o - obs).T)
      spread = np.maximum(spread, d)
      member_max.append(d.max())
      member_first.append(int(np.argmax(d > 0.1)) if (d > 0.1).any() else -1)
    runs.append({
        "kind": kind,
        "ball": ball_spawn(seed),
        "actions": actions,
        "obs": r6(obs),
        "reward": r6(rewards),
        "done": dones,
        "car_xy_yaw": r6(poses),
        "upstream_spread": r6(spread),
        "upstream_member_max": r6(member_max),
        "upstream_member_first_over_0.1": member_first,
    })
  car = env._racecar.racecarUniqueId
  links = []
  for i in range(-1, env._p.getNumJoints(car)):
    d = env._p.getDynamicsInfo(car, i)
    name = "chassis" if i < 0 else env._p.getJointInfo(car, i)[12].decode()
    links.append({"name": name, "mass": r6(d[0]), "inertia": [float("%.6g" % v) for v in d[2]]})
  return {
      "env": "RacecarGymEnv(isDiscrete=False, actionRepeat=50, renders=False)",
      "links": links,
      "note": "obs: the ball's (x, y) in the car frame after reset, then after every step; "
              "ball: its spawn point (x, y) at z = 1; car_xy_yaw: the chassis pose after each step; "
              "upstream_spread: per step, the largest distance between obs and the obs of the same run "
              "with the car spawned (dx, dy) nm away, for (dx, dy) in %s (upstream_member_max: each of "
              "those runs' largest, upstream_member_first_over_0.1: the first step each is over 0.1 m, -1 never); links: getDynamicsInfo of the chassis and joints 0-19 (mass, local "
              "inertia diagonal)" % (RACECAR_SPREAD_SHIFTS,),
      "runs": runs,
  }


def racecar_steps_per_second(episodes=20):
  """RacecarGymEnv's env steps per wall and per CPU second, resets included (as mvrl_env bench)."""
  env = RacecarGymEnv(renders=False, isDiscrete=False)
  rng = np.random.RandomState(0)
  steps = 0
  wall, cpu = time.perf_counter(), time.process_time()
  for k in range(episodes):
    random.seed(k)
    env.reset()
    done = False
    while not done:
      _, _, done, _ = env.step(rng.uniform(-1, 1, 2))
      steps += 1
  return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)


def main():
  out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
  if len(sys.argv) > 2 and sys.argv[2] == "--bench":
    print("RacecarGymEnv: %.1f env steps per wall s, %.1f per CPU s" % racecar_steps_per_second())
    return
  meta = {"pybullet_api_version": pybullet.getAPIVersion(), "gym_stand_in": STAND_IN}
  for name, fn in [("pybullet_hopper.json", record_hopper), ("pybullet_racecar.json", record_racecar)]:
    data = fn()
    data.update(meta)
    with open(os.path.join(out, name), "w") as f:
      json.dump(data, f, separators=(",", ":"))
    print("wrote", os.path.join(out, name), os.path.getsize(os.path.join(out, name)), "bytes")


if __name__ == "__main__":
  main()
