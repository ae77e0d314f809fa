/* Per-instance cache of the golfer FMU (not part of the FMU state; the runtime marks it invalid when
 * any parameter is set, at reset, at the end of initialization and at set-state): a memo of the last
 * evaluation of the dynamics (kinematics, torques, qdd), keyed by the time, the states and the club
 * inputs it was computed from. The outputs after a communication step are at the time, state and
 * inputs of the integrator's last stage (FSAL: f at the new point), so they reuse that evaluation
 * instead of repeating it; any other (t, x, inputs) is evaluated afresh, so the results are the
 * same doubles either way. The parameters (p) are gathered once per validation, not per evaluation. */
#ifndef GOLFER_CACHE_H
#define GOLFER_CACHE_H
#include "golfer_dynamics.h"
typedef struct {
    int valid;
    double t, x[2 * GOLFER_NQ], club_M[36], club_W0[6];   /* the key */
    GolferParams p;
    GolferKin k;
    double ta[GOLFER_NQ], tp[GOLFER_NQ], tau[GOLFER_NQ], qdd[GOLFER_NQ];
    double energy_passive;
} GolferCache;
#endif
