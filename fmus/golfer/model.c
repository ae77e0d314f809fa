/* Golfer FMU (paper §2.1). The equations are in the shared kernel fmus/common/golfer_dynamics.c
 * (also used by the monolithic golf_mono); docs/golfer.md has the kinematic chain and the torques.
 *
 * States x = [q (4), qd (4)], q = [torso, shoulder, forearm, wrist] (rad, positive toward the
 * backswing). The club is coupled at the grip by the inputs club_M (its effective spatial inertia)
 * and club_W0: the hand applies W = club_M a_grip + club_W0, so the golfer solves
 *     (M_g + JG^T club_M JG) qdd = tau - h_g - JG^T (club_M JG' qd + club_W0). */
#include <math.h>
#include <string.h>
#include "model.h"
#include "golfer_dynamics.h"

static void params(ModelInstance *m, GolferParams *p)
{
    GOLFER_PARAMS_FROM(p, R(m), I(m), B(m));
}

int model_initialize(ModelInstance *m, double t0, double *x)
{
    GolferParams p;
    char err[256];
    int j;
    (void)t0;
    params(m, &p);
    if (golfer_check(&p, err, sizeof(err)) != 0) {
        model_log_error(m, "golfer: %s", err);
        return -1;
    }
    for (j = 0; j < GOLFER_NQ; j++) {
        x[j] = p.joint[j].q0;
        x[GOLFER_NQ + j] = p.joint[j].lock ? 0.0 : p.joint[j].qd0;
    }
    return 2 * GOLFER_NQ;
}

/* kinematics, torques and qdd at (t, x) with the current inputs (and the passive energy), computed
 * once per distinct (t, x, club inputs) while the parameters stay: model_outputs after a step finds
 * those of the integrator's last stage (golfer_cache.h) */
static const GolferCache *evaluate(ModelInstance *m, double t, const double *x)
{
    const ModelReals *r = R(m);
    GolferCache *c = &m->cache;
    int j;
    if (!m->cache_valid) {          /* a parameter was set, reset, initialization, set-state */
        c->valid = 0;
        params(m, &c->p);           /* the parameters stay until then */
        m->cache_valid = 1;
    }
    if (c->valid && memcmp(&c->t, &t, sizeof t) == 0 && memcmp(c->x, x, sizeof c->x) == 0 &&
        memcmp(c->club_M, &r->club_M[0][0], sizeof c->club_M) == 0 &&
        memcmp(c->club_W0, r->club_W0, sizeof c->club_W0) == 0)
        return c;
    golfer_kinematics(&c->p, x, x + GOLFER_NQ, &c->k);
    c->energy_passive = golfer_torques(&c->p, &c->k, t, x, x + GOLFER_NQ, c->ta, c->tp);
    for (j = 0; j < GOLFER_NQ; j++) c->tau[j] = c->ta[j] + c->tp[j];
    if (golfer_solve(&c->p, &c->k, c->tau, &r->club_M[0][0], r->club_W0, c->qdd) != 0)
        for (j = 0; j < GOLFER_NQ; j++) c->qdd[j] = NAN;
    c->t = t;
    memcpy(c->x, x, sizeof c->x);
    memcpy(c->club_M, &r->club_M[0][0], sizeof c->club_M);
    memcpy(c->club_W0, r->club_W0, sizeof c->club_W0);
    c->valid = 1;
    return c;
}

void model_derivatives(ModelInstance *m, double t, const double *x, double *dx)
{
    const GolferCache *c = evaluate(m, t, x);
    int j;
    for (j = 0; j < GOLFER_NQ; j++) {
        dx[j] = x[GOLFER_NQ + j];
        dx[GOLFER_NQ + j] = c->qdd[j];
    }
}

void model_outputs(ModelInstance *m, double t, const double *x)
{
    ModelReals *r = R(m);
    const GolferCache *c = evaluate(m, t, x);
    const GolferKin *k = &c->k;
    double a[6];
    int i, j;
    r->energy_passive = c->energy_passive;
    golfer_grip_accel(k, c->qdd, a);
    for (j = 0; j < GOLFER_NQ; j++) {
        r->q[j] = x[j];
        r->qd[j] = x[GOLFER_NQ + j];
        r->qdd[j] = c->qdd[j];
        r->tau_active[j] = c->ta[j];
        r->tau_passive[j] = c->tp[j];
        r->tau[j] = c->tau[j];
    }
    for (i = 0; i < 3; i++) {
        r->grip_r[i] = k->p_grip[i];
        r->grip_v[i] = k->v_grip[i];
        r->grip_w[i] = k->w_grip[i];
        r->grip_a[i] = a[i];
        r->grip_alpha[i] = a[3 + i];
        r->p_hub[i] = k->p_hub[i];
        r->p_shoulder[i] = k->p_shoulder[i];
        r->p_wrist[i] = k->p_wrist[i];
        for (j = 0; j < 3; j++) r->grip_R[i][j] = k->R_grip[3 * i + j];
    }
    r->energy_kinetic = k->energy_kinetic;
    r->energy_potential = k->energy_potential;
}
