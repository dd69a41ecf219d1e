"""Wall time of the 8-worker FetchSlide run's forms, in one run on this machine: 8 ranks of 2
envs with batch 256 each (`--workers 8`, one torch thread a rank), against their arithmetic in
one process on two threads (`slide_8workers.EIGHT_WORKERS`), its 16 envs stepped in this
process (sync) or in 16 subprocesses (async). All train the same short budget of the FetchSlide
recipe of Borzillo and Cocci's DDPG+HER report and spend the same update GFLOP per env step.

    python -m benchmarks.her_paper.slide_8workers_forms         # 3 epochs of 5 cycles each
    python -m benchmarks.her_paper.slide_8workers_forms --epochs 2 --cycles 1   # smoke

A form is timed from its first to its last epoch's evaluation, so start-up (8 interpreters
importing torch, on 2 cores) is left out. Its seconds per cycle (training, evaluation left
out) and per evaluation (80 episodes in every form) give the projected hours of one seed: 50
epochs of 50 cycles and one evaluation each. This is a wall-time benchmark: nothing else may
run beside it. Writes benchmarks/results/slide_8workers_forms.json; the last printed line is its
JSON.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from benchmarks.common import machine, run_train, write_result
from benchmarks.flops import run_cost
from benchmarks.her_paper import slide_8workers
from hindsight.runio.plots import read_progress

STEPS_PER_CYCLE = slide_8workers.STEPS_PER_EPOCH // slide_8workers.CYCLES
"""16 episodes of FetchSlide's 50 steps: one cycle of the 8 workers, in every form."""
FORMS = {
    "8 ranks": ("--workers", str(slide_8workers.WORKERS), "--set", "torch_threads=1"),
    "one process, sync envs": (*slide_8workers.ONE_PROCESS, "--vector-mode", "sync"),
    "one process, async envs": slide_8workers.EIGHT_WORKERS,
}


def timing(run: Path, cycles: int) -> dict[str, float]:
    """Env steps per second between the first and the last evaluation of a finished run, and
    what they project for one seed of the report (50 epochs of 50 cycles, one eval each)."""
    cols = read_progress(run / "progress.csv")
    evals_done = len(cols.get("env_steps", []))
    if evals_done < 2:
        raise SystemExit(f"{run}/progress.csv has {evals_done} evaluation(s); give --epochs 2+")
    steps = cols["env_steps"][-1] - cols["env_steps"][0]
    wall = cols["wall_seconds"][-1] - cols["wall_seconds"][0]
    evals = sum(cols["time_eval"][1:])
    per_cycle = (wall - evals) / (cycles * (evals_done - 1))
    per_eval = evals / (evals_done - 1)
    epoch = slide_8workers.CYCLES * per_cycle + per_eval
    return {
        "env_steps_timed": steps,
        "wall_s_timed": round(wall, 2),
        "env_steps_per_s": round(steps / wall, 1),
        "s_per_cycle": round(per_cycle, 3),
        "s_per_eval": round(per_eval, 2),
        "projected_h_per_seed": round(slide_8workers.EPOCHS * epoch / 3600, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--cycles", type=int, default=5, help="cycles per epoch")
    args = parser.parse_args()
    steps = args.epochs * args.cycles * STEPS_PER_CYCLE
    common = [
        *("--preset", "baselines", "--env", "FetchSlide-v4", "--seed", "1"),
        *("--strategy", "future", "--replay-k", "4", "--total-steps", str(steps)),
        *("--set", f"cycles_per_epoch={args.cycles}", "--set", "collect_mode=sync"),
        *("--progress", "none"),
    ]
    figures: dict[str, object] = {"env_steps": steps, "machine": machine(2)}
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra in FORMS.items():
            out = Path(tmp) / name.replace(" ", "_")
            run_train(out, [*common, *extra])
            cost = run_cost(
                json.loads((out / "config.json").read_text()),
                json.loads((out / "env.json").read_text()),
            )
            figures[name] = {
                **timing(out, args.cycles),
                "gflop_per_env_step": None if cost is None else round(cost.gflop_per_env_step, 4),
                "args": [*common, *extra],
            }
            print(name, figures[name], flush=True)
    base = figures["8 ranks"]
    assert isinstance(base, dict)
    figures["speed_over_8_ranks"] = {
        name: round(form["env_steps_per_s"] / base["env_steps_per_s"], 3)
        for name in FORMS
        if isinstance(form := figures[name], dict)
    }
    write_result("slide_8workers_forms", figures)


if __name__ == "__main__":
    main()
