"""mvrl: multi-view reinforcement learning, from C++ (docs/python.md).

    import mvrl
    env = mvrl.make("cartpole", views=[{"name": "original", "type": "identity"},
                                       {"name": "noisy", "type": "paper_noisy"}])
    obs, info = env.reset(seed=0)          # obs: {"original": array, "noisy": array}
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    vec = mvrl.make_vec("cartpole", num_envs=8, threads=2)
    obs, info = vec.reset(seed=0)          # obs: {"original": [8, 4], "noisy": [8, 6]}

Envs, views, schedules and options are the "env" section of mvrl's JSON
configs: the same keys, checked the same way (a bad one raises
mvrl.ConfigError, a ValueError naming its JSON path).
"""
import json
import os

import numpy as np

from . import _mvrl
from ._mvrl import ConfigError, derive_seed, env_names
from .spaces import Box, Dict, Discrete, Space, batched, from_dict

__all__ = ["make", "make_vec", "load_policy", "load_config", "Env", "VecEnv", "Policy", "ConfigError", "env_names",
           "derive_seed", "Box", "Discrete", "Dict", "Space"]
__version__ = "0.1.0"


def load_config(file):
    """A config file as a dict, its "extends" resolved as the executables resolve
    them (bases relative to the file holding them; see docs/getting-started.md)."""
    return json.loads(_mvrl.load_config(os.fspath(file)))


def env_section(name=None, *, views=None, schedule=None, options=None, config=None):
    """The "env" config section that make() and make_vec() build from.

    config: a dict (an "env" section, or a whole experiment config holding
    one) or the path of such a JSON file; name, views, schedule and options
    replace its keys when given.
    """
    section = {}
    if config is not None:
        if isinstance(config, (str, os.PathLike)):
            config = load_config(config)
        if not isinstance(config, dict):
            raise TypeError(f"config: expected a dict or a JSON file's path, got {type(config).__name__}")
        section = dict(config.get("env", config))
        for key in ("num_envs", "threads"):  # make_vec's arguments, not the env's
            section.pop(key, None)
    if name is not None:
        section["name"] = name
    if "name" not in section:
        raise ValueError("mvrl.make: give an env name (one of " + ", ".join(env_names()) + ") or a config")
    if views is not None:
        section["views"] = list(views)
    if schedule is not None:
        section["schedule"] = schedule if isinstance(schedule, dict) else {"mode": schedule}
    if options is not None:
        section["options"] = dict(options)
    return section


def _observation_space(view_names, view_spaces):
    spaces = [from_dict(s) for s in view_spaces]
    if len(spaces) == 1:
        return spaces[0]
    return Dict(zip(view_names, spaces))


def _action(action):
    a = np.asarray(action, dtype=np.float32)
    return a.reshape(-1) if a.ndim != 1 else a


class _MultiViewEnvBase:
    """What Env and VecEnv share: observations by view, saved state, closing."""

    def _obs(self, views):
        return views[0] if self.num_views == 1 else dict(zip(self.view_names, views))

    def save_state(self):
        """Everything that determines the future (dynamics, every RNG stream), as a dict."""
        return json.loads(self._core.save_state())

    def load_state(self, state):
        self._core.load_state(json.dumps(state))

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Env(_MultiViewEnvBase):
    """One multi-view env, Gymnasium-style.

    With one view the observation is that view's array; with several it is
    a dict by view name. info holds the env's own step info plus "present"
    (uint8 per view: observed and its sensor working) and "active" (the
    scheduled view, -1 when every view is observed).
    """

    def __init__(self, section):
        self._env = self._core = _mvrl.Env(json.dumps(section))
        self.config = json.loads(self._env.config())
        self.view_names = list(self._env.view_names())
        self.num_views = len(self.view_names)
        self.observation_space = _observation_space(self.view_names, self._env.view_spaces())
        self.action_space = from_dict(self._env.action_space())
        self.spec = self._env.spec()
        self.metadata = {"render_modes": ["rgb_array"]}
        self.render_mode = "rgb_array"

    def reset(self, seed=None, options=None):
        if options:
            raise ValueError("Env.reset: mvrl envs take their options at make(); got reset options "
                             + ", ".join(options))
        views, present, active = self._env.reset(seed)
        return self._obs(views), {"present": present, "active": active}

    def step(self, action):
        views, reward, terminated, truncated, info, present, active = self._env.step(_action(action))
        info["present"] = present
        info["active"] = active
        return self._obs(views), reward, terminated, truncated, info

    def state(self):
        """The hidden state the views observe (float64)."""
        return self._env.state()

    def render(self):
        """An RGB frame [H, W, 3] uint8, or None when the env cannot draw."""
        return self._env.render()

    @property
    def elapsed_steps(self):
        return self._env.elapsed_steps()

    def __repr__(self):
        return f"mvrl.Env({self.spec['id']}, views={self.view_names})"


class VecEnv(_MultiViewEnvBase):
    """num_envs copies of one multi-view env, stepped in C++ threads.

    Arrays are batched along the first axis and handed over without a copy.
    Env i is reset with derive_seed(seed, i), so it is the same as
    mvrl.make(...).reset(seed=derive_seed(seed, i)) stepped alone.

    Autoreset (same-step, as SB3 and Gymnasium 0.26-0.29 vector envs): when
    env i's episode ends on a step, that step already returns the first
    observation of its next episode in row i; the last observation of the
    ended episode is row i of info["final_obs"] (rows of envs that did not
    end are zeros), and info["episode"] has "ended", "return", "length" and
    "truncated" per env (return NaN and length 0 where none ended).
    """

    def __init__(self, section, num_envs, threads=1):
        self._vec = self._core = _mvrl.VecEnv(json.dumps(section), int(num_envs), int(threads))
        self.num_envs = int(num_envs)
        self.config = json.loads(self._vec.config())
        self.view_names = list(self._vec.view_names())
        self.num_views = len(self.view_names)
        self.single_observation_space = _observation_space(self.view_names, self._vec.view_spaces())
        self.single_action_space = from_dict(self._vec.action_space())
        self.observation_space = batched(self.single_observation_space, self.num_envs)
        self.action_space = batched(self.single_action_space, self.num_envs)
        self.spec = self._vec.spec()

    def reset(self, seed=None, options=None):
        """Env i is reset with derive_seed(seed, i); without a seed every env
        continues its own streams (the first reset of all as with seed 0)."""
        if options:
            raise ValueError("VecEnv.reset: mvrl envs take their options at make_vec(); got reset options "
                             + ", ".join(options))
        views, present, active = self._vec.reset(None if seed is None else int(seed))
        return self._obs(views), {"present": present, "active": active}

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float32)
        views, reward, terminated, truncated, present, active, final_views, episode = self._vec.step(a)
        info = {"present": present, "active": active, "final_obs": self._obs(final_views), "episode": episode}
        return self._obs(views), reward, terminated, truncated, info


    def __repr__(self):
        return f"mvrl.VecEnv({self.spec['id']}, num_envs={self.num_envs}, views={self.view_names})"


def make(name=None, *, views=None, schedule=None, options=None, config=None):
    """One multi-view env: `name` (mvrl.env_names()) seen through `views`.

    views: a list of view objects as in the configs ({"name": ..., "type":
    "identity" | "paper_noisy" | ...}); default: the env's own observation.
    schedule: "all" (default), or a dict as the configs' "schedule".
    options: the env's options (the configs' "env.options").
    """
    return Env(env_section(name, views=views, schedule=schedule, options=options, config=config))


def make_vec(name=None, num_envs=1, *, threads=1, views=None, schedule=None, options=None, config=None):
    """num_envs copies of make(...)'s env, stepped in `threads` C++ threads."""
    return VecEnv(env_section(name, views=views, schedule=schedule, options=options, config=config),
                  num_envs, threads)


class Policy:
    """A trained run's policy for one view, as mvrl's experiments test it.

    make_env() gives the run's env with the schedule the experiment tests
    this view with (for per-view methods: only this view observed; MV-MF
    trained on all views: every view), so

        policy = mvrl.load_policy("runs/quickstart", method="mv-pt", seed=0, view="noisy")
        env = policy.make_env()
        obs, info = env.reset(seed=0)
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
            if terminated or truncated:
                break

    act() takes one observation (as mvrl.Env returns it) or a batch (as
    mvrl.VecEnv returns it). Policies with a memory (MV-PT's filtering
    posterior) restart it at reset(), and after make_env()'s env ends an
    episode the caller calls reset() before the next. act(obs, view=...)
    acts as the run's policy for another view (index or name), as the
    experiment tests that view: one loaded policy serves every view, and
    the view may change between steps (where one policy serves every view,
    as MV-PT's and MV-MF's do, its memory carries over; per-view policies
    each keep their own).
    """

    def __init__(self, run_dir, view=0, checkpoint=None, threads=1):
        self._policy = _mvrl.Policy(str(run_dir), checkpoint or "", int(threads))
        self.config = json.loads(self._policy.config())
        self.method = self._policy.method()
        self.seed = self._policy.seed()
        self.checkpoint = self._policy.checkpoint()
        self.run_dir = self._policy.run_dir()
        self.interactions = self._policy.interactions()
        self.view_names = [v.get("name", f"view{j}") for j, v in enumerate(self.config["env"]["views"])]
        self._schedules = {}
        self.view = self._view_index(view)
        self.schedule = self._schedule(self.view)
        probe = _mvrl.Env(json.dumps(env_section(config=self.config["env"])))
        self._view_ndims = [len(space["shape"]) for space in probe.view_spaces()]
        self._start = True

    def make_env(self):
        """The run's env, scheduled as the experiment tests this view."""
        section = dict(self.config["env"])
        section["schedule"] = self.schedule
        return Env(env_section(config=section))

    def reset(self):
        """The next act() begins an episode (policies with a memory restart it)."""
        self._start = True

    def _view_index(self, view):
        if isinstance(view, str):
            if view not in self.view_names:
                raise ValueError(f"view {view!r} is not one of the run's views {self.view_names}")
            return self.view_names.index(view)
        if isinstance(view, bool) or not isinstance(view, (int, np.integer)) or not 0 <= view < len(self.view_names):
            raise ValueError(f"view {view!r} is not one of the run's views (an index below "
                             f"{len(self.view_names)} or one of {self.view_names})")
        return int(view)

    def _schedule(self, view):
        if view not in self._schedules:
            self._schedules[view] = json.loads(self._policy.eval_schedule(view))
        return self._schedules[view]

    def _present(self, n, view):
        v = len(self.view_names)
        schedule = self._schedule(view)
        if schedule["mode"] == "fixed":
            present = np.zeros((n, v), np.uint8)
            present[:, schedule["view"]] = 1
            return present, np.full(n, schedule["view"], np.int64)
        return np.ones((n, v), np.uint8), np.full(n, -1, np.int64)

    def act(self, obs, info=None, deterministic=True, view=None):
        """The action for obs; view: act as the policy of this view (default: the loaded one)."""
        view = self.view if view is None else self._view_index(view)
        views = [obs] if not isinstance(obs, dict) else [obs[name] for name in self.view_names]
        if len(views) != len(self.view_names):
            raise ValueError(f"act: expected observations of the views {self.view_names}")
        single = np.ndim(views[0]) == self._view_ndims[0]
        arrays = [np.asarray(x, dtype=np.float32)[None] if single else np.asarray(x, dtype=np.float32) for x in views]
        n = arrays[0].shape[0]
        if info is not None and "present" in info:
            present = np.asarray(info["present"], np.uint8).reshape(n, -1)
            active = np.asarray(info["active"], np.int64).reshape(n)
        else:
            present, active = self._present(n, view)
        if self._start:
            # Every view's policy starts its episode (per-view methods hold one
            # policy per view, each with its own memory), so act(view=...) may
            # switch views within the episode.
            for v in range(len(self.view_names)):
                self._policy.episode_start(v, np.ones(n, dtype=bool))
            self._start = False
        actions = self._policy.act(arrays, present, active, view, deterministic)
        if not single:
            return actions
        a = actions[0]
        return int(a) if a.ndim == 0 or a.dtype.kind in "iu" else a

    def __repr__(self):
        return (f"mvrl.Policy({self.method}, seed {self.seed}, view {self.view_names[self.view]!r}, "
                f"{self.interactions} interactions)")


def load_policy(run_dir, method=None, seed=None, view=0, checkpoint=None, threads=1):
    """The policy of a trained mvrl_policy_learning run for one view.

    run_dir: the experiment's run directory (--out), or one method/seed run
    in it; method and seed may be left out where the run has only one.
    view: index or name. checkpoint: a file in the run's checkpoints/
    (default: the latest, which is the final one of a finished run).
    """
    path = _mvrl.find_run_dir(str(run_dir), method or "", seed)
    return Policy(path, view=view, checkpoint=checkpoint, threads=threads)
