"""A user's env module that cannot give an env is refused input (exit 2) in one line that
says what is wrong with it, not a crash with an AttributeError from inside the trainer."""

from __future__ import annotations

import pytest

from tests.test_bad_inputs import assert_refused

MODULES = [
    # (id, module source, entry point class, problem, fix)
    ("not-an-env", "class Thing:\n    pass\n", "Thing", "which is not an env", "gymnasium.Env"),
    (
        "no-spaces",
        "import gymnasium as gym\nclass NoSpaces(gym.Env):\n    pass\n",
        "NoSpaces",
        "has no observation_space and no action_space",
        "set them in its __init__",
    ),
    ("syntax-error", "def broken(:\n    pass\n", "X", "has a syntax error", "line 1"),
    ("exits-on-import", "import sys\nsys.exit(0)\n", "X", "called sys.exit(0)", "__main__"),
]


@pytest.mark.parametrize(
    ("source", "entry", "problem", "fix"), [m[1:] for m in MODULES], ids=[m[0] for m in MODULES]
)
def test_an_env_module_that_gives_no_env_is_refused_in_one_line(
    capsys, tmp_path, monkeypatch, request, source, entry, problem, fix
):
    name = "user_env_" + request.node.callspec.id.replace("-", "_")
    (tmp_path / f"{name}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    argv = ["train", "--env", f"{name}:{entry}", "--algo", "dqn", "--total-steps", "16",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert_refused(capsys, argv, problem, fix, tmp_path)
