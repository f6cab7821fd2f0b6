/* The paper's observer (eq. 16, 24) and laws (eq. 31, 33) of one robot, in C: the one implementation of
 * `paper.CompoundDisturbanceObserver.update`, `StateFeedbackLaw.command` and `TrackingLaw.command`.
 *
 * Each matrix–vector product is the BLAS call numpy's np.dot makes for a C-ordered matrix and a
 * contiguous vector (dgemv, row-major, no transpose, α = 1, β = 0) into the very BLAS numpy loaded
 * (bound once by `paper`, through ctypes), and each vector sum or difference an IEEE double
 * operation, in the order the numpy expressions were written: the results are np.dot's bits
 * (tests/test_linear_kernel.py), so every log is the one the numpy code gave.
 *
 * bind(dgemv, integer_bytes)
 *     the address of cblas_dgemv in numpy's BLAS and the size of its integers (8: ILP64).
 * product(A, x, out)                       out = A x
 * observe(Ad, Bd, pinv, x_prev, u, x, d_hat)
 *     eq. 16, 24: z = A_d x_prev + B_d u; d̂ = (B_dᵀB_d)⁻¹B_dᵀ (x − z) into d_hat; x_prev := x.
 * feedback(neg_k, x, x_ref, u)             eq. 31 without d̂: u = (−K)(x − x_d)
 * tracking(neg_k, pinv_b, A, x, x_ref, dx_ref, u)
 *     eq. 33: u = (−K)(x − x_d) − (BᵀB)⁻¹Bᵀ(A x_d − ẋ_d)
 * Matrices: C-ordered float64 numpy arrays (m, n); vectors: contiguous float64 ones (at most 64
 * values). Shapes are checked (ValueError naming the argument).
 */
#include "_arrays.h"
#include <stdint.h>

enum { ROW_MAJOR = 101, NO_TRANS = 111 }; /* CblasRowMajor, CblasNoTrans */
enum { MAX_DIM = 64 };                    /* the longest vector of the temporaries below */

typedef void (*gemv64_fn)(int, int, int64_t, int64_t, double, const double *, int64_t, const double *, int64_t,
                          double, double *, int64_t);
typedef void (*gemv32_fn)(int, int, int, int, double, const double *, int, const double *, int, double, double *, int);

static void *gemv_address = NULL;
static int integer_bytes = 0;

/* y = A x, A (m, n) row-major: numpy's np.dot(A, x). */
static void gemv(Py_ssize_t m, Py_ssize_t n, const double *A, const double *x, double *y) {
    if (integer_bytes == 8)
        ((gemv64_fn)gemv_address)(ROW_MAJOR, NO_TRANS, m, n, 1.0, A, n, x, 1, 0.0, y, 1);
    else
        ((gemv32_fn)gemv_address)(ROW_MAJOR, NO_TRANS, (int)m, (int)n, 1.0, A, (int)n, x, 1, 0.0, y, 1);
}

static PyObject *bind(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "bind(dgemv, integer_bytes)");
        return NULL;
    }
    void *p = PyLong_AsVoidPtr(args[0]);
    long bytes = PyLong_AsLong(args[1]);
    if (PyErr_Occurred()) return NULL;
    if (!p || (bytes != 4 && bytes != 8)) {
        PyErr_SetString(PyExc_ValueError, "bind: expected a non-null dgemv and integers of 4 or 8 bytes");
        return NULL;
    }
    gemv_address = p, integer_bytes = (int)bytes;
    Py_RETURN_NONE;
}

/* a vector of at most MAX_DIM values (the temporaries' length) */
static int short_enough(PyArrayObject *v, const char *name) {
    if (PyArray_DIM(v, 0) > MAX_DIM) {
        PyErr_Format(PyExc_ValueError, "%s: expected at most %d values", name, MAX_DIM);
        return -1;
    }
    return 0;
}

#define ROWS(a) PyArray_DIM(a, 0)
#define COLS(a) PyArray_DIM(a, 1)
#define LEN(a) PyArray_DIM(a, 0)
#define D(a) ARRAY_DOUBLES(a)

static int same(Py_ssize_t got, Py_ssize_t want, const char *name) {
    if (got != want) {
        PyErr_Format(PyExc_ValueError, "%s: expected length %zd, got %zd", name, want, got);
        return -1;
    }
    return 0;
}

static int bound(void) {
    if (!gemv_address) {
        PyErr_SetString(PyExc_RuntimeError, "twir_mj.kernels._linear: bind() was not called");
        return -1;
    }
    return 0;
}

static PyObject *product(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "product(A, x, out)");
        return NULL;
    }
    if (bound() < 0) return NULL;
    PyArrayObject *A, *x, *out;
    PyObject *result = NULL;
    if (!(A = array_arg(args[0], "A", 'd', 2, 1, 0)) || !(x = array_arg(args[1], "x", 'd', 1, 1, 0)) || !(out = array_arg(args[2], "out", 'd', 1, 1, 1))
        || same(LEN(x), COLS(A), "x") < 0 || same(LEN(out), ROWS(A), "out") < 0)
        goto done;
    gemv(ROWS(A), COLS(A), D(A), D(x), D(out));
    result = Py_NewRef(Py_None);
done:
    return result;
}

static PyObject *observe(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "observe(Ad, Bd, pinv, x_prev, u, x, d_hat)");
        return NULL;
    }
    if (bound() < 0) return NULL;
    PyArrayObject *Ad, *Bd, *pinv, *x_prev, *u, *x, *d_hat;
    PyObject *result = NULL;
    if (!(Ad = array_arg(args[0], "Ad", 'd', 2, 1, 0)) || !(Bd = array_arg(args[1], "Bd", 'd', 2, 1, 0)) || !(pinv = array_arg(args[2], "pinv", 'd', 2, 1, 0))
        || !(x_prev = array_arg(args[3], "x_prev", 'd', 1, 1, 1)) || !(u = array_arg(args[4], "u", 'd', 1, 1, 0)) || !(x = array_arg(args[5], "x", 'd', 1, 1, 0))
        || !(d_hat = array_arg(args[6], "d_hat", 'd', 1, 1, 1)))
        goto done;
    Py_ssize_t nx = ROWS(Ad);
    if (same(COLS(Ad), nx, "Ad's columns") < 0 || same(ROWS(Bd), nx, "Bd's rows") < 0
        || same(LEN(u), COLS(Bd), "u") < 0 || same(COLS(pinv), nx, "pinv's columns") < 0
        || same(LEN(x_prev), nx, "x_prev") < 0 || same(LEN(x), nx, "x") < 0 || same(LEN(d_hat), ROWS(pinv), "d_hat") < 0
        || short_enough(x, "x") < 0)
        goto done;
    {
        double a[MAX_DIM], b[MAX_DIM], e[MAX_DIM];
        gemv(nx, nx, D(Ad), D(x_prev), a);             /* np.dot(Ad, x_prev) */
        gemv(nx, COLS(Bd), D(Bd), D(u), b);           /* np.dot(Bd, u) */
        for (Py_ssize_t i = 0; i < nx; i++) e[i] = D(x)[i] - (a[i] + b[i]); /* x − z */
        gemv(ROWS(pinv), nx, D(pinv), e, D(d_hat));   /* np.dot(pinv, x − z) */
        for (Py_ssize_t i = 0; i < nx; i++) D(x_prev)[i] = D(x)[i];
    }
    result = Py_NewRef(Py_None);
done:
    return result;
}

static PyObject *feedback(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "feedback(neg_k, x, x_ref, u)");
        return NULL;
    }
    if (bound() < 0) return NULL;
    PyArrayObject *K, *x, *r, *u;
    PyObject *result = NULL;
    if (!(K = array_arg(args[0], "neg_k", 'd', 2, 1, 0)) || !(x = array_arg(args[1], "x", 'd', 1, 1, 0)) || !(r = array_arg(args[2], "x_ref", 'd', 1, 1, 0))
        || !(u = array_arg(args[3], "u", 'd', 1, 1, 1)) || same(LEN(x), COLS(K), "x") < 0 || same(LEN(r), COLS(K), "x_ref") < 0
        || same(LEN(u), ROWS(K), "u") < 0 || short_enough(x, "x") < 0)
        goto done;
    {
        double e[MAX_DIM];
        for (Py_ssize_t i = 0; i < LEN(x); i++) e[i] = D(x)[i] - D(r)[i]; /* x − x_d */
        gemv(ROWS(K), COLS(K), D(K), e, D(u));
    }
    result = Py_NewRef(Py_None);
done:
    return result;
}

static PyObject *tracking(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "tracking(neg_k, pinv_b, A, x, x_ref, dx_ref, u)");
        return NULL;
    }
    if (bound() < 0) return NULL;
    PyArrayObject *K, *P, *A, *x, *r, *dr, *u;
    PyObject *result = NULL;
    if (!(K = array_arg(args[0], "neg_k", 'd', 2, 1, 0)) || !(P = array_arg(args[1], "pinv_b", 'd', 2, 1, 0)) || !(A = array_arg(args[2], "A", 'd', 2, 1, 0))
        || !(x = array_arg(args[3], "x", 'd', 1, 1, 0)) || !(r = array_arg(args[4], "x_ref", 'd', 1, 1, 0)) || !(dr = array_arg(args[5], "dx_ref", 'd', 1, 1, 0))
        || !(u = array_arg(args[6], "u", 'd', 1, 1, 1)))
        goto done;
    Py_ssize_t nx = COLS(K), nu = ROWS(K);
    if (same(LEN(x), nx, "x") < 0 || same(LEN(r), nx, "x_ref") < 0 || same(LEN(dr), nx, "dx_ref") < 0
        || same(ROWS(A), nx, "A's rows") < 0 || same(COLS(A), nx, "A's columns") < 0 || same(ROWS(P), nu, "pinv_b's rows") < 0
        || same(COLS(P), nx, "pinv_b's columns") < 0 || same(LEN(u), nu, "u") < 0 || short_enough(x, "x") < 0
        || short_enough(u, "u") < 0)
        goto done;
    {
        double e[MAX_DIM], fb[MAX_DIM], ax[MAX_DIM], ff[MAX_DIM];
        for (Py_ssize_t i = 0; i < nx; i++) e[i] = D(x)[i] - D(r)[i]; /* x − x_d */
        gemv(nu, nx, D(K), e, fb);                                      /* np.dot(−K, x − x_d) */
        gemv(nx, nx, D(A), D(r), ax);                                  /* np.dot(A, x_d) */
        for (Py_ssize_t i = 0; i < nx; i++) ax[i] = ax[i] - D(dr)[i];   /* A x_d − ẋ_d */
        gemv(nu, nx, D(P), ax, ff);                                     /* feedforward */
        for (Py_ssize_t i = 0; i < nu; i++) D(u)[i] = fb[i] - ff[i];
    }
    result = Py_NewRef(Py_None);
done:
    return result;
}

static PyMethodDef methods[] = {
    {"bind", (PyCFunction)(void (*)(void))bind, METH_FASTCALL, "bind(dgemv, integer_bytes): numpy's BLAS dgemv."},
    {"product", (PyCFunction)(void (*)(void))product, METH_FASTCALL, "product(A, x, out): out = A x, np.dot's bits."},
    {"observe", (PyCFunction)(void (*)(void))observe, METH_FASTCALL,
     "observe(Ad, Bd, pinv, x_prev, u, x, d_hat): the compound observer's update (eq. 16, 24)."},
    {"feedback", (PyCFunction)(void (*)(void))feedback, METH_FASTCALL, "feedback(neg_k, x, x_ref, u): u = (-K)(x - x_ref)."},
    {"tracking", (PyCFunction)(void (*)(void))tracking, METH_FASTCALL,
     "tracking(neg_k, pinv_b, A, x, x_ref, dx_ref, u): the tracking law (eq. 33)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_linear", "The paper's observer and laws of one robot (see the C source's header).", -1, methods,
};

PyMODINIT_FUNC PyInit__linear(void) {
    import_array();
    return PyModule_Create(&module);
}
