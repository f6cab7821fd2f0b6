/* The paper state and the wheels' contacts from MuJoCo's sensordata: the one implementation, for
 * one robot (`sensing.StateSensor`, `mujoco_plant.MujocoPlant`) and for n (`mujoco_batch`).
 *
 * The arithmetic is Python's, operation for operation, so the results are the bits the Python
 * floats gave (tests/test_sensordata.py, tests/test_log_digests.py): IEEE double operations in
 * the written order (built with -ffp-contract=off: no fused multiply-adds), atan2, asin, sin, cos
 * and sqrt from the C library (what Python's math module calls; atan2 of a NaN a positive NaN, as Python's), Python's float `%` for the
 * heading's wrap, min/max as Python's (NaN clamps to 1), and the tangential force through Python's
 * own math.hypot (CPython computes it itself, not with the C library's hypot).
 *
 * heading_roll_pitch(w, x, y, z)
 *     (ψ, φ, θ) [rad] of a unit quaternion, R = Rz(ψ) Rx(φ) Ry(θ) (what sense reads the angles with).
 * sense(sd, rows, index, radius, psi, x, xy)
 *     sd (n, nsensordata) or (nsensordata,) float64, any strides: the robots' sensordata;
 *     rows None (every robot) or (m,) intp: the robots to read; index (7,) intp: where the
 *     quaternion, gyro, axle position, left/right hinge angle, left/right hinge speed start
 *     (`sensing.SensorLayout`); radius (n,) [m]; psi (n,) [rad]: each robot's last heading in,
 *     the new one (unwrapped) out; x (n, 6) out (one robot: (6,) too): the paper state [x, θ, ψ, ẋ, θ̇, ψ̇] (eq. 4);
 *     xy (n, 2) out: the axle midpoint on the floor [m].
 * contacts(sd, rows, index, out)
 *     index (2, 5) intp: per wheel (left, right) where its contact force, contact point and
 *     normal, collider centre, linear velocity and angular velocity start; out (n, 2, 3): per
 *     wheel the normal force, |tangential| force [N] and the sliding speed of the wheel's
 *     material point at the contact [m/s] (`sensing.wheel_contacts`).
 */
#include "_arrays.h"
#include <math.h>

enum { Q = 0, GYRO, AXLE, PHI_L, PHI_R, DPHI_L, DPHI_R, N_STATE_INDEX };      /* sense's index */
enum { FORCE = 0, POINT, CENTRE, LINVEL, ANGVEL, N_WHEEL_INDEX };           /* contacts' index, per wheel */
enum { S_X = 0, S_THETA, S_PSI, S_DX, S_DTHETA, S_DPSI, NX };                 /* model.state.S */
enum { C_NORMAL = 0, C_TANGENTIAL, C_SLIDING, N_CONTACT };                   /* plants.api.CONTACT_* */

/* the values read from each start (sensing.QUAT_DIM, GYRO_DIM, FLOOR_DIM, one per hinge; CONTACT_DIM,
 * CONTACT_POINT_DIM, FRAME_DIM) */
static const int STATE_SPANS[N_STATE_INDEX] = {4, 3, 2, 1, 1, 1, 1};
static const int WHEEL_SPANS[N_WHEEL_INDEX] = {3, 6, 3, 3, 3};

static PyObject *math_hypot = NULL;

/* Python's float a % b (b > 0 here): the result takes the divisor's sign. */
static double py_mod(double a, double b) {
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0) != (mod < 0)) mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

/* Python's math.atan2(y, x): the C library's, but a NaN argument gives a positive NaN (Python returns
 * its NaN constant; the C library carries the argument's sign, and −yb0 flips it). */
static inline double py_atan2(double y, double x) {
    if (isnan(y) || isnan(x)) return fabs((double)NAN);
    return atan2(y, x);
}

/* sensing.wrap_angle: a wrapped into [−π, π). */
static double wrap_angle(double a) { return py_mod(a + M_PI, 2 * M_PI) - M_PI; }

/* sensing.heading_roll_pitch: (ψ, φ, θ) of the unit quaternion [w, x, y, z], R = Rz(ψ) Rx(φ) Ry(θ),
 * from the body axes y_b = (−sψ cφ, cψ cφ, sφ) and z_b = Rz(ψ) (sθ, −sφ cθ, cφ cθ). */
static inline void heading_roll_pitch(double qw, double qx, double qy, double qz, double *psi, double *roll, double *theta) {
    double yb0 = 2 * (qx * qy - qw * qz), yb1 = 1 - 2 * (qx * qx + qz * qz), yb2 = 2 * (qy * qz + qw * qx);
    double zb0 = 2 * (qx * qz + qw * qy), zb1 = 2 * (qy * qz - qw * qx), zb2 = 1 - 2 * (qx * qx + qy * qy);
    *psi = py_atan2(-yb0, yb1);
    double clamped = yb2 < 1.0 ? yb2 : 1.0; /* max(-1.0, min(1.0, yb2)): NaN gives 1.0 */
    clamped = clamped > -1.0 ? clamped : -1.0;
    *roll = asin(clamped);
    double forward = cos(*psi) * zb0 + sin(*psi) * zb1;
    *theta = py_atan2(cos(*roll) * forward, zb2);
}

/* An argument array's memory, shape and strides (numpy's C API, not the buffer protocol: see
 * _arrays.h); `held` marks an optional argument that was given. */
typedef struct {
    struct {
        char *buf;
        int ndim;
        npy_intp *shape;
        npy_intp *strides;
    } view;
    int held;
    npy_intp own_shape[2], own_strides[2]; /* a 1-D row read as (1, cols) (check_rows) */
} Buf;

/* A float64 ('d') or intp ('n') numpy array of any shape and strides (index arrays: C-contiguous). */
static int get(PyObject *obj, Buf *b, const char *name, char kind, int writable) {
    if (!PyArray_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s: expected a %s array, got %s", name, kind == 'd' ? "float64" : "intp",
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    PyArrayObject *a = (PyArrayObject *)obj;
    if (PyArray_TYPE(a) != (kind == 'd' ? NPY_DOUBLE : NPY_INTP) || !PyArray_ISALIGNED(a) || !PyArray_ISNOTSWAPPED(a)
        || (kind == 'n' && !PyArray_IS_C_CONTIGUOUS(a))) {
        PyErr_Format(PyExc_TypeError, "%s: expected a %s array", name, kind == 'd' ? "float64" : "intp");
        return -1;
    }
    if (writable && !PyArray_ISWRITEABLE(a)) {
        PyErr_Format(PyExc_ValueError, "%s: the array is read-only", name);
        return -1;
    }
    b->view.buf = PyArray_BYTES(a), b->view.ndim = PyArray_NDIM(a);
    b->view.shape = PyArray_DIMS(a), b->view.strides = PyArray_STRIDES(a);
    b->held = 1;
    return 0;
}

#define AT1(b, i) (*(double *)((char *)(b)->view.buf + (i) * (b)->view.strides[0]))
#define AT2(b, i, j) (*(double *)((char *)(b)->view.buf + (i) * (b)->view.strides[0] + (j) * (b)->view.strides[1]))
#define IAT1(b, i) (*(Py_ssize_t *)((char *)(b)->view.buf + (i) * (b)->view.strides[0]))

/* sd's row of robot i as a pointer and the stride between its values (1-D sd: robot 0). */
static inline const char *sd_row(const Buf *sd, Py_ssize_t i) {
    return (const char *)sd->view.buf + (sd->view.ndim == 2 ? i * sd->view.strides[0] : 0);
}
#define SD(row, stride, k) (*(const double *)((row) + (k) * (stride)))

/* The robots to read: rows[j] or j; -1 with an error set when one is out of range. */
static int robots(PyObject *rows_obj, Buf *rows, Py_ssize_t n, Py_ssize_t *m) {
    if (rows_obj == Py_None) {
        *m = n;
        return 0;
    }
    if (get(rows_obj, rows, "rows", 'n', 0) < 0) return -1;
    if (rows->view.ndim != 1) {
        PyErr_SetString(PyExc_ValueError, "rows: expected a 1-D array");
        return -1;
    }
    *m = rows->view.shape[0];
    for (Py_ssize_t j = 0; j < *m; j++) {
        Py_ssize_t i = IAT1(rows, j);
        if (i < 0 || i >= n) {
            PyErr_Format(PyExc_IndexError, "rows: robot %zd of %zd", i, n);
            return -1;
        }
    }
    return 0;
}

/* index holds `count` starts, the k-th of spans[k % period] values, all within sd's rows. */
static int check_index(const Buf *sd, const Buf *index, Py_ssize_t count, const int *spans, Py_ssize_t period) {
    Py_ssize_t nsd = sd->view.shape[sd->view.ndim - 1];
    Py_ssize_t total = 1;
    for (int d = 0; d < index->view.ndim; d++) total *= index->view.shape[d];
    if (total != count) {
        PyErr_Format(PyExc_ValueError, "index: expected %zd contiguous values", count);
        return -1;
    }
    const Py_ssize_t *v = (const Py_ssize_t *)index->view.buf;
    for (Py_ssize_t k = 0; k < count; k++)
        if (v[k] < 0 || v[k] + spans[k % period] > nsd) {
            PyErr_Format(PyExc_IndexError, "index: sensordata value %zd of %zd", v[k], nsd);
            return -1;
        }
    return 0;
}

/* Rows of n robots: (n,) or (n, cols); one robot's row may also be given 1-D, (cols,). */
static int check_rows(Buf *b, const char *name, Py_ssize_t n, Py_ssize_t cols) {
    if (cols && n == 1 && b->view.ndim == 1 && b->view.shape[0] == cols) {
        b->own_shape[0] = 1, b->own_shape[1] = cols;
        b->own_strides[0] = cols * b->view.strides[0], b->own_strides[1] = b->view.strides[0];
        b->view.ndim = 2, b->view.shape = b->own_shape, b->view.strides = b->own_strides;
        return 0;
    }
    Py_ssize_t need = cols ? 2 : 1;
    if (b->view.ndim != need || b->view.shape[0] != n || (cols && b->view.shape[1] != cols)) {
        if (cols)
            PyErr_Format(PyExc_ValueError, "%s: expected shape (%zd, %zd)", name, n, cols);
        else
            PyErr_Format(PyExc_ValueError, "%s: expected shape (%zd,)", name, n);
        return -1;
    }
    return 0;
}

/* sd: one robot's sensordata (nsensordata,) or n robots' (n, nsensordata); n out. */
static int sensordata(PyObject *obj, Buf *sd, Py_ssize_t *n) {
    if (get(obj, sd, "sd", 'd', 0) < 0) return -1;
    if (sd->view.ndim != 1 && sd->view.ndim != 2) {
        PyErr_SetString(PyExc_ValueError, "sd: expected 1 or 2 dimensions");
        return -1;
    }
    *n = sd->view.ndim == 2 ? sd->view.shape[0] : 1;
    return 0;
}

static PyObject *sense(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "sense(sd, rows, index, radius, psi, x, xy)");
        return NULL;
    }
    Buf sd = {0}, rows = {0}, index = {0}, radius = {0}, psi = {0}, x = {0}, xy = {0};
    PyObject *result = NULL;
    Py_ssize_t n, m;
    if (sensordata(args[0], &sd, &n) < 0 || get(args[2], &index, "index", 'n', 0) < 0
        || get(args[3], &radius, "radius", 'd', 0) < 0 || get(args[4], &psi, "psi", 'd', 1) < 0
        || get(args[5], &x, "x", 'd', 1) < 0 || get(args[6], &xy, "xy", 'd', 1) < 0)
        goto done;
    if (check_index(&sd, &index, N_STATE_INDEX, STATE_SPANS, N_STATE_INDEX) < 0 || check_rows(&radius, "radius", n, 0) < 0
        || check_rows(&psi, "psi", n, 0) < 0 || check_rows(&x, "x", n, NX) < 0 || check_rows(&xy, "xy", n, 2) < 0
        || robots(args[1], &rows, n, &m) < 0)
        goto done;
    {
        const Py_ssize_t *ix = (const Py_ssize_t *)index.view.buf;
        const Py_ssize_t st = sd.view.strides[sd.view.ndim - 1];
        for (Py_ssize_t j = 0; j < m; j++) {
            Py_ssize_t i = rows.held ? IAT1(&rows, j) : j;
            const char *row = sd_row(&sd, i);
            double psi_raw, roll, theta;
            heading_roll_pitch(SD(row, st, ix[Q]), SD(row, st, ix[Q] + 1), SD(row, st, ix[Q] + 2), SD(row, st, ix[Q] + 3),
                               &psi_raw, &roll, &theta);
            double cos_roll = cos(roll);
            double last = AT1(&psi, i);
            double heading = last + wrap_angle(psi_raw - last);
            /* StateSensor.read: ω_b = ψ̇ (−sθ cφ, sφ, cθ cφ) + φ̇ (cθ, 0, sθ) + θ̇ (0, 1, 0) for ψ̇, θ̇ */
            double wx = SD(row, st, ix[GYRO]), wy = SD(row, st, ix[GYRO] + 1), wz = SD(row, st, ix[GYRO] + 2);
            double ct = cos(theta), s_t = sin(theta);
            double dpsi = (ct * wz - s_t * wx) / cos_roll;
            double dtheta = wy - dpsi * sin(roll);
            double phi = 0.5 * (SD(row, st, ix[PHI_L]) + SD(row, st, ix[PHI_R]));
            double dphi = 0.5 * (SD(row, st, ix[DPHI_L]) + SD(row, st, ix[DPHI_R]));
            double r = AT1(&radius, i);
            AT2(&x, i, S_X) = r * (phi + theta);
            AT2(&x, i, S_THETA) = theta;
            AT2(&x, i, S_PSI) = heading;
            AT2(&x, i, S_DX) = r * (dphi + dtheta);
            AT2(&x, i, S_DTHETA) = dtheta;
            AT2(&x, i, S_DPSI) = dpsi;
            AT1(&psi, i) = heading;
            AT2(&xy, i, 0) = SD(row, st, ix[AXLE]);
            AT2(&xy, i, 1) = SD(row, st, ix[AXLE] + 1);
        }
    }
    result = Py_NewRef(Py_None);
done:
    return result;
}

/* Python's math.hypot(a, b), bit for bit (it is the call); -1 with an error set. */
static int hypot_py(double a, double b, double *out) {
    PyObject *pa = PyFloat_FromDouble(a), *pb = PyFloat_FromDouble(b);
    if (!pa || !pb) {
        Py_XDECREF(pa), Py_XDECREF(pb);
        return -1;
    }
    PyObject *call_args[2] = {pa, pb};
    PyObject *h = PyObject_Vectorcall(math_hypot, call_args, 2, NULL);
    Py_DECREF(pa), Py_DECREF(pb);
    if (!h) return -1;
    *out = PyFloat_AsDouble(h);
    Py_DECREF(h);
    return 0;
}

static PyObject *contacts(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "contacts(sd, rows, index, out)");
        return NULL;
    }
    Buf sd = {0}, rows = {0}, index = {0}, out = {0};
    PyObject *result = NULL;
    Py_ssize_t n, m;
    if (sensordata(args[0], &sd, &n) < 0 || get(args[2], &index, "index", 'n', 0) < 0
        || get(args[3], &out, "out", 'd', 1) < 0)
        goto done;
    if (check_index(&sd, &index, 2 * N_WHEEL_INDEX, WHEEL_SPANS, N_WHEEL_INDEX) < 0 || robots(args[1], &rows, n, &m) < 0)
        goto done;
    if (out.view.ndim != 3 || out.view.shape[0] != n || out.view.shape[1] != 2 || out.view.shape[2] != N_CONTACT) {
        PyErr_Format(PyExc_ValueError, "out: expected shape (%zd, 2, %d)", n, N_CONTACT);
        goto done;
    }
    {
        const Py_ssize_t *ix = (const Py_ssize_t *)index.view.buf;
        const Py_ssize_t st = sd.view.strides[sd.view.ndim - 1];
        for (Py_ssize_t j = 0; j < m; j++) {
            Py_ssize_t i = rows.held ? IAT1(&rows, j) : j;
            const char *row = sd_row(&sd, i);
            for (int w = 0; w < 2; w++) {
                const Py_ssize_t *a = ix + w * N_WHEEL_INDEX;
                /* the normal and |tangential| force: zeros without a contact (0.0 + turns −0 into 0) */
                double normal = 0.0 + SD(row, st, a[FORCE]);
                double tangential;
                if (hypot_py(SD(row, st, a[FORCE] + 1), SD(row, st, a[FORCE] + 2), &tangential) < 0) goto done;
                tangential = 0.0 + tangential;
                /* sensing.wheel_contacts: v_c = v_g + ω × (p_c − p_g), less its normal part */
                Py_ssize_t p = a[POINT], g = a[CENTRE], v = a[LINVEL], o = a[ANGVEL];
                double rx = SD(row, st, p) - SD(row, st, g), ry = SD(row, st, p + 1) - SD(row, st, g + 1);
                double rz = SD(row, st, p + 2) - SD(row, st, g + 2);
                double ox = SD(row, st, o), oy = SD(row, st, o + 1), oz = SD(row, st, o + 2);
                double nx = SD(row, st, p + 3), ny = SD(row, st, p + 4), nz = SD(row, st, p + 5);
                double cx = SD(row, st, v) + (oy * rz - oz * ry);
                double cy = SD(row, st, v + 1) + (oz * rx - ox * rz);
                double cz = SD(row, st, v + 2) + (ox * ry - oy * rx);
                double vn = cx * nx + cy * ny + cz * nz;
                double found = nx * nx + ny * ny + nz * nz; /* 1 with a contact, 0 without */
                double tx = cx - vn * nx, ty = cy - vn * ny, tz = cz - vn * nz;
                double sliding = sqrt((tx * tx + ty * ty + tz * tz) * found);
                char *o3 = (char *)out.view.buf + i * out.view.strides[0] + w * out.view.strides[1];
                *(double *)(o3 + C_NORMAL * out.view.strides[2]) = normal;
                *(double *)(o3 + C_TANGENTIAL * out.view.strides[2]) = tangential;
                *(double *)(o3 + C_SLIDING * out.view.strides[2]) = sliding;
            }
        }
    }
    result = Py_NewRef(Py_None);
done:
    return result;
}

static PyObject *heading_roll_pitch_py(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    double q[4];
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "heading_roll_pitch(w, x, y, z)");
        return NULL;
    }
    for (int k = 0; k < 4; k++) {
        q[k] = PyFloat_AsDouble(args[k]);
        if (q[k] == -1.0 && PyErr_Occurred()) return NULL;
    }
    double psi, roll, theta;
    heading_roll_pitch(q[0], q[1], q[2], q[3], &psi, &roll, &theta);
    return Py_BuildValue("(ddd)", psi, roll, theta);
}

static PyMethodDef methods[] = {
    {"heading_roll_pitch", (PyCFunction)(void (*)(void))heading_roll_pitch_py, METH_FASTCALL,
     "heading_roll_pitch(w, x, y, z): (psi, roll, theta) [rad] of a unit quaternion."},
    {"sense", (PyCFunction)(void (*)(void))sense, METH_FASTCALL,
     "sense(sd, rows, index, radius, psi, x, xy): the paper state and axle position of robots rows."},
    {"contacts", (PyCFunction)(void (*)(void))contacts, METH_FASTCALL,
     "contacts(sd, rows, index, out): each wheel's normal, |tangential| force [N] and sliding speed [m/s]."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_sensordata",
    "The paper state and the wheels' contacts from MuJoCo's sensordata (see the C source's header).", -1, methods,
};

PyMODINIT_FUNC PyInit__sensordata(void) {
    PyObject *math = PyImport_ImportModule("math");
    if (!math) return NULL;
    math_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    if (!math_hypot) return NULL;
    import_array();
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    /* the layouts it writes, checked against plants.api.CONTACT_* and model.state.S by tests/test_sensordata.py */
    if (PyModule_AddIntConstant(m, "NORMAL", C_NORMAL) < 0 || PyModule_AddIntConstant(m, "TANGENTIAL", C_TANGENTIAL) < 0
        || PyModule_AddIntConstant(m, "SLIDING", C_SLIDING) < 0 || PyModule_AddIntConstant(m, "X", S_X) < 0
        || PyModule_AddIntConstant(m, "THETA", S_THETA) < 0 || PyModule_AddIntConstant(m, "PSI", S_PSI) < 0
        || PyModule_AddIntConstant(m, "DX", S_DX) < 0 || PyModule_AddIntConstant(m, "DTHETA", S_DTHETA) < 0
        || PyModule_AddIntConstant(m, "DPSI", S_DPSI) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
