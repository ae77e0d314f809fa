/* Club model kernel: flexible shaft + rigid clubhead + clubhead drag. See club_dynamics.h and
 * docs/club.md for the formulation. Pure C99, no allocation, no I/O, no FMI.
 *
 * Equations by Kane's method (= principle of virtual work with the exact partial velocities):
 * every mass element e (Gauss points along the shaft with mass and rotary inertia, and the rigid
 * clubhead) has, in grip-frame components,
 *     v_e = v_g + w_g x p_e + P_e fd,                 p_e = p_e(f)
 *     a_e = a_g + al_g x p_e + w_g x (w_g x p_e) + 2 w_g x (P_e fd) + P_e fdd + b_e(f, fd)
 *     om_e = w_g + Om_e fd,  al_e = al_g + w_g x (Om_e fd) + Om_e fdd + beta_e(f, fd)
 * with generalized speeds u = [v_g; w_g; fd]. Then M = sum Jv^T m Jv + Jw^T I_e Jw and
 * h = sum Jv^T (m (bias_v - g) - F_ext) + Jw^T (I_e bias_w + om_e x I_e om_e) + [0; K (f + beta fd)].
 * Since every p_e and rotation R_e is an exact function of f and every Jacobian and bias its exact
 * derivative, the discrete system is exactly Lagrangian with
 *     T = sum 1/2 m v_e^2 + 1/2 om_e^T I_e om_e,  V = sum m g Y_e + 1/2 f^T K f.
 */
#include "club_dynamics.h"

#include <math.h>
#include <stdio.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define NQ CLUB_MAX_Q
#define NU (6 + CLUB_MAX_Q)
#define NB CLUB_MAX_BEND
#define NT CLUB_MAX_TWIST

/* ------------------------------------------------------------------------------------------- */
/* small helpers                                                                                */

static double poly7(const double c[CLUB_NPOLY], double u)
{
    double y = c[0];
    for (int i = 1; i < CLUB_NPOLY; i++) y = y * u + c[i];
    return y;
}

static void cross(const double a[3], const double b[3], double c[3])
{
    double c0 = a[1] * b[2] - a[2] * b[1];
    double c1 = a[2] * b[0] - a[0] * b[2];
    double c2 = a[0] * b[1] - a[1] * b[0];
    c[0] = c0; c[1] = c1; c[2] = c2;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void matvec3(const double A[3][3], const double x[3], double y[3])
{
    for (int i = 0; i < 3; i++) y[i] = A[i][0] * x[0] + A[i][1] * x[1] + A[i][2] * x[2];
}

/* y = A^T x */
static void matTvec3(const double A[3][3], const double x[3], double y[3])
{
    for (int i = 0; i < 3; i++) y[i] = A[0][i] * x[0] + A[1][i] * x[1] + A[2][i] * x[2];
}

/* B = A D A^T for symmetric D */
static void rot_sym(const double A[3][3], const double D[3][3], double B[3][3])
{
    double T[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[i][j] = A[i][0] * D[0][j] + A[i][1] * D[1][j] + A[i][2] * D[2][j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            B[i][j] = T[i][0] * A[j][0] + T[i][1] * A[j][1] + T[i][2] * A[j][2];
}

static void grip_matrix(const double grip_R[9], double R[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R[i][j] = grip_R[3 * i + j];
}

/* Legendre P_n(z) and P_{n-1}(z) */
static void legendre_pair(int n, double z, double *pn, double *pn1)
{
    double p0 = 1.0, p1 = z;
    for (int k = 1; k < n; k++) {
        double p2 = ((2.0 * k + 1.0) * z * p1 - k * p0) / (k + 1.0);
        p0 = p1; p1 = p2;
    }
    *pn = p1; *pn1 = p0;
}

/* Gauss-Legendre nodes and weights on [-1, 1] (Newton from the Tricomi guess) */
static void gauss_legendre(int n, double *x, double *wt)
{
    /* roots in descending order; the rule is symmetric: compute the positive half */
    for (int i = 0; i < (n + 1) / 2; i++) {
        double z = cos(M_PI * (i + 0.75) / (n + 0.5)), pn, pn1, dp;
        for (int it = 0; it < 50; it++) {
            legendre_pair(n, z, &pn, &pn1);
            dp = n * (z * pn - pn1) / (z * z - 1.0);
            double dz = pn / dp;
            z -= dz;
            if (fabs(dz) < 1e-10) break;   /* quadratic convergence: this step left ~1e-20 */
        }
        legendre_pair(n, z, &pn, &pn1);
        dp = n * (z * pn - pn1) / (z * z - 1.0);
        x[i] = z;
        wt[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        x[n - 1 - i] = -z;
        wt[n - 1 - i] = wt[i];
    }
    if (n % 2 == 1) x[n / 2] = 0.0;
}

/* Legendre values P_0..P_{nmax+1}, and their first (I1) and second (I2) integrals from -1, at t.
 * I1_k = int_{-1}^t P_k, I2_k = int_{-1}^t I1_k. */
static void legendre_tables(int nmax, double t, double *P, double *I1, double *I2)
{
    P[0] = 1.0;
    P[1] = t;
    for (int n = 1; n <= nmax; n++) P[n + 1] = ((2.0 * n + 1.0) * t * P[n] - n * P[n - 1]) / (n + 1.0);
    I1[0] = t + 1.0;
    for (int k = 1; k <= nmax; k++) I1[k] = (P[k + 1] - P[k - 1]) / (2.0 * k + 1.0);
    I2[0] = 0.5 * (t + 1.0) * (t + 1.0);
    for (int k = 1; k < nmax; k++) I2[k] = (I1[k + 1] - I1[k - 1]) / (2.0 * k + 1.0);
}

/* Shape functions at xi (0..len). Bending: phi_i'' = P_i(2 zeta - 1) / len^2, phi(0) = phi'(0) = 0.
 * (Unweighted torsion: psi_k' = P_k(2 zeta - 1) / len, psi(0) = 0; the model uses twist_psi.)
 * zeta = xi / len. */
static void shapes(int nb, int nt, double len, double xi, double *phi, double *dphi,
                   double *ddphi, double *psi, double *dpsi)
{
    double P[NT + 3], I1[NT + 2], I2[NT + 2];
    int nmax = nb > nt ? nb : nt;
    double t = 2.0 * xi / len - 1.0;
    legendre_tables(nmax, t, P, I1, I2);
    for (int i = 0; i < nb; i++) {
        if (phi) phi[i] = 0.25 * I2[i];
        if (dphi) dphi[i] = 0.5 * I1[i] / len;
        if (ddphi) ddphi[i] = P[i] / (len * len);
    }
    for (int k = 0; k < nt; k++) {
        if (psi) psi[k] = 0.5 * I1[k];
        if (dpsi) dpsi[k] = P[k] / len;
    }
}

/* S_ij(xi) = int_0^xi phi_i' phi_j' dx, exact (Gauss rule gx, gw with nb + 1 points) */
static void shape_S(int nb, double len, double xi, const double *gx, const double *gw, double S[NB][NB])
{
    int n = nb + 1;
    for (int i = 0; i < nb; i++)
        for (int j = 0; j < nb; j++) S[i][j] = 0.0;
    if (xi <= 0.0) return;
    for (int g = 0; g < n; g++) {
        double x = 0.5 * xi * (gx[g] + 1.0), wt = 0.5 * xi * gw[g];
        double d[NB];
        shapes(nb, 0, len, x, NULL, d, NULL, NULL, NULL);
        for (int i = 0; i < nb; i++)
            for (int j = 0; j < nb; j++) S[i][j] += wt * d[i] * d[j];
    }
}

/* Torsion shape functions, flexibility-weighted: psi_k'(xi) = (GJ0 / len) P_k(2 zeta - 1) / GJ(xi),
 * psi_k(0) = 0, GJ0 = GJ at the clamp. psi_0 is the exact static twist under a tip torque (and the
 * first torsion mode, dominated by the head's inertia, is close to it); for a uniform GJ these are
 * the Legendre integrals of the bending basis. psi(xi) by a Gauss rule (fx, fw; nf points) on [0, xi]. */
static void twist_psi(const ClubParams *p, int nt, double len, double GJ0, double xi, int nf,
                      const double *fx, const double *fw, double *psi)
{
    double P[NT + 3], I1[NT + 2], I2[NT + 2];
    double L = p->shaft_length;
    for (int k = 0; k < nt; k++) psi[k] = 0.0;
    if (xi <= 0.0) return;
    for (int g = 0; g < nf; g++) {
        double x = 0.5 * xi * (fx[g] + 1.0), wt = 0.5 * xi * fw[g];
        legendre_tables(nt, 2.0 * x / len - 1.0, P, I1, I2);
        double c = wt * GJ0 / (len * poly7(p->shaft_GJ, (p->clamp_length + x) / L));
        for (int k = 0; k < nt; k++) psi[k] += c * P[k];
    }
}

/* ------------------------------------------------------------------------------------------- */
/* set-up                                                                                       */

void club_tip_from_head(double lie, double R_tc[3][3])
{
    /* tip axes in C: t1 = (0, -sin lie, cos lie) (grip -> head), t2 = (1, 0, 0) (face normal
     * before loft), t3 = t1 x t2 = (0, cos lie, sin lie). R_tc = (C <- tip)^T: rows are t1, t2, t3. */
    double s = sin(lie), c = cos(lie);
    R_tc[0][0] = 0.0; R_tc[0][1] = -s;  R_tc[0][2] = c;
    R_tc[1][0] = 1.0; R_tc[1][1] = 0.0; R_tc[1][2] = 0.0;
    R_tc[2][0] = 0.0; R_tc[2][1] = c;   R_tc[2][2] = s;
}

#define FAIL(...) do { snprintf(w->error, sizeof(w->error), __VA_ARGS__); return -1; } while (0)

static int auto_gauss(const ClubParams *p)
{
    int nmax = p->n_bend > p->n_twist ? p->n_bend : p->n_twist;
    int ng = p->n_gauss;
    if (ng == 0) {
        ng = nmax + 6;
        if (ng < 10) ng = 10;
        if (ng > CLUB_MAX_GAUSS) ng = CLUB_MAX_GAUSS;
    }
    return ng;
}

static int validate(const ClubParams *p, ClubWork *w)
{
    w->error[0] = '\0';
    int nb = p->n_bend, nt = p->n_twist;
    if (!(p->shaft_length > 0.0)) FAIL("shaft_length = %g must be > 0", p->shaft_length);
    if (!(p->clamp_length >= 0.0 && p->clamp_length < p->shaft_length))
        FAIL("clamp_length = %g must be in [0, shaft_length = %g)", p->clamp_length, p->shaft_length);
    if (nb < 1 || nb > CLUB_MAX_BEND) FAIL("n_bend = %d must be in [1, %d]", nb, CLUB_MAX_BEND);
    if (nt < 0 || nt > CLUB_MAX_TWIST) FAIL("n_twist = %d must be in [0, %d]", nt, CLUB_MAX_TWIST);
    if (2 * nb + nt > CLUB_MAX_Q)
        FAIL("2 n_bend + n_twist = %d exceeds the maximum %d elastic coordinates", 2 * nb + nt, CLUB_MAX_Q);
    if (p->stiffening != 0 && p->stiffening != 1) FAIL("stiffening = %d must be 0 or 1", p->stiffening);
    int nmax = nb > nt ? nb : nt;
    int ng = auto_gauss(p);
    if (ng < nmax + 1 || ng > CLUB_MAX_GAUSS)
        FAIL("n_gauss = %d must be 0 (automatic) or in [max(n_bend, n_twist) + 1 = %d, %d]",
             p->n_gauss, nmax + 1, CLUB_MAX_GAUSS);
    if (!(p->head_mass >= 0.0)) FAIL("head_mass = %g must be >= 0", p->head_mass);
    {
        const double *I = p->head_I;
        double sc = fabs(I[0]) + fabs(I[4]) + fabs(I[8]) + 1e-300;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < i; j++)
                if (fabs(I[3 * i + j] - I[3 * j + i]) > 1e-9 * sc)
                    FAIL("head_I must be symmetric (head_I[%d,%d] = %g, head_I[%d,%d] = %g)",
                         i + 1, j + 1, I[3 * i + j], j + 1, i + 1, I[3 * j + i]);
        double tol = 1e-12 * sc;
        if (I[0] < 0 || I[4] < 0 || I[8] < 0)
            FAIL("head_I diagonal (%g, %g, %g) must be >= 0", I[0], I[4], I[8]);
        if (I[0] + I[4] < I[8] - tol || I[4] + I[8] < I[0] - tol || I[0] + I[8] < I[4] - tol)
            FAIL("head_I diagonal (%g, %g, %g) violates the triangle inequality of a rigid body",
                 I[0], I[4], I[8]);
        double m01 = I[0] * I[4] - I[1] * I[3], m02 = I[0] * I[8] - I[2] * I[6];
        double m12 = I[4] * I[8] - I[5] * I[7];
        double det = I[0] * (I[4] * I[8] - I[5] * I[7]) - I[1] * (I[3] * I[8] - I[5] * I[6])
                     + I[2] * (I[3] * I[7] - I[4] * I[6]);
        if (m01 < -tol * sc || m02 < -tol * sc || m12 < -tol * sc || det < -tol * sc * sc)
            FAIL("head_I is not positive semi-definite");
    }
    if (!(p->lie > 0.0 && p->lie < M_PI / 2)) FAIL("lie = %g rad must be in (0, pi/2)", p->lie);
    if (!(fabs(p->loft) < M_PI / 2)) FAIL("loft = %g rad must be in (-pi/2, pi/2)", p->loft);
    if (!(p->damping_beta >= 0.0)) FAIL("damping_beta = %g must be >= 0", p->damping_beta);
    if (!isfinite(p->gravity)) FAIL("gravity = %g must be finite", p->gravity);
    if (!(p->air_density >= 0.0)) FAIL("air_density = %g must be >= 0", p->air_density);
    if (!(p->drag_area >= 0.0)) FAIL("drag_area = %g must be >= 0", p->drag_area);
    if (!(p->drag_v_low >= 0.0 && p->drag_v_high > p->drag_v_low))
        FAIL("drag speeds must satisfy 0 <= drag_v_low (%g) < drag_v_high (%g)", p->drag_v_low, p->drag_v_high);
    if (!(p->drag_low_factor >= 0.0)) FAIL("drag_low_factor = %g must be >= 0", p->drag_low_factor);
    for (int i = 0; i < CLUB_NDRAG; i++) {
        if (!(p->drag_cd[i] >= 0.0)) FAIL("drag_cd[%d] = %g must be >= 0", i + 1, p->drag_cd[i]);
        if (i > 0 && !(p->drag_yaw[i] > p->drag_yaw[i - 1]))
            FAIL("drag_yaw must be strictly increasing (drag_yaw[%d] = %g, drag_yaw[%d] = %g)",
                 i, p->drag_yaw[i - 1], i + 1, p->drag_yaw[i]);
    }
    if (!(p->drag_yaw[0] >= 0.0 && p->drag_yaw[CLUB_NDRAG - 1] <= M_PI / 2 + 1e-6))
        FAIL("drag_yaw must lie within [0, pi/2]");

    double L = p->shaft_length, len = L - p->clamp_length;

    /* section properties must be physical along the whole free shaft */
    for (int k = 0; k <= 200; k++) {
        double u = (p->clamp_length + len * k / 200.0) / L;
        double EI = poly7(p->shaft_EI, u), GJ = poly7(p->shaft_GJ, u);
        double mu = poly7(p->shaft_mu, u), rI = poly7(p->shaft_rhoI, u);
        if (!(EI > 0.0)) FAIL("shaft_EI(u = %.3f) = %g must be > 0 along the free shaft", u, EI);
        if (nt > 0 && !(GJ > 0.0)) FAIL("shaft_GJ(u = %.3f) = %g must be > 0 along the free shaft", u, GJ);
        if (!(mu > 0.0)) FAIL("shaft_mu(u = %.3f) = %g must be > 0 along the free shaft", u, mu);
        if (!(rI >= 0.0)) FAIL("shaft_rhoI(u = %.3f) = %g must be >= 0 along the free shaft", u, rI);
    }

    return 0;
}

void club_tables(const ClubParams *p, ClubWork *w)
{
    int nb = p->n_bend, nt = p->n_twist, ng = auto_gauss(p);
    double L = p->shaft_length, len = L - p->clamp_length;
    w->error[0] = '\0';
    w->nb = nb; w->nt = nt; w->nq = 2 * nb + nt; w->ng = ng;
    w->stiffening = p->stiffening;
    w->len_free = len;
    for (int i = 0; i < nb; i++)
        for (int k = 0; k < nb; k++) w->Kb[i][k] = 0.0;
    for (int i = 0; i < nt; i++)
        for (int k = 0; k < nt; k++) w->Kt[i][k] = 0.0;

    double gx[CLUB_MAX_GAUSS], gw[CLUB_MAX_GAUSS], sx[NB + 1], sw[NB + 1];
    gauss_legendre(ng, gx, gw);
    gauss_legendre(nb + 1, sx, sw);
    w->shaft_mass = 0.0;
    for (int g = 0; g < ng; g++) {
        /* ascending order from the clamp */
        double xi = 0.5 * len * (1.0 - gx[g]), wt = 0.5 * len * gw[g];
        double u = (p->clamp_length + xi) / L;
        double dd[NB];
        w->xi[g] = xi;
        w->m[g] = poly7(p->shaft_mu, u) * wt;
        w->j[g] = poly7(p->shaft_rhoI, u) * wt;
        w->shaft_mass += w->m[g];
        shapes(nb, 0, len, xi, w->phi[g], w->dphi[g], dd, NULL, NULL);
        shape_S(nb, len, xi, sx, sw, w->S[g]);
        double EI = poly7(p->shaft_EI, u) * wt;
        for (int i = 0; i < nb; i++)
            for (int k = 0; k < nb; k++) w->Kb[i][k] += EI * dd[i] * dd[k];
    }
    for (int k = 0; k < CLUB_N_PTS; k++) {
        double xi = len * k / (CLUB_N_PTS - 1.0);
        w->pxi[k] = xi;
        shapes(nb, 0, len, xi, w->pphi[k], w->pdphi[k], NULL, NULL, NULL);
        shape_S(nb, len, xi, sx, sw, w->pS[k]);
    }
    if (nt > 0) {
        /* torsion: flexibility-weighted basis, tabulated with a finer rule (1/GJ is not a polynomial) */
        double fx[CLUB_MAX_GAUSS], fw[CLUB_MAX_GAUSS];
        int nf = nt + 8;      /* 1/GJ of a taper by a factor 5 is integrated to ~1e-13 with 8 points */
        if (nf > CLUB_MAX_GAUSS) nf = CLUB_MAX_GAUSS;
        gauss_legendre(nf, fx, fw);
        double GJ0 = poly7(p->shaft_GJ, p->clamp_length / L);
        for (int g = 0; g < ng; g++) twist_psi(p, nt, len, GJ0, w->xi[g], nf, fx, fw, w->psi[g]);
        for (int k = 0; k < CLUB_N_PTS; k++) twist_psi(p, nt, len, GJ0, w->pxi[k], nf, fx, fw, w->ppsi[k]);
        /* K_t = int GJ psi_k' psi_l' = (GJ0 / len)^2 int P_k P_l / GJ */
        double P[NT + 3], I1[NT + 2], I2[NT + 2];
        for (int g = 0; g < nf; g++) {
            double x = 0.5 * len * (fx[g] + 1.0), wt = 0.5 * len * fw[g];
            legendre_tables(nt, 2.0 * x / len - 1.0, P, I1, I2);
            double c = wt * GJ0 * GJ0 / (len * len * poly7(p->shaft_GJ, (p->clamp_length + x) / L));
            for (int i = 0; i < nt; i++)
                for (int k = 0; k < nt; k++) w->Kt[i][k] += c * P[i] * P[k];
        }
    }

    /* constant part of the shaft's elastic mass matrix (accumulate_section adds the rest) */
    for (int i = 0; i < w->nq; i++)
        for (int k = 0; k < w->nq; k++) w->Mff0[i][k] = 0.0;
    for (int g = 0; g < ng; g++) {
        for (int i = 0; i < nb; i++)
            for (int k = 0; k < nb; k++) {
                double s = w->m[g] * w->phi[g][i] * w->phi[g][k] + w->j[g] * w->dphi[g][i] * w->dphi[g][k];
                w->Mff0[i][k] += s;
                w->Mff0[nb + i][nb + k] += s;
            }
        for (int i = 0; i < nt; i++)
            for (int k = 0; k < nt; k++) w->Mff0[2 * nb + i][2 * nb + k] += 2.0 * w->j[g] * w->psi[g][i] * w->psi[g][k];
    }

    /* clubhead */
    w->head_mass = p->head_mass;
    club_tip_from_head(p->lie, w->R_tc);
    matvec3((const double(*)[3])w->R_tc, p->head_com, w->head_c);
    double IC[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) IC[i][j] = 0.5 * (p->head_I[3 * i + j] + p->head_I[3 * j + i]);
    rot_sym((const double(*)[3])w->R_tc, (const double(*)[3])IC, w->head_I);
    w->face_n[0] = cos(p->loft); w->face_n[1] = sin(p->loft); w->face_n[2] = 0.0;
    for (int i = 0; i < 3; i++) w->face_off[i] = p->face_depth * w->face_n[i];
}

int club_setup(const ClubParams *p, ClubWork *w)
{
    if (validate(p, w) != 0) {
        w->nq = -1;
        return -1;
    }
    club_tables(p, w);
    return w->nq;
}

/* ------------------------------------------------------------------------------------------- */
/* kinematics of one cross-section (grip-frame components)                                      */

/* The Jacobians of a shaft section are sparse, and the assembly (accumulate_section) uses that
 * instead of forming them: with sv = S qv, sw = S qw (zero without stiffening),
 *     P  = d p / d f = [-sv^T  -sw^T  0 ;  phi^T  0  0 ;  0  phi^T  0]   (rows: grip axes 1, 2, 3)
 *     Om (relative angular velocity Jacobian) = [e_z dphi^T,  -ey1 dphi^T,  t psi^T]
 * (columns qv, qw, qt), where e_z, ey1 = Rz(a) e_2 and t = R e_1 (the section axis) are unit vectors
 * with e_z . ey1 = ey1 . t = 0 and e_z . t = t_3. The tip section's dense Jacobians (for the rigid
 * clubhead) come from section_jac. */
typedef struct {
    double p[3];        /* position relative to the grip origin */
    double pd[3];       /* P fd */
    double b[3];        /* velocity-product acceleration (dP/dt fd) */
    double t[3];        /* section axis R e_1 */
    double ey1[3];      /* Rz(a) e_2, the axis of the rotation b = -w' */
    double wr[3];       /* Om fd */
    double beta[3];     /* velocity-product angular acceleration */
    double sv[NB], sw[NB];  /* S qv, S qw */
    double sa, ca, sb, cb;  /* sin, cos of a = v' and b = -w' */
    double c;           /* twist angle */
} SecKin;

/* a rigid body's kinematics with dense Jacobians (the clubhead) */
typedef struct {
    double p[3], pd[3], b[3], wr[3], beta[3];
    double R[3][3];     /* grip <- body */
    double P[NQ][3];    /* d p / d f, by columns: P[j] = d p / d f_j */
    double Om[NQ][3];   /* relative angular velocity Jacobian, by columns */
} BodyKin;

static void section_kin(const ClubWork *w, double xi, const double *phi, const double *dphi,
                        const double *psi, const double S[NB][NB], const double *f,
                        const double *fd, SecKin *k)
{
    int nb = w->nb, nt = w->nt;
    const double *qv = f, *qw = f + nb, *qt = f + 2 * nb;
    const double *dv = fd, *dw = fd + nb, *dt = fd + 2 * nb;
    double v = 0, wv = 0, a = 0, b = 0, c = 0, ad = 0, bd = 0, cd = 0, vd = 0, wd = 0;
    for (int i = 0; i < nb; i++) {
        v += phi[i] * qv[i];   wv += phi[i] * qw[i];
        vd += phi[i] * dv[i];  wd += phi[i] * dw[i];
        a += dphi[i] * qv[i];  b -= dphi[i] * qw[i];
        ad += dphi[i] * dv[i]; bd -= dphi[i] * dw[i];
    }
    for (int i = 0; i < nt; i++) { c += psi[i] * qt[i]; cd += psi[i] * dt[i]; }

    /* axial foreshortening u_a = -1/2 (qv^T S qv + qw^T S qw) */
    double ua = 0.0, uad = 0.0, bias_a = 0.0;
    if (w->stiffening) {
        for (int i = 0; i < nb; i++) {
            double sv = 0, sw = 0, sdv = 0, sdw = 0;
            for (int j = 0; j < nb; j++) {
                sv += S[i][j] * qv[j];  sw += S[i][j] * qw[j];
                sdv += S[i][j] * dv[j]; sdw += S[i][j] * dw[j];
            }
            ua -= 0.5 * (qv[i] * sv + qw[i] * sw);
            k->sv[i] = sv;
            k->sw[i] = sw;
            uad -= dv[i] * sv + dw[i] * sw;
            bias_a -= dv[i] * sdv + dw[i] * sdw;
        }
    } else {
        for (int i = 0; i < nb; i++) { k->sv[i] = 0.0; k->sw[i] = 0.0; }
    }
    k->p[0] = xi + ua; k->p[1] = v; k->p[2] = wv;
    k->pd[0] = uad; k->pd[1] = vd; k->pd[2] = wd;
    k->b[0] = bias_a; k->b[1] = 0.0; k->b[2] = 0.0;

    /* section rotation R = Rz(a) Ry(b) Rx(c), a = v', b = -w', c = twist (section_R) */
    double sa = sin(a), ca = cos(a), sb = sin(b), cb = cos(b);
    k->sa = sa; k->ca = ca; k->sb = sb; k->cb = cb; k->c = c;
    double *t = k->t, *ey1 = k->ey1;
    t[0] = ca * cb; t[1] = sa * cb; t[2] = -sb;
    ey1[0] = -sa; ey1[1] = ca; ey1[2] = 0.0;
    for (int r = 0; r < 3; r++) k->wr[r] = bd * ey1[r] + cd * t[r];
    k->wr[2] += ad;
    /* beta = bd ad (e_z x ey1) + cd ((ad e_z + bd ey1) x t) */
    double wzy[3] = {bd * ey1[0], bd * ey1[1], ad}, tmp[3];
    cross(wzy, t, tmp);
    k->beta[0] = bd * ad * (-ca) + cd * tmp[0];
    k->beta[1] = bd * ad * (-sa) + cd * tmp[1];
    k->beta[2] = cd * tmp[2];
}

/* the section's rotation matrix, grip <- section */
static void section_R(const SecKin *k, double R[3][3])
{
    double sc = sin(k->c), cc = cos(k->c);
    double RzRy[3][3] = {{k->ca * k->cb, -k->sa, k->ca * k->sb},
                         {k->sa * k->cb, k->ca, k->sa * k->sb},
                         {-k->sb, 0.0, k->cb}};
    for (int i = 0; i < 3; i++) {
        R[i][0] = RzRy[i][0];
        R[i][1] = RzRy[i][1] * cc + RzRy[i][2] * sc;
        R[i][2] = -RzRy[i][1] * sc + RzRy[i][2] * cc;
    }
}

/* the section's dense Jacobians P, Om by columns (the structure in the SecKin comment) */
static void section_jac(const ClubWork *w, const double *phi, const double *dphi, const double *psi,
                        const SecKin *k, double P[NQ][3], double Om[NQ][3])
{
    int nb = w->nb, nt = w->nt;
    for (int i = 0; i < nb; i++) {
        double *pv = P[i], *pw = P[nb + i], *ov = Om[i], *ow = Om[nb + i];
        pv[0] = -k->sv[i]; pv[1] = phi[i]; pv[2] = 0.0;
        pw[0] = -k->sw[i]; pw[1] = 0.0;    pw[2] = phi[i];
        ov[0] = 0.0; ov[1] = 0.0; ov[2] = dphi[i];       /* d a / d qv_i = dphi_i, about e_z */
        for (int r = 0; r < 3; r++) ow[r] = -dphi[i] * k->ey1[r];
    }
    for (int i = 0; i < nt; i++) {
        double *pt = P[2 * nb + i], *ot = Om[2 * nb + i];
        for (int r = 0; r < 3; r++) { pt[r] = 0.0; ot[r] = psi[i] * k->t[r]; }
    }
}

/* rigid clubhead from the tip section (kinematics tip, rotation Rt, shape functions at the tip):
 * p_h = p_tip + Rt c. Dense Jacobians only when jac != 0. */
static void head_kin(const ClubWork *w, const SecKin *tip, const double Rt[3][3], const double *phi,
                     const double *dphi, const double *psi, int jac, BodyKin *h)
{
    int nq = w->nq;
    double rc[3];
    matvec3(Rt, w->head_c, rc);
    for (int r = 0; r < 3; r++) h->p[r] = tip->p[r] + rc[r];
    if (jac) {
        /* P_h = P_tip - [rc]x Om  (column j: P_j + Om_j x rc) */
        section_jac(w, phi, dphi, psi, tip, h->P, h->Om);
        for (int j = 0; j < nq; j++) {
            double cj[3];
            cross(h->Om[j], rc, cj);
            for (int r = 0; r < 3; r++) h->P[j][r] += cj[r];
        }
    }
    double wxr[3], t1[3], t2[3];
    cross(tip->wr, rc, wxr);
    cross(tip->beta, rc, t1);
    cross(tip->wr, wxr, t2);
    for (int r = 0; r < 3; r++) {
        h->pd[r] = tip->pd[r] + wxr[r];
        h->b[r] = tip->b[r] + t1[r] + t2[r];
        h->wr[r] = tip->wr[r];
        h->beta[r] = tip->beta[r];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++) s += Rt[i][k] * w->R_tc[k][j];
            h->R[i][j] = s;   /* grip <- C */
        }
}

/* ------------------------------------------------------------------------------------------- */
/* drag (paper eqs 6-7, Table 6)                                                                */

double club_drag_cd(const ClubParams *p, double yaw, double vp)
{
    if (yaw < 0.0) yaw = -yaw;
    if (yaw > M_PI) yaw = M_PI;
    if (yaw > 0.5 * M_PI) yaw = M_PI - yaw;       /* mirror about the face-first presentation */
    const double *x = p->drag_yaw, *y = p->drag_cd;
    double cd;
    if (yaw <= x[0]) cd = y[0];
    else if (yaw >= x[CLUB_NDRAG - 1]) cd = y[CLUB_NDRAG - 1];
    else {
        int i = 1;
        while (i < CLUB_NDRAG - 1 && yaw > x[i]) i++;
        double t = (yaw - x[i - 1]) / (x[i] - x[i - 1]);
        cd = y[i - 1] + t * (y[i] - y[i - 1]);
    }
    double fac;
    if (vp <= p->drag_v_low) fac = p->drag_low_factor;
    else if (vp >= p->drag_v_high) fac = 1.0;
    else fac = p->drag_low_factor
               + (1.0 - p->drag_low_factor) * (vp - p->drag_v_low) / (p->drag_v_high - p->drag_v_low);
    return cd * fac;
}

/* drag force (grip components) from the air-relative head velocity V (grip components) and the
 * tip section rotation (grip <- tip). Aero frame: X = tip axis 2 (out of the face), Y = -tip axis 1
 * (up the shaft), Z = tip axis 3 (along the face toward the toe). */
static void drag_force(const ClubParams *p, const double Rt[3][3], const double V[3], double F[3],
                       double *cd_out, double *yaw_out, double *vp_out)
{
    double X[3] = {Rt[0][1], Rt[1][1], Rt[2][1]}, Z[3] = {Rt[0][2], Rt[1][2], Rt[2][2]};
    double vx = dot3(V, X), vz = dot3(V, Z);
    double vp = sqrt(vx * vx + vz * vz);
    double yaw = atan2(fabs(vx), -vz);          /* angle between v_p and -Z, 0..pi */
    double cd = club_drag_cd(p, yaw, vp);
    double k = 0.5 * p->air_density * p->drag_area * cd * vp;   /* F = -k v_p */
    for (int r = 0; r < 3; r++) F[r] = -k * (vx * X[r] + vz * Z[r]);
    if (cd_out) *cd_out = cd;
    if (yaw_out) *yaw_out = yaw;
    if (vp_out) *vp_out = vp;
}

/* ------------------------------------------------------------------------------------------- */
/* equations of motion                                                                          */

/* The equations are assembled in grip-frame components into
 *     A (6 x 6, upper triangle), C (6 x nq), out->M_ff (nq x nq, upper triangle), hr (6), out->h_f,
 * M = [A C; C^T M_ff], and the rigid rows are rotated to global components at the end. */
typedef struct {
    double A[6][6];
    double C[6][NQ];
    double hr[6];
} RigidSums;

/* the rigid block of one mass element: m 1, -m [p]x, m [p]x^T [p]x + Ie (Ie symmetric) */
static void add_rigid(RigidSums *s, double m, const double p[3], const double Ie[3][3])
{
    double pp = dot3(p, p);
    for (int r = 0; r < 3; r++) s->A[r][r] += m;
    s->A[0][4] += m * p[2]; s->A[0][5] -= m * p[1];
    s->A[1][3] -= m * p[2]; s->A[1][5] += m * p[0];
    s->A[2][3] += m * p[1]; s->A[2][4] -= m * p[0];
    for (int a = 0; a < 3; a++) {
        s->A[3 + a][3 + a] += m * (pp - p[a] * p[a]) + Ie[a][a];
        for (int b = a + 1; b < 3; b++) s->A[3 + a][3 + b] += -m * p[a] * p[b] + Ie[a][b];
    }
}

/* inertia force F = m (bias - g) - Fext and moment T = Ie bw + we x Ie we of one mass element */
static void inertia_loads(double m, const double Ie[3][3], const double p[3], const double pd[3],
                          const double b[3], const double wr[3], const double beta[3], const double wg[3],
                          const double g[3], const double *Fext, double F[3], double T[3])
{
    double wp[3], wwp[3], wpd[3];
    cross(wg, p, wp);
    cross(wg, wp, wwp);
    cross(wg, pd, wpd);
    for (int r = 0; r < 3; r++) F[r] = m * (wwp[r] + 2.0 * wpd[r] + b[r] - g[r]) - (Fext ? Fext[r] : 0.0);
    double we[3], Iw[3], gy[3], wxr[3], bw[3];
    for (int r = 0; r < 3; r++) we[r] = wg[r] + wr[r];
    matvec3(Ie, we, Iw);
    cross(we, Iw, gy);
    cross(wg, wr, wxr);
    for (int r = 0; r < 3; r++) bw[r] = wxr[r] + beta[r];
    matvec3(Ie, bw, T);
    for (int r = 0; r < 3; r++) T[r] += gy[r];
}

/* a rigid body with dense Jacobians (the clubhead): M += Jv^T m Jv + Jw^T Ie Jw, h += Jv^T F + Jw^T T
 * with Jv = [1, -[p]x, P], Jw = [0, 1, Om]; Fext an applied force at its reference point */
static void accumulate_body(int nq, RigidSums *s, double Mff[NQ][NQ], double *hf, double m,
                            const double Ie[3][3], const BodyKin *k, const double wg[3], const double g[3],
                            const double Fext[3])
{
    double F[3], T[3];
    inertia_loads(m, Ie, k->p, k->pd, k->b, k->wr, k->beta, wg, g, Fext, F, T);
    add_rigid(s, m, k->p, Ie);
    double IO[NQ][3];
    for (int c = 0; c < nq; c++) matvec3(Ie, k->Om[c], IO[c]);
    for (int c = 0; c < nq; c++) {
        const double *Pc = k->P[c], *Oc = k->Om[c];
        double mP[3], pxP[3];
        for (int r = 0; r < 3; r++) mP[r] = m * Pc[r];
        cross(k->p, mP, pxP);
        for (int r = 0; r < 3; r++) {
            s->C[r][c] += mP[r];
            s->C[3 + r][c] += pxP[r] + IO[c][r];
        }
        for (int d = c; d < nq; d++) Mff[c][d] += dot3(mP, k->P[d]) + dot3(Oc, IO[d]);
        hf[c] += dot3(Pc, F) + dot3(Oc, T);
    }
    double pxF[3];
    cross(k->p, F, pxF);
    for (int r = 0; r < 3; r++) {
        s->hr[r] += F[r];
        s->hr[3 + r] += pxF[r] + T[r];
    }
}

/* shaft mass element g (kinematics k): the same sums as accumulate_body with the sparse Jacobians
 * of the SecKin comment written out, and the section inertia Ie = j (1 + t t^T) (polar 2 j,
 * diametral j). The parts of M_ff that do not depend on f are in w->Mff0 (club_dynamics starts
 * from them). */
static void accumulate_section(const ClubWork *w, int g, const SecKin *k, const double wg[3],
                               const double gG[3], RigidSums *s, double Mff[NQ][NQ], double *hf)
{
    const int nb = w->nb, nt = w->nt;
    const int V = 0, W = nb, T = 2 * nb;       /* first elastic coordinates of qv, qw, qt */
    const double m = w->m[g], j = w->j[g];
    const double *phi = w->phi[g], *dphi = w->dphi[g], *psi = w->psi[g];
    const double *p = k->p, *t = k->t, *ey1 = k->ey1, *sv = k->sv, *sw = k->sw;

    /* F = m (bias - g), Tq = Ie bw + we x Ie we with Ie x = j (x + t (t . x)) */
    double F[3], Tq[3], wp[3], wwp[3], wpd[3];
    cross(wg, p, wp);
    cross(wg, wp, wwp);
    cross(wg, k->pd, wpd);
    for (int r = 0; r < 3; r++) F[r] = m * (wwp[r] + 2.0 * wpd[r] + k->b[r] - gG[r]);
    double we[3], Iw[3], gy[3], wxr[3], bw[3];
    for (int r = 0; r < 3; r++) we[r] = wg[r] + k->wr[r];
    double twe = dot3(t, we);
    for (int r = 0; r < 3; r++) Iw[r] = j * (we[r] + t[r] * twe);
    cross(we, Iw, gy);
    cross(wg, k->wr, wxr);
    for (int r = 0; r < 3; r++) bw[r] = wxr[r] + k->beta[r];
    double tbw = dot3(t, bw);
    for (int r = 0; r < 3; r++) Tq[r] = j * (bw[r] + t[r] * tbw) + gy[r];
    double Ie[3][3];
    Ie[0][0] = j * (1.0 + t[0] * t[0]); Ie[1][1] = j * (1.0 + t[1] * t[1]); Ie[2][2] = j * (1.0 + t[2] * t[2]);
    Ie[0][1] = Ie[1][0] = j * t[0] * t[1];
    Ie[0][2] = Ie[2][0] = j * t[0] * t[2];
    Ie[1][2] = Ie[2][1] = j * t[1] * t[2];
    add_rigid(s, m, p, (const double(*)[3])Ie);

    /* rigid-elastic block: rows 0-2 m P_c, rows 3-5 m p x P_c + Ie Om_c (column c) */
    for (int i = 0; i < nb; i++) {
        /* qv_i: m P_c = (P0, P1, 0), Ie Om_c = j dphi_i (e_z + t_3 t) */
        double P0 = -m * sv[i], P1 = m * phi[i], cz = j * dphi[i], ct = cz * t[2];
        s->C[0][V + i] += P0;
        s->C[1][V + i] += P1;
        s->C[3][V + i] += -p[2] * P1 + ct * t[0];
        s->C[4][V + i] += p[2] * P0 + ct * t[1];
        s->C[5][V + i] += p[0] * P1 - p[1] * P0 + cz + ct * t[2];
        /* qw_i: m P_c = (Q0, 0, Q2), Ie Om_c = -j dphi_i ey1 */
        double Q0 = -m * sw[i], Q2 = m * phi[i], cy = -j * dphi[i];
        s->C[0][W + i] += Q0;
        s->C[2][W + i] += Q2;
        s->C[3][W + i] += p[1] * Q2 + cy * ey1[0];
        s->C[4][W + i] += p[2] * Q0 - p[0] * Q2 + cy * ey1[1];
        s->C[5][W + i] += -p[1] * Q0;
    }
    for (int i = 0; i < nt; i++) {
        /* qt_i: P_c = 0, Ie Om_c = 2 j psi_i t */
        double c2 = 2.0 * j * psi[i];
        for (int r = 0; r < 3; r++) s->C[3 + r][T + i] += c2 * t[r];
    }
    /* elastic block, the f-dependent part: m (sv sv^T, sv sw^T, sw sw^T) from the foreshortening,
     * j t_3^2 dphi dphi^T and 2 j t_3 dphi psi^T from the section inertia */
    double jt = j * t[2] * t[2], jvt = 2.0 * j * t[2];
    for (int i = 0; i < nb; i++) {
        double msv = m * sv[i], msw = m * sw[i], jd = jt * dphi[i], jv = jvt * dphi[i];
        double *rv = Mff[V + i], *rw = Mff[W + i];
        for (int l = i; l < nb; l++) {
            rv[V + l] += msv * sv[l] + jd * dphi[l];
            rw[W + l] += msw * sw[l];
        }
        for (int l = 0; l < nb; l++) rv[W + l] += msv * sw[l];
        for (int l = 0; l < nt; l++) rv[T + l] += jv * psi[l];
    }

    /* generalized forces */
    double pxF[3];
    cross(p, F, pxF);
    for (int r = 0; r < 3; r++) {
        s->hr[r] += F[r];
        s->hr[3 + r] += pxF[r] + Tq[r];
    }
    double eyT = ey1[0] * Tq[0] + ey1[1] * Tq[1], tT = dot3(t, Tq);
    for (int i = 0; i < nb; i++) {
        hf[V + i] += -sv[i] * F[0] + phi[i] * F[1] + dphi[i] * Tq[2];
        hf[W + i] += -sw[i] * F[0] + phi[i] * F[2] - dphi[i] * eyT;
    }
    for (int i = 0; i < nt; i++) hf[T + i] += psi[i] * tT;
}

/* B = R A R^T (3 x 3 blocks of a 6 x 6 matrix at row r0, col c0) */
static void rot_block(const double R[3][3], const double A[6][6], int r0, int c0, double B[6][6])
{
    double T[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[i][j] = R[i][0] * A[r0][c0 + j] + R[i][1] * A[r0 + 1][c0 + j] + R[i][2] * A[r0 + 2][c0 + j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            B[r0 + i][c0 + j] = T[i][0] * R[j][0] + T[i][1] * R[j][1] + T[i][2] * R[j][2];
}

void club_dynamics(const ClubParams *p, const ClubWork *w, const double grip_r[3],
                   const double grip_R[9], const double grip_v[3], const double grip_w[3],
                   const double *f, const double *fd, const double wind[3], ClubDyn *out)
{
    (void)grip_r;
    int nq = w->nq, nb = w->nb, nt = w->nt;
    double Rg[3][3];
    grip_matrix(grip_R, Rg);
    double wg[3], vg[3], gG[3], gglob[3] = {0.0, -p->gravity, 0.0};
    matTvec3((const double(*)[3])Rg, grip_w, wg);
    matTvec3((const double(*)[3])Rg, grip_v, vg);
    matTvec3((const double(*)[3])Rg, gglob, gG);

    static const double zero3[3] = {0, 0, 0};
    RigidSums s;
    memset(&s, 0, sizeof s);
    double (*Mff)[NQ] = out->M_ff, *hf = out->h_f;
    for (int i = 0; i < nq; i++) {
        hf[i] = 0.0;
        for (int l = i; l < nq; l++) Mff[i][l] = w->Mff0[i][l];
    }

    SecKin k;
    for (int g = 0; g < w->ng; g++) {
        section_kin(w, w->xi[g], w->phi[g], w->dphi[g], w->psi[g], (const double(*)[NB])w->S[g], f, fd, &k);
        accumulate_section(w, g, &k, wg, gG, &s, Mff, hf);
    }
    if (w->head_mass > 0.0 || w->head_I[0][0] + w->head_I[1][1] + w->head_I[2][2] > 0.0 ||
        p->drag_area * p->air_density > 0.0) {
        SecKin tip;
        BodyKin hk;
        double Rt[3][3];
        const int it = CLUB_N_PTS - 1;
        section_kin(w, w->pxi[it], w->pphi[it], w->pdphi[it], w->ppsi[it], (const double(*)[NB])w->pS[it], f, fd, &tip);
        section_R(&tip, Rt);
        head_kin(w, &tip, (const double(*)[3])Rt, w->pphi[it], w->pdphi[it], w->ppsi[it], 1, &hk);
        double Ie[3][3], Fd[3] = {0, 0, 0};
        rot_sym((const double(*)[3])Rt, (const double(*)[3])w->head_I, Ie);
        if (p->drag_area * p->air_density > 0.0) {
            double V[3], wp[3], wind_G[3];
            matTvec3((const double(*)[3])Rg, wind ? wind : zero3, wind_G);
            cross(wg, hk.p, wp);
            for (int r = 0; r < 3; r++) V[r] = vg[r] + wp[r] + hk.pd[r] - wind_G[r];
            drag_force(p, (const double(*)[3])Rt, V, Fd, NULL, NULL, NULL);
        }
        accumulate_body(nq, &s, Mff, hf, w->head_mass, (const double(*)[3])Ie, &hk, wg, gG, Fd);
    }
    for (int i = 0; i < nq; i++)
        for (int l = 0; l < i; l++) Mff[i][l] = Mff[l][i];
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < a; b++) s.A[a][b] = s.A[b][a];

    /* elastic and damping forces */
    double beta = p->damping_beta;
    for (int i = 0; i < nb; i++) {
        double sv = 0, sw = 0;
        for (int j = 0; j < nb; j++) {
            sv += w->Kb[i][j] * (f[j] + beta * fd[j]);
            sw += w->Kb[i][j] * (f[nb + j] + beta * fd[nb + j]);
        }
        hf[i] += sv;
        hf[nb + i] += sw;
    }
    for (int i = 0; i < nt; i++) {
        double st = 0;
        for (int j = 0; j < nt; j++) st += w->Kt[i][j] * (f[2 * nb + j] + beta * fd[2 * nb + j]);
        hf[2 * nb + i] += st;
    }

    /* rigid rows/columns to global components: B = blockdiag(Rg, Rg) */
    out->nq = nq;
    const double (*R)[3] = (const double(*)[3])Rg;
    rot_block(R, (const double(*)[6])s.A, 0, 0, out->M_rr);
    rot_block(R, (const double(*)[6])s.A, 0, 3, out->M_rr);
    rot_block(R, (const double(*)[6])s.A, 3, 3, out->M_rr);
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) out->M_rr[3 + a][b] = out->M_rr[b][3 + a];
    for (int blk = 0; blk < 6; blk += 3)
        for (int r = 0; r < 3; r++) {
            const double *c0 = s.C[blk], *c1 = s.C[blk + 1], *c2 = s.C[blk + 2];
            double *o = out->M_rf[blk + r];
            for (int j = 0; j < nq; j++) o[j] = R[r][0] * c0[j] + R[r][1] * c1[j] + R[r][2] * c2[j];
            out->h_r[blk + r] = R[r][0] * s.hr[blk] + R[r][1] * s.hr[blk + 1] + R[r][2] * s.hr[blk + 2];
        }
}

/* ------------------------------------------------------------------------------------------- */
/* condensation                                                                                 */

/* Cholesky factor L (lower) of the n x n SPD matrix A; returns 0 on success */
static int cholesky(int n, const double A[NQ][NQ], double L[NQ][NQ])
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            double s = A[i][j];
            for (int k = 0; k < j; k++) s -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(s > 0.0)) return -1;
                L[i][i] = sqrt(s);
            } else {
                L[i][j] = s / L[j][j];
            }
        }
    return 0;
}

static void chol_solve(int n, const double L[NQ][NQ], double *x)
{
    for (int i = 0; i < n; i++) {
        double s = x[i];
        for (int k = 0; k < i; k++) s -= L[i][k] * x[k];
        x[i] = s / L[i][i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = x[i];
        for (int k = i + 1; k < n; k++) s -= L[k][i] * x[k];
        x[i] = s / L[i][i];
    }
}

void club_factor(ClubDyn *d)
{
    d->factored = cholesky(d->nq, (const double(*)[NQ])d->M_ff, d->L) == 0 ? 1 : -1;
}

void club_condense(const ClubDyn *d, double M_eff[6][6], double W0[6])
{
    int nq = d->nq;
    if (d->factored != 1) {
        for (int a = 0; a < 6; a++) {
            W0[a] = NAN;
            for (int b = 0; b < 6; b++) M_eff[a][b] = NAN;
        }
        return;
    }
    /* with M_ff = L L^T: Y = L^-1 [M_fr | h_f] (forward substitution only), and
     * M_eff = M_rr - M_rf M_ff^-1 M_fr = M_rr - Y_r^T Y_r (symmetric by construction),
     * W0 = h_r - M_rf M_ff^-1 h_f = h_r - Y_r^T y_h */
    double Y[7][NQ];
    for (int c = 0; c < 7; c++) {
        const double *b = c < 6 ? d->M_rf[c] : d->h_f;
        double *y = Y[c];
        for (int i = 0; i < nq; i++) {
            double s = b[i];
            for (int k = 0; k < i; k++) s -= d->L[i][k] * y[k];
            y[i] = s / d->L[i][i];
        }
    }
    for (int a = 0; a < 6; a++) {
        for (int b = 0; b <= a; b++) {
            double s = 0;
            for (int i = 0; i < nq; i++) s += Y[a][i] * Y[b][i];
            M_eff[a][b] = M_eff[b][a] = d->M_rr[a][b] - s;
        }
        double s = 0;
        for (int i = 0; i < nq; i++) s += Y[a][i] * Y[6][i];
        W0[a] = d->h_r[a] - s;
    }
}

void club_elastic_accel(const ClubDyn *d, const double a[6], double *fdd)
{
    int nq = d->nq;
    for (int i = 0; i < nq; i++) {
        double s = d->h_f[i];
        for (int c = 0; c < 6; c++) s += d->M_rf[c][i] * a[c];
        fdd[i] = -s;
    }
    if (d->factored != 1) {
        for (int i = 0; i < nq; i++) fdd[i] = NAN;
        return;
    }
    chol_solve(nq, (const double(*)[NQ])d->L, fdd);
}

/* ------------------------------------------------------------------------------------------- */
/* quasi-static equilibrium                                                                     */

static void static_residual(const ClubParams *p, const ClubWork *w, const double grip_r[3],
                            const double grip_R[9], const double grip_v[3], const double grip_w[3],
                            const double a[6], const double wind[3], const double *f, double *res)
{
    static const double zero[NQ] = {0};
    ClubDyn d;
    club_dynamics(p, w, grip_r, grip_R, grip_v, grip_w, f, zero, wind, &d);
    for (int i = 0; i < d.nq; i++) {
        double s = d.h_f[i];
        for (int c = 0; c < 6; c++) s += d.M_rf[c][i] * a[c];
        res[i] = s;
    }
}

/* solve A x = b (n x n, row-major in A[NQ][NQ]) by Gaussian elimination with partial pivoting;
 * A and b are destroyed, x returned in b. Returns 0, or -1 if singular. */
static int lu_solve(int n, double A[NQ][NQ], double *b)
{
    for (int k = 0; k < n; k++) {
        int piv = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(A[i][k]) > fabs(A[piv][k])) piv = i;
        if (!(fabs(A[piv][k]) > 0.0)) return -1;
        if (piv != k) {
            for (int j = 0; j < n; j++) { double t = A[k][j]; A[k][j] = A[piv][j]; A[piv][j] = t; }
            double t = b[k]; b[k] = b[piv]; b[piv] = t;
        }
        for (int i = k + 1; i < n; i++) {
            double l = A[i][k] / A[k][k];
            for (int j = k; j < n; j++) A[i][j] -= l * A[k][j];
            b[i] -= l * b[k];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < n; j++) s -= A[i][j] * b[j];
        b[i] = s / A[i][i];
    }
    return 0;
}

int club_static(const ClubParams *p, const ClubWork *w, const double grip_r[3], const double grip_R[9],
                const double grip_v[3], const double grip_w[3], const double a[6], const double wind[3],
                double *f)
{
    int nq = w->nq;
    double r0[NQ], r1[NQ], fp[NQ], J[NQ][NQ];
    /* scale of the generalized forces: the stiffness diagonal times a 1 mm / 1 mrad deflection */
    double kscale = 0.0;
    for (int i = 0; i < w->nb; i++) kscale = fmax(kscale, w->Kb[i][i] * 1e-3);
    for (int i = 0; i < w->nt; i++) kscale = fmax(kscale, w->Kt[i][i] * 1e-3);
    for (int it = 0; it < 50; it++) {
        static_residual(p, w, grip_r, grip_R, grip_v, grip_w, a, wind, f, r0);
        double rn = 0.0;
        for (int i = 0; i < nq; i++) rn = fmax(rn, fabs(r0[i]));
        if (rn <= 1e-12 * kscale) return it;
        for (int j = 0; j < nq; j++) {
            double h = 1e-7 * fmax(1e-2, fabs(f[j]));
            for (int i = 0; i < nq; i++) fp[i] = f[i];
            fp[j] += h;
            static_residual(p, w, grip_r, grip_R, grip_v, grip_w, a, wind, fp, r1);
            for (int i = 0; i < nq; i++) J[i][j] = (r1[i] - r0[i]) / h;
        }
        for (int i = 0; i < nq; i++) r0[i] = -r0[i];
        if (lu_solve(nq, J, r0) != 0) return -1;
        double dn = 0.0;
        for (int i = 0; i < nq; i++) {
            f[i] += r0[i];
            dn = fmax(dn, fabs(r0[i]));
        }
        if (dn <= 1e-14) return it + 1;   /* the update is below the rounding of f (~1e-2 m) */
    }
    return -1;
}

/* ------------------------------------------------------------------------------------------- */
/* outputs                                                                                      */

void club_kinematics(const ClubParams *p, const ClubWork *w, const double grip_r[3],
                     const double grip_R[9], const double grip_v[3], const double grip_w[3],
                     const double *f, const double *fd, const double wind[3], ClubOut *o)
{
    static const double zero3[3] = {0, 0, 0};
    int nb = w->nb, nt = w->nt;
    double Rg[3][3];
    grip_matrix(grip_R, Rg);
    double wg[3], vg[3];
    matTvec3((const double(*)[3])Rg, grip_w, wg);
    matTvec3((const double(*)[3])Rg, grip_v, vg);
    double gmag = p->gravity;

    double Ek = 0.0, Ep = 0.0;
    SecKin k;
    for (int g = 0; g < w->ng; g++) {
        section_kin(w, w->xi[g], w->phi[g], w->dphi[g], w->psi[g], (const double(*)[NB])w->S[g], f, fd, &k);
        double v[3], wp[3], r[3], we[3], Iw[3];
        cross(wg, k.p, wp);
        for (int i = 0; i < 3; i++) { v[i] = vg[i] + wp[i] + k.pd[i]; we[i] = wg[i] + k.wr[i]; }
        double twe = dot3(k.t, we);     /* section inertia j (1 + t t^T) */
        for (int i = 0; i < 3; i++) Iw[i] = w->j[g] * (we[i] + k.t[i] * twe);
        Ek += 0.5 * w->m[g] * dot3(v, v) + 0.5 * dot3(we, Iw);
        matvec3((const double(*)[3])Rg, k.p, r);
        Ep += w->m[g] * gmag * (grip_r[1] + r[1]);
    }

    for (int q = 0; q < CLUB_N_PTS; q++) {
        section_kin(w, w->pxi[q], w->pphi[q], w->pdphi[q], w->ppsi[q], (const double(*)[NB])w->pS[q], f, fd, &k);
        double r[3];
        matvec3((const double(*)[3])Rg, k.p, r);
        for (int i = 0; i < 3; i++) o->shaft_pts[q][i] = grip_r[i] + r[i];
    }
    /* tip section (the last output point, still in k) and head */
    const int it = CLUB_N_PTS - 1;
    double Rt[3][3];
    BodyKin hk;
    section_R(&k, Rt);
    head_kin(w, &k, (const double(*)[3])Rt, w->pphi[it], w->pdphi[it], w->ppsi[it], 0, &hk);
    for (int i = 0; i < 3; i++) o->tip_r[i] = o->shaft_pts[it][i];
    double vG[3], wp[3], weG[3], r[3];
    cross(wg, hk.p, wp);
    for (int i = 0; i < 3; i++) { vG[i] = vg[i] + wp[i] + hk.pd[i]; weG[i] = wg[i] + hk.wr[i]; }
    matvec3((const double(*)[3])Rg, hk.p, r);
    for (int i = 0; i < 3; i++) o->head_r[i] = grip_r[i] + r[i];
    matvec3((const double(*)[3])Rg, vG, o->head_v);
    matvec3((const double(*)[3])Rg, weG, o->head_w);
    double RC[3][3];   /* global <- C */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int c = 0; c < 3; c++) s += Rg[i][c] * hk.R[c][j];
            RC[i][j] = s;
            o->head_R[3 * i + j] = s;
        }
    double fo[3];
    matvec3((const double(*)[3])RC, w->face_off, fo);
    matvec3((const double(*)[3])RC, w->face_n, o->face_n);
    for (int i = 0; i < 3; i++) o->face_r[i] = o->head_r[i] + fo[i];
    {
        double Ie[3][3], Iw[3];
        rot_sym((const double(*)[3])Rt, (const double(*)[3])w->head_I, Ie);
        matvec3((const double(*)[3])Ie, weG, Iw);
        Ek += 0.5 * w->head_mass * dot3(vG, vG) + 0.5 * dot3(weG, Iw);
        Ep += w->head_mass * gmag * o->head_r[1];
    }
    /* drag */
    {
        double V[3], wind_G[3], FG[3];
        matTvec3((const double(*)[3])Rg, wind ? wind : zero3, wind_G);
        for (int i = 0; i < 3; i++) V[i] = vG[i] - wind_G[i];
        drag_force(p, (const double(*)[3])Rt, V, FG, &o->drag_cd, &o->drag_yaw, &o->drag_speed);
        matvec3((const double(*)[3])Rg, FG, o->drag_F);
    }
    /* deflections at the tip, grip frame */
    double dv = 0, dw = 0, tw = 0;
    for (int i = 0; i < nb; i++) { dv += w->pphi[it][i] * f[i]; dw += w->pphi[it][i] * f[nb + i]; }
    for (int i = 0; i < nt; i++) tw += w->ppsi[it][i] * f[2 * nb + i];
    o->defl_lead = dv;
    o->defl_toe = dw;
    o->twist = tw;
    /* strain energy */
    double Es = 0.0;
    for (int i = 0; i < nb; i++)
        for (int j = 0; j < nb; j++)
            Es += 0.5 * w->Kb[i][j] * (f[i] * f[j] + f[nb + i] * f[nb + j]);
    for (int i = 0; i < nt; i++)
        for (int j = 0; j < nt; j++) Es += 0.5 * w->Kt[i][j] * f[2 * nb + i] * f[2 * nb + j];
    o->energy_kinetic = Ek;
    o->energy_potential = Ep;
    o->energy_strain = Es;
}
