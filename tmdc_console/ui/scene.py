"""The 3D view (viser) of one browser tab: the vehicle built from its vehicle file, its gripper,
payloads, the set point, a fading trail, the workspace walls and the fan region. World frame ENU
(viser's +z up). The light scene, for software (CPU) renderers, has no shadows, no environment
lighting, no trail and no translucent rotor discs.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import viser

from ..live.session import SceneState
from ..vehicle import VehicleSpec
from ..vehicle_shapes import (
    DISC_LIFT,
    FINGER_BROWN,
    FINGER_SPREAD_CLOSED,
    FINGER_SPREAD_OPEN,
    Shape,
    finger_frame,
    finger_tip,
    frame_shapes,
    gripper_shapes,
    quat_about,
)

TRAIL = 160  # samples (at the 30 Hz scene rate: about 5 s)
PAYLOAD_GREEN = (40, 180, 90)
BACKGROUND = np.array([255, 255, 255])
TRAIL_COLOUR = np.array([230, 90, 20])


#: where a tab's camera starts: close enough that a 0.15 kg payload in the jaw is more than a
#: few pixels, looking at the hovering vehicle and its 1 m arm
CAMERA_POSITION = (-1.25, -1.55, 1.0)
CAMERA_LOOK_AT = (0.3, 0.0, 0.35)


class SceneView:
    """Builds the static scene once per vehicle/workspace/lightness and moves it each frame.
    ``client`` is the browser tab (its own scene), or the server (every tab)."""

    def __init__(self, client: viser.ClientHandle | viser.ViserServer, light: bool = False) -> None:
        self.server = client  # anything with .scene and .atomic()
        self.light = light
        self._spin = [0.0, 0.0, 0.0, 0.0]
        self._trail: deque[np.ndarray] = deque(maxlen=TRAIL + 1)
        self._payload_handles: dict[str, object] = {}
        self._jaw_closed: bool | None = None
        self._fan_handle = None
        self._built_for: tuple | None = None
        self.follow_clients: set[int] = set()

    @property
    def shadows(self) -> bool:
        """Ground shadows help judge height, and cost most of a software renderer's frame."""
        return not self.light

    def set_light(self, light: bool) -> None:
        """Switch between the full and the light scene (rebuilt at once)."""
        if light != self.light:
            self.light = light
            spec, ws = self._spec, self._workspace
            self._built_for = None
            self.build(spec, ws)

    def clear(self) -> None:
        """Nothing in the 3D view (the plots-only layout): no node to update or draw."""
        self.server.scene.reset()
        self._built_for = None
        self._payload_handles.clear()
        self._fan_handle = None

    # ---- static parts -----------------------------------------------------------------------
    def build(self, spec: VehicleSpec, workspace: str, wall_clearance: float = 0.10) -> None:
        key = (spec.name, spec.source, workspace, self.light)
        self._spec, self._workspace = spec, workspace
        if key == self._built_for:
            return
        self._built_for = key
        sc = self.server.scene
        sc.reset()
        if self.light:
            sc.configure_environment_map(None)  # image-based lighting is per-pixel work on a CPU
            self._env_off = True
        elif getattr(self, "_env_off", False):
            sc.configure_environment_map("city", environment_intensity=0.8)
            self._env_off = False
        self._payload_handles.clear()
        self._jaw_closed = None
        self._fan_handle = None
        self._trail.clear()
        ground_z = -spec.airframe.gear_height
        sc.configure_default_lights(cast_shadow=self.shadows)
        sc.add_grid("/ground", width=8.0, height=8.0, plane="xy", cell_size=0.5, position=(0.0, 0.0, ground_z))
        if workspace == "constrained":
            y = spec.half_width + wall_clearance
            for s, side in ((1, "left"), (-1, "right")):
                sc.add_box(
                    f"/walls/{side}",
                    color=(200, 80, 80),
                    dimensions=(6.0, 0.1, 2.5),
                    position=(0.0, s * (y + 0.05), ground_z + 1.25),
                    opacity=0.25,
                )
        self.vehicle = sc.add_frame("/vehicle", show_axes=False)
        for shape in frame_shapes(spec) + (gripper_shapes(spec.gripper) if spec.gripper is not None else []):
            if self.light and shape.opacity < 1.0:
                continue  # translucent discs are the costliest thing a CPU renderer draws here
            self._add_shape(shape)
        self.blades = []
        for i, (x, y, z) in enumerate(spec.rotor_positions):
            spin = sc.add_frame(f"/vehicle/rotor{i}/spin", show_axes=False, position=(x, y, z + DISC_LIFT + 0.005))
            sc.add_box(
                f"/vehicle/rotor{i}/spin/blade", color=(40, 60, 120), dimensions=(2 * spec.rotors.radius * 0.95, 0.03, 0.006)
            )
            self.blades.append(spin)
        self.fingers = []
        if spec.gripper is not None:
            g = spec.gripper
            size, centre = finger_tip(g)
            for k in range(3):
                frame = sc.add_frame(f"/vehicle/gripper/finger{k}", show_axes=False, position=g.jaw)
                sc.add_box(f"/vehicle/gripper/finger{k}/tip", color=FINGER_BROWN, dimensions=size, position=centre)
                self.fingers.append(frame)
            self._set_jaw(False, g.finger_length)
        self.setpoint = sc.add_icosphere("/setpoint", radius=0.03, color=(20, 120, 255), opacity=0.8)
        pts = np.zeros((TRAIL, 2, 3), np.float32)
        fade = np.linspace(0.0, 1.0, TRAIL + 1)[:, None]
        cols = (BACKGROUND - fade * (BACKGROUND - TRAIL_COLOUR)).astype(np.uint8)
        self._trail_colors = np.stack([cols[:-1], cols[1:]], 1)
        self.trail = (
            None
            if self.light
            else sc.add_line_segments("/trail", points=pts, colors=self._trail_colors, thickness=2.5, thickness_units="screen")
        )

    def _add_shape(self, shape: Shape) -> None:
        name, sc = f"/vehicle/{shape.name}", self.server.scene
        opacity = {"opacity": shape.opacity} if shape.opacity < 1.0 else {}
        if shape.kind == "cylinder":
            sc.add_cylinder(
                name,
                radius=shape.size[0] / 2,
                height=shape.size[2],
                color=shape.rgb,
                position=shape.position,
                wxyz=shape.wxyz,
                **opacity,
            )
        else:
            sc.add_box(name, color=shape.rgb, dimensions=shape.size, position=shape.position, wxyz=shape.wxyz, **opacity)

    def _set_jaw(self, closed: bool, finger_length: float) -> None:
        """Three fingers about the jaw: spread open, or closed around the payload."""
        if closed == self._jaw_closed:
            return
        self._jaw_closed = closed
        spread = FINGER_SPREAD_CLOSED if closed else FINGER_SPREAD_OPEN
        for k, f in enumerate(self.fingers):
            f.wxyz = finger_frame(k, spread)

    # ---- per frame --------------------------------------------------------------------------
    def update(self, st: SceneState, dt: float) -> None:
        if self._built_for is None:
            return
        spec = self._spec
        p = np.array(st.p)
        with self.server.atomic():
            self.vehicle.position = st.p
            self.vehicle.wxyz = st.quat
            # rotors visibly turn faster with thrust (scaled down so 30 Hz frames do not alias)
            for i, blade in enumerate(self.blades):
                share = st.rotor_thrust[i] / max(spec.rotors.max_thrust, 1e-6)
                self._spin[i] = (self._spin[i] + spec.rotor_spin[i] * 12.0 * math.sqrt(max(share, 0.0)) * dt) % (2 * math.pi)
                blade.wxyz = quat_about("z", self._spin[i])
            self.setpoint.position = st.p_sp
            self._trail.append(p.astype(np.float32))
            hist = np.array(self._trail)
            if len(hist) >= 2 and self.trail is not None:
                pad = np.repeat(hist[:1], TRAIL + 1 - len(hist), axis=0)
                hist = np.concatenate([pad, hist])
                self.trail.points = np.stack([hist[:-1], hist[1:]], 1)
            self._update_payloads(st)
            self._update_fan(st)

    def _update_payloads(self, st: SceneState) -> None:
        names = {pl.name for pl in st.payloads}
        for name in list(self._payload_handles):
            if name not in names:
                self._payload_handles.pop(name).remove()  # type: ignore[attr-defined]
        for pl in st.payloads:
            if pl.name not in self._payload_handles:
                self._payload_handles[pl.name] = self.server.scene.add_box(
                    f"/vehicle/payload_{pl.name}", color=PAYLOAD_GREEN, dimensions=(pl.size,) * 3, position=pl.offset
                )
        if self._spec.gripper is not None:
            jaw = np.array(self._spec.gripper.jaw)
            held = any(np.linalg.norm(np.array(pl.offset) - jaw) < 0.15 for pl in st.payloads)
            self._set_jaw(held, self._spec.gripper.finger_length)

    def _update_fan(self, st: SceneState) -> None:
        if st.fan is None or not st.fan.on:
            if self._fan_handle is not None:
                self._fan_handle.remove()  # type: ignore[attr-defined]
                self._fan_handle = None
            return
        if self._fan_handle is None:
            fan = st.fan
            self._fan_handle = self.server.scene.add_cylinder(
                "/fan",
                radius=fan.radius,
                height=2.5,
                color=(120, 170, 255),
                position=(fan.center[0], fan.center[1], -st.gear_height + 1.25),
                opacity=0.15,
            )

    # ---- cameras ----------------------------------------------------------------------------
    def camera_preset(self, client: viser.ClientHandle, preset: str, st: SceneState) -> None:
        p = np.array(st.p)
        if preset == "follow":
            self.follow_clients.add(client.client_id)
            self.follow(client, st)
            return
        self.follow_clients.discard(client.client_id)
        client.camera.up_direction = (0.0, 0.0, 1.0)
        if preset == "side":
            client.camera.position = tuple(p + np.array([0.3, -2.6, 0.5]))
        elif preset == "top":
            client.camera.position = tuple(p + np.array([0.01, 0.0, 4.0]))
        else:
            raise ValueError(f"unknown camera preset {preset!r}")
        client.camera.look_at = tuple(p)

    def follow(self, client: viser.ClientHandle, st: SceneState) -> None:
        p = np.array(st.p)
        client.camera.position = tuple(p + np.array([-2.2, -2.2, 1.4]))
        client.camera.look_at = tuple(p)
