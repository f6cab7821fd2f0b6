/* The C kernels' arguments: numpy arrays, checked and read through numpy's C API (the buffer
 * protocol costs a numpy array a few hundred instructions per argument, every control period).
 * Each kernel module calls import_array() in its init. Errors: ValueError naming the argument and
 * what was expected. */
#ifndef TWIR_MJ_ARRAYS_H_
#define TWIR_MJ_ARRAYS_H_

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_2_0_API_VERSION
#include <numpy/arrayobject.h>

/* A float64 (kind 'd') or intp (kind 'n') array of `ndim` dimensions (0: 1 or 2), C-contiguous if
 * `contiguous`, writable if `writable`; NULL with ValueError otherwise (borrowed, not a new reference). */
static inline PyArrayObject *array_arg(PyObject *obj, const char *name, char kind, int ndim, int contiguous, int writable) {
    if (!PyArray_Check(obj)) {
        PyErr_Format(PyExc_ValueError, "%s: expected a numpy array, got %s", name, Py_TYPE(obj)->tp_name);
        return NULL;
    }
    PyArrayObject *a = (PyArrayObject *)obj;
    int type = PyArray_TYPE(a), nd = PyArray_NDIM(a);
    int type_ok = kind == 'd' ? type == NPY_DOUBLE : type == NPY_INTP;
    int nd_ok = ndim ? nd == ndim : (nd == 1 || nd == 2);
    int aligned = PyArray_ISALIGNED(a) && PyArray_ISNOTSWAPPED(a);
    if (!type_ok || !nd_ok || !aligned || (contiguous && !PyArray_IS_C_CONTIGUOUS(a))) {
        PyErr_Format(PyExc_ValueError, "%s: expected a%s %s %s", name, contiguous ? " contiguous" : "",
                     kind == 'd' ? "float64" : "intp", ndim == 2 ? "matrix" : ndim == 1 ? "vector" : "array");
        return NULL;
    }
    if (writable && !PyArray_ISWRITEABLE(a)) {
        PyErr_Format(PyExc_ValueError, "%s: the array is read-only", name);
        return NULL;
    }
    return a;
}

#define ARRAY_DOUBLES(a) ((double *)PyArray_DATA(a))
#define ARRAY_INTPS(a) ((npy_intp *)PyArray_DATA(a))

#endif /* TWIR_MJ_ARRAYS_H_ */
