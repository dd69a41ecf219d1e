"""Render a trained policy to MP4 or GIF.

MuJoCo envs render offscreen (`MUJOCO_GL=egl` works on a CPU with Mesa). Envs that cannot
render images, such as bit flipping, are drawn as a strip per step: the state's bits on top,
the goal's below, each cell green where the state matches the goal.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from hindsight.config import TrainConfig
from hindsight.config.checks import ConfigError
from hindsight.envs import make_env
from hindsight.runio.crashpoint import crash_point
from hindsight.runio.rundir import atomic_output
from hindsight.types import GoalEnvInfo

CELL = 24


class Rendered(Protocol):
    """What a video asks of a policy (`hindsight.policy.Policy`): its run's config and env,
    its flat view of the env's observation, and an action for it."""

    config: TrainConfig
    env_info: GoalEnvInfo

    def flatten(self, obs: dict[str, Any]) -> dict[str, np.ndarray]: ...

    def act(self, obs: dict[str, Any]) -> np.ndarray: ...


def record_video(
    policy: Rendered, output: str | Path, episodes: int = 3, seed: int = 0, fps: int = 25
) -> tuple[Path, int]:
    """Run `episodes` deterministic episodes of `policy` (`hindsight.policy.load`) and write
    their frames; returns (path, frames)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    output = Path(output)
    if output.is_dir() or str(output).endswith(os.sep):
        output = output / "policy.mp4"
    if output.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"video output must end in .mp4 or .gif, not {output.name!r}")
    cfg = policy.config
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", module="glfw")  # its own copy of the error
            env, native = _render_env(cfg.env_id, cfg.env_kwargs, cfg.single_goal)
            frames = _episodes(env, policy, native, episodes, seed)
    except Exception as exc:
        raise _render_error(exc) from exc
    with atomic_output(output) as tmp:
        _write(tmp, frames, fps)
    return output, len(frames)


def _episodes(
    env: Any, policy: Rendered, native: bool, episodes: int, seed: int
) -> list[np.ndarray]:
    frames: list[np.ndarray] = []
    try:
        crash_point("video")  # the renderer is open: the episodes begin
        for episode in range(episodes):
            obs, _ = env.reset(seed=seed + episode)
            frames.append(_frame(env, policy.flatten(obs), native))
            for _ in range(policy.env_info.horizon):
                obs, _, terminated, truncated, _ = env.step(policy.act(obs))
                frames.append(_frame(env, policy.flatten(obs), native))
                if terminated or truncated:
                    break
    finally:
        # Also on a signal: a renderer left open fails in its __del__ at exit, in ten lines.
        env.close()
    return frames


def _render_error(exc: Exception) -> Exception:
    """A rendering failure under a MUJOCO_GL other than egl names the value that works."""
    gl = os.environ.get("MUJOCO_GL", "")
    if gl == "egl" or not _looks_like_gl(exc):
        return exc
    # The half-built GL contexts fail again in __del__ at exit; the line below says it all.
    sys.unraisablehook = lambda *_: None
    cause = " ".join(str(exc).split())[:160] or type(exc).__name__
    no_display = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    hint = (
        " (glfw needs a display, and DISPLAY and WAYLAND_DISPLAY are unset)"
        if gl == "glfw" and no_display
        else ""
    )
    return ConfigError(
        f"MUJOCO_GL={gl} cannot render here{hint}: {cause}; use MUJOCO_GL=egl, which renders "
        "offscreen on a CPU with Mesa"
    )


def _looks_like_gl(exc: Exception) -> bool:
    text = f"{type(exc).__module__} {type(exc).__name__} {exc}".lower()
    return any(word in text for word in ("gl", "mujoco", "display", "render"))


def _render_env(env_id: str, env_kwargs: dict[str, Any], single_goal: bool) -> tuple[Any, bool]:
    from hindsight.envs.single_goal import SingleGoal

    try:
        env = make_env(env_id, env_kwargs, render_mode="rgb_array")
        native = "rgb_array" in (env.metadata.get("render_modes") or [])
    except (TypeError, ValueError):  # an entry point or env that takes no render_mode
        env, native = make_env(env_id, env_kwargs), False
    # The policy encodes the env's own observations; strips draw them flat (Policy.flatten).
    return (SingleGoal(env) if single_goal else env), native


def _frame(env: Any, obs: dict[str, np.ndarray], native: bool) -> np.ndarray:
    if native:
        image = env.render()
        if image is not None:
            return np.asarray(image, np.uint8)
    return strip_frame(np.asarray(obs["achieved_goal"]), np.asarray(obs["desired_goal"]))


def strip_frame(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Two rows of cells: achieved goal (top) and desired goal (bottom), [H, W, 3] uint8."""
    lo = min(achieved.min(), desired.min())
    span = max(achieved.max(), desired.max()) - lo or 1.0
    shade = lambda v: (40 + 200 * (v - lo) / span).astype(np.uint8)  # noqa: E731
    rows = np.stack([shade(achieved), shade(desired)])
    image = np.repeat(rows[..., None], 3, -1)
    match = np.isclose(achieved, desired, atol=1e-3)
    image[0, match] = (60, 200, 90)
    image = np.repeat(np.repeat(image, CELL, 0), CELL, 1)
    image[:, ::CELL] = image[::CELL] = 20  # grid lines between cells
    return image


def _write(output: Path, frames: list[np.ndarray], fps: int) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(
            output, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
        )
        return
    import imageio.v2 as imageio

    # macro_block_size=1 keeps odd frame sizes (strips) instead of resizing them.
    with imageio.get_writer(output, fps=fps, codec="libx264", macro_block_size=1) as writer:
        for frame in frames:
            writer.append_data(frame)  # type: ignore[attr-defined]
