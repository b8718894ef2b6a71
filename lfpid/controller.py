"""The learnable fuzzy gain-scheduled PID (LF-PID) of Sec 3.1, plain PID, and the manual fuzzy-PID table.

Per joint i the torque is the PID law of Eq. 1 with gains scheduled by a Takagi-Sugeno system:

    K_*,i(t) = Kbar_*,i * (1 + beta * tanh(dK_*,i(x_i)))            * in {p, i, d}
    dK_*,i(x) = sum_r w_r(x) (a_*,i,r . x + b_*,i,r) / (sum_r w_r(x) + eps)
    x_i = [s_e,i e_i / e_ref,  s_de,i de_i / de_ref,  s_I,i int(e_i) / I_ref]

with w_r the product of three shared Gaussian memberships (3 per input, R = 27 rules).
Kbar = softplus(theta_K) times the joint's gain unit (below), so gains are positive and,
because |tanh| < 1 and beta < 1, bounded: Kbar (1 - beta) < K < Kbar (1 + beta).
With all consequents zero, dK = 0 exactly and the controller *is* the PID with gains Kbar.

Gain units. A 0.01 kg m^2 wrist and a 4 kg m^2 shoulder cannot share gain bounds, so every
gain in theta is dimensionless and multiplied by a per-joint unit built from the joint's
effective inertia J (M_ii at q_nom, capped at 10x the apparent inertia 1/(M^-1)_ii: see
`robots.effective_inertia`), its damping b and friction f:

    Kp = kp * (J omega_c^2 + b omega_c + f / e_ref)     stiffness that moves J, b and f at omega_c
    Ki = ki * (J omega_c^2 + b omega_c + f / e_ref) * omega_c
    Kd = kd * J omega_c                                 the plant's own damping b adds to Kd

omega_c is a closed-loop bandwidth well inside the 240 Hz discrete stability limit: kp = 1,
kd = 2 is a critically damped loop on every joint of every robot, and (Kd + b) dt / J stays
below 2 (the explicit-damping stability bound) even on a light wrist with heavy joint damping.

The parameter vector theta (dimension 330 n) is laid out as in the paper:
[Kbar (3n: p_1..p_n, i_1..i_n, d_1..d_n), s (3n: e_1, de_1, I_1, e_2, ...), c (12nR: (3, n, R, 4))]
where c[g, i, r] = (a_1, a_2, a_3, b) for gain g, joint i, rule r.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit


from .errors import LfpidError
from .rate import DT
from .timing import fastest_per_call

#: Membership functions per input and rules (Sec 3.1: M_e = M_de = M_I = 3, R = 27).
N_MF = 3
N_RULES = N_MF ** 3
#: Closed-loop reference bandwidth of the gain units (rad/s); omega_c * DT = 0.17.
OMEGA_C = 40.0
#: Maximal relative gain correction: K in (1 - BETA, 1 + BETA) * Kbar.
BETA = 0.5
#: Bounds on the fuzzy input scales (the RL update clips to the same range, Sec 3.2.2).
S_MIN, S_MAX = 0.1, 10.0
#: Error that maps to fuzzy input 1 at scale 1: rad for revolute, m for prismatic joints.
E_REF_REVOLUTE, E_REF_PRISMATIC = 0.05, 0.002
#: Velocity and integral references relative to e_ref: de_ref = 10 e_ref /s, I_ref = 0.2 e_ref s.
DE_REF_PER_E, I_REF_PER_E = 10.0, 0.2
#: Cut-off of the first-order low-pass on the derivative term (Hz); see `Controller`.
DERIVATIVE_CUTOFF_HZ = 60.0
#: Normalised gains of the default ("hand-set") PID: critically damped PD plus a slow integrator.
DEFAULT_GAINS = (1.0, 0.05, 2.0)


@dataclass(frozen=True)
class Partition:
    """Shared Gaussian membership partitions, one row per input (e, de, I), one column per MF (N, Z, P)."""

    centres: np.ndarray = field(default_factory=lambda: np.array([[-1.0, 0.0, 1.0]] * 3))
    widths: np.ndarray = field(default_factory=lambda: np.array([[0.5, 0.5, 0.5]] * 3))

    def membership(self, x: np.ndarray, dim: int) -> np.ndarray:
        """mu_m(x) for input `dim`, shape x.shape + (3,)."""
        z = (np.asarray(x)[..., None] - self.centres[dim]) / self.widths[dim]
        return np.exp(-0.5 * z * z)


PARTITION = Partition()


def param_dim(n: int) -> int:
    """D = 6n(1 + 2R) = 330n for R = 27.

    Examples
    --------
    >>> param_dim(7)
    2310
    """
    return 6 * n * (1 + 2 * N_RULES)


@dataclass
class Theta:
    """Named views of theta: raw base gains (3, n), scales (n, 3), consequents (3, n, R, 4).

    `k_raw` is theta_K of the paper: the base gains before the softplus and the gain units,
    dimensionless. The physical base gains Kbar (N m/rad ...) are `Controller.kbar`.
    """

    k_raw: np.ndarray
    s: np.ndarray
    c: np.ndarray

    @property
    def n(self) -> int:
        return self.k_raw.shape[1]

    @property
    def gains(self) -> np.ndarray:
        """The normalised base gains softplus(k_raw), (3, n): rows kp, ki, kd."""
        return softplus(self.k_raw)

    def pack(self) -> np.ndarray:
        """The flat theta (330n,) in the paper's layout (module docstring)."""
        return np.concatenate([self.k_raw.ravel(), self.s.ravel(), self.c.ravel()])

    @classmethod
    def unpack(cls, theta: np.ndarray, n: int) -> Theta:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (param_dim(n),):
            raise LfpidError(f"parameter vector has {theta.size} values, a {n}-DOF robot needs {param_dim(n)}")
        a, b = 3 * n, 6 * n
        return cls(theta[:a].reshape(3, n).copy(), theta[a:b].reshape(n, 3).copy(),
                   theta[b:].reshape(3, n, N_RULES, 4).copy())

    @classmethod
    def default(cls, n: int, gains: tuple[float, float, float] = DEFAULT_GAINS) -> Theta:
        """The hand-set PID: `gains` (normalised kp, ki, kd) on every joint, unit scales, zero consequents.

        Examples
        --------
        >>> th = Theta.default(2)
        >>> th.pack().shape, th.gains[:, 0].round(6).tolist()
        ((660,), [1.0, 0.05, 2.0])
        """
        k_raw = np.repeat(inv_softplus(np.asarray(gains, float))[:, None], n, axis=1)
        return cls(k_raw, np.ones((n, 3)), np.zeros((3, n, N_RULES, 4)))

    @classmethod
    def of_pid(cls, robot, gains: np.ndarray) -> Theta:
        """The LF-PID theta that *is* the PID with physical `gains` (3, n): unit scales, zero
        consequents (the exact reduction of the module docstring)."""
        th = cls.default(robot.n_dof)
        th.k_raw = inv_softplus(np.asarray(gains, float) / gain_units(robot))
        return th

    def with_bandwidth(self, c: float) -> Theta:
        """The same controller with its loop slowed down by c (0 < c <= 1), see `bandwidth_scaled`."""
        return Theta(inv_softplus(bandwidth_scaled(self.gains, c)), self.s, self.c)


def bandwidth_scaled(gains: np.ndarray, c: float) -> np.ndarray:
    """PID gains (3, ...) of the same loop at c times its bandwidth: (Kp, Ki, Kd) -> (c^2 Kp, c^3 Ki, c Kd).

    The back-off of Z-N's fallback and of the stability check. Scaling all three gains alike
    would not do: on an inertia the loop needs Kp Kd > J Ki, which a uniformly smaller set
    violates sooner; the bandwidth scaling keeps the loop's shape and relaxes that bound.

    Examples
    --------
    >>> bandwidth_scaled(np.array([1.0, 0.05, 2.0]), 0.5).tolist()
    [0.25, 0.00625, 1.0]
    """
    g = np.asarray(gains, float)
    return g * np.array([c ** 2, c ** 3, c]).reshape((3,) + (1,) * (g.ndim - 1))


def softplus(x: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, x)


def inv_softplus(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    return y + np.log(-np.expm1(-y))


def gain_units(robot) -> np.ndarray:
    """Per-joint gain units (3, n) for Kp, Ki, Kd in N m/rad, N m/(rad s), N m s/rad (N/m ... if prismatic)."""
    stiffness = robot.inertia * OMEGA_C ** 2 + robot.damping * OMEGA_C + robot.friction / error_ref(robot)
    return np.stack([stiffness, stiffness * OMEGA_C, robot.inertia * OMEGA_C])


def error_ref(robot) -> np.ndarray:
    """Per-joint error reference e_ref (n,): rad for revolute, m for prismatic joints."""
    return np.where(robot.revolute, E_REF_REVOLUTE, E_REF_PRISMATIC)


def input_refs(robot) -> np.ndarray:
    """(n, 3) references [e_ref, de_ref, I_ref] that map an error state to fuzzy input 1 at unit scale."""
    e = error_ref(robot)
    return np.stack([e, DE_REF_PER_E * e, I_REF_PER_E * e], axis=1)


# One explicit signature (compiling nothing else): a single cache entry that every robot shares, so
# that workers compiling at once from an empty cache write the same entry (issue 35: one
# specialisation per shape let two workers overwrite each other's under one file number).
_C1, _C2, _C3, _C4 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "float64[:, :, :, ::1]"


@njit(f"void({_C2}, {_C2}, {_C2}, {_C2}, {_C3}, {_C3}, {_C4}, {_C2}, {_C2}, {_C2}, float64, float64, float64, "
      f"boolean, {_C2}, {_C3})", cache=True, fastmath={"reassoc", "contract"})
def _step(e, de, integ, dfilt, kbar, s, cons, centres, inv_w, effort, beta, dt, alpha, fuzzy, tau, gains):
    """One control period for B robots x n joints, in place (see `Controller.step`).

    `cons` is laid out (B, n, R, 12) with [a_1, a_2, a_3, b] of Kp, Ki, Kd in a row, so the rule
    sum accumulates sum_r w_r c_r (12 values) and applies the affine map to x once:
    sum_r w_r (a_r . x + b_r) = (sum_r w_r a_r) . x + sum_r w_r b_r.
    """
    nb, n = e.shape
    mu = np.empty((3, 3))
    x = np.empty(3)
    acc = np.empty(12)
    k_out = np.empty(3)
    for b in range(nb):
        for i in range(n):
            # without the filter (alpha 1) the D term is exactly Kd de, not its rounding through the update
            d = de[b, i] if alpha == 1.0 else dfilt[b, i] + alpha * (de[b, i] - dfilt[b, i])
            dfilt[b, i] = d
            k_out[0], k_out[1], k_out[2] = kbar[b, 0, i], kbar[b, 1, i], kbar[b, 2, i]
            if fuzzy:
                x[0] = s[b, i, 0] * e[b, i]
                x[1] = s[b, i, 1] * d
                x[2] = s[b, i, 2] * integ[b, i]
                for k in range(3):
                    for m in range(3):
                        z = (x[k] - centres[k, m]) * inv_w[k, m]
                        mu[k, m] = math.exp(-0.5 * z * z)
                acc[:] = 0.0
                wsum = 0.0
                table = cons[b, i]
                r = 0
                for m0 in range(3):
                    for m1 in range(3):
                        w01 = mu[0, m0] * mu[1, m1]
                        for m2 in range(3):
                            w = w01 * mu[2, m2]
                            wsum += w
                            for k in range(12):
                                acc[k] += w * table[r, k]
                            r += 1
                inv = 1.0 / (wsum + 1e-9)
                for g in range(3):
                    dk = (acc[4 * g] * x[0] + acc[4 * g + 1] * x[1] + acc[4 * g + 2] * x[2] + acc[4 * g + 3]) * inv
                    k_out[g] = k_out[g] * (1.0 + beta * math.tanh(dk))
            kp, ki, kd = k_out[0], k_out[1], k_out[2]
            u = kp * e[b, i] + ki * integ[b, i] + kd * d
            lim = effort[b, i]
            sat = min(max(u, -lim), lim)
            tau[b, i] = sat
            gains[b, 0, i] = kp
            gains[b, 1, i] = ki
            gains[b, 2, i] = kd
            # Anti-windup by conditional integration: stop integrating while the actuator saturates
            # in the direction the error would push it, and keep |Ki * I| within the effort limit.
            if not (sat != u and e[b, i] * u > 0.0):
                integ[b, i] += e[b, i] * dt
            if ki > 0.0:
                cap = lim / ki
                integ[b, i] = min(max(integ[b, i], -cap), cap)


class Controller:
    """PID or LF-PID for a batch of B robots with n joints each, vectorised and compiled.

    Gains are physical (N m/rad ...). The derivative acts on de = qd_ref - qd (measured velocity,
    so no derivative kick on reference steps) through a first-order low-pass at
    `DERIVATIVE_CUTOFF_HZ`; the integrator uses conditional integration (anti-windup) and is
    bounded so that Ki*I never exceeds the effort limit; the torque is saturated at the effort limit.
    """

    def __init__(self, kbar: np.ndarray, effort: np.ndarray, scales: np.ndarray | None = None,
                 consequents: np.ndarray | None = None, partition: Partition = PARTITION,
                 beta: float = BETA, derivative_cutoff_hz: float | None = DERIVATIVE_CUTOFF_HZ, dt: float = DT):
        kbar = np.asarray(kbar, float)
        self.single = kbar.ndim == 2
        # copies, C-contiguous and writeable: the one layout `_step` is compiled for
        self.kbar = np.array(kbar[None] if self.single else kbar, float, order="C")
        nb, _, n = self.kbar.shape
        self.effort = np.array(np.broadcast_to(effort, (nb, n)), dtype=float, order="C")
        self.fuzzy = consequents is not None
        shp_s, shp_c = (nb, n, 3), (nb, 3, n, N_RULES, 4)
        self.scales = np.array(np.broadcast_to(scales if scales is not None else 1.0, shp_s), float, order="C")
        self.cons = np.array(np.broadcast_to(consequents if self.fuzzy else 0.0, shp_c), float, order="C")
        # kernel layout (B, n, R, 12): the 12 coefficients of a rule contiguous
        self._table = np.ascontiguousarray(self.cons.transpose(0, 2, 3, 1, 4).reshape(nb, n, N_RULES, 12))
        self.centres = np.array(partition.centres, float, order="C")
        self.inv_w = np.array(1.0 / partition.widths, float, order="C")
        self.beta = float(beta)
        self.dt = float(dt)      #: the control period (s) the integral and the derivative filter run at
        self.alpha = 1.0 if not derivative_cutoff_hz else dt / (dt + 1.0 / (2 * math.pi * derivative_cutoff_hz))
        self.gains = np.zeros((nb, 3, n))
        self.tau = np.zeros((nb, n))
        self.reset()

    @property
    def n(self) -> int:
        return self.kbar.shape[2]

    def reset(self) -> None:
        """Zero the integrator and derivative-filter states."""
        nb, _, n = self.kbar.shape
        self.integ = np.zeros((nb, n))
        self.dfilt = np.zeros((nb, n))

    def step(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Torques (n,) or (B, n) for errors e = q_ref - q and de = qd_ref - qd; advances the state by one period."""
        e2 = np.ascontiguousarray(e, float).reshape(self.integ.shape)
        de2 = np.ascontiguousarray(de, float).reshape(self.integ.shape)
        return self.step_into(e2, de2)

    def step_into(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """`step` for C-contiguous float arrays already shaped (B, n): the rollout's fast path."""
        _step(e, de, self.integ, self.dfilt, self.kbar, self.scales, self._table, self.centres, self.inv_w,
              self.effort, self.beta, self.dt, self.alpha, self.fuzzy, self.tau, self.gains)
        return self.tau[0] if self.single else self.tau

    def current_gains(self) -> np.ndarray:
        """Gains (3, n) or (B, 3, n) used at the last step: rows Kp, Ki, Kd."""
        return self.gains[0] if self.single else self.gains

    # ---- constructors -----------------------------------------------------------------------
    @classmethod
    def pid(cls, robot, gains=DEFAULT_GAINS, **kw) -> Controller:
        """Plain PID with normalised gains (3,) or (3, n), scaled by the robot's gain units, at its rate."""
        g = np.broadcast_to(np.asarray(gains, float).reshape(3, -1), (3, robot.n_dof))
        return cls(g * gain_units(robot), robot.effort, **{"dt": robot.rate.dt, **kw})

    @classmethod
    def lfpid(cls, robot, theta: np.ndarray | Theta, kbar: np.ndarray | None = None,
              effort: np.ndarray | None = None, **kw) -> Controller:
        """LF-PID for `robot` from theta (330n,) or its named views.

        `kbar` (3, n), if given, replaces theta's base gains softplus(k_raw) x gain units: the
        released setting's shared raw gains, scheduled by theta's scales and rules. `effort` (n,)
        replaces the URDF's force limits (`Setting.effort`)."""
        th = theta if isinstance(theta, Theta) else Theta.unpack(theta, robot.n_dof)
        if th.n != robot.n_dof:
            raise LfpidError(f"parameters are for a {th.n}-DOF robot, {robot.name} has {robot.n_dof}")
        check_finite(th.pack())
        if kbar is None:
            kbar = softplus(th.k_raw) * gain_units(robot)
        elif np.shape(kbar) != (3, robot.n_dof) or not np.all(np.isfinite(kbar)) or np.any(np.asarray(kbar) < 0):
            raise LfpidError(f"base gains must be finite, non-negative and of shape (3, {robot.n_dof})")
        scales = np.clip(th.s, S_MIN, S_MAX) / input_refs(robot)
        return cls(np.array(kbar, float), robot.effort if effort is None else effort, scales=scales,
                   consequents=th.c, **{"dt": robot.rate.dt, **kw})


def step_latency_us(ctl: Controller, calls: int = 2000, blocks: int = 7, seed: int = 0) -> float:
    """Microseconds per control step of `ctl` through the path the rollout uses (`step_into`), on
    random errors of its joint count: the fastest of `blocks` timed blocks of `calls`, as `timeit`
    advises (`timing.fastest_per_call`)."""
    rng = np.random.default_rng(seed)
    e, de = rng.normal(0, 0.05, (1, ctl.n)), rng.normal(0, 0.5, (1, ctl.n))
    seconds = fastest_per_call(lambda: ctl.step_into(e, de), calls, blocks)
    ctl.reset()
    return seconds * 1e6


def check_finite(theta: np.ndarray) -> None:
    if not np.all(np.isfinite(theta)):
        raise LfpidError(f"parameter vector holds {int(np.sum(~np.isfinite(theta)))} NaN or infinite values")


def manual_fuzzy_theta(n: int, gains: tuple[float, float, float] = DEFAULT_GAINS) -> Theta:
    """The textbook fuzzy-PID rule table as zero-order TS consequents ("manual fuzzy-PID" baseline).

    Classical self-tuning fuzzy-PID rules over (|e|, |de|, |I|) with labels N, Z, P:
    large |e| -> raise Kp, lower Ki (avoid wind-up), lower Kd (fast response);
    small |e| -> lower Kp, raise Ki (remove offset), raise Kd (damp the approach);
    large |de| -> raise Kd; large |I| -> lower Ki. Values are in units of the tanh argument.
    """
    th = Theta.default(n, gains)
    r = 0
    for m0 in range(3):
        for m1 in range(3):
            for m2 in range(3):
                big_e, big_de, big_i = m0 != 1, m1 != 1, m2 != 1
                dkp = 0.8 if big_e else -0.4
                dki = (-0.8 if big_e else 0.5) - (0.4 if big_i else 0.0)
                dkd = (-0.4 if big_e else 0.4) + (0.6 if big_de else 0.0)
                th.c[:, :, r, 3] = np.array([dkp, dki, dkd])[:, None]
                r += 1
    return th
