/* Club model kernel: flexible shaft (Rayleigh beam, floating frame on the grip frame) + rigid
 * clubhead + clubhead aerodynamic drag (paper §2.2). Pure C99, knows nothing of FMI.
 * Used by the `club` FMU (fmus/club/model.c) and by the monolithic model.
 * Formulation, frames and signs: docs/club.md.
 *
 * Frames
 *   global (docs/frames.md): X downrange, Y up, Z = X x Y.
 *   grip frame G: origin at the clamp point (bottom of the grip, distal end of the hand);
 *     axis 1 = shaft axis from grip to clubhead, axis 2 = direction of the face normal before loft
 *     (the "lead" direction), axis 3 = axis1 x axis2 (toe-up direction at address).
 *   clubhead frame C (docs/frames.md): x_c out of the face before loft, y_c up at address, z_c toward
 *     the toe. Fixed to the shaft tip section by the lie angle.
 *
 * Elastic coordinates f[0..nq-1] = [q_v (n_bend, m) ; q_w (n_bend, m) ; q_t (n_twist, rad)]:
 *   v(xi) = sum phi_i(xi) q_v[i]  deflection along grip axis 2 (lead),
 *   w(xi) = sum phi_i(xi) q_w[i]  deflection along grip axis 3 (toe-up),
 *   theta(xi) = sum psi_k(xi) q_t[k] twist about the shaft axis (psi_k' ~ P_k / GJ: docs/club.md),
 *   xi = s - clamp_length the distance from the clamp, s from the butt.
 */
#ifndef CLUB_DYNAMICS_H
#define CLUB_DYNAMICS_H

#include <string.h>

#define CLUB_MAX_Q 24          /* max elastic coordinates 2 n_bend + n_twist */
#define CLUB_MAX_BEND 11       /* max shape functions per bending direction */
#define CLUB_MAX_TWIST 22      /* max torsion shape functions */
#define CLUB_MAX_GAUSS 32      /* max quadrature points along the shaft */
#define CLUB_N_PTS 9           /* shaft output points, clamp to tip */
#define CLUB_NPOLY 7           /* 6th-order polynomial coefficients, highest power first */
#define CLUB_NDRAG 7           /* Cd table length (paper Table 6) */

typedef struct ClubParams {
    double shaft_length;               /* m, butt to tip */
    double clamp_length;               /* m, from the butt to the clamp (bottom of the grip) */
    double shaft_EI[CLUB_NPOLY];       /* N m^2, polynomial in u = s / shaft_length */
    double shaft_GJ[CLUB_NPOLY];       /* N m^2 */
    double shaft_mu[CLUB_NPOLY];       /* kg/m, mass per length */
    double shaft_rhoI[CLUB_NPOLY];     /* kg m, diametral rotary inertia per length (polar = 2x) */
    double head_mass;                  /* kg */
    double head_I[9];                  /* kg m^2, about the head CoM, in C, row-major */
    double head_com[3];                /* m, shaft tip point -> head CoM, in C */
    double face_depth;                 /* m, head CoM -> face centre along the face normal */
    double loft;                       /* rad */
    double lie;                        /* rad */
    double damping_beta;               /* s, stiffness-proportional damping */
    double gravity;                    /* m/s^2, along -Y */
    double air_density;                /* kg/m^3 */
    double drag_area;                  /* m^2 */
    double drag_yaw[CLUB_NDRAG];       /* rad, increasing, table of Cd at high speed */
    double drag_cd[CLUB_NDRAG];        /* 1 */
    double drag_v_low;                 /* m/s, Cd = drag_low_factor * table at and below */
    double drag_v_high;                /* m/s, Cd = table at and above */
    double drag_low_factor;            /* 1 */
    int n_bend;                        /* shape functions per bending direction */
    int n_twist;                       /* torsion shape functions */
    int n_gauss;                       /* quadrature points along the shaft (0 = automatic) */
    int stiffening;                    /* 1: axial foreshortening in the kinematics, 0: dropped */
} ClubParams;

/* Fill ClubParams *P from any struct pointers having fields of the same names:
 * VR the Reals (ModelReals), VI the Integers (ModelInts). Arrays are copied by the size of the
 * ClubParams field (head_I as 9 contiguous doubles, whether declared [9] or [3][3]). */
#define CLUB_PARAMS_FROM(P, VR, VI) do {                                              \
        (P)->shaft_length = (VR)->shaft_length;                                       \
        (P)->clamp_length = (VR)->clamp_length;                                       \
        memcpy((P)->shaft_EI, (VR)->shaft_EI, sizeof((P)->shaft_EI));                 \
        memcpy((P)->shaft_GJ, (VR)->shaft_GJ, sizeof((P)->shaft_GJ));                 \
        memcpy((P)->shaft_mu, (VR)->shaft_mu, sizeof((P)->shaft_mu));                 \
        memcpy((P)->shaft_rhoI, (VR)->shaft_rhoI, sizeof((P)->shaft_rhoI));           \
        (P)->head_mass = (VR)->head_mass;                                             \
        memcpy((P)->head_I, (VR)->head_I, sizeof((P)->head_I));                       \
        memcpy((P)->head_com, (VR)->head_com, sizeof((P)->head_com));                 \
        (P)->face_depth = (VR)->face_depth;                                           \
        (P)->loft = (VR)->loft;                                                       \
        (P)->lie = (VR)->lie;                                                         \
        (P)->damping_beta = (VR)->damping_beta;                                       \
        (P)->gravity = (VR)->gravity;                                                 \
        (P)->air_density = (VR)->air_density;                                         \
        (P)->drag_area = (VR)->drag_area;                                             \
        memcpy((P)->drag_yaw, (VR)->drag_yaw, sizeof((P)->drag_yaw));                 \
        memcpy((P)->drag_cd, (VR)->drag_cd, sizeof((P)->drag_cd));                    \
        (P)->drag_v_low = (VR)->drag_v_low;                                           \
        (P)->drag_v_high = (VR)->drag_v_high;                                         \
        (P)->drag_low_factor = (VR)->drag_low_factor;                                 \
        (P)->n_bend = (VI)->n_bend;                                                   \
        (P)->n_twist = (VI)->n_twist;                                                 \
        (P)->n_gauss = (VI)->n_gauss;                                                 \
        (P)->stiffening = (VI)->stiffening;                                           \
    } while (0)

/* Precomputed quadrature and shape-function tables (a pure function of ClubParams). */
typedef struct ClubWork {
    int nb, nt, nq, ng;
    int stiffening;
    double len_free;                                   /* m, clamp to tip */
    /* quadrature elements along the free shaft */
    double xi[CLUB_MAX_GAUSS];                         /* m from the clamp */
    double m[CLUB_MAX_GAUSS];                          /* kg, mu * weight */
    double j[CLUB_MAX_GAUSS];                          /* kg m^2, rhoI * weight */
    double phi[CLUB_MAX_GAUSS][CLUB_MAX_BEND];         /* bending shape functions */
    double dphi[CLUB_MAX_GAUSS][CLUB_MAX_BEND];        /* d/dxi, 1/m */
    double psi[CLUB_MAX_GAUSS][CLUB_MAX_TWIST];        /* torsion shape functions */
    double S[CLUB_MAX_GAUSS][CLUB_MAX_BEND][CLUB_MAX_BEND]; /* int_0^xi phi_i' phi_j', 1/m */
    /* output points xi_k = k len_free / 8 (k = 8 is the tip) */
    double pxi[CLUB_N_PTS];
    double pphi[CLUB_N_PTS][CLUB_MAX_BEND];
    double pdphi[CLUB_N_PTS][CLUB_MAX_BEND];
    double ppsi[CLUB_N_PTS][CLUB_MAX_TWIST];
    double pS[CLUB_N_PTS][CLUB_MAX_BEND][CLUB_MAX_BEND];
    /* stiffness (block diagonal: bending v, bending w, torsion) */
    double Kb[CLUB_MAX_BEND][CLUB_MAX_BEND];          /* N/m */
    double Kt[CLUB_MAX_TWIST][CLUB_MAX_TWIST];        /* N m/rad */
    /* the part of the shaft's M_ff that does not depend on f: blocks qv-qv and qw-qw
     * sum m phi phi^T + j phi' phi'^T, qt-qt sum 2 j psi psi^T (kg, kg m, kg m^2 per unit q) */
    double Mff0[CLUB_MAX_Q][CLUB_MAX_Q];
    /* clubhead in the tip-section frame */
    double head_mass;
    double R_tc[3][3];                                 /* tip section <- C */
    double head_c[3];                                  /* tip point -> CoM, tip frame */
    double head_I[3][3];                               /* inertia about CoM, tip frame */
    double face_off[3];                                /* CoM -> face centre, C */
    double face_n[3];                                  /* face normal, C */
    double shaft_mass;                                 /* kg, free part */
    char error[256];
} ClubWork;

/* Validate the parameters and fill the tables. Returns nq = 2 n_bend + n_twist, or -1 with a
 * message in w->error. */
int club_setup(const ClubParams *p, ClubWork *w);

/* The table half of club_setup without the validation (a few microseconds), for callers that cannot
 * keep a ClubWork between calls (an FMU's state is one plain struct): call it only with parameters
 * that club_setup has accepted. */
void club_tables(const ClubParams *p, ClubWork *w);

typedef struct ClubDyn {
    int nq;
    double M_rr[6][6];               /* W = M_rr a + M_rf fdd + h_r        */
    double M_rf[6][CLUB_MAX_Q];      /* M_fr a + M_ff fdd + h_f = 0 ; M_fr = M_rf^T */
    double M_ff[CLUB_MAX_Q][CLUB_MAX_Q];
    double h_r[6], h_f[CLUB_MAX_Q];
    int factored;                    /* club_factor: 1 L holds M_ff's Cholesky factor, -1 M_ff not SPD */
    double L[CLUB_MAX_Q][CLUB_MAX_Q];
} ClubDyn;

/* a = [grip linear acceleration; grip angular acceleration], global.
 * W = [force; moment about the grip origin] that the hand applies to the club, global.
 * h_f includes elastic + damping + gravity + clubhead drag + velocity terms; h_r likewise.
 * grip_R is row-major, global <- grip. wind may be NULL (still air). */
void club_dynamics(const ClubParams *p, const ClubWork *w, const double grip_r[3],
                   const double grip_R[9], const double grip_v[3], const double grip_w[3],
                   const double *f, const double *fd, const double wind[3], ClubDyn *out);

/* Effective interface inertia and wrench: M_eff = M_rr - M_rf M_ff^-1 M_fr,
 * W0 = h_r - M_rf M_ff^-1 h_f, so that W = M_eff a + W0. */
/* M_ff's Cholesky factor into d->L (d->factored), once per club_dynamics result: club_condense and
 * club_elastic_accel use it, so both solve with the same factor (and the FMU computes it once for a
 * derivative and the outputs at the same state). */
void club_factor(ClubDyn *d);

void club_condense(const ClubDyn *d, double M_eff[6][6], double W0[6]);

/* fdd = -M_ff^-1 (M_fr a + h_f) */
void club_elastic_accel(const ClubDyn *d, const double a[6], double *fdd);

/* Quasi-static (relative) equilibrium of the shaft for a given grip state and grip acceleration a
 * (global): solves M_fr(f) a + h_f(f, fd = 0) = 0 for f by Newton's method (finite-difference
 * Jacobian), starting from the f passed in. Returns the number of iterations, or -1 if it did not
 * converge (f is then left at the last iterate). */
int club_static(const ClubParams *p, const ClubWork *w, const double grip_r[3], const double grip_R[9],
                const double grip_v[3], const double grip_w[3], const double a[6], const double wind[3],
                double *f);

typedef struct ClubOut {
    double head_r[3], head_v[3];     /* head CoM, global */
    double head_R[9];                /* global <- C, row-major */
    double head_w[3];                /* head angular velocity, global */
    double face_r[3], face_n[3];     /* face centre (projected CoM) and its normal, global */
    double drag_F[3];                /* drag on the head, global, N */
    double drag_cd, drag_yaw, drag_speed;  /* Cd used, yaw angle (rad), |v_p| (m/s) */
    double defl_lead;                /* m, tip deflection along grip axis 2 (toward the face) */
    double defl_toe;                 /* m, tip deflection along grip axis 3 (toe-up positive) */
    double twist;                    /* rad, tip twist about the shaft axis */
    double tip_r[3];                 /* shaft tip point, global */
    double shaft_pts[CLUB_N_PTS][3]; /* deformed centreline, clamp to tip, global */
    double energy_kinetic;           /* J */
    double energy_potential;         /* J, gravity, zero at Y = 0 */
    double energy_strain;            /* J */
} ClubOut;

void club_kinematics(const ClubParams *p, const ClubWork *w, const double grip_r[3],
                     const double grip_R[9], const double grip_v[3], const double grip_w[3],
                     const double *f, const double *fd, const double wind[3], ClubOut *o);

/* Drag coefficient of the head at yaw angle yaw (rad, angle between v_p and -Z of the aero frame,
 * 0..pi; mirrored about pi/2) and in-plane speed vp (m/s). */
double club_drag_cd(const ClubParams *p, double yaw, double vp);

/* Rotation tip section <- C for a lie angle (rad): columns are C's axes in the tip frame. */
void club_tip_from_head(double lie, double R_tc[3][3]);


/* Copy a ClubOut into any struct V with the club FMU's output fields (the club FMU's and the
 * monolithic model's ModelReals): one place for the output mapping. f: elastic coordinates, nq. */
#define CLUB_OUTPUTS_TO(V, O, F, NQ)                                                    \
    do {                                                                                \
        for (int ci_ = 0; ci_ < 3; ci_++) {                                             \
            (V)->head_r[ci_] = (O).head_r[ci_];                                         \
            (V)->head_v[ci_] = (O).head_v[ci_];                                         \
            (V)->head_w[ci_] = (O).head_w[ci_];                                         \
            (V)->face_r[ci_] = (O).face_r[ci_];                                         \
            (V)->face_n[ci_] = (O).face_n[ci_];                                         \
            (V)->drag_F[ci_] = (O).drag_F[ci_];                                         \
            (V)->tip_r[ci_] = (O).tip_r[ci_];                                           \
            for (int cj_ = 0; cj_ < 3; cj_++) (V)->head_R[ci_][cj_] = (O).head_R[3 * ci_ + cj_]; \
        }                                                                               \
        for (int ck_ = 0; ck_ < CLUB_N_PTS; ck_++)                                      \
            for (int ci_ = 0; ci_ < 3; ci_++) (V)->shaft_pts[ck_][ci_] = (O).shaft_pts[ck_][ci_]; \
        (V)->drag_coef = (O).drag_cd;                                                   \
        (V)->drag_yaw_angle = (O).drag_yaw;                                             \
        (V)->defl_lead = (O).defl_lead;                                                 \
        (V)->defl_toe = (O).defl_toe;                                                   \
        (V)->twist = (O).twist;                                                         \
        for (int ci_ = 0; ci_ < CLUB_MAX_Q; ci_++) (V)->q_el[ci_] = ci_ < (NQ) ? (F)[ci_] : 0.0; \
    } while (0)

#endif
