"""`sur-sim run`: the world in lock-step with a firmware backend, driven through the host tool
(hil.sim.run), the world's slice (hil.sim.world), the simulated host link (hil.sim.hostlink),
the backend adaptor (hil.sim.backend) and the plots (hil.sim.plots)."""

from .run import SimError, run_scenario, run_world

__all__ = ["SimError", "run_scenario", "run_world"]
