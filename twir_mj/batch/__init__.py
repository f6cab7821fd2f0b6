"""The batched engine: N robots in lockstep, each log its single run's bit for bit."""

from twir_mj._moved import package_face

__all__ = ['BLOCK_PERIODS', 'MUJOCO_ENGINES', 'fast_path_reason', 'simulate_batch']
_FACE = {'simulate_batch': 'twir_mj.batch.engine', 'fast_path_reason': 'twir_mj.batch.engine', 'MUJOCO_ENGINES': 'twir_mj.plants.api', 'BLOCK_PERIODS': 'twir_mj.sim.tables'}
__getattr__, __dir__ = package_face(__name__, _FACE, forward='twir_mj.batch.engine')
