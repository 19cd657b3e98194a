"""The vehicle's model for 3D panels: its drawing (:mod:`tmdc_console.vehicle_shapes`) as one
``visualization_msgs/msg/MarkerArray`` in ``base_link``.

Each solid is a CUBE or a CYLINDER marker (namespace ``vehicle``, ids in drawing order) posed in
the body frame (FLU, m), coloured as the console's 3D view colours it, ``frame_locked`` so a
viewer moves it with ``base_link`` (``/tf``) and with no lifetime (it stays until replaced).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from ..vehicle import VehicleSpec
from ..vehicle_shapes import Shape, vehicle_shapes

MARKER_NS = "vehicle"
FRAME = "base_link"


def _marker(ts: Typestore, header: Any, k: int, shape: Shape) -> Any:
    T = ts.types
    Marker = T["visualization_msgs/msg/Marker"]
    w, x, y, z = shape.wxyz
    r, g, b = (c / 255.0 for c in shape.rgb)
    return Marker(
        header=header,
        ns=MARKER_NS,
        id=k,
        type=Marker.CYLINDER if shape.kind == "cylinder" else Marker.CUBE,
        action=Marker.ADD,
        pose=T["geometry_msgs/msg/Pose"](
            T["geometry_msgs/msg/Point"](*shape.position), T["geometry_msgs/msg/Quaternion"](x, y, z, w)
        ),
        scale=T["geometry_msgs/msg/Vector3"](*shape.size),
        color=T["std_msgs/msg/ColorRGBA"](r, g, b, shape.opacity),
        lifetime=T["builtin_interfaces/msg/Duration"](0, 0),
        frame_locked=True,
        points=[],
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](header, "", np.zeros(0, np.uint8)),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"]("", np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )


def vehicle_model(ts: Typestore, spec: VehicleSpec, ns: int) -> Any:
    """``spec`` drawn as a MarkerArray stamped ``ns`` (plant time, ns) in ``base_link``."""
    T = ts.types
    header = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](ns // 1_000_000_000, ns % 1_000_000_000), FRAME)
    markers = [_marker(ts, header, k, shape) for k, shape in enumerate(vehicle_shapes(spec))]
    return T["visualization_msgs/msg/MarkerArray"](markers)
