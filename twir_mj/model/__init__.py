"""The robot's model: parameters, state names, the paper's equations, the linear theory."""

from twir_mj._moved import package_face

__all__ = []
_FACE = {}
__getattr__, __dir__ = package_face(__name__, _FACE, forward='twir_mj.model.equations')
