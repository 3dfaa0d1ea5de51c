"""The camera hook of `sur-sim run`: what the world expects of the OpenMV emulation on USART1.

The camera helper's ``CameraRunner`` (its own branch) plugs in here; until it is merged only
``sim.camera = "off"`` runs. A factory per camera mode makes the runner for a scenario:

    from hil.sim import camera
    camera.FACTORIES["render"] = lambda scn: CameraRunner(scn, mode="render")

The world calls, every slice of sim.step_s, in this order:
    runner.from_autopilot(data: bytes)        what the AVR's USART1 sent (may be empty)
    runner.advance(t_s, pose, obstacles)      pose: {"p": W position (3,), "q": quaternion
                                              (w, x, y, z) B -> W, "v": W velocity (3,)};
                                              obstacles: [(ObstacleTrack, W position (3,))]
                                              (hil.world.pool.ObstacleTrack: shape, radius_m,
                                              height_m, velocity(t), and the scenario's colour
                                              in .colour_rgb)
    runner.to_autopilot() -> bytes            MAVLink 2 bytes to put on the AVR's USART1 RX
The bytes of to_autopilot() are logged to camera.tlog. Fault camera_silent_at_s stops carrying
them (the runner keeps running, as a camera whose cable came off).
"""

from __future__ import annotations

from typing import Callable, Protocol

__all__ = ["CameraRunnerLike", "FACTORIES", "factory_for"]


class CameraRunnerLike(Protocol):
    def from_autopilot(self, data: bytes) -> None: ...
    def advance(self, t_s: float, pose: dict, obstacles: list) -> None: ...
    def to_autopilot(self) -> bytes: ...


#: camera mode ("render", "model") -> factory(scenario) -> runner
FACTORIES: dict[str, Callable[[object], CameraRunnerLike]] = {}


def factory_for(mode: str):
    """The factory registered for a camera mode, None for "off" or an unregistered mode."""
    return None if mode == "off" else FACTORIES.get(mode)
