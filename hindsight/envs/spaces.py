"""Flat float32 vectors for the entries of a goal env's observation dict, and back.

Storage, normaliser and networks see one flat float32 vector per entry. The env's own
`compute_reward` must still get goals in the env's format, so every encoding here is exact
and invertible on the values the env can produce:

- Box of any shape and dtype (float32/64, integer): flattened, cast to float32; decoded by
  reshaping and casting back (integers rounded first).
- MultiBinary (any shape): as an integer Box of 0/1.
- Discrete(n, start): one-hot of size n; decoded by argmax.
- MultiDiscrete(nvec): one one-hot block per component, concatenated; decoded per block.

Images (uint8 Box of 2 or 3 dimensions) are refused: pixels need an encoder this tool does
not have yet. `space_spec` writes an accepted space as plain JSON data and `space_from_spec`
rebuilds it, so a checkpoint's policy encodes raw observations without the env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np


class SpaceError(ValueError):
    """A space this tool cannot flatten; the message says which and what to do."""


@dataclass(frozen=True)
class Codec:
    """Encodes one observation-dict entry of `space` to [..., dim] float32 and back."""

    space: gym.Space
    dim: int
    kind: str
    """box | onehot | multi_onehot"""
    label: str = ""
    """How the env declares the space, when `space` is a stand-in (MultiBinary as a Box)."""

    @property
    def identity(self) -> bool:
        """A flat float32 Box: stored as it is."""
        shape = self.space.shape or ()
        return self.kind == "box" and len(shape) == 1 and self.space.dtype == np.float32

    def encode(self, x: np.ndarray) -> np.ndarray:
        """[..., *space.shape] (or [...] ints for Discrete) -> [..., dim] float32."""
        if self.identity:
            return np.asarray(x, np.float32)
        x = np.asarray(x)
        if self.kind == "box":
            lead = x.shape[: x.ndim - len(self.space.shape)]  # type: ignore[arg-type]
            return x.reshape(*lead, self.dim).astype(np.float32, copy=False)
        offsets, sizes, start = self._blocks()
        if self.kind == "onehot":
            x = x[..., None]
        else:
            x = x.reshape(*x.shape[: x.ndim - len(self.space.shape)], -1)  # type: ignore[arg-type]
        out = np.zeros((*x.shape[:-1], self.dim), np.float32)
        index = offsets + np.clip(x.astype(np.int64) - start, 0, sizes - 1)
        np.put_along_axis(out, index, 1.0, axis=-1)
        return out

    def decode(self, flat: np.ndarray) -> np.ndarray:
        """[..., dim] float -> values in the env's own format (shape and dtype)."""
        flat = np.asarray(flat)
        lead = flat.shape[:-1]
        space = self.space
        if self.kind == "box":
            values = flat.reshape(*lead, *space.shape)  # type: ignore[misc]
            if np.issubdtype(space.dtype, np.integer):  # type: ignore[arg-type]
                values = np.rint(values)
            return values.astype(space.dtype, copy=False)  # type: ignore[arg-type]
        offsets, sizes, start = self._blocks()
        picks = [
            np.argmax(flat[..., o : o + n], axis=-1) for o, n in zip(offsets, sizes, strict=True)
        ]
        values = np.stack(picks, axis=-1) + start
        if self.kind == "onehot":
            return values[..., 0].astype(space.dtype)  # type: ignore[arg-type]
        return values.reshape(*lead, *space.shape).astype(space.dtype)  # type: ignore[misc,arg-type]

    def flat_space(self) -> gym.spaces.Box:
        if self.kind == "box":
            low = np.asarray(self.space.low, np.float64).reshape(-1)  # type: ignore[attr-defined]
            high = np.asarray(self.space.high, np.float64).reshape(-1)  # type: ignore[attr-defined]
            return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        return gym.spaces.Box(0.0, 1.0, (self.dim,), np.float32)

    def diameter(self) -> float | None:
        """Largest Euclidean distance between two encoded values; None when unbounded."""
        if self.kind == "box":
            space = self.flat_space()
            if not (np.isfinite(space.low).all() and np.isfinite(space.high).all()):
                return None
            return float(np.linalg.norm(space.high.astype(np.float64) - space.low))
        return float(np.sqrt(2.0 * len(self._blocks()[1])))

    def describe(self) -> str:
        s = self.space
        if self.identity:
            return f"Box{s.shape} float32 as is"
        shape = self.label or (
            f"Box{s.shape} {s.dtype}" if isinstance(s, gym.spaces.Box) else str(s)
        )
        how = {"box": "flattened", "onehot": "one-hot", "multi_onehot": "one-hot per component"}
        return f"{shape} -> {how[self.kind]} {self.dim} float32"

    def _blocks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(block offsets, block sizes, value starts), one entry per component."""
        space = self.space
        if isinstance(space, gym.spaces.Discrete):
            sizes, start = np.array([space.n]), np.array([space.start])
        else:
            sizes = np.asarray(space.nvec, np.int64).reshape(-1)  # type: ignore[attr-defined]
            start = np.asarray(space.start, np.int64).reshape(-1)  # type: ignore[attr-defined]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return offsets, sizes.astype(np.int64), start.astype(np.int64)


def codec_for(space: gym.Space, key: str) -> Codec:
    """The codec of observation[key]; SpaceError for images and unsupported spaces."""
    if isinstance(space, gym.spaces.Box):
        if space.dtype == np.uint8 and len(space.shape) in (2, 3):
            raise SpaceError(
                f"observation[{key!r}] is an image (Box{space.shape} uint8); image observations "
                "are not supported yet: give a state vector in this key (e.g. positions), or "
                "encode the image yourself"
            )
        if not (np.issubdtype(space.dtype, np.floating) or np.issubdtype(space.dtype, np.integer)):
            raise SpaceError(f"observation[{key!r}] has dtype {space.dtype}; use a numeric Box")
        return Codec(space, int(np.prod(space.shape, dtype=np.int64)), "box")
    if isinstance(space, gym.spaces.MultiBinary):
        shape = tuple(int(n) for n in np.atleast_1d(space.n))
        box = gym.spaces.Box(0, 1, shape, np.int8)
        return Codec(box, int(np.prod(shape, dtype=np.int64)), "box", f"MultiBinary{shape}")
    if isinstance(space, gym.spaces.Discrete):
        return Codec(space, int(space.n), "onehot")
    if isinstance(space, gym.spaces.MultiDiscrete):
        return Codec(space, int(np.sum(space.nvec)), "multi_onehot")
    raise SpaceError(
        f"observation[{key!r}] has space {type(space).__name__}, which this tool cannot flatten; "
        "use Box, MultiBinary, Discrete or MultiDiscrete (nested Dict/Tuple: flatten them in a "
        "wrapper)"
    )


def space_spec(space: gym.Space) -> dict[str, Any]:
    """`space` (one `codec_for` accepts) as JSON data that `space_from_spec` rebuilds exactly;
    Box bounds are flat lists, an infinite bound written as None (JSON has no infinity)."""
    if isinstance(space, gym.spaces.Box):
        low, high = (
            [v if math.isfinite(v) else None for v in np.asarray(b).reshape(-1).tolist()]
            for b in (space.low, space.high)
        )
        return {"type": "Box", "shape": list(space.shape), "dtype": str(space.dtype), "low": low,
                "high": high}  # fmt: skip
    if isinstance(space, gym.spaces.MultiBinary):
        return {"type": "MultiBinary", "n": np.asarray(space.n).tolist()}
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, gym.spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": space.nvec.tolist(),
                "start": space.start.tolist(), "dtype": str(space.dtype)}  # fmt: skip
    raise SpaceError(f"no spec for space {type(space).__name__}; codec_for refuses it too")


def space_from_spec(spec: dict[str, Any]) -> gym.Space:
    """The space `space_spec` wrote."""
    kind = spec["type"]
    if kind == "Box":
        shape, dtype = tuple(spec["shape"]), np.dtype(spec["dtype"])
        low, high = (
            np.array([fill if v is None else v for v in spec[key]], dtype).reshape(shape)
            for key, fill in (("low", -np.inf), ("high", np.inf))
        )
        return gym.spaces.Box(low, high, shape, dtype)  # type: ignore[arg-type]
    if kind == "MultiBinary":
        return gym.spaces.MultiBinary(spec["n"])
    if kind == "Discrete":
        return gym.spaces.Discrete(spec["n"], start=spec["start"])
    if kind == "MultiDiscrete":
        nvec = np.asarray(spec["nvec"], spec["dtype"])
        return gym.spaces.MultiDiscrete(nvec, np.dtype(spec["dtype"]), start=spec["start"])  # type: ignore[arg-type]
    raise SpaceError(f"unknown space spec {kind!r}; the checkpoint is from another version")
