"""Hindsight subgoal correction: where reaching settles against the target it is given, fitted as a
function of the target's place relative to the robot, and added to a script's reaching subgoal.

    python -m skillblender.hindsight far_reach --out runs/hindsight/far_reach.json

Reaching drives its subgoal (wrist − target) towards zero and settles at a steady-state error that
depends on where the target is: FarReach's script, which passes the goal block on as reaching's
subgoal, stops 1.5–2 cm short in x and 1.3 cm low on average, and by more or less in different parts
of the working space. Shifting the subgoal by the error reaching would settle at moves the wrist onto
the target (the skill settles where its subgoal reads that error). This module learns that error in
hindsight: it runs the script in `sb-eval`'s protocol (a new target every 5 s, no observation noise,
pushes or friction randomisation), records the signed wrist − target error at every target switch
where reaching had held the joints for at least `SETTLED_S`, and fits it by ridge regression on a
quadratic of both targets' positions relative to the pelvis (heading frame). A second round gathers
with the first correction applied and fits what is left on top of it.

The correction needs the simulator's state (base position and the targets), which a blender does not
see; it is a teacher's: `python -m skillblender.distill far_reach --teacher-correction F.json`
distils the script plus it, and the network has to infer the correction from its observation.
"""

import argparse
import json
import os
from pathlib import Path

import numpy as np

from .configs import GOAL_PASSTHROUGH

SETTLED_S = 0.5  # reaching alone for at least this long before a switch: the error is a settled one
NEW_TARGET = 0.2  # a goal-block jump larger than this (m) is a target switch (as the script's)
FORMAT = "skillblender-subgoal-correction/1"
# Tasks whose goals() hold both wrist targets (world frame) and whose script passes the goal block on
# as reaching's subgoal (configs.GOAL_PASSTHROUGH says where).
TASKS = ("far_reach",)


def target_features(env) -> np.ndarray:
    """Both wrist targets relative to the pelvis, in the heading frame (x forward, y left, z up):
    (num_envs, 6), left then right, from the targets of `goals()` (world frame)."""
    state, goals = env.state(), env.goals()
    yaw = state["rpy"][:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    cols = []
    for k in (0, 3):
        d = goals[:, k : k + 3] - state["base_pos"]
        cols += [c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]]
    return np.stack(cols, 1).astype(np.float64)


def _quadratic(f: np.ndarray) -> np.ndarray:
    n = f.shape[1]
    return np.stack([np.ones(len(f))] + list(f.T) + [f[:, i] * f[:, j] for i in range(n) for j in range(i, n)], 1)


class SubgoalCorrection:
    """correction = clip(quadratic(clip(features, lo, hi)) @ coef, ±max_m), added to the reaching
    subgoal (`goal` columns of the task's goal block, GOAL_PASSTHROUGH). Features are clipped to the
    range the fit saw: outside it (a target 2 m away while walking) the quadratic means nothing."""

    def __init__(self, task: str, coef, lo, hi, max_m: float, fit: dict | None = None):
        if task not in TASKS:
            raise ValueError(f"a subgoal correction is for {', '.join(TASKS)}, not {task!r}")
        self.task, self.max_m, self.fit = task, float(max_m), fit or {}
        self.coef, self.lo, self.hi = (np.asarray(v, np.float64) for v in (coef, lo, hi))
        if self.coef.shape != (28, 6) or self.lo.shape != (6,) or self.hi.shape != (6,):
            raise ValueError(
                f"a subgoal correction holds 28 × 6 coefficients and 6 feature bounds, got "
                f"{self.coef.shape}, {self.lo.shape}, {self.hi.shape}"
            )
        if not np.isfinite(self.coef).all():
            raise ValueError("the subgoal correction's coefficients are not finite")

    @property
    def skill(self) -> str:
        """The skill whose subgoal it corrects."""
        return GOAL_PASSTHROUGH[self.task]["skill"]

    def __call__(self, features: np.ndarray) -> np.ndarray:
        x = _quadratic(np.clip(features, self.lo, self.hi))
        return np.clip(x @ self.coef, -self.max_m, self.max_m).astype(np.float32)

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "task": self.task,
            "features": "both wrist targets − pelvis, heading frame (m)",
            "basis": "1, f, f_i f_j (i ≤ j)",
            "coef": self.coef.tolist(),
            "lo": self.lo.tolist(),
            "hi": self.hi.tolist(),
            "max_m": self.max_m,
            "fit": self.fit,
        }

    def save(self, path: Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(self.to_json(), indent=1) + "\n")

    @classmethod
    def load(cls, path) -> "SubgoalCorrection":
        try:
            d = json.loads(Path(path).read_text())
            if d.get("format") != FORMAT:
                raise ValueError(f"format {d.get('format')!r}, expected {FORMAT!r}")
            return cls(d["task"], d["coef"], d["lo"], d["hi"], d["max_m"], d.get("fit"))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise ValueError(f"cannot read a subgoal correction from {path}: {e}") from None


def fit(
    errors: np.ndarray,
    features: np.ndarray,
    task: str,
    base: SubgoalCorrection | None = None,
    ridge: float = 0.1,
    max_m: float = 0.05,
) -> SubgoalCorrection:
    """Ridge fit of the settled errors on the quadratic features, on top of `base` (the correction
    they were gathered under)."""
    x = _quadratic(features)
    coef = np.linalg.solve(x.T @ x + ridge * np.eye(x.shape[1]), x.T @ errors)
    lo, hi = features.min(0), features.max(0)
    if base is not None:
        coef, lo, hi = coef + base.coef, np.minimum(lo, base.lo), np.maximum(hi, base.hi)
    return SubgoalCorrection(task, coef, lo, hi, max_m)


def gather(
    task: str,
    skills_dir: str,
    seed: int,
    num_envs: int,
    correction: SubgoalCorrection | None = None,
    seconds: float = 25.0,
    threads: int | None = 1,
    progress: bool = True,
):
    """The script (plus `correction`) in sb-eval's protocol: (errors, features, reaching_s) at every
    target switch, errors the signed wrist − target of the goal block (m), reaching_s how long
    reaching had held the joints."""
    import torch
    from tqdm import tqdm

    from . import _native, make
    from .blend import blend_torch, output_from, subgoal_slice
    from .hierarchical import frozen_skills

    env = make(
        task,
        num_envs,
        seed=seed,
        threads=threads,
        obs_noise=False,
        push_interval_s=0,
        friction_randomization=False,
        goal_period_s=5.0,
    )
    script = _native.ScriptedBlender(task, skills_dir)
    skills = [f.as_blend_skill() for f in frozen_skills([f"{skills_dir}/{s}" for s in script.skill_names])]
    goal_dim = env.obs_layout["goal"].stop
    skill = GOAL_PASSTHROUGH[task]["skill"]
    reach = script.skill_names.index(skill)
    corrected = subgoal_slice([(n, s.goal_dim) for n, s in zip(script.skill_names, skills)], skill)
    obs, _ = env.reset()
    last, feats, reaching_steps = obs[:, :6].copy(), target_features(env), np.zeros(num_envs)
    rows = []
    for _ in tqdm(range(int(round(seconds / env.dt))), desc=f"{task} seed {seed}", unit="step", disable=not progress):
        _, w, g = script.act(obs)
        if correction is not None:
            g[:, corrected] += correction(feats)
        with torch.no_grad():
            act, weights, _ = blend_torch(
                torch.from_numpy(output_from(g, w)), torch.from_numpy(obs), goal_dim, skills, env.num_actions
            )
        reaching_steps = np.where(weights[:, reach].mean(dim=1).numpy() > 0.9, reaching_steps + 1, 0)
        obs, _, _, done, _ = env.step(np.ascontiguousarray(act.numpy()))
        done = done.astype(bool)
        switch = (np.abs(obs[:, :6] - last).max(axis=1) > NEW_TARGET) & ~done
        rows += [np.concatenate([last[i], feats[i], [reaching_steps[i] * env.dt]]) for i in np.nonzero(switch)[0]]
        reaching_steps[switch | done] = 0
        last, feats = obs[:, :6].copy(), target_features(env)
    r = np.array(rows).reshape(-1, 13)
    return r[:, :6], r[:, 6:12], r[:, 12]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m skillblender.hindsight",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "task", help=f"a task whose script passes its goal block of wrist targets to reaching ({', '.join(TASKS)})"
    )
    p.add_argument("--out", required=True, help="the correction's JSON file")
    p.add_argument(
        "--skills-dir", help="the frozen skills (default: the task's shipped blender's, assets/policies/<task>/skills)"
    )
    p.add_argument("--seeds", type=int, nargs="+", default=[11, 12], help="seeds to gather on (default 11 12)")
    p.add_argument("--check-seed", type=int, default=13, help="held-out seed the fit is measured on (default 13)")
    p.add_argument("--envs", type=int, default=256, help="rollouts per seed (default 256, 25 s each)")
    p.add_argument("--rounds", type=int, default=1, help="fits, each gathered under the one before (default 1)")
    p.add_argument("--ridge", type=float, default=0.1, help="ridge penalty of the fit (default 0.1)")
    p.add_argument("--max-correction", type=float, default=0.05, help="clip of each component (m, default 0.05)")
    return p


def main(argv=None) -> int:
    from . import _native
    from .paths import policies_dir

    a = _parser().parse_args(argv)
    if a.task not in TASKS:
        raise SystemExit(
            f"hindsight: {a.task!r} has no goal block of wrist targets that its script passes to "
            f"reaching ({', '.join(TASKS)} has)"
        )
    if a.rounds < 1 or a.envs < 1 or not a.ridge >= 0 or not a.max_correction > 0:
        raise SystemExit("hindsight: --rounds and --envs must be ≥ 1, --ridge ≥ 0, --max-correction > 0")
    skills_dir = a.skills_dir or str(policies_dir() / a.task / "skills")
    try:  # the skills, and somewhere to write, before minutes of rollouts
        _native.ScriptedBlender(a.task, skills_dir)
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    except (ValueError, OSError) as e:
        raise SystemExit(f"hindsight: {e}") from None
    correction, report = None, []
    for r in range(a.rounds + 1):
        e, f, t = gather(a.task, skills_dir, a.check_seed, a.envs, correction)
        settled = t >= SETTLED_S
        entry = {
            "round": r,
            "check_seed": a.check_seed,
            "switches": len(e),
            "error_m": round(float(np.abs(e).mean()), 5),
            "settled_switches": int(settled.sum()),
            "settled_error_m": round(float(np.abs(e[settled]).mean()), 5),
            "settled_signed_mean_m": [round(float(v), 4) for v in e[settled].mean(0)],
            # what no correction of the end point removes: switches reaching had not settled at
            "unsettled_share_of_error": round(float(np.abs(e[~settled]).sum() / np.abs(e).sum()), 3),
        }
        report.append(entry)
        print(
            f"round {r} ({'script' if correction is None else 'script + correction'}), seed {a.check_seed}: "
            f"mean per-axis |error| {entry['error_m']:.4f} m over {len(e)} switches; settled "
            f"{entry['settled_error_m']:.4f} m over {entry['settled_switches']}; the unsettled "
            f"{len(e) - entry['settled_switches']} hold {entry['unsettled_share_of_error']:.0%} of the error"
        )
        if r == a.rounds:
            break
        data = [gather(a.task, skills_dir, s, a.envs, correction) for s in a.seeds]
        e, f, t = (np.concatenate(c) for c in zip(*data))
        settled = t >= SETTLED_S
        correction = fit(e[settled], f[settled], a.task, correction, a.ridge, a.max_correction)
    rel = os.path.relpath(skills_dir)  # the repository's own skills named as in its docs
    correction.fit = {
        "skills_dir": skills_dir if rel.startswith("..") else rel,
        "seeds": a.seeds,
        "envs": a.envs,
        "ridge": a.ridge,
        "settled_s": SETTLED_S,
        "rounds": report,
    }
    try:
        correction.save(Path(a.out))
    except OSError as e:
        raise SystemExit(f"hindsight: cannot write {a.out}: {e}") from None
    print(f"correction written to {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
