"""Gymnasium-robotics robot envs (Fetch, Hand) with their joint readings looked up once.

Every step, a gymnasium-robotics robot env builds its observation with
`mujoco_utils.robot_get_obs`, which finds each of the robot's joints by name
(`mj_name2id`), reads its type and address, and copies one slice of `qpos` and one of
`qvel` per joint. On FetchPush that is 15 joints and about a fifth of an env step, more
than everything but the physics itself, and the model never changes after the env is built.
`cache_joint_reads` gives the env a `_utils` whose `robot_get_obs` reads the same entries
through index arrays found once, so it returns the same values, dtype and shape
(tests/envs/test_robot_obs.py steps the stock and the cached env side by side and compares
every observation for exact equality). Every other helper is the library's own. A copy or
pickle of a Fetch env is rebuilt from its constructor's arguments (gymnasium's EzPickle), so
it comes back with the library's own reads; `make_env` is what adds the cache.
"""

from __future__ import annotations

import types
from collections.abc import Sequence
from typing import Any

import numpy as np

_SCALAR_JOINTS = (2, 3)  # mjJNT_SLIDE, mjJNT_HINGE: one qpos and one qvel entry each


class CachedJointReads:
    """A stand-in for the `mujoco_utils` module of one env: `robot_get_obs` for that env's
    model and joint names uses precomputed addresses; any other call goes to the module."""

    def __init__(self, utils: types.ModuleType, model: Any, joint_names: Sequence[str]) -> None:
        import mujoco

        self._utils, self._model, self._names = utils, model, joint_names
        robot = [n for n in joint_names if n.startswith("robot")]
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot]
        self._qpos: np.ndarray | None = None
        self._qvel: np.ndarray | None = None
        if robot and all(i >= 0 and int(model.jnt_type[i]) in _SCALAR_JOINTS for i in ids):
            self._qpos = np.asarray(model.jnt_qposadr[ids], dtype=np.intp)
            self._qvel = np.asarray(model.jnt_dofadr[ids], dtype=np.intp)

    def robot_get_obs(self, model: Any, data: Any, joint_names: Sequence[str]) -> Any:
        """The robot's joint positions and velocities, as `mujoco_utils.robot_get_obs`."""
        if self._qpos is None or model is not self._model or joint_names is not self._names:
            return self._utils.robot_get_obs(model, data, joint_names)
        # np.squeeze(np.array([...])) of one-entry slices is a 1-d copy; a lone joint gives 0-d.
        return np.squeeze(data.qpos[self._qpos]), np.squeeze(data.qvel[self._qvel])

    def __getattr__(self, name: str) -> Any:
        utils = self.__dict__.get("_utils")  # absent while a copy or unpickle builds self
        if utils is None:
            raise AttributeError(name)
        return getattr(utils, name)


def cache_joint_reads(env: Any) -> bool:
    """Give a gymnasium-robotics mujoco robot env (the unwrapped one) cached joint reads;
    any other env is left alone. Returns whether the env was changed."""
    utils = getattr(env, "_utils", None)
    names = getattr(getattr(env, "_model_names", None), "joint_names", None)
    model = getattr(env, "model", None)
    if not isinstance(utils, types.ModuleType) or names is None or model is None:
        return False
    if not utils.__name__.startswith("gymnasium_robotics.") or not hasattr(utils, "robot_get_obs"):
        return False
    env._utils = CachedJointReads(utils, model, names)
    return True
