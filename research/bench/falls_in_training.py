"""How often a trained blender falls in its training env (pushes, friction and observation noise on),
with sampled and with mean actions: `python research/bench/falls_in_training.py RUN [DECISIONS]`.

RUN is a task run folder (a copy of checkpoints/<run>); DECISIONS the high-level steps per env (default
600: 60 s at a hold of 5). Prints falls and time-outs per env-minute (docs/rl-blender.md)."""

import json
import sys
from pathlib import Path

import torch

from skillblender.build import build

run = Path(sys.argv[1])
decisions = int(sys.argv[2]) if len(sys.argv) > 2 else 600
meta = json.loads((run / "config.json").read_text())
cfg = meta["train"]
env, rsl, runner = build(meta["skill"], cfg, 11, 1, run_dir=run)
runner.load(str(run / "checkpoint.pt"))
torch.set_num_threads(1)
control_s = env.dt * cfg["actor"].get("hold", 1)  # seconds per high-level step
for mode in ("sampled", "mean"):
    obs = rsl.get_observations()
    act = runner.alg.act if mode == "sampled" else runner.get_inference_policy()
    falls = time_outs = 0
    with torch.inference_mode():
        for _ in range(decisions):
            obs, _, dones, extras = rsl.step(act(obs))
            timed_out = extras["time_outs"] > 0
            falls += int((dones.bool() & ~timed_out).sum())
            time_outs += int(timed_out.sum())
    minutes = rsl.num_envs * decisions * control_s / 60
    print(f"{mode}: {falls / minutes:.2f} falls, {time_outs / minutes:.2f} time-outs per env-minute ({minutes:.0f} env-min)")
