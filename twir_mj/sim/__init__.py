"""One run: the conditions between plant and controller, the step-level environment, the loop."""

from twir_mj._moved import package_face

__all__ = ['Environment', 'SimResult', 'run_loop', 'simulate']
_FACE = {'simulate': 'twir_mj.sim.loop', 'SimResult': 'twir_mj.sim.loop', 'run_loop': 'twir_mj.sim.loop', 'Environment': 'twir_mj.sim.environment'}
__getattr__, __dir__ = package_face(__name__, _FACE, forward='twir_mj.sim.loop')
