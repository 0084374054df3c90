"""The MuJoCo renderer of env states: our simulator's states drawn on the same URDF (headless
through EGL, or OSMesa with MUJOCO_GL=osmesa). What `VecEnv.render` draws with; the rollouts and
videos around it are render.py's.

The robot is drawn from the URDF's `<visual>` primitives and materials (a link without visuals
from its collision shapes, in grey); scene objects (table, box, goal and target markers) from the
env's scene; reaching's wrist targets as spheres. The camera follows the pelvis. Only drawing:
nothing here feeds back into the simulation.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")  # headless; must be set before mujoco is imported

from .paths import default_urdf  # noqa: E402

COLLISION_RGBA = (0.7, 0.7, 0.72, 1)  # links that have no <visual>
HIDDEN = 3  # a geom group MuJoCo's renderer does not draw by default
MARKERS = 4  # spheres available for caller-supplied markers (e.g. wrist targets)


def _mujoco():
    # Importing triton (torch's compiler, pulled in later by training's optimiser) after an EGL
    # context exists crashes the process (a segfault in triton's native module). Importing it
    # first does not, so a process may render, then train.
    try:
        import triton  # noqa: F401
    except ImportError:
        pass
    try:
        import mujoco
    except ImportError as e:
        raise ImportError("rendering needs MuJoCo: pip install 'skillblender[render]' (or pip install mujoco)") from e
    return mujoco


class Renderer:
    """Draws env states. `objects`: the `state()["objects"]` list of the env being drawn."""

    def __init__(self, joint_names, objects=(), width=480, height=360, urdf=None):
        mujoco = _mujoco()
        self.mujoco = mujoco
        urdf = Path(urdf or default_urdf())
        # MuJoCo's URDF parser keeps <visual> elements only when told so in the file itself
        # (a compiler setting made after parsing is too late), so the setting goes into the text.
        compiler = f'<mujoco><compiler discardvisual="false" meshdir="{urdf.parent.resolve()}"/></mujoco>'
        text = urdf.read_text().replace("</robot>", compiler + "</robot>")
        spec = mujoco.MjSpec.from_string(text)
        spec.compiler.fusestatic = True
        spec.body("pelvis").add_freejoint()
        for body in spec.bodies:
            # Visual geoms come in as group 1 without contacts, collision geoms as group 0.
            has_visual = any(g.group == 1 for g in body.geoms)
            for g in body.geoms:
                if g.group != 1:
                    g.group = HIDDEN if has_visual else 0
                    g.rgba = COLLISION_RGBA
                g.contype = g.conaffinity = 0  # drawing only
        tex = spec.add_texture(
            name="grid",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.82, 0.84, 0.86],
            rgb2=[0.7, 0.72, 0.75],
            width=256,
            height=256,
        )
        # No reflectance: a reflective floor renders the scene twice (≈ 30 % of a frame on a CPU).
        mat = spec.add_material(name="grid", texrepeat=[1, 1], texuniform=True)
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
        spec.add_texture(
            name="sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.62, 0.72, 0.86],
            rgb2=[0.96, 0.96, 0.98],
            width=256,
            height=256,
        )
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_PLANE, size=[30, 30, 0.05], material="grid", contype=0, conaffinity=0
        )
        spec.worldbody.add_light(
            pos=[0, 0, 5],
            dir=[0.3, 0.2, -1],
            diffuse=[0.6, 0.6, 0.6],
            castshadow=False,
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        )
        spec.worldbody.add_light(
            pos=[0, 0, 5],
            dir=[-0.5, 0.5, -1],
            diffuse=[0.3, 0.3, 0.3],
            castshadow=False,
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        )
        self.object_bodies = []
        for o in objects:
            b = spec.worldbody.add_body(name=f"obj_{o['name']}", mocap=True)
            if "box_half_extents" in o:
                b.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_BOX, size=o["box_half_extents"], rgba=o["rgba"], contype=0, conaffinity=0
                )
            else:
                b.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[o["sphere_radius"], 0, 0],
                    rgba=o["rgba"],
                    contype=0,
                    conaffinity=0,
                )
            self.object_bodies.append(b.name)
        for k in range(MARKERS):
            b = spec.worldbody.add_body(name=f"marker_{k}", mocap=True, pos=[0, 0, -10])
            b.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[0.04, 0, 0],
                rgba=[0.9, 0.2, 0.2, 0.8],
                contype=0,
                conaffinity=0,
            )
        self.model = spec.compile()
        self.model.vis.global_.offwidth = max(width, 640)
        self.model.vis.global_.offheight = max(height, 480)
        # Software rendering on a CPU: no shadows and no multisampling keep a frame near 20 ms (a
        # shadow map alone is ~35 ms more; with 4× multisampling and a reflective floor, 150–200 ms).
        self.model.vis.quality.offsamples = 0
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in joint_names])
        self.object_mocap = [m.body_mocapid[m.body(n).id] for n in self.object_bodies]
        self.marker_mocap = [m.body_mocapid[m.body(f"marker_{k}").id] for k in range(MARKERS)]
        self.marker_geoms = [m.body_geomadr[m.body(f"marker_{k}").id] for k in range(MARKERS)]
        self.renderer = mujoco.Renderer(m, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 3.2, 140.0, -18.0

    def frame(self, state: dict, env: int = 0, markers=()) -> np.ndarray:
        """One (H, W, 3) uint8 picture of env `env` in `state` (an env's `state()`); `markers`:
        up to four (position, rgba) spheres, e.g. reaching targets."""
        d = self.data
        d.qpos[0:3] = state["base_pos"][env]
        x, y, z, w = state["base_quat_xyzw"][env]
        d.qpos[3:7] = [w, x, y, z]
        d.qpos[self.qadr] = state["q"][env]
        for k, mid in enumerate(self.object_mocap):
            d.mocap_pos[mid] = state["object_pos"][env, k]
            x, y, z, w = state["object_quat_xyzw"][env, k]
            d.mocap_quat[mid] = [w, x, y, z]
        for k, mid in enumerate(self.marker_mocap):
            if k < len(markers):
                d.mocap_pos[mid] = markers[k][0]
                self.model.geom_rgba[self.marker_geoms[k]] = markers[k][1]
            else:
                d.mocap_pos[mid] = [0, 0, -10]
        self.mujoco.mj_forward(self.model, d)
        self.camera.lookat[:] = [d.qpos[0], d.qpos[1], 0.8]
        self.renderer.update_scene(d, self.camera)
        return self.renderer.render().copy()

    def close(self):
        self.renderer.close()


def reach_markers(env, goals, i):
    """Reaching's two wrist targets (world frame, from the env's goals) as red/blue spheres."""
    if env.name != "h1_reaching":
        return ()
    g = goals[i]
    return [(g[0:3], (0.9, 0.2, 0.2, 0.8)), (g[3:6], (0.2, 0.3, 0.9, 0.8))]
