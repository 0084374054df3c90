"""A Foxglove layout for an `sb-eval --mcap` log, built with Foxglove's own layout types
(`foxglove.layouts`, from the foxglove-sdk package): a 3D panel that follows the robot, a plot of the
reward and the task error, and for a blender a plot of its per-joint weights.

    sb-eval --task far_reach --rollouts 20 --mcap far_reach.mcap
    python -m skillblender.foxglove_layout far_reach.mcap --out far_reach.layout.json

Then in Foxglove: *Open local file* (the log), and *Layouts → Import from file* (the layout).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# Per-joint weights worth watching in a blend: a leg joint and an arm joint.
WEIGHT_JOINTS = ("left_knee_joint", "left_elbow_joint")


def describe(log: Path) -> dict:
    """What a log holds: its rollouts' topic prefixes ('' for a one-rollout log) and, for a
    blender, its skills (from the first weights message)."""
    try:
        from mcap.reader import make_reader
    except ImportError as e:
        raise ImportError("reading MCAP logs needs mcap: pip install 'skillblender[render]'") from e
    from mcap.exceptions import McapError

    with open(log, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
        except McapError as e:
            raise ValueError(f"{log}: {e}") from e
        if summary is None:
            raise ValueError(f"{log} has no summary: not a finished MCAP file")
        topics = sorted(c.topic for c in summary.channels.values())
        prefixes = sorted({t[: -len("/tf")] for t in topics if t.endswith("/tf")})
        if not prefixes:
            raise ValueError(f"{log} has no /tf topic: not an sb-eval log")
        skills = []
        weights = f"{prefixes[0]}/blend/weights"
        if weights in topics:
            for _schema, _channel, msg in reader.iter_messages(topics=[weights]):
                skills = sorted(json.loads(msg.data))
                break
    return {"prefixes": prefixes, "skills": skills}


def layout(prefixes: list[str], skills: list[str], plotted: int = 4):
    """The layout for rollouts under `prefixes`: the 3D panel follows the first rollout's pelvis;
    the plots show up to `plotted` rollouts."""
    try:
        import foxglove.layouts as fl
    except ImportError as e:
        raise ImportError("building Foxglove layouts needs foxglove-sdk: pip install 'skillblender[render]'") from e
    first = prefixes[0].strip("/")
    pelvis = f"{first}/pelvis" if first else "pelvis"
    three_d = fl.ThreeDeePanel(
        title="robot",
        config=fl.ThreeDeeConfig(
            follow_tf=pelvis,
            follow_mode="follow-position",
            camera_state=fl.ThreeDeeCameraState(distance=4.0, phi=65.0, theta_offset=40.0, perspective=True),
            topics={f"{p}/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True) for p in prefixes},
        ),
    )
    shown = prefixes[:plotted]
    series = [
        fl.PlotSeries(value=f"{p}/metrics.{name}", label=f"{p.strip('/') or 'rollout 0'} {name}")
        for name in ("task_error", "reward")
        for p in shown
    ]
    plots = [
        fl.SplitItem(
            content=fl.PlotPanel(title="reward and task error", config=fl.PlotConfig(paths=series, show_legend=True))
        )
    ]
    if skills:
        weights = [
            fl.PlotSeries(value=f"{shown[0]}/blend/weights.{s}.{j}", label=f"{s} · {j}")
            for s in skills
            for j in WEIGHT_JOINTS
        ]
        plots.append(
            fl.SplitItem(
                content=fl.PlotPanel(title="blend weights", config=fl.PlotConfig(paths=weights, show_legend=True))
            )
        )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=3, content=three_d),
                fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="column", items=plots)),
            ],
        )
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m skillblender.foxglove_layout",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("log", type=Path, help="an MCAP file written by sb-eval --mcap (read for its topics)")
    ap.add_argument("--out", type=Path, required=True, help="layout file to write (.json)")
    a = ap.parse_args(argv)
    try:
        d = describe(a.log)
        a.out.write_text(layout(d["prefixes"], d["skills"]).to_json() + "\n")
    except (ValueError, OSError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    n = len(d["prefixes"])
    print(
        f"{a.out}: 3D panel + plots for {n} rollout{'s' if n > 1 else ''}"
        + (f", blend weights of {', '.join(d['skills'])}" if d["skills"] else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
