"""Time signals: references x_d(t), input disturbances d(t), pushes, and their sampling on arrays."""

from twir_mj._moved import package_face

__all__ = []
_FACE = {}
__getattr__, __dir__ = package_face(__name__, _FACE, forward=None)
