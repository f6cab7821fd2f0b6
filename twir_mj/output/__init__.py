"""What a run leaves: files, metrics, plots, video frames, reports."""

from twir_mj._moved import package_face

__all__ = []
_FACE = {}
__getattr__, __dir__ = package_face(__name__, _FACE, forward=None)
