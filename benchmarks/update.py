"""Milliseconds per DDPG update (3x256, batch 256) through our learner against a bare torch
loop doing the same math on the same batch, in one run; and, with --sweep, fp32 against bf16
autocast for 3x256 and 3x512 nets at batch 1024 and 256, plus Adam's for-loop, foreach and
fused steps (DDPG in fp32, the goal-env defaults' SAC in fp32 and bf16), all in one run
(ratios, not absolute times, are what compare across machines).

    python -m benchmarks.update [--batch-size 256] [--threads 1]
    python -m benchmarks.update --sweep [--calls 5]

Both sides start from the numpy minibatch the sampler returns, normalise inputs, compute the
clipped TD target with target networks, and take one Adam step for critic and actor. The sweep
forces bf16 even where the CPU lacks native bf16 (training would fall back to fp32 there, see
`resolve_precision`), so the table shows what emulated bf16 would cost.
"""

from __future__ import annotations

import argparse
import copy
from collections.abc import Callable
from functools import partial
from typing import TypeVar

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from benchmarks.common import time_per_call, write_result
from hindsight.algos.common import cpu_has_bf16
from hindsight.algos.ddpg import DDPG
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.factory import build_learner
from hindsight.algos.learner import LearnerSetup
from hindsight.algos.sac import SAC
from hindsight.config import DDPGConfig, SACConfig, TrainConfig
from hindsight.types import GoalEnvInfo, TransitionBatch

OBS, GOAL, ACT = 25, 3, 4  # FetchPush sizes
Learner = TypeVar("Learner", DDPG, SAC)


def random_batch(n: int, rng: np.random.Generator) -> TransitionBatch:
    return TransitionBatch(
        observation=rng.normal(size=(n, OBS)).astype(np.float32),
        goal=rng.normal(size=(n, GOAL)).astype(np.float32),
        action=rng.uniform(-1, 1, (n, ACT)).astype(np.float32),
        reward=-(rng.random(n) < 0.8).astype(np.float32),
        next_observation=rng.normal(size=(n, OBS)).astype(np.float32),
        discount=np.full(n, 0.98, np.float32),
        terminated=np.zeros(n, bool),
        relabeled=rng.random(n) < 0.8,
    )


class BareDDPG:
    """The same computation written as a plain loop body, no abstractions."""

    def __init__(self, gamma: float = 0.98) -> None:
        def net(i: int, o: int) -> nn.Sequential:
            return nn.Sequential(
                nn.Linear(i, 256),
                nn.ReLU(),
                nn.Linear(256, 256),
                nn.ReLU(),
                nn.Linear(256, 256),
                nn.ReLU(),
                nn.Linear(256, o),
            )

        self.actor, self.critic = net(OBS + GOAL, ACT), net(OBS + GOAL + ACT, 1)
        self.actor_t, self.critic_t = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.a_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-3)
        self.c_opt = torch.optim.Adam(self.critic.parameters(), lr=1e-3)
        self.mean, self.std = torch.zeros(OBS + GOAL), torch.ones(OBS + GOAL)
        self.gamma = gamma

    def update(self, b: TransitionBatch) -> None:
        o = torch.as_tensor(np.concatenate([b.observation, b.goal], 1))
        o2 = torch.as_tensor(np.concatenate([b.next_observation, b.goal], 1))
        o = ((o.clamp(-200, 200) - self.mean) / self.std).clamp(-5, 5)
        o2 = ((o2.clamp(-200, 200) - self.mean) / self.std).clamp(-5, 5)
        u, r = torch.as_tensor(b.action), torch.as_tensor(b.reward)[:, None]
        with torch.no_grad():
            q2 = self.critic_t(torch.cat([o2, torch.tanh(self.actor_t(o2))], 1))
            y = (r + self.gamma * q2).clamp(-1 / (1 - self.gamma), 0)
        critic_loss = F.mse_loss(self.critic(torch.cat([o, u], 1)), y)
        self.c_opt.zero_grad()
        critic_loss.backward()
        self.c_opt.step()
        pi = torch.tanh(self.actor(o))
        actor_loss = -self.critic(torch.cat([o, pi], 1)).mean() + pi.pow(2).mean()
        self.a_opt.zero_grad()
        actor_loss.backward()
        self.a_opt.step()


INFO = GoalEnvInfo(OBS, GOAL, ACT, 50, -np.ones(ACT, np.float32), np.ones(ACT, np.float32), None)


def with_adam(learner: Learner, kind: str) -> Learner:
    """`learner` with each of its Adams rebuilt as the for-loop, foreach or fused variant (the
    learners build fused ones where the device has the kernel, `algos.common.adam`)."""
    variants = {"for-loop": (False, None), "foreach": (True, None), "fused": (None, True)}
    foreach, fused = variants[kind]
    for name, optim in list(vars(learner).items()):
        if isinstance(optim, torch.optim.Adam):
            params = [p for group in optim.param_groups for p in group["params"]]
            lr = optim.param_groups[0]["lr"]
            setattr(learner, name, torch.optim.Adam(params, lr=lr, foreach=foreach, fused=fused))
    return learner


def learner(width: int, precision: str = "fp32", adam: str = "for-loop") -> DDPG:
    torch.manual_seed(0)
    config = DDPGConfig(hidden_sizes=(width,) * 3)
    encoder = InputEncoder(OBS, GOAL)
    ddpg = DDPG(config, LearnerSetup(INFO, encoder, (-50.0, 0.0), precision=precision))
    return with_adam(ddpg, adam)


def nets(widths: tuple[int, ...]) -> str:
    """Hidden widths as the sweep labels them: 3x128, or 256-128 where they differ."""
    return f"{len(widths)}x{widths[0]}" if len(set(widths)) == 1 else "-".join(map(str, widths))


SAC_NETS = nets(SACConfig().hidden_sizes)
"""The default SAC's widths."""


def sac(precision: str, adam: str) -> SAC:
    """The goal-env defaults' learner: SAC with its default nets."""
    torch.manual_seed(0)
    setup = LearnerSetup(INFO, InputEncoder(OBS, GOAL), (-50.0, 0.0), precision=precision)
    return with_adam(SAC(SACConfig(), setup), adam)


def sweep(calls: int, threads: int) -> None:
    """fp32 vs bf16 per (width, batch), then the Adam variants at 3x256 / 1024, one run."""
    rng = np.random.default_rng(0)
    rows = []
    for width in (256, 512):
        for batch_size in (1024, 256):
            batch = random_batch(batch_size, rng)
            ms = {}
            for precision in ("fp32", "bf16"):
                ddpg = learner(width, precision)
                ms[precision] = time_per_call(partial(ddpg.update, batch), calls, 2) * 1e3
            rows.append(
                {
                    "hidden": f"3x{width}",
                    "batch_size": batch_size,
                    "fp32_ms": round(ms["fp32"], 2),
                    "bf16_ms": round(ms["bf16"], 2),
                    "speedup_bf16": round(ms["fp32"] / ms["bf16"], 3),
                }
            )
            print(rows[-1], flush=True)
    adam: dict[str, dict[str, float]] = {}
    cases: dict[str, tuple[Callable[..., DDPG | SAC], int]] = {
        "ddpg 3x256 batch 1024 fp32": (partial(learner, 256, "fp32"), 1024),
        f"sac {SAC_NETS} batch 256 fp32": (partial(sac, "fp32"), 256),
        f"sac {SAC_NETS} batch 256 bf16": (partial(sac, "bf16"), 256),
    }
    for case, (make, batch_size) in cases.items():
        batch = random_batch(batch_size, rng)
        learners = {kind: make(adam=kind) for kind in ("for-loop", "foreach", "fused")}
        times: dict[str, list[float]] = {kind: [] for kind in learners}
        for _ in range(3):  # interleaved, so the variants see the same machine load
            for kind, each in learners.items():
                # 10x the calls: the variants differ by about a millisecond per update
                taken = time_per_call(partial(each.update, batch), 10 * calls, 2) * 1e3
                times[kind].append(taken)
        adam[case] = {kind: round(min(each_ms), 2) for kind, each_ms in times.items()}
        print(f"adam, {case}, ms/update:", adam[case], flush=True)
    write_result(
        "update_precision",
        {
            "threads": threads,
            "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "native_bf16": cpu_has_bf16(),
            "precision": rows,
            "adam_ms_per_update": adam,
        },
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--calls", type=int, default=100)
    parser.add_argument("--sweep", action="store_true", help="fp32/bf16 and Adam variants")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.sweep:
        sweep(args.calls, args.threads)
        return
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    ours, bare = build_learner(TrainConfig(algo="ddpg"), INFO), BareDDPG()
    assert isinstance(ours, DDPG)
    ours.encoder.merge(
        ours.encoder.local_stats(rng.normal(size=(100, OBS)), rng.normal(size=(100, GOAL)))
    )
    batch = random_batch(args.batch_size, rng)
    ours_ms, bare_ms = [], []
    for _ in range(3):  # interleave so both see the same machine load
        ours_ms.append(time_per_call(lambda: ours.update(batch), args.calls, 3) * 1e3)
        bare_ms.append(time_per_call(lambda: bare.update(batch), args.calls, 3) * 1e3)
    figures = {
        "batch_size": args.batch_size,
        "threads": args.threads,
        "ours_ms": round(min(ours_ms), 3),
        "bare_ms": round(min(bare_ms), 3),
    }
    figures["ratio"] = round(figures["ours_ms"] / figures["bare_ms"], 3)
    print(
        f"ours {figures['ours_ms']:.2f} ms, bare torch {figures['bare_ms']:.2f} ms, "
        f"ratio {figures['ratio']:.2f}"
    )
    write_result(f"update_b{args.batch_size}", figures)


if __name__ == "__main__":
    main()
