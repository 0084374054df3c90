#!/usr/bin/env python3
"""The benchmark suite: every part of the training and evaluation loop against its best peer, in
one run, written to docs/performance.md (+ docs/performance-growth.png).

    python bench/run.py [--quick] [--out docs/performance.md]

Builds what it needs (cargo --release), installs MuJoCo into the running interpreter if missing
(benchmark-only dependency). Sections: physics vs MuJoCo (1/8/64 worlds, 1/2 threads), env through
Python vs the raw Rust loop, the rapier patch against stock rapier (a second build of sim_bench), a PPO
iteration split, Rust MLP inference vs torch, sb-eval throughput
and peak memory, and cost growth with worlds (1 → 1024) and scene complexity. Each figure is the
median of repeated runs with min and max. Do not run it while anything else loads the machine.
"""

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "bench"))
sys.path.insert(0, os.path.join(REPO, "python"))


def med(v):
    return f"{statistics.median(v):,.0f} ({min(v):,.0f}–{max(v):,.0f})"


def med3(v, unit=""):
    return f"{statistics.median(v):.3f}{unit} ({min(v):.3f}–{max(v):.3f})"


def sim_section(repeats, seconds):
    import sim_vs_mujoco as svm

    svm.ensure_mujoco()
    import mujoco

    ours = svm.rapier_records(repeats, seconds)
    dt = ours[0]["dt"]
    peer = {(r["threads"], r["worlds"]): r for r in svm.mujoco_records(dt, repeats)}
    lines = [
        "## Physics: sb-sim (rapier multibody) vs MuJoCo, same URDF",
        "",
        f"MuJoCo {mujoco.__version__} (`rollout`, `nthread` = threads), dt {dt} s, both holding the default "
        "pose and resetting every simulated second; sb-sim: 2 TGS substeps, 4 PGS sweeps, implicit PD motors; "
        "MuJoCo: implicitfast, position actuators, the URDF's boxes.",
        "",
        "| worlds | threads | sb-sim physics steps/s | MuJoCo physics steps/s | sb-sim / MuJoCo |",
        "|---|---|---|---|---|",
    ]
    single = {r["worlds"]: r["steps_per_s_median"] for r in ours if r["threads"] == 1}
    ratios = {}
    for r in ours:
        m = peer[(r["threads"], r["worlds"])]
        ratio = r["steps_per_s_median"] / m["steps_per_s_median"]
        ratios[(r["worlds"], r["threads"])] = ratio
        lines.append(
            f"| {r['worlds']} | {r['threads']} | {r['steps_per_s_median']:,.0f} ({r['min']:,.0f}–{r['max']:,.0f}) "
            f"| {m['steps_per_s_median']:,.0f} ({m['min']:,.0f}–{m['max']:,.0f}) | {ratio:.3f} |"
        )
    scaling = {r["worlds"]: r["steps_per_s_median"] / single[r["worlds"]] for r in ours if r["threads"] == 2}
    lines += ["", "sb-sim 2-thread scaling: " + ", ".join(f"{w} worlds {s:.2f}×" for w, s in scaling.items()) + "."]
    # MuJoCo needs a finer step than ours for the same robot (docs/sim-to-sim.md runs the policies at
    # 5 ms), so the fair speed is simulated robot time per wall second at each engine's own step.
    fine_dt = 0.005
    fine = {(r["threads"], r["worlds"]): r for r in svm.mujoco_records(fine_dt, repeats)}
    lines += [
        "",
        f"Robot-seconds simulated per wall-second, each engine at its own step: sb-sim at dt {dt} s (as "
        f"above), MuJoCo at dt {fine_dt} s (its step for these policies, docs/sim-to-sim.md).",
        "",
        "| worlds | threads | sb-sim (robot-s/s) | MuJoCo dt 5 ms (robot-s/s) | sb-sim / MuJoCo |",
        "|---|---|---|---|---|",
    ]
    robot_ratios = {}
    for r in ours:
        m = fine[(r["threads"], r["worlds"])]
        a, b = r["steps_per_s_median"] * dt, m["steps_per_s_median"] * fine_dt
        robot_ratios[(r["worlds"], r["threads"])] = a / b
        lines.append(
            f"| {r['worlds']} | {r['threads']} | {a:,.0f} ({r['min'] * dt:,.0f}–{r['max'] * dt:,.0f}) | "
            f"{b:,.0f} ({m['min'] * fine_dt:,.0f}–{m['max'] * fine_dt:,.0f}) | {a / b:.2f} |"
        )
    return lines, {
        "sim_vs_mujoco_64x2": ratios.get((64, 2)),
        "scaling_64": scaling.get(64),
        "robot_s_vs_mujoco_5ms_1x1": robot_ratios.get((1, 1)),
        "robot_s_vs_mujoco_5ms_64x2": robot_ratios.get((64, 2)),
    }


def stock_build():
    """`sim_bench` and the Python extension built against stock rapier3d 0.36.1: this commit's
    workspace without its `[patch.crates-io]` section (docs/rapier-patch.md), exported to
    target/stock-rapier/src and built into its own target directory (kept between runs, so only the
    first run compiles). Returns the stock `sim_bench` and a `python/` directory whose
    `skillblender` package carries the stock extension."""
    import io
    import re
    import shutil
    import tarfile

    base = os.path.join(REPO, "target", "stock-rapier")
    src = os.path.join(base, "src")
    shutil.rmtree(src, ignore_errors=True)
    os.makedirs(src)
    tar = subprocess.run(
        ["git", "archive", "HEAD", "Cargo.toml", "Cargo.lock", ".cargo", "crates", "assets", "python"],
        cwd=REPO,
        check=True,
        capture_output=True,
    ).stdout
    tarfile.open(fileobj=io.BytesIO(tar)).extractall(src)
    toml = open(os.path.join(src, "Cargo.toml")).read()
    stock = re.sub(r"\n\[patch\.crates-io\][^\[]*", "\n", toml)
    assert "[patch" not in stock, "could not remove the [patch.crates-io] section"
    open(os.path.join(src, "Cargo.toml"), "w").write(stock)
    target = os.path.join(base, "target")
    # `--cfg stock_rapier` leaves out the calls into the patch's API (stock rapier has no
    # `set_implicit_coriolis`: it always integrates the velocity-product forces implicitly), on top
    # of the flags the patched build gets (scripts/env.sh).
    flags = os.environ.get("RUSTFLAGS") or os.environ.get("CARGO_BUILD_RUSTFLAGS", "")
    env = dict(os.environ, RUSTFLAGS=f"{flags} --cfg stock_rapier".strip())
    for what in (["-p", "sb-sim", "--example", "sim_bench", "--example", "crosscheck"], ["-p", "sb-py"]):
        subprocess.run(
            ["cargo", "build", "-q", "--release", *what, "--target-dir", target], cwd=src, check=True, env=env
        )
    # The package as maturin lays it out: the sources with the extension beside them.
    shutil.copy(
        os.path.join(target, "release", "lib_native.so"), os.path.join(src, "python", "skillblender", "_native.abi3.so")
    )
    return os.path.join(target, "release", "examples", "sim_bench"), os.path.join(src, "python")


def ppo_pairs(pairs, iterations, stock_python):
    """One PPO iteration through Python (bench/ppo_split.py), stock vs patched extension,
    alternating in subprocesses; per build, the per-iteration lists of the split."""
    runs = {"stock": {}, "patched": {}}
    script = os.path.join(REPO, "bench", "ppo_split.py")
    for _ in range(pairs):
        for name, python_dir in (("stock", stock_python), ("patched", os.path.join(REPO, "python"))):
            out = subprocess.run(
                [sys.executable, script, "--python-dir", python_dir, "--iterations", str(iterations), "--json"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            r = json.loads(out.splitlines()[-1])
            for k in ("simulation_s", "policy_forward_s", "update_s"):
                runs[name].setdefault(k, []).extend(r[k])
            runs[name]["transitions"] = r["transitions"]
    return runs


def patch_section(pairs, seconds, ppo_iterations):
    stock, stock_python = stock_build()
    patched = os.path.join(REPO, "target", "release", "examples", "sim_bench")
    # "patched, implicit": the patch with rapier's own (semi-implicit) Coriolis integration, the same
    # dynamics as stock; "patched": sb-sim's default, explicit Coriolis (docs/rapier-patch.md).
    variants = (("stock", stock, []), ("implicit", patched, ["--implicit-coriolis"]), ("patched", patched, []))
    rates = {name: {} for name, _, _ in variants}
    for _ in range(pairs):  # alternate, so drift in the machine's speed hits all alike
        for name, exe, flags in variants:
            out = subprocess.run(
                [exe, "--repeats", "1", "--seconds", str(seconds), "--worlds", "1,64", "--threads", "1,2", *flags],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            for r in (json.loads(line) for line in out.splitlines() if line.startswith("{")):
                rates[name].setdefault((r["worlds"], r["threads"]), []).append(r["steps_per_s_median"])
    lines = [
        "## The rapier patch: stock 0.36.1 vs the vendored branch-sparse multibody code",
        "",
        f"`sim_bench` (H1 holding its default pose, reset every simulated second) built from this commit with and "
        f"without `[patch.crates-io]`; the binaries alternate, {pairs} runs each (docs/rapier-patch.md). "
        "*Patched, implicit*: the patch with rapier's semi-implicit Coriolis integration (stock's dynamics); "
        "*patched*: sb-sim's default, explicit Coriolis.",
        "",
        "| worlds | threads | stock physics steps/s | patched, implicit | patched | implicit / stock | "
        "patched / stock (medians) |",
        "|---|---|---|---|---|---|---|",
    ]
    ratios = {}
    for key in sorted(rates["stock"]):
        s, i, p = rates["stock"][key], rates["implicit"][key], rates["patched"][key]
        ratios[key] = statistics.median(p) / statistics.median(s)
        implicit_ratio = statistics.median(i) / statistics.median(s)
        lines.append(
            f"| {key[0]} | {key[1]} | {med(s)} | {med(i)} | {med(p)} | {implicit_ratio:.2f}× | {ratios[key]:.2f}× |"
        )
    headline = {f"patched_over_stock_{w}x{t}": r for (w, t), r in ratios.items()}
    runs = ppo_pairs(pairs, ppo_iterations, stock_python)
    n = runs["stock"]["transitions"]
    lines += [
        "",
        f"One PPO iteration of `sb-train skill h1_walking` (default config, {n:,} transitions, 2 threads; "
        f"bench/ppo_split.py with each build's extension, alternating, {pairs} × {ppo_iterations} iterations): "
        "seconds per iteration, medians (min–max).",
        "",
        "| part | stock | patched | stock / patched |",
        "|---|---|---|---|",
    ]
    parts = (
        ("simulation_s", "simulation (env step via Python)"),
        ("policy_forward_s", "policy forward + storage"),
        ("update_s", "returns + PPO update"),
    )
    for r in runs.values():
        r["total_s"] = [a + b + c for a, b, c in zip(*(r[k] for k, _ in parts))]
    for k, name in parts + (("total_s", "**total**"),):
        s, p = runs["stock"][k], runs["patched"][k]
        lines.append(f"| {name} | {med3(s)} | {med3(p)} | {statistics.median(s) / statistics.median(p):.2f}× |")
    env_rates = {b: n / statistics.median(runs[b]["simulation_s"]) for b in runs}
    lines += [
        "",
        f"h1_walking env steps/s through Python (256 envs, 2 threads, inside the PPO loop): stock "
        f"{env_rates['stock']:,.0f}, patched {env_rates['patched']:,.0f}, "
        f"**{env_rates['patched'] / env_rates['stock']:.2f}×**.",
    ]
    headline |= {
        "python_env_patched_over_stock": env_rates["patched"] / env_rates["stock"],
        "ppo_iteration_stock_over_patched": statistics.median(runs["stock"]["total_s"])
        / statistics.median(runs["patched"]["total_s"]),
    }
    return lines, headline


def env_section(repeats, seconds):
    import env_python_vs_rust as epr

    py, rs, ratios, over = epr.paired("h1_walking", 64, 2, seconds, repeats)
    ratio = statistics.median(ratios)
    lines = [
        "## Env steps: through Python (zero-copy) vs the raw Rust loop",
        "",
        "h1_walking, 64 envs, 2 threads, zero actions (observations, rewards, resets included); "
        "Python and Rust runs alternate, the ratio is the median over the pairs.",
        "",
        "| path | env steps/s |",
        "|---|---|",
        f"| raw Rust loop (`env_bench`) | {med(rs)} |",
        f"| Python `VecEnv.step` | {med(py)} |",
        "",
        f"Python / Rust = {ratio:.3f} (pairs {min(ratios):.3f}–{max(ratios):.3f}; Python overhead "
        f"{100 * (1 - ratio):.1f} % of the step).",
        "",
        "Measured inside the Python process (wall time of `VecEnv.step` calls minus the time spent "
        "inside the Rust step, which the binding sums in `step_seconds`), immune to run-to-run drift: "
        f"the binding costs {100 * statistics.median(over):.2f} % of the step "
        f"({100 * min(over):.2f}–{100 * max(over):.2f} %).",
    ]
    return lines, {"python_over_rust": ratio, "python_overhead_in_process": statistics.median(over)}


def ppo_section(iterations):
    import ppo_split

    r = ppo_split.run("h1_walking", iterations, 2)
    total = [a + b + c for a, b, c in zip(r["simulation_s"], r["policy_forward_s"], r["update_s"])]
    lines = [
        "## One PPO iteration (sb-train, h1_walking default config)",
        "",
        f"{r['num_envs']} envs × {r['transitions'] // r['num_envs']} steps = {r['transitions']:,} transitions, "
        "2 sim threads, 2 torch threads.",
        "",
        "| part | seconds per iteration | share |",
        "|---|---|---|",
    ]
    for k, name in (
        ("simulation_s", "simulation (env step via Python)"),
        ("policy_forward_s", "policy forward + storage (rsl-rl act / process_env_step)"),
        ("update_s", "returns + PPO update (2 epochs × 4 minibatches)"),
    ):
        lines.append(f"| {name} | {med3(r[k])} | {100 * statistics.median(r[k]) / statistics.median(total):.0f} % |")
    lines.append(f"| total | {med3(total)} | {r['transitions'] / statistics.median(total):,.0f} transitions/s |")
    return lines, {"ppo_iteration_s": statistics.median(total)}


# The blender's config before the RL recipe (noise on the 19 blended joints, torch skills with
# gradients, one decision per control step), measured beside the recipe.
JOINT_NOISE = (
    "actor.class_name=skillblender.hierarchical:BlendedModel",
    "actor.hold=1",
    "actor.distribution_cfg.init_std=1.0",
)  # configs.joint_noise as --set flags


def blender_section(iterations):
    """A far_reach blender PPO iteration on one core, today's recipe against the joint-noise config,
    beside sb-eval's rate on the same env and core and the h1_reaching skill iteration."""
    import ppo_split

    rows = [
        ("h1_reaching skill (default config)", ppo_split.run("h1_reaching", iterations, 1)),
        (
            "far_reach blender, joint noise (BlendedModel, torch skills)",
            ppo_split.run("far_reach", iterations, 1, JOINT_NOISE),
        ),
        ("far_reach blender, output noise, hold 1", ppo_split.run("far_reach", iterations, 1, ("actor.hold=1",))),
        ("far_reach blender, the recipe (output noise, hold 5)", ppo_split.run("far_reach", iterations, 1)),
    ]
    import tempfile

    evals = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(3):
            subprocess.run(
                [
                    os.path.join(REPO, "target", "release", "sb-eval"),
                    "--task",
                    "far_reach",
                    "--rollouts",
                    "64",
                    "--threads",
                    "1",
                    "--json",
                    os.path.join(tmp, "m.json"),
                ],
                capture_output=True,
                check=True,
            )
            m = json.loads(open(os.path.join(tmp, "m.json")).read())
            evals.append(m["env_steps"] / m["wall_s"])
    sb_eval = statistics.median(evals)
    lines = [
        "## Blender training throughput (far_reach, one core)",
        "",
        "256 envs × 24 PPO steps per iteration, 1 sim thread, 1 torch thread; a PPO step is `hold` control "
        f"steps. sb-eval: `sb-eval --task far_reach --rollouts 64 --threads 1`, {sb_eval:,.0f} env steps/s "
        "(median of 3, Rust inference of the shipped blender).",
        "",
        "| config | simulation | skills | policy forward | update | env steps/s | vs joint noise | vs sb-eval |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rates = {}
    for name, r in rows:
        total = statistics.median(
            [
                a + b + c + d
                for a, b, c, d in zip(r["simulation_s"], r["skills_s"], r["policy_forward_s"], r["update_s"])
            ]
        )
        rates[name] = r["env_steps"] / total
    base = rates[rows[1][0]]
    for name, r in rows:
        parts = " | ".join(
            f"{statistics.median(r[k]):.2f} s" for k in ("simulation_s", "skills_s", "policy_forward_s", "update_s")
        )
        lines.append(
            f"| {name} | {parts} | {rates[name]:,.0f} | {rates[name] / base:.2f}× | {rates[name] / sb_eval:.2f}× |"
        )
    recipe = rates[rows[3][0]]
    return lines, {
        "blender_steps_per_s": recipe,
        "blender_vs_joint_noise": recipe / base,
        "blender_vs_sb_eval": recipe / sb_eval,
    }


def ray_section(iterations):
    import ray_overhead

    rows = [{"setup": label, **ray_overhead.run("h1_walking", w, t, iterations)} for label, w, t in ray_overhead.SETUPS]
    base = rows[0]
    lines = [
        "## Ray workers against one process (sb-train --workers, h1_walking default config)",
        "",
        f"{base['transitions']:,} transitions per PPO iteration (256 envs × 24 steps), split evenly over the "
        "workers; local Ray instance on this machine; learner with 2 torch threads. Medians of "
        f"{iterations} iterations after one warm-up.",
        "",
        "| setup | collect (s/it) | update (s/it) | iteration (s) | env steps/s | vs one process | "
        "weights out, transitions in (MB/it) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mb = f"{r['bytes_out'] / 1e6:.2f}, {r['bytes_in'] / 1e6:.1f}" if r["workers"] else "—"
        lines.append(
            f"| {r['setup']} | {r['collect_s']:.3f} | {r['learn_s']:.3f} | {r['iteration_s']:.3f} | "
            f"{r['steps_per_s']:,.0f} | {base['iteration_s'] / r['iteration_s']:.2f}× | {mb} |"
        )
    return lines, {f"ray_{r['workers']}w_{r['threads']}t_iteration_s": r["iteration_s"] for r in rows}


def inference_section(repeats):
    import inference

    rows = inference.run(os.path.join(REPO, "assets", "policies", "h1_walking"), repeats)
    lines = [
        "## Policy inference: Rust (sb-blend) vs torch, same weights",
        "",
        "The shipped h1_walking actor ([68, 512, 256, 128, 19], normaliser + ELU); torch "
        f"{__import__('torch').__version__} under `inference_mode` with `set_num_threads` = threads.",
        "",
        inference.markdown(rows),
    ]
    return lines, {f"inference_b{r['batch']}_t{r['threads']}": r["speedup"] for r in rows}


def sb_eval_section(repeats):
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "sb-blend", "--bin", "sb-eval"], cwd=REPO, check=True)
    exe = os.path.join(REPO, "target", "release", "sb-eval")
    out = os.path.join(REPO, "target", "bench_eval.json")
    rates, peaks = [], []
    for _ in range(repeats):
        pid = os.fork()
        if pid == 0:  # a fresh child per run, so ru_maxrss is this run's peak
            r = subprocess.run(
                [exe, "--skill", "h1_walking", "--command", "1,0", "--rollouts", "64", "--threads", "2", "--json", out],
                capture_output=True,
            )
            os._exit(r.returncode)
        _, status = os.waitpid(pid, 0)
        assert status == 0, "sb-eval failed"
        m = json.load(open(out))
        rates.append(m["env_steps"] / m["wall_s"])
        peaks.append(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
    lines = [
        "## sb-eval rollouts",
        "",
        "`sb-eval --skill h1_walking --command 1,0 --rollouts 64 --threads 2` (24-s rollouts, inference included).",
        "",
        "| env steps/s | peak memory (MiB) |",
        "|---|---|",
        f"| {med(rates)} | {max(peaks):.0f} |",
    ]
    return lines, {"sb_eval_steps_per_s": statistics.median(rates), "sb_eval_peak_mib": max(peaks)}


def growth_section(repeats, seconds, png):
    worlds = [1, 4, 16, 64, 256, 1024]
    rec = {}
    for scene in ("empty", "box_push"):
        out = subprocess.run(
            [
                "cargo",
                "run",
                "-q",
                "--release",
                "-p",
                "sb-sim",
                "--example",
                "sim_bench",
                "--",
                "--repeats",
                str(repeats),
                "--seconds",
                str(seconds),
                "--threads",
                "2",
                "--worlds",
                ",".join(map(str, worlds)),
                "--scene",
                scene,
            ],
            cwd=REPO,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        rec[scene] = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for scene, label in (("empty", "robot alone"), ("box_push", "+ table and box")):
        ax.plot(worlds, [1e6 * 2 / r["policy_steps_per_s_median"] for r in rec[scene]], marker="o", label=label)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("worlds (2 threads)")
    ax.set_ylabel("core-µs per world per policy step")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("cost per world step vs number of worlds")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    lines = [
        "## Growth with worlds and scene complexity",
        "",
        f"Policy steps/s on 2 threads (50 Hz control, 2 substeps each); plot: `{os.path.basename(png)}` "
        "(core-µs per world step = 2 threads / rate).",
        "",
        "| worlds | robot alone | + table and box | box scene / alone |",
        "|---|---|---|---|",
    ]
    for a, b in zip(rec["empty"], rec["box_push"]):
        lines.append(
            f"| {a['worlds']} | {a['policy_steps_per_s_median']:,.0f} ({a['policy_min']:,.0f}–{a['policy_max']:,.0f}) "
            f"| {b['policy_steps_per_s_median']:,.0f} ({b['policy_min']:,.0f}–{b['policy_max']:,.0f}) "
            f"| {b['policy_steps_per_s_median'] / a['policy_steps_per_s_median']:.2f} |"
        )
    lines += ["", f"![growth]({os.path.basename(png)})"]
    return lines, {}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="fewer repeats and shorter runs (a smoke test, noisy)")
    p.add_argument("--out", default=os.path.join(REPO, "docs", "performance.md"))
    p.add_argument("--only", help="comma-separated sections: sim,patch,env,ppo,blender,ray,inference,eval,growth")
    a = p.parse_args()
    reps, secs = (2, 0.5) if a.quick else (5, 1.5)
    only = set(a.only.split(",")) if a.only else {"sim", "patch", "env", "ppo", "ray", "inference", "eval", "growth"}
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "sb-sim", "--examples"], cwd=REPO, check=True)
    t0 = time.time()
    sections, headline = [], {}
    png = os.path.join(os.path.dirname(a.out), "performance-growth.png")
    steps = [
        ("sim", lambda: sim_section(reps, secs)),
        ("patch", lambda: patch_section(3 if not a.quick else 1, secs, 3 if not a.quick else 1)),
        ("env", lambda: env_section(5 if not a.quick else 1, 5 if not a.quick else 1)),
        ("ppo", lambda: ppo_section(5 if not a.quick else 1)),
        ("blender", lambda: blender_section(5 if not a.quick else 1)),
        ("ray", lambda: ray_section(5 if not a.quick else 1)),
        ("inference", lambda: inference_section(7 if not a.quick else 2)),
        ("eval", lambda: sb_eval_section(3 if not a.quick else 1)),
        ("growth", lambda: growth_section(3 if not a.quick else 1, 1.0 if not a.quick else 0.3, png)),
    ]
    for name, fn in steps:
        if name in only:
            print(f"[bench] {name} …", file=sys.stderr, flush=True)
            lines, h = fn()
            sections.append("\n".join(lines))
            headline.update(h)
    import torch

    head = [
        "# Performance (generated by `python bench/run.py`)",
        "",
        f"Run {datetime.datetime.now().isoformat(timespec='minutes')} on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Linux {platform.release()}; Python {platform.python_version()}, torch {torch.__version__}; "
        f"rustc {subprocess.run(['rustc', '--version'], capture_output=True, text=True).stdout.split()[1]} "
        f"(release, LTO, rustflags `{os.environ.get('RUSTFLAGS') or os.environ.get('CARGO_BUILD_RUSTFLAGS', '')}`). Suite wall time {time.time() - t0:.0f} s. "
        f"Medians of repeated runs, (min–max).",
        "",
    ]
    if a.only and os.path.exists(a.out):
        # A partial run replaces its own sections of the existing report and keeps the others.
        sections, headline, head = merge_report(a.out, sections, headline, head, sorted(only))
    report = "\n\n".join(["\n".join(head)] + sections) + "\n"
    with open(a.out, "w") as f:
        f.write(report)
    with open(os.path.splitext(a.out)[0] + ".json", "w") as f:
        json.dump(headline, f, indent=1)
    print(report)


def merge_report(path, new_sections, new_headline, head, names):
    """The report at `path` with the sections of the same title (their `## ` line) replaced by
    `new_sections` (new titles appended), its headline figures updated, and its header kept with a
    line saying which sections were re-run and when."""
    text = open(path).read()
    parts = text.split("\n\n## ")
    old_head, old_sections = parts[0], ["## " + p.rstrip("\n") for p in parts[1:]]
    title = lambda s: s.splitlines()[0]  # noqa: E731
    fresh = {title(s): s for s in new_sections}
    merged = [fresh.pop(title(s), s) for s in old_sections] + list(fresh.values())
    headline_path = os.path.splitext(path)[0] + ".json"
    old_headline = json.load(open(headline_path)) if os.path.exists(headline_path) else {}
    note = (
        f"Sections {', '.join(names)} re-run {datetime.datetime.now().isoformat(timespec='minutes')} "
        f"(`python bench/run.py --only {','.join(names)}`); the others are from the run above."
    )
    kept = [ln for ln in old_head.rstrip("\n").splitlines() if not ln.startswith(f"Sections {', '.join(names)} re-run")]
    return merged, {**old_headline, **new_headline}, kept + ["", note]


if __name__ == "__main__":
    main()
