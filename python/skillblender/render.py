"""Pictures and videos of rollouts: our simulator's states replayed in MuJoCo's offscreen renderer
on the same URDF (headless through EGL, or OSMesa with MUJOCO_GL=osmesa), encoded with imageio.

    python -m skillblender.render h1_walking --out walking.mp4              # shipped policy, 8 s
    python -m skillblender.render h1_reaching --out reaching.gif --seconds 4
    python -m skillblender.render far_reach --policy runs/far_reach/policy --out far_reach.mp4
    python -m skillblender.render h1_walking --command 0.5 0 0.5 --out turn.gif

    env = sb.make("box_push", num_envs=4); env.reset()
    frames = env.render()          # (4, H, W, 3) uint8, gymnasium's rgb_array

The drawing is renderer.py's: the robot from the URDF's `<visual>` primitives and materials (a
link without visuals from its collision shapes, in grey); scene objects (table, box, goal and
target markers) from the env's scene; reaching's wrist targets as spheres. The camera follows the
pelvis. Only drawing: nothing here feeds back into the simulation.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .renderer import Renderer, reach_markers


def report_progress(done: int, total: int) -> None:
    """`rendering: 40% (250/625 frames)` on stderr at every tenth (sb-eval --video relays it)."""
    if total and (done == total or done * 10 // total != (done - 1) * 10 // total):
        end = "\n" if done == total else ""
        print(f"\rrendering: {100 * done // total}% ({done}/{total} frames)", end=end, file=sys.stderr, flush=True)


def write_video(frames, path: Path, fps: float):
    """mp4 (H.264 through imageio-ffmpeg) or gif, by the file's extension."""
    try:
        import imageio.v3 as iio
    except ImportError as e:
        raise ImportError("writing videos needs imageio: pip install 'skillblender[render]'") from e
    path = Path(path)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, np.stack(frames), duration=1000 / fps, loop=0)
    elif path.suffix.lower() in (".mp4", ".mkv", ".webm", ".mov"):
        iio.imwrite(
            path,
            np.stack(frames),
            fps=fps,
            codec="libx264" if path.suffix.lower() == ".mp4" else None,
            macro_block_size=8,
        )
    else:
        raise ValueError(f"unknown video format {path.suffix!r} (use .mp4 or .gif)")


def rollout_frames(env_name: str, policy, seconds: float, seed: int, width: int, height: int, fps: float, command=None):
    """Frames of one rollout of `policy` (a loaded policy: numpy obs → actions) under the evaluation
    settings (no observation noise, no pushes, no friction randomisation)."""
    from . import make

    env = make(
        env_name,
        1,
        seed=seed,
        threads=1,
        obs_noise=False,
        push_interval_s=0,
        friction_randomization=0,
        episode_s=seconds + 1.0,
    )
    if command is not None:
        env.set_goals(np.array([command], np.float32))
    obs, _ = env.reset()
    state = env.state()
    r = Renderer(env.joint_names, state["objects"], width, height)
    every = max(1, round(1.0 / (fps * env.dt)))
    steps = round(seconds / env.dt)
    frames = [r.frame(state, 0, reach_markers(env, env.goals(), 0))]
    for t in range(steps):
        obs, _, _, done, _ = env.step(policy(obs).astype(np.float32))
        if (t + 1) % every == 0:
            frames.append(r.frame(env.state(), 0, reach_markers(env, env.goals(), 0)))
            report_progress(len(frames) - 1, steps // every)
        if done[0]:
            break
    r.close()
    return frames, 1.0 / (every * env.dt)


def replay(states: Path, out: Path, size) -> int:
    """Encodes the states recorded by `sb-eval --video` (one env) as a video."""
    import json

    try:
        rec = json.loads(Path(states).read_text())
        r = Renderer(rec["joint_names"], rec["objects"], size[0], size[1])
        frames = []
        for f in rec["frames"]:
            st = {k: np.asarray(v, np.float64)[None] for k, v in f.items()}
            frames.append(r.frame(st, 0))
            report_progress(len(frames), len(rec["frames"]))
        r.close()
        if not frames:
            raise ValueError(f"{states} holds no frames")
        write_video(frames, out, rec["fps"])
    except (ValueError, KeyError, OSError, ImportError) as e:
        print(f"render: error: {e}", file=sys.stderr)
        return 2
    print(f"{out}: {len(frames)} frames at {rec['fps']:g} fps")
    return 0


def torch_policy(directory):
    """numpy obs → actions of the exported policy in `directory`; a blender with its frozen skills
    (and its mirror, if it runs some episodes in the mirror: one rollout per row, every call). A
    blender that remembers its episode (or has a gate) runs on
    sb-eval's Rust inference, which keeps that state."""
    import torch

    from . import _native
    from .export import load_policy
    from .onnx_export import policy_module

    blend = load_policy(directory).meta.get("blend", {})
    if blend.get("memory") or blend.get("gate"):
        rust = _native.BlendedPolicy(str(directory))
        return lambda obs: rust.act(np.ascontiguousarray(obs, np.float32))[0]
    module, _ = policy_module(directory)
    module.eval()
    meta = load_policy(directory).meta
    mirror = (
        _native.EpisodeMirror(meta["env"], meta["blend"]["mirror"]) if meta.get("blend", {}).get("mirror") else None
    )

    def act(obs):
        seen = mirror.observe(np.ascontiguousarray(obs, np.float32)) if mirror else obs
        with torch.inference_mode():
            out = module(torch.from_numpy(np.ascontiguousarray(seen, np.float32)))
        a = (out[0] if isinstance(out, tuple) else out).numpy()
        return mirror.restore(np.ascontiguousarray(a)) if mirror else a

    return act


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("env", nargs="?", help="skill or task (h1_walking, h1_reaching, far_reach, box_push, …)")
    p.add_argument(
        "--replay",
        type=Path,
        help="draw recorded states instead of running a policy "
        "(the file `sb-eval --video` writes: joint names, objects, fps, frames)",
    )
    p.add_argument("--policy", type=Path, help="policy directory (default: the shipped one)")
    p.add_argument("--out", type=Path, required=True, help="video file: .mp4 or .gif; .png writes the first frame")
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fps", type=float, default=25.0)
    p.add_argument("--size", type=int, nargs=2, default=[480, 360], metavar=("W", "H"))
    p.add_argument(
        "--command",
        type=float,
        nargs=3,
        metavar=("VX", "VY", "WZ"),
        help="walking: hold this command (m/s, m/s, rad/s) in the units of env.goals()",
    )
    a = p.parse_args(argv)
    if a.replay:
        return replay(a.replay, a.out, a.size)
    if a.env is None:
        p.error("name an env, or --replay a states file")
    from .export import PolicyError, load_policy
    from .paths import policies_dir

    try:
        directory = a.policy or policies_dir() / a.env
        trained_on = load_policy(directory).meta["env"]  # also refuses a diverged (NaN) policy
        if trained_on != a.env:
            raise PolicyError(f"policy {directory} was trained on {trained_on}, not {a.env}")
        policy = torch_policy(directory)
        png = a.out.suffix.lower() == ".png"  # the first frame only: no rollout to render
        seconds = 0.0 if png else a.seconds
        frames, fps = rollout_frames(a.env, policy, seconds, a.seed, a.size[0], a.size[1], a.fps, a.command)
        if png:
            import imageio.v3 as iio

            iio.imwrite(a.out, frames[0])
        else:
            write_video(frames, a.out, fps)
    except (PolicyError, ValueError, KeyError, OSError, ImportError) as e:
        print(f"render: error: {e}", file=sys.stderr)
        return 2
    print(f"{a.out}: {len(frames)} frames at {fps:g} fps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
