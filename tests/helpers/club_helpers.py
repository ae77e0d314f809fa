"""Test helpers for the club model: a ctypes harness around the C kernel fmus/common/club_dynamics.c.

The harness is compiled once per session into a temporary folder. Parameters are set by name
(the names of fmus/club/model.toml), defaults are read from model.toml, so nothing here repeats
the parameter list of the kernel.
"""
from __future__ import annotations

import ctypes
import subprocess
import tempfile
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
COMMON = ROOT / "fmus" / "common"
MODEL_TOML = ROOT / "fmus" / "club" / "model.toml"
MAXQ = 24
FMU_ONLY = {"init_static", "tip_to_sole"}   # parameters of the FMU that are not ClubParams fields
NPTS = 9

HARNESS_C = r"""
#include "club_dynamics.h"
#include <stddef.h>
#include <string.h>

static ClubParams P;
static ClubWork W;

typedef struct { const char *name; size_t off; int n; int is_int; } Field;
#define FR(nm, n) { #nm, offsetof(ClubParams, nm), n, 0 }
#define FI(nm) { #nm, offsetof(ClubParams, nm), 1, 1 }
static const Field fields[] = {
    FR(shaft_length, 1), FR(clamp_length, 1), FR(shaft_EI, 7), FR(shaft_GJ, 7), FR(shaft_mu, 7),
    FR(shaft_rhoI, 7), FR(head_mass, 1), FR(head_I, 9), FR(head_com, 3), FR(face_depth, 1),
    FR(loft, 1), FR(lie, 1), FR(damping_beta, 1), FR(gravity, 1), FR(air_density, 1),
    FR(drag_area, 1), FR(drag_yaw, 7), FR(drag_cd, 7), FR(drag_v_low, 1), FR(drag_v_high, 1),
    FR(drag_low_factor, 1), FI(n_bend), FI(n_twist), FI(n_gauss), FI(stiffening),
};

int h_set(const char *name, const double *v, int n)
{
    for (size_t i = 0; i < sizeof(fields) / sizeof(fields[0]); i++) {
        if (strcmp(fields[i].name, name) != 0) continue;
        if (n != fields[i].n) return -2;
        char *base = (char *)&P + fields[i].off;
        for (int k = 0; k < n; k++) {
            if (fields[i].is_int) ((int *)base)[k] = (int)v[k];
            else ((double *)base)[k] = v[k];
        }
        return 0;
    }
    return -1;
}

int h_setup(char *err)
{
    int r = club_setup(&P, &W);
    if (r < 0) strcpy(err, W.error);
    return r;
}

size_t h_sizeof_dyn(void) { return sizeof(ClubDyn); }
size_t h_sizeof_out(void) { return sizeof(ClubOut); }

/* g = [r(3), R(9), v(3), w(3)] */
void h_dyn(const double *g, const double *f, const double *fd, const double *wind, ClubDyn *d)
{
    club_dynamics(&P, &W, g, g + 3, g + 12, g + 15, f, fd, wind, d);
    club_factor(d);       /* as the club FMU does: club_condense and club_elastic_accel use the factor */
}
void h_condense(const ClubDyn *d, double *Meff, double *W0)
{
    club_condense(d, (double (*)[6])Meff, W0);
}
void h_accel(const ClubDyn *d, const double *a, double *fdd) { club_elastic_accel(d, a, fdd); }
void h_kin(const double *g, const double *f, const double *fd, const double *wind, ClubOut *o)
{
    club_kinematics(&P, &W, g, g + 3, g + 12, g + 15, f, fd, wind, o);
}
double h_cd(double yaw, double vp) { return club_drag_cd(&P, yaw, vp); }
/* full stiffness matrix, nq x nq row-major */
void h_K(double *K)
{
    int nq = W.nq, nb = W.nb, nt = W.nt;
    memset(K, 0, sizeof(double) * nq * nq);
    for (int i = 0; i < nb; i++)
        for (int j = 0; j < nb; j++) {
            K[i * nq + j] = W.Kb[i][j];
            K[(nb + i) * nq + nb + j] = W.Kb[i][j];
        }
    for (int i = 0; i < nt; i++)
        for (int j = 0; j < nt; j++) K[(2 * nb + i) * nq + 2 * nb + j] = W.Kt[i][j];
}
double h_shaft_mass(void) { return W.shaft_mass; }
int h_static(const double *g, const double *a, const double *wind, double *f)
{
    return club_static(&P, &W, g, g + 3, g + 12, g + 15, a, wind, f);
}
"""


class ClubDyn(ctypes.Structure):
    _fields_ = [("nq", ctypes.c_int),
                ("M_rr", ctypes.c_double * 36),
                ("M_rf", ctypes.c_double * (6 * MAXQ)),
                ("M_ff", ctypes.c_double * (MAXQ * MAXQ)),
                ("h_r", ctypes.c_double * 6),
                ("h_f", ctypes.c_double * MAXQ),
                ("factored", ctypes.c_int),
                ("L", ctypes.c_double * (MAXQ * MAXQ))]


class ClubOut(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double * k) for n, k in [
        ("head_r", 3), ("head_v", 3), ("head_R", 9), ("head_w", 3), ("face_r", 3), ("face_n", 3),
        ("drag_F", 3), ("drag_cd", 1), ("drag_yaw", 1), ("drag_speed", 1), ("defl_lead", 1),
        ("defl_toe", 1), ("twist", 1), ("tip_r", 3), ("shaft_pts", NPTS * 3),
        ("energy_kinetic", 1), ("energy_potential", 1), ("energy_strain", 1)]]

    def get(self, name):
        a = np.array(getattr(self, name))
        return a[0] if a.size == 1 else a


def param_dims() -> dict[str, tuple]:
    """Shape of every parameter as declared in fmus/club/model.toml."""
    with open(MODEL_TOML, "rb") as fh:
        doc = tomllib.load(fh)
    return {v["name"]: tuple(v.get("dims", ())) for v in doc["var"] if v["causality"] == "parameter"}


def default_params() -> dict[str, object]:
    """Parameter defaults from golfsim.fmus/club/model.toml (lists for arrays)."""
    with open(MODEL_TOML, "rb") as fh:
        doc = tomllib.load(fh)
    return {v["name"]: v["start"] for v in doc["var"] if v["causality"] == "parameter"}


_LIB = None


def _lib():
    global _LIB
    if _LIB is None:
        tmp = Path(tempfile.mkdtemp(prefix="club_harness_"))
        src = tmp / "harness.c"
        src.write_text(HARNESS_C)
        so = tmp / "harness.so"
        subprocess.run(["gcc", "-Wall", "-Wextra", "-Werror", "-O2", "-std=c99", "-shared", "-fPIC",
                        "-I", str(COMMON), str(src), str(COMMON / "club_dynamics.c"), "-o", str(so),
                        "-lm"], check=True)
        lib = ctypes.CDLL(str(so))
        lib.h_set.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_double), ctypes.c_int]
        lib.h_setup.argtypes = [ctypes.c_char_p]
        lib.h_sizeof_dyn.restype = ctypes.c_size_t
        lib.h_sizeof_out.restype = ctypes.c_size_t
        lib.h_cd.restype = ctypes.c_double
        lib.h_cd.argtypes = [ctypes.c_double, ctypes.c_double]
        lib.h_shaft_mass.restype = ctypes.c_double
        assert lib.h_sizeof_dyn() == ctypes.sizeof(ClubDyn)
        assert lib.h_sizeof_out() == ctypes.sizeof(ClubOut)
        _LIB = lib
    return _LIB


def _dp(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class Kernel:
    """One parameter set of the club kernel (the harness holds a single global instance: call
    `Kernel(...)` again to switch parameters)."""

    def __init__(self, **overrides):
        self.lib = _lib()
        self.params = default_params()
        self.params.update(overrides)
        for name, val in self.params.items():
            if name.startswith("solver_") or name in FMU_ONLY:
                continue
            arr = np.atleast_1d(np.asarray(val, dtype=float)).ravel().copy()
            rc = self.lib.h_set(name.encode(), _dp(arr), arr.size)
            if rc != 0:
                raise KeyError(f"harness cannot set {name} (rc {rc})")
        err = ctypes.create_string_buffer(256)
        self.nq = self.lib.h_setup(err)
        self.error = err.value.decode()

    # --- grip state packing ------------------------------------------------------------------
    @staticmethod
    def grip(r=(0, 0, 0), R=np.eye(3), v=(0, 0, 0), w=(0, 0, 0)):
        return np.concatenate([np.asarray(r, float), np.asarray(R, float).ravel(),
                               np.asarray(v, float), np.asarray(w, float)])

    def _fq(self, f, fd):
        F = np.zeros(MAXQ)
        Fd = np.zeros(MAXQ)
        if f is not None:
            F[:self.nq] = f
        if fd is not None:
            Fd[:self.nq] = fd
        return F, Fd

    def dyn(self, g, f=None, fd=None, wind=(0, 0, 0)):
        """Return (M_rr 6x6, M_rf 6xnq, M_ff nqxnq, h_r 6, h_f nq) and the raw struct."""
        F, Fd = self._fq(f, fd)
        d = ClubDyn()
        wnd = np.asarray(wind, float).copy()
        g = np.ascontiguousarray(g, float)
        self.lib.h_dyn(_dp(g), _dp(F), _dp(Fd), _dp(wnd), ctypes.byref(d))
        n = self.nq
        Mrr = np.array(d.M_rr).reshape(6, 6)
        Mrf = np.array(d.M_rf).reshape(6, MAXQ)[:, :n]
        Mff = np.array(d.M_ff).reshape(MAXQ, MAXQ)[:n, :n]
        return Mrr, Mrf, Mff, np.array(d.h_r), np.array(d.h_f)[:n], d

    def condense(self, d):
        Meff = np.zeros(36)
        W0 = np.zeros(6)
        self.lib.h_condense(ctypes.byref(d), _dp(Meff), _dp(W0))
        return Meff.reshape(6, 6), W0

    def accel(self, d, a):
        a = np.ascontiguousarray(a, float)
        fdd = np.zeros(MAXQ)
        self.lib.h_accel(ctypes.byref(d), _dp(a), _dp(fdd))
        return fdd[:self.nq]

    def kin(self, g, f=None, fd=None, wind=(0, 0, 0)) -> ClubOut:
        F, Fd = self._fq(f, fd)
        o = ClubOut()
        wnd = np.asarray(wind, float).copy()
        g = np.ascontiguousarray(g, float)
        self.lib.h_kin(_dp(g), _dp(F), _dp(Fd), _dp(wnd), ctypes.byref(o))
        return o

    def K(self):
        K = np.zeros(self.nq * self.nq)
        self.lib.h_K(_dp(K))
        return K.reshape(self.nq, self.nq)

    def static(self, g, a=np.zeros(6), wind=(0, 0, 0), f0=None):
        """Quasi-static equilibrium f (Newton in the kernel); returns (f, iterations)."""
        f = np.zeros(MAXQ)
        if f0 is not None:
            f[:self.nq] = f0
        a = np.ascontiguousarray(a, float)
        wnd = np.asarray(wind, float).copy()
        g = np.ascontiguousarray(g, float)
        it = self.lib.h_static(_dp(g), _dp(a), _dp(wnd), _dp(f))
        return f[:self.nq], it

    def cd(self, yaw, vp):
        return self.lib.h_cd(float(yaw), float(vp))

    @property
    def shaft_mass(self):
        return self.lib.h_shaft_mass()

    @property
    def nb(self):
        return int(self.params["n_bend"])


def uniform_poly(value):
    """6th-order polynomial coefficients (highest power first) of a constant."""
    return [0.0] * 6 + [float(value)]


# ----------------------------------------------------------------------------------------------
# the club FMU through the project's FMU wrapper

def fmi_names(base: str, shape) -> list[str]:
    """FMI names of a (possibly array) variable: a, a[i] or a[i,j] (1-based)."""
    shape = tuple(shape)
    if shape == ():
        return [base]
    if len(shape) == 1:
        return [f"{base}[{i + 1}]" for i in range(shape[0])]
    return [f"{base}[{i + 1},{j + 1}]" for i in range(shape[0]) for j in range(shape[1])]


OUT_SHAPES = dict(grip_M=(6, 6), grip_W0=(6,), grip_wrench=(6,), head_r=(3,), head_v=(3,), head_R=(3, 3),
                  head_w=(3,), face_r=(3,), face_n=(3,), drag_F=(3,), drag_coef=(), drag_yaw_angle=(),
                  defl_lead=(), defl_toe=(), twist=(), tip_r=(3,), shaft_pts=(9, 3), energy_kinetic=(),
                  energy_potential=(), energy_strain=(), q_el=(24,))
GRIP_INPUTS = dict(grip_r=(3,), grip_R=(3, 3), grip_v=(3,), grip_w=(3,), grip_a=(3,), grip_alpha=(3,))


class ClubFMU:
    """The club FMU: ``ClubFMU(path, **params)`` (arrays by base name), ``grip(...)`` sets the grip
    inputs, ``step(t, h)``, ``out()`` returns every output as arrays of their shapes."""

    def __init__(self, path, **params):
        from golfsim.cosim.fmu import FMU
        self.fmu = FMU(path, "club")
        self.set_params(params)
        self._in = self.fmu.port([n for b, s in GRIP_INPUTS.items() for n in fmi_names(b, s)])
        self._out_names = [(b, s) for b, s in OUT_SHAPES.items()]
        self._out = self.fmu.port([n for b, s in self._out_names for n in fmi_names(b, s)])

    def set_params(self, params):
        vals, dims = {}, param_dims()
        for base, v in params.items():
            arr = np.asarray(v)
            if arr.ndim == 0:
                vals[base] = v.item() if hasattr(v, "item") else v
            else:
                shape = dims.get(base, arr.shape)
                if arr.size != int(np.prod(shape)):
                    raise ValueError(f"{base}: {arr.size} values for a parameter of shape {shape}")
                for n, x in zip(fmi_names(base, shape), arr.ravel()):
                    vals[n] = float(x)
        self.fmu.set(vals)

    def grip(self, r=(0, 0, 0), R=np.eye(3), v=(0, 0, 0), w=(0, 0, 0), a=(0, 0, 0), alpha=(0, 0, 0)):
        self._in.set(np.concatenate([np.ravel(np.asarray(x, float)) for x in (r, R, v, w, a, alpha)]))

    def initialize(self, t0=0.0):
        self.fmu.initialize(t0)

    def step(self, t, h):
        self.fmu.do_step(t, h)

    def out(self) -> dict[str, np.ndarray]:
        flat = self._out.get()
        res, k = {}, 0
        for base, shape in self._out_names:
            n = int(np.prod(shape)) if shape else 1
            res[base] = flat[k] if not shape else flat[k:k + n].reshape(shape).copy()
            k += n
        return res

    def free(self):
        self.fmu.free()
