"""The package's C kernels (everything else is in pyproject.toml): numpy's headers are needed to build them."""

import numpy
from setuptools import Extension, setup

FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]  # no fused multiply-adds: Python's and numpy's bits


def kernel(name: str, source: str) -> Extension:
    return Extension(name, [source], include_dirs=[numpy.get_include()], depends=["twir_mj/kernels/_arrays.h"],
                     extra_compile_args=FLAGS)


setup(ext_modules=[
    kernel("twir_mj.kernels._sensordata", "twir_mj/kernels/_sensordata.c"),  # the paper state and contacts
    kernel("twir_mj.kernels._steps", "twir_mj/kernels/_steps.c"),  # a control period's physics steps
    kernel("twir_mj.kernels._rk4", "twir_mj/kernels/_rk4.c"),  # the analytic plant's RK4 period
    kernel("twir_mj.kernels._linear", "twir_mj/kernels/_linear.c"),  # the paper's observer and laws
    kernel("twir_mj.kernels._rows", "twir_mj/kernels/_rows.c"),  # a control instant's log rows
])
