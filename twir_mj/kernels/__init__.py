"""The compiled arithmetic of a control period: small C extensions (this folder's `.c` files, built by
`pip install`, setup.py), each the one implementation of its piece and each giving the bits of the
Python and numpy code it replaced (docs/architecture.md, "The C kernels"):

- `_sensordata`: the paper state and the wheels' contacts from MuJoCo's sensordata, one robot or n;
- `_steps`: a control period's MuJoCo physics steps (bound by `plants.mujoco_steps`);
- `_rk4`: the analytic plant's RK4 period (eq. 5);
- `_linear`: the paper's observer (eq. 16, 24) and laws (31, 33) of one robot (bound by `controllers.blas`);
- `_rows`: a control instant's log rows in one call.

They import nothing of the package (the bottom of the layers); `_arrays.h` checks their numpy arguments.
"""
