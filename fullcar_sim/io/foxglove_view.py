"""The live view on the pip route, where there is no RViz: a Foxglove WebSocket
server (``foxglove-sdk``) with a 3D scene of the car and JSON channels of the
series behind the paper's figures.  No rclpy: the visualizer node feeds it.

Open the Foxglove app, "Open connection", ``ws://127.0.0.1:8765``.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from ..core.analysis.scene import Primitive

#: The scene's channel, and its frame.
SCENE_TOPIC = '/visualization/scene'
FRAME = 'odom'


class FoxgloveView:
    """Serves ``series`` (one JSON channel per output topic) and the scene, on
    ``host:port`` (127.0.0.1 unless told otherwise); :meth:`stop` closes it."""

    def __init__(self, host: str, port: int, series: Sequence[str]) -> None:
        import foxglove
        from foxglove.channels import SceneUpdateChannel

        self._foxglove = foxglove
        self.server = foxglove.start_server(name='fullcar_sim', host=host, port=port)
        self.channels = {topic: foxglove.Channel(topic) for topic in series}
        self.scene_channel = SceneUpdateChannel(SCENE_TOPIC)

    @property
    def port(self) -> int:
        """The port it listens on (the chosen one, or the free one port 0 found)."""
        return int(self.server.port)

    def log_series(self, topic: str, stamp_ns: int, values: Mapping[str, Any]) -> None:
        """One sample of an output topic: its stamp (ns and s) and values."""
        self.channels[topic].log({'stamp_ns': int(stamp_ns), 'time': stamp_ns * 1e-9,
                                  **values}, log_time=int(stamp_ns))

    def log_scene(self, stamp_ns: int, shapes: Sequence[Primitive]) -> None:
        """The car's shapes (:func:`fullcar_sim.core.analysis.scene.primitives`) as one
        scene entity."""
        from foxglove.messages import (
            Color,
            CubePrimitive,
            CylinderPrimitive,
            Pose,
            Quaternion,
            SceneEntity,
            SceneUpdate,
            Timestamp,
            Vector3,
        )
        cubes, cylinders = [], []
        for shape in shapes:
            x, y, z, w = (float(v) for v in shape.orientation)
            centre = dict(zip('xyz', (float(v) for v in shape.centre), strict=True))
            pose = Pose(position=Vector3(**centre),
                        orientation=Quaternion(x=x, y=y, z=z, w=w))
            size = Vector3(**dict(zip('xyz', (float(v) for v in shape.size), strict=True)))
            color = Color(**dict(zip('rgba', (float(v) for v in shape.color), strict=True)))
            kind = CubePrimitive if shape.kind == 'cube' else CylinderPrimitive
            (cubes if shape.kind == 'cube' else cylinders).append(
                kind(pose=pose, size=size, color=color))
        seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
        entity = SceneEntity(timestamp=Timestamp(sec=seconds, nsec=nanoseconds),
                             frame_id=FRAME, id='car', cubes=cubes, cylinders=cylinders)
        self.scene_channel.log(SceneUpdate(entities=[entity]), log_time=int(stamp_ns))

    def stop(self) -> None:
        """Close the server."""
        self.server.stop()
