"""A picture of an `sb-eval --mcap` log without Foxglove: the log's own `/scene` primitives placed by
its `/tf` frames at one instant (drawn by MuJoCo's offscreen renderer), beside a plot of `/metrics`,
as Foxglove's 3D and Plot panels would show them (docs/foxglove.md).

    python -m skillblender.mcap_view far_reach.mcap --out far_reach.png --time 4.0
    python -m skillblender.mcap_view box_push.mcap --out box.png --plot reward task_error

Nothing here reads the simulator: what it draws is exactly what the log holds, so the picture also
checks the log (a wrong frame or a missing link shows).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")  # headless; must be set before mujoco is imported


def read(path: Path):
    """(scenes, transforms, metrics): per topic prefix ('' or '/rollout_k'), the time-ordered
    SceneUpdate and FrameTransforms messages, and the metrics as {name: (times, values)}."""
    try:
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory
    except ImportError as e:
        raise ImportError(
            "reading MCAP logs needs mcap and mcap-protobuf-support: pip install 'skillblender[render]'"
        ) from e

    class Json:
        def decoder_for(self, encoding, schema):
            return json.loads if encoding == "json" else None

    from mcap.exceptions import McapError

    scenes, transforms, metrics = {}, {}, {}
    with open(path, "rb") as f:
        try:
            messages = list(make_reader(f, decoder_factories=[DecoderFactory(), Json()]).iter_decoded_messages())
        except McapError as e:
            raise ValueError(f"{path}: {e}") from e
        for schema, channel, msg, data in messages:
            prefix, _, name = channel.topic.rpartition("/")
            t = msg.log_time * 1e-9
            if schema.name == "foxglove.SceneUpdate":
                scenes.setdefault(prefix, []).append((t, data))
            elif schema.name == "foxglove.FrameTransforms":
                transforms.setdefault(prefix, []).append((t, data))
            elif name == "metrics":
                for k, v in data.items():
                    ts, vs = metrics.setdefault(prefix, {}).setdefault(k, ([], []))
                    ts.append(t)
                    vs.append(v)
    if not transforms:
        raise ValueError(f"{path} has no foxglove.FrameTransforms messages: not an sb-eval log")
    return scenes, transforms, metrics


def _at(messages, t):
    """The last message at or before t (the first one if t precedes them all)."""
    best = messages[0][1]
    for mt, m in messages:
        if mt > t:
            break
        best = m
    return best


def _quat_mul(a, b):
    """Hamilton product of (w, x, y, z) quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _rotate(q, v):
    p = _quat_mul(_quat_mul(q, np.array([0.0, *v])), q * np.array([1, -1, -1, -1]))
    return p[1:]


def _pose(p):
    """Foxglove Pose → (position, (w, x, y, z))."""
    o = p.orientation
    return np.array([p.position.x, p.position.y, p.position.z]), np.array([o.w, o.x, o.y, o.z])


def frame_poses(tf_messages) -> dict:
    """Every frame's world pose, composing parent chains up to `world`."""
    parent = {}
    for m in tf_messages:
        for tf in m.transforms:
            r = tf.rotation
            parent[tf.child_frame_id] = (
                tf.parent_frame_id,
                np.array([tf.translation.x, tf.translation.y, tf.translation.z]),
                np.array([r.w, r.x, r.y, r.z]),
            )
    out = {"world": (np.zeros(3), np.array([1.0, 0, 0, 0]))}

    def resolve(name, depth=0):
        if name in out:
            return out[name]
        if name not in parent or depth > 64:
            raise ValueError(f"frame {name!r} does not lead to 'world' in /tf")
        up, t, q = parent[name]
        pt, pq = resolve(up, depth + 1)
        out[name] = (pt + _rotate(pq, t), _quat_mul(pq, q))
        return out[name]

    for name in list(parent):
        resolve(name)
    return out


def draw_scene(scene_messages, frames, width=640, height=480, focus=None, distance=3.2):
    """One RGB picture of the entities of `scene_messages` (latest state per entity id) placed in
    `frames`; `focus`: the point the camera looks at (default: the first pelvis frame)."""
    import mujoco

    entities = {}
    for m in scene_messages:
        for e in m.entities:
            entities[e.id] = e
    spec = mujoco.MjSpec()
    spec.worldbody.add_light(
        pos=[0, 0, 6],
        dir=[0.3, 0.2, -1],
        diffuse=[0.6, 0.6, 0.6],
        castshadow=True,
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    )
    spec.worldbody.add_light(
        pos=[0, 0, 6],
        dir=[-0.5, 0.5, -1],
        diffuse=[0.35, 0.35, 0.35],
        castshadow=False,
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.62, 0.72, 0.86],
        rgb2=[0.96, 0.96, 0.98],
        width=256,
        height=256,
    )
    drawn = 0

    def add(frame, prim, geom_type, size):
        ft, fq = frame
        pt, pq = _pose(prim.pose)
        c = prim.color
        spec.worldbody.add_geom(
            type=geom_type,
            size=size,
            pos=ft + _rotate(fq, pt),
            quat=_quat_mul(fq, pq),
            rgba=[c.r, c.g, c.b, c.a],
            contype=0,
            conaffinity=0,
        )

    for e in entities.values():
        if e.frame_id not in frames:
            raise ValueError(f"entity {e.id!r} is locked to frame {e.frame_id!r}, which /tf never gives")
        f = frames[e.frame_id]
        for p in e.cubes:
            add(f, p, mujoco.mjtGeom.mjGEOM_BOX, [p.size.x / 2, p.size.y / 2, max(p.size.z / 2, 1e-4)])
        for p in e.spheres:
            add(f, p, mujoco.mjtGeom.mjGEOM_SPHERE, [p.size.x / 2, 0, 0])
        for p in e.cylinders:
            add(f, p, mujoco.mjtGeom.mjGEOM_CYLINDER, [p.size.x / 2, p.size.z / 2, 0])
        drawn += len(e.cubes) + len(e.spheres) + len(e.cylinders)
    if drawn == 0:
        raise ValueError("the scene holds no primitives")
    model = spec.compile()
    model.vis.global_.offwidth, model.vis.global_.offheight = max(width, 640), max(height, 480)
    model.vis.quality.shadowsize = 2048
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    if focus is None:
        focus = next((frames[f][0] for f in sorted(frames) if f.endswith("pelvis")), np.zeros(3))
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [focus[0], focus[1], 0.8]
    cam.distance, cam.azimuth, cam.elevation = distance, 140.0, -18.0
    with mujoco.Renderer(model, height, width) as r:
        r.update_scene(data, cam)
        return r.render().copy()


def picture(log: Path, out: Path, time: float | None, plot: list[str], width: int, height: int) -> str:
    """Writes the 3D view at `time` beside the metrics plot; returns a one-line summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes, transforms, metrics = read(log)
    prefixes = sorted(transforms)
    end = max(m[-1][0] for m in transforms.values())
    t = end / 2 if time is None else min(max(time, 0.0), end)
    frames = {}
    for p in prefixes:
        frames.update(frame_poses([transforms[p][0][1], _at(transforms[p], t)]))
    scene_msgs = [m for p in sorted(scenes) for mt, m in scenes[p] if mt <= t] or [
        scenes[p][0][1] for p in sorted(scenes)
    ]
    grid = len(prefixes) > 1
    if grid:
        roots = np.array([frames[f"{p.strip('/')}/world"][0] for p in prefixes])
        focus, distance = roots.mean(0), 2.5 + 1.0 * np.ptp(roots[:, :2], axis=0).max()
    else:
        focus, distance = None, 3.2
    image = draw_scene(scene_msgs, frames, width, height, focus=focus, distance=distance)
    fig, (a3d, ap) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [1.25, 1]})
    a3d.imshow(image)
    a3d.set_axis_off()
    a3d.set_title(f"3D: /scene + /tf at t = {t:.2f} s" + (f" ({len(prefixes)} rollouts)" if grid else ""), fontsize=10)
    shown = metrics.get(prefixes[0], {})
    for name in plot:
        if name in shown:
            ap.plot(*shown[name], label=f"{prefixes[0]}/metrics.{name}", lw=1.2)
    ap.axvline(t, color="k", lw=0.8, ls="--")
    ap.set_xlabel("log time (s)")
    ap.legend(fontsize=8)
    ap.grid(alpha=0.3)
    ap.set_title("Plot: /metrics", fontsize=10)
    fig.suptitle(f"{log.name}: drawn from the log by skillblender.mcap_view", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    n_ent = len({e.id for m in scene_msgs for e in m.entities})
    return (
        f"{out}: t = {t:.2f} s of {end:.2f} s, {len(prefixes)} rollout(s), {n_ent} scene entities, {len(frames)} frames"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m skillblender.mcap_view",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("log", type=Path, help="an MCAP file written by sb-eval --mcap")
    ap.add_argument("--out", type=Path, required=True, help="picture to write (.png)")
    ap.add_argument("--time", type=float, default=None, help="log time to draw, s (default: the middle)")
    ap.add_argument(
        "--plot",
        nargs="+",
        default=["reward", "task_error"],
        help="/metrics fields to plot (default: reward task_error)",
    )
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"), help="3D view in pixels")
    a = ap.parse_args(argv)
    try:
        print(picture(a.log, a.out, a.time, a.plot, *a.size))
    except (ValueError, OSError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
