"""twir_mj: a MuJoCo testbed for two-wheeled inverted robots (see README.md)."""

__version__ = "0.1.0"
