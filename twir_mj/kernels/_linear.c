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
 * Matrices: C-ordered float64 numpy arrays of at most 64 rows and columns; vectors: contiguous
 * float64 ones, each (n,) for one robot or (m, n) for m robots (the batch's rows, each computed as
 * one robot's). Shapes are checked (ValueError naming the argument).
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

#define ROWS(a) PyArray_DIM(a, 0)
#define COLS(a) PyArray_DIM(a, 1)
#define D(a) ARRAY_DOUBLES(a)

/* Vectors: one (n,) or the rows of one per robot (m, n), contiguous float64. */
typedef struct {
    double *p;
    Py_ssize_t len, rows;
} Vec;

static int vec(PyObject *obj, const char *name, int writable, Py_ssize_t len, Vec *v) {
    if (!PyArray_Check(obj) || (PyArray_NDIM((PyArrayObject *)obj) != 1 && PyArray_NDIM((PyArrayObject *)obj) != 2)) {
        PyErr_Format(PyExc_ValueError, "%s: expected a contiguous float64 vector or rows of them", name);
        return -1;
    }
    PyArrayObject *a = array_arg(obj, name, 'd', PyArray_NDIM((PyArrayObject *)obj), 1, writable);
    if (!a) return -1;
    int two = PyArray_NDIM(a) == 2;
    v->p = D(a), v->len = PyArray_DIM(a, two ? 1 : 0), v->rows = two ? PyArray_DIM(a, 0) : 1;
    if (v->len != len) {
        PyErr_Format(PyExc_ValueError, "%s: expected length %zd, got %zd", name, len, v->len);
        return -1;
    }
    return 0;
}

/* every vector has the first's rows */
static int same_rows(const Vec *const *vs, int count) {
    for (int i = 1; i < count; i++)
        if (vs[i]->rows != vs[0]->rows) {
            PyErr_Format(PyExc_ValueError, "expected the same rows in every vector (%zd and %zd)", vs[0]->rows, vs[i]->rows);
            return -1;
        }
    return 0;
}

static int matrix(PyObject *obj, const char *name, Py_ssize_t rows, Py_ssize_t cols, PyArrayObject **out) {
    PyArrayObject *a = array_arg(obj, name, 'd', 2, 1, 0);
    if (!a) return -1;
    if ((rows >= 0 && ROWS(a) != rows) || (cols >= 0 && COLS(a) != cols) || ROWS(a) > MAX_DIM || COLS(a) > MAX_DIM) {
        PyErr_Format(PyExc_ValueError, "%s: expected a (%zd, %zd) matrix of at most %d rows and columns, got (%zd, %zd)",
                     name, rows, cols, MAX_DIM, (Py_ssize_t)ROWS(a), (Py_ssize_t)COLS(a));
        return -1;
    }
    *out = a;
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
    PyArrayObject *A;
    Vec x, out;
    if (bound() < 0 || matrix(args[0], "A", -1, -1, &A) < 0 || vec(args[1], "x", 0, COLS(A), &x) < 0
        || vec(args[2], "out", 1, ROWS(A), &out) < 0)
        return NULL;
    const Vec *vs[] = {&x, &out};
    if (same_rows(vs, 2) < 0) return NULL;
    for (Py_ssize_t r = 0; r < x.rows; r++) gemv(ROWS(A), COLS(A), D(A), x.p + r * x.len, out.p + r * out.len);
    Py_RETURN_NONE;
}

static PyObject *observe(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "observe(Ad, Bd, pinv, x_prev, u, x, d_hat)");
        return NULL;
    }
    PyArrayObject *Ad, *Bd, *pinv;
    Vec x_prev, u, x, d_hat;
    if (bound() < 0 || matrix(args[0], "Ad", -1, -1, &Ad) < 0) return NULL;
    Py_ssize_t nx = ROWS(Ad);
    if (COLS(Ad) != nx) {
        PyErr_Format(PyExc_ValueError, "Ad: expected a square matrix, got (%zd, %zd)", nx, (Py_ssize_t)COLS(Ad));
        return NULL;
    }
    if (matrix(args[1], "Bd", nx, -1, &Bd) < 0
        || matrix(args[2], "pinv", -1, nx, &pinv) < 0 || vec(args[3], "x_prev", 1, nx, &x_prev) < 0
        || vec(args[4], "u", 0, COLS(Bd), &u) < 0 || vec(args[5], "x", 0, nx, &x) < 0
        || vec(args[6], "d_hat", 1, ROWS(pinv), &d_hat) < 0)
        return NULL;
    const Vec *vs[] = {&x_prev, &u, &x, &d_hat};
    if (same_rows(vs, 4) < 0) return NULL;
    for (Py_ssize_t r = 0; r < x.rows; r++) {
        double *xp = x_prev.p + r * nx, *dh = d_hat.p + r * d_hat.len;
        const double *xr = x.p + r * nx, *ur = u.p + r * u.len;
        double a[MAX_DIM], b[MAX_DIM], e[MAX_DIM];
        gemv(nx, nx, D(Ad), xp, a);                      /* np.dot(Ad, x_prev) */
        gemv(nx, COLS(Bd), D(Bd), ur, b);                /* np.dot(Bd, u) */
        for (Py_ssize_t i = 0; i < nx; i++) e[i] = xr[i] - (a[i] + b[i]); /* x − z */
        gemv(ROWS(pinv), nx, D(pinv), e, dh);            /* np.dot(pinv, x − z) */
        for (Py_ssize_t i = 0; i < nx; i++) xp[i] = xr[i];
    }
    Py_RETURN_NONE;
}

static PyObject *feedback(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "feedback(neg_k, x, x_ref, u)");
        return NULL;
    }
    PyArrayObject *K;
    Vec x, r, u;
    if (bound() < 0 || matrix(args[0], "neg_k", -1, -1, &K) < 0 || vec(args[1], "x", 0, COLS(K), &x) < 0
        || vec(args[2], "x_ref", 0, COLS(K), &r) < 0 || vec(args[3], "u", 1, ROWS(K), &u) < 0)
        return NULL;
    const Vec *vs[] = {&x, &r, &u};
    if (same_rows(vs, 3) < 0) return NULL;
    Py_ssize_t nx = COLS(K);
    for (Py_ssize_t j = 0; j < x.rows; j++) {
        double e[MAX_DIM];
        for (Py_ssize_t i = 0; i < nx; i++) e[i] = x.p[j * nx + i] - r.p[j * nx + i]; /* x − x_d */
        gemv(ROWS(K), nx, D(K), e, u.p + j * u.len);
    }
    Py_RETURN_NONE;
}

static PyObject *tracking(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "tracking(neg_k, pinv_b, A, x, x_ref, dx_ref, u)");
        return NULL;
    }
    PyArrayObject *K, *P, *A;
    Vec x, r, dr, u;
    if (bound() < 0 || matrix(args[0], "neg_k", -1, -1, &K) < 0) return NULL;
    Py_ssize_t nx = COLS(K), nu = ROWS(K);
    if (matrix(args[1], "pinv_b", nu, nx, &P) < 0 || matrix(args[2], "A", nx, nx, &A) < 0
        || vec(args[3], "x", 0, nx, &x) < 0 || vec(args[4], "x_ref", 0, nx, &r) < 0 || vec(args[5], "dx_ref", 0, nx, &dr) < 0
        || vec(args[6], "u", 1, nu, &u) < 0)
        return NULL;
    const Vec *vs[] = {&x, &r, &dr, &u};
    if (same_rows(vs, 4) < 0) return NULL;
    for (Py_ssize_t j = 0; j < x.rows; j++) {
        const double *xj = x.p + j * nx, *rj = r.p + j * nx, *drj = dr.p + j * nx;
        double e[MAX_DIM], fb[MAX_DIM], ax[MAX_DIM], ff[MAX_DIM];
        for (Py_ssize_t i = 0; i < nx; i++) e[i] = xj[i] - rj[i];   /* x − x_d */
        gemv(nu, nx, D(K), e, fb);                                   /* np.dot(−K, x − x_d) */
        gemv(nx, nx, D(A), rj, ax);                                  /* np.dot(A, x_d) */
        for (Py_ssize_t i = 0; i < nx; i++) ax[i] = ax[i] - drj[i];  /* A x_d − ẋ_d */
        gemv(nu, nx, D(P), ax, ff);                                  /* feedforward */
        for (Py_ssize_t i = 0; i < nu; i++) u.p[j * nu + i] = fb[i] - ff[i];
    }
    Py_RETURN_NONE;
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
