/* The analytic plant's period, in C: classical RK4 of the paper's model (eq. 5), the one implementation of
 * `analytic.AnalyticPlant.advance` (no Python per RK4 stage).
 *
 * The arithmetic is the Python floats' it replaced, operation for operation and in the same order
 * (built with -ffp-contract=off), with sin and cos from the C library (what math calls): the same
 * bits (tests/test_log_digests.py). Where Python raised, this stops at the same operation and says
 * which: a sine or cosine of ±inf (math's "math domain error") or a division by ±0 ("float division by
 * zero"); the caller reports it with the substep's time.
 *
 * advance(y, k, k_push, u_l, u_r, d, push, extra, t0, duration)
 *     y (8,) [x, θ, ψ, ẋ, θ̇, ψ̇, x_w, y_w] in and out; k (15,) eq. (5)'s coefficients
 *     (AnalyticPlant._refresh_constants: r, 2C, Ml, Mgl, k_i, k_yaw, a, c, I_ψ0, d, 2r, C d², 2r², a c, 2k_i);
 *     k_push (9,) the push / slope groups (−g sin α, the uphill heading, M + 2m, M, l, Ml, a, c, a c);
 *     u_l, u_r [N·m] the torques held; d (substeps, 3, 2) d(t) at each substep's stage times t, t + h/2
 *     and just before t + h [N·m]; push None or the same of the push [N] (world x, y); extra: a push or
 *     a slope acts; the period [t0, t0 + duration] in `substeps` RK4 steps.
 *     Returns None, or (what, t): what 1 a domain error, 2 a division by zero, t the substep's start [s].
 * advance_rows(y, k, k_push, u, d, push, pushed, rows, h)
 *     the batch's period: y (8, n) component-major, k (n, 15), k_push (n, 9) per robot, u (rows, 2),
 *     d (substeps, 3, 2, n), push None or the same with `pushed` (n,) bool, rows (m,) intp, h (n,)
 *     each robot's RK4 step [s]; each robot exactly as `advance` (the push's terms only where pushed).
 *     Returns the rows whose state is no longer finite (the batch re-runs them alone).
 */
#include "_arrays.h"
#include <math.h>

enum { OK = 0, DOMAIN = 1, ZERO_DIVISION = 2 };
enum { K_R = 0, K_TWO_C, K_ML, K_MGL, K_KI, K_KYAW, K_A, K_C, K_IPSI0, K_D, K_TWO_R, K_C_D2, K_TWO_R2, K_AC, K_TWO_KI, N_K };
enum { P_GSIN = 0, P_DIR, P_M2M, P_M, P_L, P_ML, P_A, P_C, P_AC, N_KP };
enum { Y_X = 0, Y_TH, Y_PS, Y_DX, Y_DTH, Y_DPS, Y_XW, Y_YW, N_Y };

typedef struct {
    const double *k, *kp;
    int extra;
    int error;
} Model;

/* math.sin / math.cos: a domain error at ±inf */
static inline double m_sin(Model *m, double v) {
    if (isinf(v) && !m->error) m->error = DOMAIN;
    return sin(v);
}
static inline double m_cos(Model *m, double v) {
    if (isinf(v) && !m->error) m->error = DOMAIN;
    return cos(v);
}
/* Python's float division: an error at a zero divisor */
static inline double m_div(Model *m, double a, double b) {
    if (b == 0.0) {
        if (!m->error) m->error = ZERO_DIVISION;
        return NAN;
    }
    return a / b;
}

/* AnalyticPlant._generalized_accel_at: (ẍ, θ̈) of the push / slope forces along the heading */
static void generalized(Model *m, double th, double psi, double f_heading, double *ex, double *eth) {
    const double *p = m->kp;
    double a_t = p[P_GSIN] * m_cos(m, psi - p[P_DIR]);
    double q_x = f_heading + p[P_M2M] * a_t;
    double q_th = (f_heading + p[P_M] * a_t) * p[P_L] * m_cos(m, th);
    double b = p[P_ML] * m_cos(m, th);
    double det = p[P_AC] - b * b;
    *ex = m_div(m, p[P_C] * q_x - b * q_th, det);
    *eth = m_div(m, p[P_A] * q_th - b * q_x, det);
}

/* `stage`: (ẍ, θ̈, ψ̈, ẋ_w, ẏ_w) at pitch th, heading ps, speeds v, q = θ̇, p = ψ̇, the wheel torques'
 * sum ts and difference td (R − L), the push f (world x, y) */
static void stage(Model *m, double th, double ps, double v, double q, double p, double ts, double td, const double *f,
                  double out[5]) {
    const double *k = m->k;
    double s = m_sin(m, th), c = m_cos(m, th);
    double slip = m_div(m, v, k[K_R]) - q;
    double f_x = m_div(m, ts, k[K_R]) - m_div(m, k[K_TWO_C] * slip, k[K_R]) + k[K_ML] * s * (q * q + p * p);
    double f_th = -ts + k[K_TWO_C] * slip + k[K_MGL] * s + k[K_KI] * s * c * (p * p);
    double b = k[K_ML] * c;
    double det = k[K_AC] - b * b;
    double acc = m_div(m, k[K_C] * f_x - b * f_th, det);
    double alpha = m_div(m, k[K_A] * f_th - b * f_x, det);
    double i_psi = k[K_IPSI0] + k[K_KYAW] * s * s;
    double cor = (k[K_ML] * v + k[K_TWO_KI] * q * c) * p * s;
    double w = m_div(m, m_div(m, td * k[K_D], k[K_TWO_R]) - cor - m_div(m, k[K_C_D2] * p, k[K_TWO_R2]), i_psi);
    if (m->extra) {
        double ex, eth;
        double along = f[0] * m_cos(m, ps) + f[1] * m_sin(m, ps);
        generalized(m, th, ps, along, &ex, &eth);
        acc += ex;
        alpha += eth;
    }
    out[0] = acc, out[1] = alpha, out[2] = w, out[3] = v * m_cos(m, ps), out[4] = v * m_sin(m, ps);
}

/* One robot's period: y (N_Y values at stride ys) advanced by `substeps` RK4 steps of h from t0, the
 * torques u held, the inputs of step j, stage s, wheel w at in[((j * 3 + s) * 2 + w) * is] (d, and the
 * push where m->extra and push is given). Returns OK, or the error and the failing substep's start
 * *t_fail, the state then NaN. */
static int period(Model *m, double *y, Py_ssize_t ys, double u_l, double u_r, const double *d, const double *push,
                  Py_ssize_t is, Py_ssize_t substeps, double h, double t0, double *t_fail) {
    static const double zero2[2] = {0.0, 0.0};
    double X = y[Y_X * ys], th = y[Y_TH * ys], ps = y[Y_PS * ys], dx = y[Y_DX * ys], dth = y[Y_DTH * ys];
    double dps = y[Y_DPS * ys], xw = y[Y_XW * ys], yw = y[Y_YW * ys];
    double h2 = h / 2, h6 = h / 6, t = t0;
#define IN(a, j, s, w) ((a)[(((j) * 3 + (s)) * 2 + (w)) * is])
    for (Py_ssize_t j = 0; j < substeps; j++) {
        t = t0 + (double)j * h;
        double f[3][2]; /* the push at the stage times t, t + h/2, t + h − ε */
        for (int s = 0; s < 3; s++)
            for (int w = 0; w < 2; w++) f[s][w] = push ? IN(push, j, s, w) : zero2[w];
        double k1[5], k2[5], k3[5], k4[5];
        double tl = u_l + IN(d, j, 0, 0), tr = u_r + IN(d, j, 0, 1);
        stage(m, th, ps, dx, dth, dps, tl + tr, tr - tl, f[0], k1);
        if (m->error) break;
        double th2 = th + h2 * dth, ps2 = ps + h2 * dps, v2 = dx + h2 * k1[0], q2 = dth + h2 * k1[1], p2 = dps + h2 * k1[2];
        tl = u_l + IN(d, j, 1, 0), tr = u_r + IN(d, j, 1, 1);
        stage(m, th2, ps2, v2, q2, p2, tl + tr, tr - tl, f[1], k2);
        if (m->error) break;
        double th3 = th + h2 * q2, ps3 = ps + h2 * p2, v3 = dx + h2 * k2[0], q3 = dth + h2 * k2[1], p3 = dps + h2 * k2[2];
        stage(m, th3, ps3, v3, q3, p3, tl + tr, tr - tl, f[1], k3);
        if (m->error) break;
        double th4 = th + h * q3, ps4 = ps + h * p3, v4 = dx + h * k3[0], q4 = dth + h * k3[1], p4 = dps + h * k3[2];
        tl = u_l + IN(d, j, 2, 0), tr = u_r + IN(d, j, 2, 1);
        stage(m, th4, ps4, v4, q4, p4, tl + tr, tr - tl, f[2], k4);
        if (m->error) break;
        X = X + h6 * (dx + 2 * v2 + 2 * v3 + v4);
        th = th + h6 * (dth + 2 * q2 + 2 * q3 + q4);
        ps = ps + h6 * (dps + 2 * p2 + 2 * p3 + p4);
        dx = dx + h6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
        dth = dth + h6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
        dps = dps + h6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
        xw = xw + h6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]);
        yw = yw + h6 * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4]);
    }
#undef IN
    if (m->error) {
        for (int i = 0; i < N_Y; i++) y[i * ys] = NAN;
        *t_fail = t;
        return m->error;
    }
    y[Y_X * ys] = X, y[Y_TH * ys] = th, y[Y_PS * ys] = ps, y[Y_DX * ys] = dx, y[Y_DTH * ys] = dth;
    y[Y_DPS * ys] = dps, y[Y_XW * ys] = xw, y[Y_YW * ys] = yw;
    return OK;
}

static PyObject *advance(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError, "advance(y, k, k_push, u_l, u_r, d, push, extra, t0, duration)");
        return NULL;
    }
    PyArrayObject *ya = array_arg(args[0], "y", 'd', 1, 1, 1), *ka = array_arg(args[1], "k", 'd', 1, 1, 0);
    PyArrayObject *kpa = array_arg(args[2], "k_push", 'd', 1, 1, 0);
    if (!ya || !ka || !kpa) return NULL;
    if (PyArray_DIM(ya, 0) != N_Y || PyArray_DIM(ka, 0) != N_K || PyArray_DIM(kpa, 0) != N_KP) {
        PyErr_Format(PyExc_ValueError, "y, k, k_push: expected %d, %d and %d values", N_Y, N_K, N_KP);
        return NULL;
    }
    double u_l = PyFloat_AsDouble(args[3]), u_r = PyFloat_AsDouble(args[4]);
    double t0 = PyFloat_AsDouble(args[8]), duration = PyFloat_AsDouble(args[9]);
    int extra = PyObject_IsTrue(args[7]);
    if (PyErr_Occurred() || extra < 0) return NULL;
    PyArrayObject *da = array_arg(args[5], "d", 'd', 3, 1, 0), *pa = NULL;
    if (!da) return NULL;
    Py_ssize_t n = PyArray_DIM(da, 0);
    if (n < 1 || PyArray_DIM(da, 1) != 3 || PyArray_DIM(da, 2) != 2) {
        PyErr_SetString(PyExc_ValueError, "d: expected shape (substeps, 3, 2), substeps >= 1");
        return NULL;
    }
    if (args[6] != Py_None) {
        if (!(pa = array_arg(args[6], "push", 'd', 3, 1, 0))) return NULL;
        if (PyArray_DIM(pa, 0) != n || PyArray_DIM(pa, 1) != 3 || PyArray_DIM(pa, 2) != 2) {
            PyErr_SetString(PyExc_ValueError, "push: expected the shape of d");
            return NULL;
        }
    }
    Model m = {ARRAY_DOUBLES(ka), ARRAY_DOUBLES(kpa), extra, OK};
    double t_fail = t0;
    int error = period(&m, ARRAY_DOUBLES(ya), 1, u_l, u_r, ARRAY_DOUBLES(da), pa ? ARRAY_DOUBLES(pa) : NULL, 1, n,
                       duration / (double)n, t0, &t_fail);
    if (error) return Py_BuildValue("(id)", error, t_fail);
    Py_RETURN_NONE;
}

/* The batch's period (`analytic_batch.AnalyticBatch.advance`): robots `rows` of n, each with its own
 * coefficients and step, advanced exactly as `advance` advances one robot. */
static PyObject *advance_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "advance_rows(y, k, k_push, u, d, push, pushed, rows, h)");
        return NULL;
    }
    PyArrayObject *ya = array_arg(args[0], "y", 'd', 2, 1, 1), *ka = array_arg(args[1], "k", 'd', 2, 1, 0);
    PyArrayObject *kpa = array_arg(args[2], "k_push", 'd', 2, 1, 0), *ua = array_arg(args[3], "u", 'd', 2, 1, 0);
    PyArrayObject *da = array_arg(args[4], "d", 'd', 4, 1, 0), *pa = NULL;
    PyArrayObject *ra = array_arg(args[7], "rows", 'n', 1, 1, 0), *ha = array_arg(args[8], "h", 'd', 1, 1, 0);
    if (!ya || !ka || !kpa || !ua || !da || !ra || !ha) return NULL;
    Py_ssize_t n = PyArray_DIM(ya, 1), m_rows = PyArray_DIM(ra, 0), substeps = PyArray_DIM(da, 0);
    if (PyArray_DIM(ya, 0) != N_Y || PyArray_DIM(ka, 0) != n || PyArray_DIM(ka, 1) != N_K || PyArray_DIM(kpa, 0) != n
        || PyArray_DIM(kpa, 1) != N_KP || PyArray_DIM(ua, 0) != m_rows || PyArray_DIM(ua, 1) != 2 || substeps < 1
        || PyArray_DIM(da, 1) != 3 || PyArray_DIM(da, 2) != 2 || PyArray_DIM(da, 3) != n || PyArray_DIM(ha, 0) != n) {
        PyErr_Format(PyExc_ValueError, "advance_rows: expected y (%d, n), k (n, %d), k_push (n, %d), u (rows, 2), "
                     "d (substeps, 3, 2, n), h (n,)", N_Y, N_K, N_KP);
        return NULL;
    }
    const npy_bool *pushed = NULL;
    if (args[5] != Py_None) {
        if (!(pa = array_arg(args[5], "push", 'd', 4, 1, 0))) return NULL;
        if (!PyArray_SAMESHAPE(pa, da)) {
            PyErr_SetString(PyExc_ValueError, "push: expected the shape of d");
            return NULL;
        }
        PyArrayObject *pb = (PyArrayObject *)args[6];
        if (!PyArray_Check(args[6]) || PyArray_TYPE(pb) != NPY_BOOL || PyArray_NDIM(pb) != 1 || PyArray_DIM(pb, 0) != n
            || !PyArray_IS_C_CONTIGUOUS(pb)) {
            PyErr_SetString(PyExc_ValueError, "pushed: expected a contiguous bool vector of n");
            return NULL;
        }
        pushed = (const npy_bool *)PyArray_DATA(pb);
    }
    const npy_intp *rows = ARRAY_INTPS(ra);
    for (Py_ssize_t j = 0; j < m_rows; j++)
        if (rows[j] < 0 || rows[j] >= n) {
            PyErr_Format(PyExc_IndexError, "rows: robot %zd of %zd", (Py_ssize_t)rows[j], n);
            return NULL;
        }
    PyObject *bad = PyList_New(0);
    if (!bad) return NULL;
    double *y = ARRAY_DOUBLES(ya);
    const double *k = ARRAY_DOUBLES(ka), *kp = ARRAY_DOUBLES(kpa), *u = ARRAY_DOUBLES(ua), *h = ARRAY_DOUBLES(ha);
    const double *d = ARRAY_DOUBLES(da), *push = pa ? ARRAY_DOUBLES(pa) : NULL;
    for (Py_ssize_t j = 0; j < m_rows; j++) {
        npy_intp i = rows[j];
        int extra = push && pushed[i];
        Model m = {k + N_K * i, kp + N_KP * i, extra, OK};
        double t_fail = 0.0;
        period(&m, y + i, n, u[2 * j], u[2 * j + 1], d + i, extra ? push + i : NULL, n, substeps, h[i], 0.0, &t_fail);
        int finite = 1;
        for (int c = 0; c < N_Y; c++) finite &= isfinite(y[c * n + i]) != 0;
        if (!finite) {
            PyObject *row = PyLong_FromSsize_t((Py_ssize_t)i);
            if (!row || PyList_Append(bad, row) < 0) {
                Py_XDECREF(row);
                Py_DECREF(bad);
                return NULL;
            }
            Py_DECREF(row);
        }
    }
    return bad;
}

static PyMethodDef methods[] = {
    {"advance", (PyCFunction)(void (*)(void))advance, METH_FASTCALL,
     "advance(y, k, k_push, u_l, u_r, d, push, extra, t0, duration): one period of RK4 (eq. 5)."},
    {"advance_rows", (PyCFunction)(void (*)(void))advance_rows, METH_FASTCALL,
     "advance_rows(y, k, k_push, u, d, push, pushed, rows, h): the period of robots rows; those not finite."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_rk4", "The analytic plant's RK4 period (see the C source).", -1, methods};

PyMODINIT_FUNC PyInit__rk4(void) {
    import_array();
    return PyModule_Create(&module);
}
