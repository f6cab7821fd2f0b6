/* MuJoCo's physics steps of one control period, in C: the one implementation of
 * `mujoco_plant.MujocoPlant.advance`'s steps (no Python per physics step).
 *
 * Step i of a period writes the wheel controls u + d_i [N·m] (and the push p_i [N] on the chassis'
 * xfrc_applied), then calls mj_step2 (actuation, acceleration, constraints, integration) and
 * mj_step1 (positions, velocities and their sensors of the new state): MuJoCo's control-callback
 * pattern, together mj_step. The additions are IEEE double additions, the ones numpy's u + d gave.
 *
 * bind(mj_step1, mj_step2, set_tls_log_handler, get_global_log_handler, fatal_error)
 *     the addresses of MuJoCo's functions (ctypes, from the library the bindings loaded) and the
 *     exception to raise for a MuJoCo error (mujoco.FatalError); once, at import.
 * steps(model, data, ctrl, left, right, u, d, xfrc, chassis, push, first, count, finish)
 *     model, data: mjModel* and mjData* (`_address`); ctrl (nu,) data.ctrl; left, right: the
 *     wheels' actuators; u (2,) [N·m]; d (steps, 2) [N·m]; xfrc None or data.xfrc_applied
 *     (nbody, 6) with push (steps, 2) [N] on body `chassis`; runs steps first … first + count − 1,
 *     the last one without its mj_step1 unless `finish` (the caller measures between them).
 *
 * warned(counts, which)
 *     whether MuJoCo counted any of the warnings `which` (intp) in counts (data.warning.number).
 *
 * The steps run without the GIL (other Python threads go on, as with the bindings' mj_step2).
 * MuJoCo reports an error (mju_error) through the log handler: as the Python bindings do, a
 * thread-local handler set around the calls jumps back here, and the error is raised as
 * mujoco.FatalError with MuJoCo's words; warnings and other messages go on to the handler that was
 * active (the bindings' or MuJoCo's global one, which calls mju_user_warning).
 */
#include "_arrays.h"
#include <setjmp.h>
#include <stdio.h>

/* mjLogMessage's leading fields as MuJoCo 4.0.1's mjtype.h declares them (the version pinned by
 * pyproject.toml); only level, subject and func are read. */
typedef struct {
    int level;
    int topic;
    char subject[1024];
    const char *body;
    const char *func;
} log_message;
enum { LOG_ERROR = 3 }; /* mjLOG_ERROR */

typedef void (*step_fn)(const void *, void *);
typedef void (*log_handler)(const log_message *);
typedef log_handler (*set_handler_fn)(log_handler);
typedef log_handler (*get_handler_fn)(void);

static step_fn mj_step1 = NULL, mj_step2 = NULL;
static set_handler_fn set_tls_handler = NULL;
static get_handler_fn get_global_handler = NULL;
static PyObject *fatal_error = NULL;

static _Thread_local jmp_buf error_jump;
static _Thread_local char error_text[2048];
static _Thread_local log_handler forward = NULL;

static void on_log(const log_message *msg) {
    if (msg->level != LOG_ERROR) {
        if (forward) forward(msg);
        return;
    }
    if (msg->func)
        snprintf(error_text, sizeof error_text, "%s: %s", msg->func, msg->subject);
    else
        snprintf(error_text, sizeof error_text, "%s", msg->subject);
    longjmp(error_jump, 1);
}

static void *address(PyObject *obj, const char *name) {
    void *p = PyLong_AsVoidPtr(obj);
    if (!p && !PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "%s: a null address", name);
    return p;
}

static PyObject *bind(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "bind(mj_step1, mj_step2, set_tls_log_handler, get_global_log_handler, fatal_error)");
        return NULL;
    }
    void *s1 = address(args[0], "mj_step1"), *s2 = address(args[1], "mj_step2");
    void *st = address(args[2], "set_tls_log_handler"), *gg = address(args[3], "get_global_log_handler");
    if (!s1 || !s2 || !st || !gg) return NULL;
    mj_step1 = (step_fn)s1, mj_step2 = (step_fn)s2;
    set_tls_handler = (set_handler_fn)st, get_global_handler = (get_handler_fn)gg;
    Py_XSETREF(fatal_error, Py_NewRef(args[4]));
    Py_RETURN_NONE;
}

/* A C-contiguous float64 numpy array of `rows` × `cols` (cols 0: one dimension of `rows`; rows −1:
 * any); NULL with ValueError otherwise. */
static PyArrayObject *get(PyObject *obj, const char *name, Py_ssize_t rows, Py_ssize_t cols, int writable) {
    PyArrayObject *a = array_arg(obj, name, 'd', cols ? 2 : 1, 1, writable);
    if (a && ((rows >= 0 && PyArray_DIM(a, 0) != rows) || (cols && PyArray_DIM(a, 1) != cols))) {
        if (cols)
            PyErr_Format(PyExc_ValueError, "%s: expected a contiguous float64 array of shape (%zd, %zd)", name, rows, cols);
        else
            PyErr_Format(PyExc_ValueError, "%s: expected a contiguous float64 array of shape (%zd,)", name, rows);
        return NULL;
    }
    return a;
}

static PyObject *steps(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 13) {
        PyErr_SetString(PyExc_TypeError, "steps(model, data, ctrl, left, right, u, d, xfrc, chassis, push, first, count, finish)");
        return NULL;
    }
    if (!mj_step1) {
        PyErr_SetString(PyExc_RuntimeError, "steps: bind() was not called");
        return NULL;
    }
    PyArrayObject *ctrl, *u, *d, *xfrc = NULL, *push = NULL;
    PyObject *result = NULL;
    void *model = address(args[0], "model"), *data = address(args[1], "data");
    Py_ssize_t left = PyLong_AsSsize_t(args[3]), right = PyLong_AsSsize_t(args[4]);
    Py_ssize_t chassis = PyLong_AsSsize_t(args[8]);
    Py_ssize_t first = PyLong_AsSsize_t(args[10]), count = PyLong_AsSsize_t(args[11]);
    int finish = PyObject_IsTrue(args[12]);
    if (!model || !data || PyErr_Occurred() || finish < 0) return NULL;
    if (!(ctrl = get(args[2], "ctrl", -1, 0, 1)) || !(u = get(args[5], "u", 2, 0, 0)) || !(d = get(args[6], "d", -1, 2, 0)))
        goto done;
    Py_ssize_t n = PyArray_DIM(d, 0), nu = PyArray_DIM(ctrl, 0);
    if (left < 0 || left >= nu || right < 0 || right >= nu) {
        PyErr_Format(PyExc_IndexError, "left, right: actuators %zd, %zd of %zd", left, right, nu);
        goto done;
    }
    if (first < 0 || count < 0 || first + count > n) {
        PyErr_Format(PyExc_IndexError, "first, count: steps %zd to %zd of %zd", first, first + count - 1, n);
        goto done;
    }
    int pushed = args[7] != Py_None;
    if (pushed) {
        if (!(xfrc = get(args[7], "xfrc", -1, 6, 1)) || !(push = get(args[9], "push", n, 2, 0))) goto done;
        if (chassis < 0 || chassis >= PyArray_DIM(xfrc, 0)) {
            PyErr_Format(PyExc_IndexError, "chassis: body %zd of %zd", chassis, (Py_ssize_t)PyArray_DIM(xfrc, 0));
            goto done;
        }
    }
    {
        double *c = ARRAY_DOUBLES(ctrl);
        const double *uu = ARRAY_DOUBLES(u), *dd = ARRAY_DOUBLES(d);
        double *f = pushed ? ARRAY_DOUBLES(xfrc) + 6 * chassis : NULL;
        const double *pp = pushed ? ARRAY_DOUBLES(push) : NULL;
        log_handler previous = set_tls_handler(on_log);
        forward = previous ? previous : get_global_handler();
        /* volatile: read after a longjmp back into this frame */
        volatile Py_ssize_t i = first;
        volatile int failed = 0;
        /* MuJoCo runs without the GIL, as the bindings' own mj_step2 does (a warning's Python
         * handler takes it itself) */
        PyThreadState *thread = PyEval_SaveThread();
        if (setjmp(error_jump) == 0) {
            for (; i < first + count; i++) {
                c[left] = uu[0] + dd[2 * i];
                c[right] = uu[1] + dd[2 * i + 1];
                if (f) {
                    f[0] = pp[2 * i];
                    f[1] = pp[2 * i + 1];
                }
                mj_step2(model, data);
                if (finish || i < first + count - 1) mj_step1(model, data);
            }
        } else {
            failed = 1;
        }
        PyEval_RestoreThread(thread);
        set_tls_handler(previous);
        if (failed)
            PyErr_Format(fatal_error, "%s", error_text);
        else
            result = Py_NewRef(Py_None);
    }
done:
    return result;
}

static PyObject *warned(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "warned(counts, which)");
        return NULL;
    }
    PyArrayObject *which = array_arg(args[1], "which", 'n', 1, 1, 0);
    if (!which) return NULL;
    if (!PyArray_Check(args[0]) || PyArray_TYPE((PyArrayObject *)args[0]) != NPY_INT32
        || PyArray_NDIM((PyArrayObject *)args[0]) != 1) {
        PyErr_SetString(PyExc_ValueError, "counts: expected an int32 vector (data.warning.number)");
        return NULL;
    }
    PyArrayObject *counts = (PyArrayObject *)args[0];
    const npy_intp *w = ARRAY_INTPS(which);
    int any = 0;
    for (npy_intp k = 0; k < PyArray_DIM(which, 0); k++) {
        if (w[k] < 0 || w[k] >= PyArray_DIM(counts, 0)) {
            PyErr_Format(PyExc_IndexError, "which: warning %zd of %zd", (Py_ssize_t)w[k], (Py_ssize_t)PyArray_DIM(counts, 0));
            return NULL;
        }
        if (*(const npy_int32 *)(PyArray_BYTES(counts) + w[k] * PyArray_STRIDE(counts, 0)) > 0) any = 1;
    }
    return PyBool_FromLong(any);
}

static PyMethodDef methods[] = {
    {"warned", (PyCFunction)(void (*)(void))warned, METH_FASTCALL,
     "warned(counts, which): whether any of MuJoCo's warning counters `which` is positive."},
    {"bind", (PyCFunction)(void (*)(void))bind, METH_FASTCALL,
     "bind(mj_step1, mj_step2, set_tls_log_handler, get_global_log_handler, fatal_error): MuJoCo's functions."},
    {"steps", (PyCFunction)(void (*)(void))steps, METH_FASTCALL,
     "steps(model, data, ctrl, left, right, u, d, xfrc, chassis, push, first, count, finish): physics steps."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_steps", "MuJoCo's physics steps of one control period (see the C source's header).", -1, methods,
};

PyMODINIT_FUNC PyInit__steps(void) {
    import_array();
    return PyModule_Create(&module);
}
