/* A control instant's log rows in one call: put(k, logs, rows) copies each rows[j] (a float64 vector
 * of m values) into row k of logs[j] (a C-contiguous float64 (R, m) array), what `logs[j][k] = rows[j]`
 * does for each j (numpy's indexing and assignment cost a few hundred instructions per array, every
 * control period: `sim.loop.RunLog`). ValueError (nothing written) where a pair does not fit. */
#include "_arrays.h"
#include <string.h>

static PyObject *put(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 3 || !PyTuple_Check(args[1]) || !PyTuple_Check(args[2])) {
        PyErr_SetString(PyExc_TypeError, "put(k, logs, rows): logs and rows tuples");
        return NULL;
    }
    Py_ssize_t k = PyLong_AsSsize_t(args[0]);
    if (k == -1 && PyErr_Occurred()) return NULL;
    PyObject *logs = args[1], *rows = args[2];
    Py_ssize_t n = PyTuple_GET_SIZE(logs);
    if (PyTuple_GET_SIZE(rows) != n) {
        PyErr_SetString(PyExc_ValueError, "put: as many rows as logs");
        return NULL;
    }
    for (int pass = 0; pass < 2; pass++) { /* check every pair, then copy: nothing half-written */
        for (Py_ssize_t j = 0; j < n; j++) {
            PyArrayObject *log = array_arg(PyTuple_GET_ITEM(logs, j), "log", 'd', 2, 1, 1);
            if (!log) return NULL;
            PyObject *src_obj = PyTuple_GET_ITEM(rows, j);
            if (!PyArray_Check(src_obj)) {
                PyErr_SetString(PyExc_ValueError, "row: expected a float64 vector");
                return NULL;
            }
            PyArrayObject *src = (PyArrayObject *)src_obj;
            npy_intp m = PyArray_DIM(log, 1);
            if (pass == 0) {
                if (PyArray_TYPE(src) != NPY_DOUBLE || PyArray_NDIM(src) != 1 || PyArray_DIM(src, 0) != m
                    || !PyArray_ISALIGNED(src) || !PyArray_ISNOTSWAPPED(src)) {
                    PyErr_Format(PyExc_ValueError, "row %zd: expected a float64 vector of %zd values", j, (Py_ssize_t)m);
                    return NULL;
                }
                if (k < 0 || k >= PyArray_DIM(log, 0)) {
                    PyErr_Format(PyExc_IndexError, "k: row %zd of %zd", k, (Py_ssize_t)PyArray_DIM(log, 0));
                    return NULL;
                }
                continue;
            }
            double *dst = ARRAY_DOUBLES(log) + k * m;
            const char *s = PyArray_BYTES(src);
            npy_intp st = PyArray_STRIDE(src, 0);
            if (st == (npy_intp)sizeof(double))
                memcpy(dst, s, (size_t)m * sizeof(double));
            else
                for (npy_intp i = 0; i < m; i++) dst[i] = *(const double *)(s + i * st);
        }
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"put", (PyCFunction)(void (*)(void))put, METH_FASTCALL, "put(k, logs, rows): logs[j][k] = rows[j] for each j."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_rows", "A control instant's log rows in one call.", -1, methods};

PyMODINIT_FUNC PyInit__rows(void) {
    import_array();
    return PyModule_Create(&module);
}
