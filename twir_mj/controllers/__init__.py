"""Controllers: the paper's laws and observer, the baselines, the registry of specs, laws on arrays."""

from twir_mj._moved import package_face

__all__ = []
_FACE = {}
__getattr__, __dir__ = package_face(__name__, _FACE, forward=None)
