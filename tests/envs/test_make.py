"""Env ids as gymnasium spells them, and env_kwargs errors that list the accepted keywords."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import pytest

from hindsight.envs import make_env

if TYPE_CHECKING:
    from tests.envs.synthetic import LineGoalEnv

LINE = "tests.envs.synthetic:LineGoalEnv"


def test_module_colon_id_imports_the_module_then_makes_the_registered_id():
    env = make_env("tests.envs.registering:LineGoalRegistered-v0", {"reward": "binary"})
    assert env.spec is not None
    line = cast("LineGoalEnv", env.unwrapped)
    assert env.spec.id == "LineGoalRegistered-v0" and line.reward_kind == "binary"


def test_an_entry_point_naming_a_module_says_to_name_a_class():
    with pytest.raises(ValueError, match="names a module, not an env class; give 'tests.envs.s"):
        make_env("tests.envs:synthetic")
    with pytest.raises(ValueError, match="looks like a module, not an env: give 'tests.envs.syn"):
        make_env("tests.envs.synthetic")


def test_an_unknown_keyword_lists_the_accepted_ones_on_one_line():
    with pytest.raises(ValueError) as err:
        make_env(LINE, {"rewards": "binary"})
    message = str(err.value)
    assert "does not take env_kwargs 'rewards'; it accepts: reward, success_key" in message
    assert "\n" not in message


def test_gymnasium_robotics_keywords_are_followed_through_base_classes():
    with pytest.raises(ValueError) as err:
        make_env("FetchReach-v4", {"reward": "dense"})
    message = str(err.value)
    assert "does not take env_kwargs 'reward'" in message and "reward_type" in message
    assert "\n" not in message
    fetch: Any = make_env("FetchReach-v4", {"reward_type": "dense"}).unwrapped  # untyped
    assert fetch.reward_type == "dense"


def test_a_wrong_typed_keyword_is_one_line_too():
    with pytest.raises(ValueError) as err:
        make_env("BitFlipping-v0", {"n_bits": "ten"})
    message = str(err.value)
    assert message.startswith("BitFlipping n_bits must be >= 1, a whole number (got 'ten')")
    assert """--env-kwargs '{"n_bits": 10}'""" in message and "\n" not in message


POINT_ENV = Path(__file__).resolve().parents[2] / "benchmarks" / "point_env.py"


@pytest.fixture
def env_folder(tmp_path, monkeypatch):
    """A folder holding myenv.py, made the current directory; sys.path as the `hindsight`
    command sees it (its own folder, not the user's) and restored afterwards."""
    folder = tmp_path / "project"
    folder.mkdir()
    shutil.copy(POINT_ENV, folder / "myenv.py")
    monkeypatch.chdir(folder)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(folder))])
    monkeypatch.delitem(sys.modules, "myenv", raising=False)
    yield folder
    sys.modules.pop("myenv", None)


def test_an_env_module_in_the_current_directory_trains_and_evaluates(env_folder, capsys):
    """`hindsight train --env myenv:PointGoalEnv --horizon 50`, run from the folder holding
    myenv.py, failed with "No module named 'myenv'"; so did `eval`."""
    from hindsight.cli import main

    out = str(env_folder / "run")
    args = ["train", "--env", "myenv:PointGoalEnv", "--horizon", "10", "--total-steps", "40"]
    assert main([*args, "--cycles-per-epoch", "2", "--progress", "none", "--out", out]) == 0
    sys.modules.pop("myenv")
    sys.path.remove(str(env_folder))  # a new process: eval finds the module on its own
    assert main(["eval", out, "--episodes", "2", "--json"]) == 0
    assert '"episodes": 2' in capsys.readouterr().out


def test_a_module_found_nowhere_names_pythonpath(env_folder, monkeypatch):
    monkeypatch.chdir(env_folder.parent)  # not the folder that holds myenv.py
    with pytest.raises(ValueError, match=r"No module named 'myenv'.*PYTHONPATH=\."):
        make_env("myenv:PointGoalEnv")
