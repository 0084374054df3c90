#!/usr/bin/env python3
"""Physics cross-check: four short experiments on the H1, our simulator against MuJoCo on the same URDF.

Our side is `cargo run --release --example crosscheck` (crates/sb-sim/examples/crosscheck.rs: the
env's settings, dt 0.02 s with 2 TGS substeps, implicit PD, armature 0.1 kg·m² and damping
1 N·m·s/rad on every joint). MuJoCo loads assets/h1/h1.urdf as bench/mujoco_h1.py does, with the same
gains, torque limits, armature and damping, at its own fine step (1 ms by default, implicitfast):

- standing: stiff standing gains (legs and torso Kp 1000), 3 s: pelvis height change and tilt;
- free fall: released at 3 m holding the default pose, 0.4 s: the drop against ½gt²;
- PD step: pelvis pinned at 2 m, default gains, left knee and left elbow targets +0.4 rad: time to
  90 % of the step, overshoot, error after 1.5 s;
- passive fall: all gains zero, released standing: pelvis height at 0.5, 1.0 and 1.5 s.

    python bench/physics_crosscheck.py [--mujoco-dt 0.001 0.005] [--json out.json]
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mujoco  # noqa: E402
import mujoco_h1  # noqa: E402

REPO = mujoco_h1.REPO
POLICY_DT = 0.02
G = 9.81


def ours(exe=None):
    """Our side's JSON; `exe`: a prebuilt `crosscheck` binary (e.g. against stock rapier)."""
    cmd = [exe] if exe else ["cargo", "run", "-q", "--release", "-p", "sb-sim", "--example", "crosscheck"]
    return json.loads(subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True).stdout)


def mujoco_side(dt, integrator, armature, damping):
    args = argparse.Namespace(
        urdf=os.path.join(REPO, "assets/h1/h1.urdf"), integrator=integrator, armature=armature, damping=damping, dt=[dt]
    )
    per = round(POLICY_DT / dt)

    def run(model, data, seconds, probe):
        rows = []
        for _ in range(round(seconds / POLICY_DT)):
            for _ in range(per):
                mujoco.mj_step(model, data)
            rows.append(probe(data))
        return np.array(rows).T

    res = {}
    model = mujoco_h1.build_model(args, stiff=True)
    data, _ = mujoco_h1.initial_data(model, stiff=True)
    z0 = float(data.qpos[2])
    pelvis = model.body("pelvis").id

    def tilt(d):
        r = d.xmat[pelvis].reshape(3, 3)
        return float(np.arccos(np.clip(r[2, 2], -1, 1)))

    z, t = run(model, data, 3.0, lambda d: (d.qpos[2], tilt(d)))
    res["standing"] = {"z0": z0, "z": z.tolist(), "tilt": t.tolist()}

    model = mujoco_h1.build_model(args, stiff=False)
    data, _ = mujoco_h1.initial_data(model, stiff=False)
    data.qpos[2] = 3.0
    mujoco.mj_forward(model, data)
    (z,) = run(model, data, 0.4, lambda d: (d.qpos[2],))
    res["free_fall"] = {"z0": 3.0, "z": z.tolist()}

    model = mujoco_h1.build_model(args, stiff=False, pinned_at=2.0)
    data = mujoco.MjData(model)
    ctrl = np.array([mujoco_h1.default_target(n) for n in mujoco_h1.JOINTS])
    qadr = [model.jnt_qposadr[model.joint(n).id] for n in mujoco_h1.JOINTS]
    data.qpos[qadr] = ctrl
    knee, elbow = mujoco_h1.JOINTS.index("left_knee_joint"), mujoco_h1.JOINTS.index("left_elbow_joint")
    q0 = [float(ctrl[knee]), float(ctrl[elbow])]
    ctrl[knee] += 0.4
    ctrl[elbow] += 0.4
    data.ctrl[:] = ctrl
    mujoco.mj_forward(model, data)
    k, e = run(model, data, 1.5, lambda d: (d.qpos[qadr[knee]], d.qpos[qadr[elbow]]))
    res["pd_step"] = {"q0": q0, "step": 0.4, "knee": k.tolist(), "elbow": e.tolist()}

    model = mujoco_h1.build_model(args, stiff=False)
    model.actuator_gainprm[:, 0] = 0.0  # no Kp
    model.actuator_biasprm[:, 1:3] = 0.0  # no Kp, no Kd
    data, _ = mujoco_h1.initial_data(model, stiff=False)
    z0 = float(data.qpos[2])
    (z,) = run(model, data, 1.5, lambda d: (d.qpos[2],))
    res["passive_fall"] = {"z0": z0, "z": z.tolist()}
    return res


def metrics(r):
    """The figures compared, from one side's time series."""
    st, ff, pd, pf = r["standing"], r["free_fall"], r["pd_step"], r["passive_fall"]
    t_ff = len(ff["z"]) * POLICY_DT
    m = {
        "standing: Δz after 3 s (mm)": 1000 * (st["z"][-1] - st["z0"]),
        "standing: max tilt (mrad)": 1000 * max(st["tilt"]),
        "free fall: drop − ½gt² at 0.4 s (mm)": 1000 * ((ff["z0"] - ff["z"][-1]) - 0.5 * G * t_ff**2),
    }
    for j in ("knee", "elbow"):
        q = np.array(pd[j])
        q0 = pd["q0"][0 if j == "knee" else 1]
        frac = (q - q0) / pd["step"]
        reach = np.nonzero(frac >= 0.9)[0]
        m[f"PD step, {j}: time to 90 % (ms)"] = 1000 * POLICY_DT * (reach[0] + 1) if len(reach) else float("nan")
        m[f"PD step, {j}: overshoot (%)"] = 100 * max(0.0, frac.max() - 1)
        m[f"PD step, {j}: error at 1.5 s (mrad)"] = 1000 * (q0 + pd["step"] - q[-1])
    for s in (0.5, 1.0, 1.5):
        m[f"passive fall: pelvis height at {s:.1f} s (m)"] = pf["z"][round(s / POLICY_DT) - 1]
    return m


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mujoco-dt", type=float, nargs="+", default=[0.001, 0.005], help="MuJoCo physics steps (s)")
    p.add_argument("--integrator", default="implicitfast", choices=["euler", "implicit", "implicitfast", "rk4"])
    p.add_argument(
        "--with-stock",
        action="store_true",
        help="also run our side on stock rapier 0.36.1 (built once by bench/run.py's stock_build)",
    )
    p.add_argument("--json", metavar="PATH", help="write the time series and figures as JSON")
    a = p.parse_args()
    r = ours()
    sides = {"ours, patched rapier (dt 0.02, 2 substeps)": r}
    if a.with_stock:
        import run

        sim_bench, _ = run.stock_build()
        sides["ours, stock rapier 0.36.1"] = ours(os.path.join(os.path.dirname(sim_bench), "crosscheck"))
    for dt in a.mujoco_dt:
        sides[f"MuJoCo dt {1000 * dt:g} ms"] = mujoco_side(dt, a.integrator, r["armature"], r["joint_damping"])
    table = {name: metrics(s) for name, s in sides.items()}
    names = list(table)
    print("| quantity | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for key in table[names[0]]:
        print(f"| {key} | " + " | ".join(f"{table[n][key]:.3f}" for n in names) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"sides": sides, "figures": table}, f)


if __name__ == "__main__":
    main()
