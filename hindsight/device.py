"""Whether this machine has the torch device a config names (a one-line error if not)."""

from __future__ import annotations

import torch

from hindsight.config.checks import ConfigError, check_device_name


def check_device(name: str) -> None:
    """`name` must be a device this machine has: checked before any env or net is built."""
    check_device_name(name)
    device = torch.device(name)
    if device.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise ConfigError(
                f"device {name!r} is not available: this torch {torch.__version__} sees no CUDA "
                "GPU; use --device cpu or install a CUDA build of torch"
            )
        if device.index is not None and device.index >= count:
            raise ConfigError(
                f"device {name!r} is not available: {count} CUDA GPU(s) seen; use cuda:0 to "
                f"cuda:{count - 1}"
            )
    elif device.type == "mps" and not torch.backends.mps.is_available():
        raise ConfigError(f"device {name!r} is not available on this machine; use --device cpu")


def usable_device(name: str) -> str:
    """`name` if this machine has it, else cpu: for loading runs trained elsewhere."""
    try:
        check_device(name)
    except ConfigError:
        return "cpu"
    return name
