/* Club FMU (paper §2.2): flexible shaft + rigid clubhead + clubhead drag, on a grip whose motion
 * is prescribed by the inputs. The equations are in the shared kernel fmus/common/club_dynamics.c
 * (also used by the monolithic model); docs/club.md has the formulation.
 *
 * States x = [grip r (3), grip quaternion (4: w, x, y, z; global <- grip), grip v (3), grip w (3),
 *             f (nq), fd (nq)].
 * At the start of every doStep (model_step_begin) the grip pose and twist states are overwritten
 * from the inputs grip_r, grip_R, grip_v, grip_w; within the step the grip is integrated with the
 * input accelerations grip_a, grip_alpha held constant, so that it follows the golfer's grip to
 * second order and is re-anchored each step. The elastic coordinates obey
 *     fdd = -M_ff^-1 (M_fr [grip_a; grip_alpha] + h_f).
 * Outputs are computed from the states (the grip pose at the start of a step equals the inputs;
 * at its end it is the second-order extrapolation). */
#include <math.h>
#include <string.h>

#include "model.h"
#include "club_dynamics.h"
#include "grip_frame.h"     /* grip states: quaternion helpers, re-anchoring, their derivatives */

enum { X_F = X_GRIP_END };   /* elastic coordinates after the grip states */

static void params(ModelInstance *m, ClubParams *p)
{
    CLUB_PARAMS_FROM(p, R(m), I(m));
}

/* parameters and kernel tables, rebuilt only when a parameter changed (runtime cache) */
static ClubCache *tables(ModelInstance *m)
{
    if (!m->cache_valid) {
        params(m, &m->cache.p);
        club_tables(&m->cache.p, &m->cache.w);
        m->cache.dyn_valid = 0;
        m->cache_valid = 1;
    }
    return &m->cache;
}

/* the kernel's equations of motion at the states x (grip rotation Rg from the quaternion), computed
 * once per distinct (x, wind): model_outputs after a step finds those of the last stage */
static const ClubDyn *dynamics(ModelInstance *m, const double *x, double Rg[9])
{
    ClubCache *c = tables(m);
    const double *wind = R(m)->wind;
    int nq = c->w.nq, nx = X_F + 2 * nq;
    quat_to_R(x + X_Q, Rg);
    if (c->dyn_valid && memcmp(c->dyn_x, x, sizeof(double) * (size_t)nx) == 0 &&
        memcmp(c->dyn_wind, wind, sizeof c->dyn_wind) == 0)
        return &c->dyn;
    club_dynamics(&c->p, &c->w, x + X_R, Rg, x + X_V, x + X_W, x + X_F, x + X_F + nq, wind, &c->dyn);
    club_factor(&c->dyn);
    memcpy(c->dyn_x, x, sizeof(double) * (size_t)nx);
    memcpy(c->dyn_wind, wind, sizeof c->dyn_wind);
    c->dyn_valid = 1;
    return &c->dyn;
}

int model_initialize(ModelInstance *m, double t0, double *x)
{
    (void)t0;
    ClubParams p;
    ClubWork w;
    params(m, &p);
    int nq = club_setup(&p, &w);
    if (nq < 0) {
        model_log_error(m, "club: invalid parameters: %s", w.error);
        return -1;
    }
    if (grip_check_rotation(m, "club") != 0) return -1;
    anchor(m, x, 0);
    for (int i = 0; i < 2 * nq; i++) x[X_F + i] = 0.0;
    if (I(m)->init_static) {
        const ModelReals *r = R(m);
        double a[6], Rq[9];
        /* 1: under the grip acceleration inputs; 2: the grip held (zero acceleration) */
        for (int i = 0; i < 3; i++) {
            a[i] = I(m)->init_static == 1 ? r->grip_a[i] : 0.0;
            a[3 + i] = I(m)->init_static == 1 ? r->grip_alpha[i] : 0.0;
        }
        quat_to_R(x + X_Q, Rq);
        int it = club_static(&p, &w, x + X_R, Rq, x + X_V, x + X_W, a, r->wind, x + X_F);
        if (it < 0) {
            model_log_error(m, "club: init_static: no quasi-static equilibrium found for the initial grip state");
            return -1;
        }
        model_log_info(m, "club: init_static: equilibrium in %d Newton iterations", it);
    }
    return X_F + 2 * nq;
}

void model_step_begin(ModelInstance *m, double t, double *x)
{
    (void)t;
    anchor(m, x, 1);
}

void model_derivatives(ModelInstance *m, double t, const double *x, double *dx)
{
    (void)t;
    const ModelReals *r = R(m);
    double Rg[9];
    const ClubDyn *d = dynamics(m, x, Rg);
    int nq = d->nq;
    const double *fd = x + X_F + nq;
    double a[6];
    for (int i = 0; i < 3; i++) { a[i] = r->grip_a[i]; a[3 + i] = r->grip_alpha[i]; }
    grip_derivatives(m, x, dx);
    for (int i = 0; i < nq; i++) dx[X_F + i] = fd[i];
    club_elastic_accel(d, a, dx + X_F + nq);
}

void model_outputs(ModelInstance *m, double t, const double *x)
{
    (void)t;
    ModelReals *r = R(m);
    double Rg[9];
    const ClubDyn *d = dynamics(m, x, Rg);
    const ClubCache *c = &m->cache;
    ClubOut o;
    int nq = d->nq;
    const double *f = x + X_F, *fd = x + X_F + nq;
    double Me[6][6], W0[6], a[6];
    club_condense(d, Me, W0);
    for (int i = 0; i < 3; i++) { a[i] = r->grip_a[i]; a[3 + i] = r->grip_alpha[i]; }
    for (int i = 0; i < 6; i++) {
        double s = W0[i];
        for (int j = 0; j < 6; j++) {
            r->grip_M[i][j] = Me[i][j];
            s += Me[i][j] * a[j];
        }
        r->grip_W0[i] = W0[i];
        r->grip_wrench[i] = s;
    }
    club_kinematics(&c->p, &c->w, x + X_R, Rg, x + X_V, x + X_W, f, fd, r->wind, &o);
    CLUB_OUTPUTS_TO(r, o, f, nq);
    r->energy_kinetic = o.energy_kinetic;
    r->energy_potential = o.energy_potential;
    r->energy_strain = o.energy_strain;
    for (int i = 0; i < CLUB_MAX_Q; i++) r->q_el[i] = i < nq ? f[i] : 0.0;
}
