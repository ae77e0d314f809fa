/* Test model with Integer and Boolean inputs and outputs: y' = on_in ? n_in * u : 0. */
#include "model.h"

int model_initialize(ModelInstance *m, double t0, double *x) {
    (void)m;
    (void)t0;
    x[0] = 0.0;
    return 1;
}

void model_derivatives(ModelInstance *m, double t, const double *x, double *dx) {
    (void)t;
    (void)x;
    dx[0] = B(m)->on_in ? (double)I(m)->n_in * R(m)->u : 0.0;
}

void model_outputs(ModelInstance *m, double t, const double *x) {
    (void)t;
    R(m)->y = x[0];
    I(m)->n_out = I(m)->n_in + 1;
    B(m)->on_out = !B(m)->on_in;
}
