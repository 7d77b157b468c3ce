/* The master's stepping loop in C: the same calls, in the same order, on the same arrays as the
 * Python loop of master.py (Execution._gauss_seidel, Execution._jacobi), without the interpreter
 * between them.
 *
 * Per element: its connected inputs gathered from the flat output array `values` into its input
 * buffer, fmi2SetReal, fmi2DoStep(t_k, h), fmi2GetReal straight into its slice of `values`; after
 * every macro step `values` is copied into row k + 1 of `data` (rows `stride` doubles apart: the
 * result table's time column lies between them).  Gauss-Seidel does the three per
 * element in order; Jacobi sets every element's inputs, then steps all, then reads all.
 * t_k = t0 + k h, computed as Python computes it (no fused multiply-add: -ffp-contract=off).
 *
 * A status above fmi2Warning stops the loop: the function returns it and says where (the step, the
 * element, the call: 0 fmi2SetReal, 1 fmi2DoStep, 2 fmi2GetReal).  Warnings pass, as in Python.
 * Loaded with ctypes.PyDLL: the interpreter lock stays held, so the FMUs' own Python (pythonfmu)
 * finds it taken by this thread.
 */

#include <stddef.h>
#include <string.h>

typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*do_step_fn)(void *, double, double, int);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);

typedef struct {
    set_real_fn set_real;
    do_step_fn do_step;
    get_real_fn get_real;
    void *component;
    const unsigned int *in_vr;
    size_t n_in;
    double *in_buf;
    const long *gather; /* in_buf[i] = values[gather[i]] */
    const unsigned int *out_vr;
    size_t n_out;
    double *out; /* the element's slice of values */
} wmr_element;

#define FMI2_WARNING 1

typedef struct {
    long k;
    long element;
    int call;
} wmr_failure;

static int set_inputs(const wmr_element *e, const double *values) {
    if (e->n_in == 0) return 0;
    for (size_t i = 0; i < e->n_in; ++i) e->in_buf[i] = values[e->gather[i]];
    return e->set_real(e->component, e->in_vr, e->n_in, e->in_buf);
}

#define CHECK(status, element_index, call_code)                                  \
    do {                                                                         \
        int s_ = (status);                                                       \
        if (s_ > FMI2_WARNING) {                                                 \
            failure->k = k;                                                      \
            failure->element = (element_index);                                  \
            failure->call = (call_code);                                         \
            return s_;                                                           \
        }                                                                        \
    } while (0)

__attribute__((visibility("default"))) int wmr_loop(const wmr_element *elements, long n_elements, int jacobi,
                                                    double t0, double h, long k0, long k1, const double *values,
                                                    long n_values, double *data, long stride,
                                                    wmr_failure *failure) {
    size_t row = sizeof(double) * (size_t)n_values;
    for (long k = k0; k < k1; ++k) {
        double t = t0 + (double)k * h;
        if (jacobi) {
            for (long j = 0; j < n_elements; ++j) CHECK(set_inputs(&elements[j], values), j, 0);
            for (long j = 0; j < n_elements; ++j)
                CHECK(elements[j].do_step(elements[j].component, t, h, 1), j, 1);
            for (long j = 0; j < n_elements; ++j) {
                const wmr_element *e = &elements[j];
                CHECK(e->get_real(e->component, e->out_vr, e->n_out, e->out), j, 2);
            }
        } else {
            for (long j = 0; j < n_elements; ++j) {
                const wmr_element *e = &elements[j];
                CHECK(set_inputs(e, values), j, 0);
                CHECK(e->do_step(e->component, t, h, 1), j, 1);
                CHECK(e->get_real(e->component, e->out_vr, e->n_out, e->out), j, 2);
            }
        }
        memmove(data + (size_t)(k + 1) * (size_t)stride, values, row);
    }
    return 0;
}
