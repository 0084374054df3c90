#!/usr/bin/env python3
"""MuJoCo peer benchmark for the Rust H1 simulator.

Loads the same URDF (assets/h1/h1.urdf) through MuJoCo's URDF importer, turns
it into a floating-base humanoid standing on a plane under PD position control,
and measures physics steps/s with mujoco.rollout for several (dt, threads,
worlds) combinations.  Run with --help for options.
"""

import argparse
import json
import os
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Same joint order as the Rust simulator's action vector.
JOINTS = [
    "left_hip_yaw_joint",
    "left_hip_roll_joint",
    "left_hip_pitch_joint",
    "left_knee_joint",
    "left_ankle_joint",
    "right_hip_yaw_joint",
    "right_hip_roll_joint",
    "right_hip_pitch_joint",
    "right_knee_joint",
    "right_ankle_joint",
    "torso_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
]
DEFAULT_POSE = {"hip_pitch": -0.4, "knee": 0.8, "ankle": -0.4}
# sb_sim::Gains::stiff_standing(): feet flat with the centre of mass over mid-foot.
STIFF_POSE = {"hip_pitch": -0.25, "knee": 0.8, "ankle": -0.55}


def joint_params(name, stiff):
    """(kp, kd, effort) for a joint, keyed on the substring of its name."""
    # Order matters: "hip_yaw" must not be caught by a shoulder "yaw" rule.
    if "hip" in name:
        kp, kd, effort = 200.0, 5.0, 200.0
    elif "knee" in name:
        kp, kd, effort = 300.0, 6.0, 300.0
    elif "ankle" in name:
        kp, kd, effort = 40.0, 2.0, 40.0
    elif "torso" in name:
        kp, kd, effort = 300.0, 6.0, 200.0
    elif "shoulder_yaw" in name:
        kp, kd, effort = 100.0, 2.0, 18.0
    elif "shoulder" in name:
        kp, kd, effort = 100.0, 2.0, 40.0
    elif "elbow" in name:
        kp, kd, effort = 100.0, 2.0, 18.0
    else:
        raise ValueError(name)
    if stiff and not ("shoulder" in name or "elbow" in name):
        kp = 1000.0  # --stiff: legs + torso only, arms keep their gains
    return kp, kd, effort


def default_target(name, stiff=False):
    for key, q in (STIFF_POSE if stiff else DEFAULT_POSE).items():
        if key in name:
            return q
    return 0.0


def build_model(args, stiff, pinned_at=None):
    """The H1 on a ground plane under PD position actuators; `pinned_at`: the pelvis welded to
    the world at that height (m) instead of floating."""
    spec = mujoco.MjSpec.from_file(args.urdf)
    # The URDF importer welds the root link to the world; with fusestatic on,
    # the compiler would then merge pelvis into the world body.  Adding a
    # freejoint first means only the massless, geom-less fixed links
    # (wrists, imu) get fused, which is harmless.
    spec.compiler.fusestatic = True
    spec.compiler.discardvisual = True
    if pinned_at is None:
        spec.body("pelvis").add_freejoint()
    else:
        spec.body("pelvis").pos = [0.0, 0.0, pinned_at]
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + args.integrator.upper())
    # Infinite ground plane (size 0 => infinite); MuJoCo takes the max of
    # the two geoms' frictions, and the URDF geoms import with friction 1.0.
    spec.worldbody.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], friction=[1.0, 0.005, 0.0001]
    )
    for name in JOINTS:
        kp, kd, effort = joint_params(name, stiff)
        j = spec.joint(name)
        j.armature = args.armature
        # Newer MuJoCo (4.x) stores damping as [linear, poly...]; older: scalar.
        if np.ndim(j.damping):
            j.damping = [args.damping] + [0.0] * (len(j.damping) - 1)
        else:
            j.damping = args.damping
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kd)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-0.85 * effort, 0.85 * effort]
    model = spec.compile()
    model.opt.timestep = args.dt[0]
    return model


def initial_data(model, stiff=False):
    """Default pose with the lowest collision box corner 1 mm above ground."""
    data = mujoco.MjData(model)
    ctrl = np.array([default_target(n, stiff) for n in JOINTS])
    for i, name in enumerate(JOINTS):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = ctrl[i]
    data.qpos[0:7] = [0, 0, 1.0, 1, 0, 0, 0]
    mujoco.mj_kinematics(model, data)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    min_z = np.inf
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue  # skip the plane
        corners = data.geom_xpos[g] + (signs * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T
        min_z = min(min_z, corners[:, 2].min())
    data.qpos[2] += 0.001 - min_z
    data.ctrl[:] = ctrl  # actuators were added in JOINTS order
    mujoco.mj_forward(model, data)
    return data, ctrl


def get_state(model, data):
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def bench_one(model, state0, ctrl, threads, worlds, repeats, ep_steps, target_s=1.5):
    """Aggregate physics steps/s; returns (rates, last trajectory).

    With ep_steps, every rollout call is one short episode from the initial
    state (like RL resets), repeated until ~target_s, so the timing reflects
    the standing/foot-contact regime rather than a robot lying on the floor
    for most of a long run.  Without it, one long rollout per measurement.
    """
    datas = [mujoco.MjData(model) for _ in range(threads)]
    init = np.tile(state0, (worlds, 1))
    control = ctrl.reshape(1, 1, -1)  # tiled over worlds and steps by rollout
    with rollout.Rollout(nthread=threads) as r:

        def run(nstep, ncalls, out):
            t0 = time.perf_counter()
            for _ in range(ncalls):
                r.rollout([model] * worlds, datas, init, control, nstep=nstep, state=out)
            return time.perf_counter() - t0

        # Calibrate so one measurement lasts ~target_s (also warms up).
        nstep, ncalls = ep_steps or 100, 1
        while True:
            out = np.empty((worlds, nstep, state0.size))
            el = run(nstep, ncalls, out)
            if el > 0.2:
                break
            if ep_steps:
                ncalls *= 4
            else:
                nstep *= 4
        scale = target_s / el
        if ep_steps:
            ncalls = max(1, round(ncalls * scale))
        else:
            nstep = max(1, int(nstep * scale))
        # Preallocate the trajectory output so allocation is not timed.
        out = np.empty((worlds, nstep, state0.size))
        rates = [worlds * nstep * ncalls / run(nstep, ncalls, out) for _ in range(repeats)]
    return rates, out


def standing_check(args):
    """Fidelity sanity check: stiff gains, one world, dt 0.005, 10 s.

    Returns {t: (pelvis z, pelvis tilt from vertical in degrees)}.
    """
    model = build_model(args, stiff=True)
    model.opt.timestep = 0.005
    data, _ = initial_data(model, stiff=True)
    marks = {}
    for step in range(int(round(10 / 0.005)) + 1):
        t = step * 0.005
        if any(abs(t - m) < 1e-9 for m in (0, 1, 2, 5, 10)):
            tilt = np.degrees(np.arccos(np.clip(data.xmat[model.body("pelvis").id][8], -1, 1)))
            marks[round(t)] = (float(data.qpos[2]), float(tilt))
        mujoco.mj_step(model, data)
    return marks


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--urdf", default=os.path.join(REPO, "assets/h1/h1.urdf"))
    p.add_argument("--dt", type=float, nargs="+", default=[0.005])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--worlds", type=int, nargs="+", default=[1, 8, 64])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument(
        "--decimation", type=int, default=1, help="physics steps per policy step (for the policy steps/s column)"
    )
    p.add_argument("--stiff", action="store_true", help="legs+torso kp 1000 for the throughput runs")
    p.add_argument("--armature", type=float, default=0.1)
    p.add_argument("--damping", type=float, default=1.0)
    p.add_argument(
        "--integrator",
        default="implicitfast",
        choices=["euler", "implicit", "implicitfast", "rk4"],
        help="implicitfast integrates the actuators' kv implicitly",
    )
    p.add_argument(
        "--horizon",
        type=float,
        default=1.0,
        help="episode length in s per rollout call (0: one long rollout); the PD-only robot tips over after ~1.8 s",
    )
    p.add_argument("--json", metavar="PATH", help="write results as JSON")
    args = p.parse_args()

    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}, cpus {os.cpu_count()}")
    model = build_model(args, args.stiff)
    data, ctrl = initial_data(model)
    print(
        f"model: nq={model.nq} nv={model.nv} nbody={model.nbody} ngeom={model.ngeom} "
        f"nu={model.nu} integrator={args.integrator} pelvis z0={data.qpos[2]:.4f} "
        f"initial contacts={data.ncon}"
    )

    results = []
    print("\n| dt | threads | worlds | physics steps/s (median) | min | max | policy steps/s | pelvis z at end |")
    print("|---|---|---|---|---|---|---|---|")
    for dt in args.dt:
        model.opt.timestep = dt
        state0 = get_state(model, data)
        for threads in args.threads:
            for worlds in args.worlds:
                ep_steps = max(1, round(args.horizon / dt)) if args.horizon > 0 else None
                rates, out = bench_one(model, state0, ctrl, threads, worlds, args.repeats, ep_steps)
                med = statistics.median(rates)
                rec = dict(
                    engine="mujoco",
                    dt=dt,
                    horizon_s=args.horizon,
                    threads=threads,
                    worlds=worlds,
                    steps_per_s_median=med,
                    min=min(rates),
                    max=max(rates),
                    policy_steps_per_s=med / args.decimation,
                )
                results.append(rec)
                # FULLPHYSICS state is [time, qpos, ...]: qpos[2] is pelvis z.
                # A fallen robot has other contacts, so report it next to the rate.
                z_end = out[0, -1, 1 + 2]
                print(
                    f"| {dt} | {threads} | {worlds} | {med:,.0f} | {min(rates):,.0f} | "
                    f"{max(rates):,.0f} | {med / args.decimation:,.0f} | {z_end:.3f} |",
                    flush=True,
                )

    print("\nStanding check (stiff gains, dt 0.005, 1 world): pelvis z")
    for t, (z, tilt) in standing_check(args).items():
        print(f"  t={t:>2} s: z {z:.4f} m, tilt {tilt:5.1f} deg")

    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
