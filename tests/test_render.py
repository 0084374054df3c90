"""Rendering: a frame of a rollout shows the robot (not a blank or constant image), videos are
written in both formats, and bad input is a clear error."""

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")
import skillblender as sb  # noqa: E402


def robot_pixels(frame, background):
    return int((np.abs(frame.astype(int) - background.astype(int)).sum(axis=2) > 60).sum())


def test_the_robot_is_in_the_picture():
    env = sb.make("box_push", num_envs=2, seed=0, threads=1)
    env.reset()
    frames = env.render(width=160, height=120)
    assert frames.shape == (2, 120, 160, 3) and frames.dtype == np.uint8
    assert frames.std() > 10, "a constant image"
    # Move env 1's robot far away: the pixels that change are the robot (and its shadow).
    from skillblender.render import Renderer

    state = env.state()
    r = Renderer(env.joint_names, state["objects"], 160, 120)
    with_robot = r.frame(state, 0)
    state["base_pos"][0, 0] += 100.0
    without = r.frame(state, 0)
    assert robot_pixels(with_robot, without) > 0.02 * 160 * 120


def test_gym_rgb_array_and_bad_ids():
    from skillblender.gym import Env

    e = Env("h1_reaching", render_mode="rgb_array")
    e.reset(seed=0)
    assert e.render().shape == (360, 480, 3)
    assert Env("h1_reaching").render() is None
    with pytest.raises(IndexError):
        e.native.render([5])
    with pytest.raises(ValueError, match="render_mode"):
        Env("h1_reaching", render_mode="human")


def test_a_png_is_the_first_frame_only(tmp_path, capsys):
    pytest.importorskip("imageio")
    from skillblender.render import main

    # It rendered the whole --seconds rollout for one picture.
    assert main(["h1_walking", "--out", str(tmp_path / "a.png"), "--seconds", "60", "--size", "96", "64"]) == 0
    assert (tmp_path / "a.png").stat().st_size > 1000
    out = capsys.readouterr()
    assert "1 frames" in out.out and "rendering:" not in out.err


@pytest.mark.slow
def test_videos_are_written(tmp_path):
    pytest.importorskip("imageio")
    from skillblender.render import main

    for name in ("walk.gif", "walk.mp4"):
        assert main(["h1_walking", "--out", str(tmp_path / name), "--seconds", "0.4", "--size", "96", "64"]) == 0
        assert (tmp_path / name).stat().st_size > 1000
    assert main(["h1_walking", "--out", str(tmp_path / "x.avi"), "--seconds", "0.1"]) == 2
    assert (
        main(["h1_walking", "--policy", str(sb.paths.policies_dir() / "h1_reaching"), "--out", str(tmp_path / "y.gif")])
        == 2
    )


@pytest.mark.slow
def test_sb_eval_writes_a_video(tmp_path):
    import os
    import subprocess
    import sys

    pytest.importorskip("imageio")
    from test_sb_eval_mcap import sb_eval_binary

    out = tmp_path / "box_push.gif"
    env = dict(os.environ, SKILLBLENDER_PYTHON=sys.executable)
    r = subprocess.run(
        [str(sb_eval_binary()), "--task", "box_push", "--rollouts", "1", "--video", str(out)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000 and not (tmp_path / "box_push.states.json").exists()
    # The renderer's progress is relayed (it used to be silent for minutes).
    assert "rendering the video: 100% (" in r.stderr, r.stderr
    r = subprocess.run(
        [str(sb_eval_binary()), "--task", "box_push", "--video", str(tmp_path / "x.avi")],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2 and "--video writes .mp4 or .gif" in r.stderr


@pytest.mark.slow
def test_a_process_can_render_then_train():
    # Importing triton after the EGL context existed used to segfault the process (render.py).
    pytest.importorskip("triton")
    code = (
        "import skillblender as sb, torch\n"
        "env = sb.make('box_push', num_envs=1, seed=0, threads=1); env.reset(); env.render()\n"
        "import triton\n"
        "x = torch.zeros(3, requires_grad=True); opt = torch.optim.AdamW([x]); x.sum().backward(); opt.step()\n"
        "print('ok')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr[-2000:]
