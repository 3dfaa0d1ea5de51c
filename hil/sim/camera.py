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
Optional: ``runner.wants_advance(t_s, dt) -> bool``; when it returns False the world skips
that slice's ``advance`` (and the pose and obstacle positions it would build). The model
camera uses it to be advanced only around its frames (the same reports, a fraction of the
calls); a runner without it is advanced every slice.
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


class _OpenMvCamera:
    """The OpenMV camera in the loop (hil.camera.runner.CameraRunner: firmware/openmv/main.py
    under the OpenMV emulation on rendered frames, or the statistical model), fed the world's
    pose of the robot; its obstacles come from the same scenario (hil.camera.scene)."""

    def __init__(self, scn, mode: str):
        import math
        import tomllib

        from hil.camera.runner import SCRIPT_DIR, CameraRunner
        from hil.camera.scene import scene_from_dict
        from hil.scenario import dumps

        self._math = math
        self.scene = scene_from_dict(tomllib.loads(dumps(scn)), str(scn.path))
        self.runner = CameraRunner(script_dir=SCRIPT_DIR, scene=self.scene, camera_mode=mode,
                                   seed=int(scn.sim.seed))

    def from_autopilot(self, data: bytes) -> None:
        if data:
            self.runner.from_autopilot(data)

    def wants_advance(self, t_s: float, dt: float) -> bool:
        """False when advance(t_s) can be skipped without changing anything: the statistical
        model only works at its frames, and a frame at tf is drawn from the poses of the two
        advance() calls around it, so the call at the slice before a frame and the one at or
        after it are made (the render path runs the script every slice: always True)."""
        model = self.runner.model
        if model is None or self.runner._cur is None:
            return True
        return (model.k + 1) * model.period <= t_s + dt + 1e-9

    def advance(self, t_s: float, pose: dict, obstacles: list) -> None:
        m = self._math
        (x, y, z), (qw, qx, qy, qz) = pose["p"], pose["q"]
        roll = m.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        pitch = m.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
        yaw = m.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        self.runner.advance(t_s, (float(x), float(y), float(z), roll, pitch, yaw), self.scene.obstacle_states(t_s))

    def to_autopilot(self) -> bytes:
        return self.runner.to_autopilot()

    def close(self) -> None:
        self.runner.close()


FACTORIES["render"] = lambda scn: _OpenMvCamera(scn, "render")
FACTORIES["model"] = lambda scn: _OpenMvCamera(scn, "model")
