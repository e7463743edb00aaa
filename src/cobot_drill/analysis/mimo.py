"""K(s) = J diag(T_i) J† (paper eq. VKVref; a physical arm: J T J†, T coupled) and the Cartesian
admittance loop around its translational block (docs/analysis.md, "K(s) and the MIMO loop")."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping, Sequence

import control
import numpy as np
import scipy.linalg

from cobot_drill import lti
from cobot_drill.analysis import arm_model as am
from cobot_drill.analysis import loop as lp
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, butterworth_analog, check_pair, first_stable_b
from cobot_drill.analysis.plant import paper_joint_tf_coefficients
from cobot_drill.analysis.sampled import sampled_force_path
from cobot_drill.analysis.settings import FilterSettings, Sampling
from cobot_drill.control.admittance import AdmittancePair, CartesianPair
from cobot_drill.control.spec import ControllerSpec

__all__ = [
    "AXES", "PAPER_STAND_INS", "TANGENTIAL_STIFFNESS_N_PER_M", "Admittance3", "ArmTerms3",
    "CartesianPlant", "Environment3", "MimoLoop", "PhysicalCartesianPlant", "paper_joints",
]  # fmt: skip

AXES = ("x", "y", "z")
#: Joints the paper did not identify → the identified joint of the same drive whose T_i they take
#: (iiwa 7 R800 rated torques 176/176/110/110/110/40/40 N·m; an assumption, docs/analysis.md).
PAPER_STAND_INS: Mapping[int, int] = {1: 2, 3: 4, 5: 4, 7: 6}
#: The board's tangential stiffness beyond the hand's [N/m] (an assumption: the bit sliding under
#: Coulomb friction adds none, dF/dv = 0; docs/analysis.md).
TANGENTIAL_STIFFNESS_N_PER_M = 0.0

JointTFs = Mapping[int, tuple[tuple[float, ...], tuple[float, ...]]]


def paper_joints(
    n: int = 7, stand_ins: Mapping[int, int] | None = None
) -> tuple[dict[int, tuple[tuple[float, ...], tuple[float, ...]]], dict[int, str]]:
    """(T_i per joint, the source of each) of the paper's T_2, T_4, T_6 and ``stand_ins``."""
    paper = paper_joint_tf_coefficients()
    stand_ins = dict(PAPER_STAND_INS if stand_ins is None else stand_ins)
    tfs, sources = {}, {}
    for j in range(1, n + 1):
        if j in paper:
            tfs[j], sources[j] = paper[j], "paper"
        elif stand_ins.get(j) in paper:
            tfs[j] = paper[stand_ins[j]]
            sources[j] = f"assumed: the paper's T_{stand_ins[j]} (nearest joint, same drive)"
        else:
            raise AnalysisError(f"joint {j}: no T_i (the paper identified {sorted(paper)}; "
                                f"stand_ins give {dict(stand_ins)})")  # fmt: skip
    return tfs, sources


class _JacobianTerms:
    """J† and the k_i of a plant with a 6×n Jacobian ``J``."""

    J: np.ndarray

    @functools.cached_property
    def J_pinv(self) -> np.ndarray:
        """J† (n×6), the Moore-Penrose pseudo-inverse."""
        return np.linalg.pinv(self.J)

    def weights(self, row: int = 0, col: int = 0) -> np.ndarray:
        """k_i = J[row, i] J†[i, col] of entry (row, col) (the paper's k_i: (0, 0))."""
        return self.J[row] * self.J_pinv[:, col]

    def ss(self, diagonal_only: bool = False) -> control.StateSpace:
        """K = J T J† (6×6 StateSpace); ``diagonal_only``: its off-diagonal entries dropped."""
        return self._k(range(6), diagonal_only)

    def translational(self, diagonal_only: bool = False) -> control.StateSpace:
        """The 3×3 block v_ref (linear) → v (linear) of K, orientation references zero."""
        return self._k(range(3), diagonal_only)

    def _k(self, rows: Sequence[int], diagonal_only: bool) -> control.StateSpace:
        t, Jp, J = self._joint_ss, self.J_pinv, self.J  # type: ignore[attr-defined]
        blocks = [[r] for r in rows] if diagonal_only else [list(rows)]
        parts = [
            control.ss(t.A, t.B @ Jp[:, r], J[r] @ t.C, J[r] @ t.D @ Jp[:, r], t.dt) for r in blocks
        ]
        return control.append(*parts) if diagonal_only else parts[0]


@dataclasses.dataclass(frozen=True, eq=False)
class CartesianPlant(_JacobianTerms):
    """K(s) = J diag(T_i) J† at one pose: ``J`` the 6×n Jacobian of ``site`` (linear rows first,
    base-aligned axes), ``joints`` every joint's T_i = (num, den) in s, ``sources`` per joint."""

    J: np.ndarray
    joints: JointTFs
    sources: Mapping[int, str] = dataclasses.field(default_factory=dict)
    site: str = ""
    q: np.ndarray | None = None

    def __post_init__(self) -> None:
        J = np.array(self.J, dtype=float)
        if J.ndim != 2 or J.shape[0] != 6 or not np.all(np.isfinite(J)):
            raise AnalysisError(f"J must be a finite 6×n Jacobian, got shape {J.shape}")
        if sorted(self.joints) != list(range(1, J.shape[1] + 1)):
            raise AnalysisError(f"joints {sorted(self.joints)} must be 1..{J.shape[1]} (one T_i "
                                "per column of J)")  # fmt: skip
        J.setflags(write=False)
        object.__setattr__(self, "J", J)

    @functools.cached_property
    def _joint_ss(self) -> control.StateSpace:
        return control.append(*(control.ss(lti.tf(*self.joints[j])) for j in sorted(self.joints)))

    def freqresp(self, f_hz: np.ndarray | float) -> np.ndarray:
        """K(j2πf), shape (..., 6, 6), from each T_i's response (:func:`lti.freqresp`)."""
        f = np.asarray(f_hz, dtype=float)
        t = np.stack([lti.freqresp(lti.tf(*self.joints[j]), f) for j in sorted(self.joints)], -1)
        return np.einsum("ai,...i,ib->...ab", self.J, t, self.J_pinv)

    def record(self) -> dict:
        """The JSON record: site, pose, J, the T_i and their sources."""
        return {"site": self.site, "q_rad": None if self.q is None else list(map(float, self.q)),
                "jacobian": self.J.tolist(),
                "joints": {str(j): {"num": list(n), "den": list(d),
                                    "source": self.sources.get(j, "")}
                           for j, (n, d) in sorted(self.joints.items())}}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Environment3:
    """The hand (isotropic) and the board as 3×3 impedances: along ``normal`` (base frame) the
    hand's k_h = min(k_hand, k_eq), the board's k_eq − k_h; tangential k_h + ``tangential``."""

    normal: tuple[float, float, float] = (1.0, 0.0, 0.0)
    k_hand_n_per_m: float = 401.0
    tangential_n_per_m: float = TANGENTIAL_STIFFNESS_N_PER_M
    contact_stiffness_n_per_m: float = math.inf
    env_mass_kg: float = 0.0

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
            raise AnalysisError(f"normal {self.normal!r} must be a non-zero 3-vector")
        object.__setattr__(self, "normal", tuple(float(x) for x in n / np.linalg.norm(n)))
        for name in ("k_hand_n_per_m", "tangential_n_per_m", "env_mass_kg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise AnalysisError(f"{name} = {v!r} must be finite and >= 0")
        if not self.contact_stiffness_n_per_m > 0:
            raise AnalysisError("contact_stiffness_n_per_m must be > 0 (inf: rigid)")

    def parts(self, corner: Corner, k_eq: float) -> tuple[np.ndarray, ...]:
        """(K_board normal, tangential, K_hand [N/m], B_hand [N·s/m], M_board [kg]), 3×3 base
        frame (no hand mass)."""
        k_h = min(self.k_hand_n_per_m, k_eq)
        k_b = k_eq - k_h  # the board's share, in series with the contact
        k_c = self.contact_stiffness_n_per_m
        if k_b > 0 and math.isfinite(k_c):
            k_b = k_b * k_c / (k_b + k_c)
        m_env = self.env_mass_kg if k_eq > k_h else 0.0
        nn, eye = np.outer(self.normal, self.normal), np.eye(3)
        K_tan = self.tangential_n_per_m * (eye - nn)
        return k_b * nn, K_tan, k_h * eye, corner.b_eq * eye, m_env * nn

    def matrices(self, corner: Corner, k_eq: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M_e [kg], B_e [N·s/m], K_e [N/m]), 3×3 base frame, of the hand and the board."""
        Kn, Ks, Kh, Bh, Me = self.parts(corner, k_eq)
        return corner.m_eq * np.eye(3) + Me, Bh, Kh + Kn + Ks  # summed in this order


@dataclasses.dataclass(frozen=True, eq=False)
class ArmTerms3:
    """What the simulated robot adds (the 3-D :class:`~cobot_drill.analysis.loop.LoopTerms`):
    ``m_tool_kg`` beyond the sensor, the JPC-held arm's compliance C(s) = c/(s² + kd s + kp)
    with ``mobility`` c = (J M⁻¹ Jᵀ) translational [1/kg] (None: rigid)."""

    m_tool_kg: float = 0.0
    mobility: np.ndarray | None = None
    kp: float = 0.0
    kd: float = 0.0

    def __post_init__(self) -> None:
        if self.mobility is not None:
            c = np.array(self.mobility, dtype=float)
            if c.shape != (3, 3) or not np.all(np.linalg.eigvalsh(0.5 * (c + c.T)) > 0):
                raise AnalysisError("mobility must be a symmetric positive definite 3×3")
            if not (self.kp > 0 and self.kd > 0):
                raise AnalysisError("the compliance needs the servo's kp, kd > 0")
            object.__setattr__(self, "mobility", c)

    def diagonal(self) -> ArmTerms3:
        """The same terms with the compliance's off-diagonal entries dropped."""
        if self.mobility is None:
            return self
        return dataclasses.replace(self, mobility=np.diag(np.diag(self.mobility)))


RIGID = ArmTerms3()


@dataclasses.dataclass(frozen=True)
class Admittance3:
    """Y = (M s + B)⁻¹ in the task frame ``R`` (columns: task axes in the base frame), M [kg]
    and B [N·s/m] symmetric 3×3 (positive definite on the free axes); ``held`` axes are not
    admittance-controlled (v_ref = 0 along them)."""

    M: tuple[tuple[float, ...], ...]
    B: tuple[tuple[float, ...], ...]
    held: tuple[bool, bool, bool] = (False, False, False)
    R: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def __post_init__(self) -> None:
        M, B, R = (np.asarray(x, dtype=float) for x in (self.M, self.B, self.R))
        for name, a in (("M", M), ("B", B), ("R", R)):
            if a.shape != (3, 3) or not np.all(np.isfinite(a)):
                raise AnalysisError(f"{name} must be a finite 3×3")
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
            raise AnalysisError("R must be orthonormal")
        if all(self.held):
            raise AnalysisError("every axis held: no admittance left")
        free = [i for i in range(3) if not self.held[i]]
        for name, a in (("M", M), ("B", B)):
            f = a[np.ix_(free, free)]
            if not np.allclose(f, f.T) or not np.all(np.linalg.eigvalsh(f) > 0):
                raise AnalysisError(f"{name} on the free axes must be symmetric positive definite")

    @classmethod
    def axis(cls, axis: int, m: float, b: float, R: np.ndarray | None = None) -> Admittance3:
        """(m, b) along task axis ``axis``, the other two held stiff."""
        d = np.zeros(3)
        d[axis] = 1.0
        held = tuple(bool(i != axis) for i in range(3))
        return cls(_t(np.diag(d * m + (1 - d))), _t(np.diag(d * b + (1 - d))), held,  # type: ignore[arg-type]
                   _t(np.eye(3) if R is None else R))  # fmt: skip

    @classmethod
    def direction(cls, u: Sequence[float], m: float, b: float) -> Admittance3:
        """(m, b) along the unit direction ``u`` (base frame), the orthogonal plane held."""
        u = np.asarray(u, dtype=float)
        u = u / np.linalg.norm(u)
        q, _ = np.linalg.qr(np.column_stack([u, np.eye(3)]))
        R = q[:, :3] * np.sign(q[:, 0] @ u)
        return cls.axis(0, m, b, R)

    @classmethod
    def isotropic(cls, m: float, b: float) -> Admittance3:
        """M = m I, B = b I on every axis (hand guiding)."""
        return cls(_t(m * np.eye(3)), _t(b * np.eye(3)))

    def modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(W (3, r), m_i, b_i): Y = Σ_i w_i w_iᵀ/(m_i s + b_i) over the r free modes (diagonal
        M, B: the task axes; full: generalised eigenvectors, Wᵀ M W = I)."""
        M, B, R = (np.asarray(x, dtype=float) for x in (self.M, self.B, self.R))
        free = [i for i in range(3) if not self.held[i]]
        Mf, Bf = M[np.ix_(free, free)], B[np.ix_(free, free)]
        Rf = R[:, free]
        if not (np.any(Mf - np.diag(np.diag(Mf))) or np.any(Bf - np.diag(np.diag(Bf)))):
            return Rf, np.diag(Mf).copy(), np.diag(Bf).copy()
        lam, V = scipy.linalg.eigh(Bf, Mf)
        return Rf @ V, np.ones(len(free)), lam


def _t(a: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(a))


def force_path(
    K: control.StateSpace, env: tuple[np.ndarray, np.ndarray, np.ndarray], arm: ArmTerms3
) -> tuple[np.ndarray, ...]:
    """(A, B, B1, C, D, E): ẋ = A x + B u + B1 u̇, Z u = −F_int = C x + D u + E u̇ of the reference
    u (3), docs/analysis.md's Z_c in 3-D: x = K u + δ, c⁻¹(δ̈ + kd δ̇ + kp δ) = −F_env."""
    A_k, B_k, C_k, D_k = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    if np.any(D_k != 0):
        raise AnalysisError("K must be strictly proper (every T_i is)")
    Me, Be, Ke = env
    Ms = Me + arm.m_tool_kg * np.eye(3)
    nk = A_k.shape[0]
    # Rows over [ξ, δ, δ̇ | u | u̇] of the tip's position, velocity and K's acceleration.
    nd = 0 if arm.mobility is None else 6
    N = nk + nd
    z3, e3 = np.zeros((3, 3)), np.eye(3)

    def rows(xi, d, dd, u, ud):
        parts = [xi] + ([d, dd] if nd else [])
        return np.hstack(parts), u, ud

    pos = rows(C_k, e3, z3, z3, z3)
    vel = rows(C_k @ A_k, z3, e3, C_k @ B_k, z3)
    acc_k = rows(C_k @ A_k @ A_k, z3, z3, C_k @ A_k @ B_k, C_k @ B_k)
    A = np.zeros((N, N))
    A[:nk, :nk] = A_k
    B = np.zeros((N, 3))
    B[:nk] = B_k
    B1 = np.zeros((N, 3))
    if nd:
        lam = np.linalg.inv(arm.mobility)
        Winv = np.linalg.inv(lam + Me)
        # δ̈ = W⁻¹[−M_e ẍ_K − B_e ẋ − K_e x − Λ (kd δ̇ + kp δ)]
        spring = (np.hstack([np.zeros((3, nk)), arm.kp * lam, arm.kd * lam]), z3, z3)
        ddd = tuple(-Winv @ (Me @ a + Be @ v + Ke @ p + s)
                    for a, v, p, s in zip(acc_k, vel, pos, spring, strict=True))  # fmt: skip
        A[nk : nk + 3, nk + 3 :] = e3
        A[nk + 3 :], B[nk + 3 :], B1[nk + 3 :] = ddd
        acc = tuple(a + d for a, d in zip(acc_k, ddd, strict=True))
    else:
        acc = acc_k
    C, D, E = (Ms @ a + Be @ v + Ke @ p for a, v, p in zip(acc, vel, pos, strict=True))
    return A, B, B1, C, D, E


@dataclasses.dataclass(frozen=True, eq=False)
class MimoLoop:
    """The Cartesian admittance loop (docs/analysis.md) over corners and normal stiffnesses;
    ``diagonal_only``: K's and the compliance's off-diagonal entries dropped; ``body``: the
    multibody arm the hand and board load, in place of K with ``arm``'s terms."""

    plant: CartesianPlant | PhysicalCartesianPlant
    env: Environment3 = dataclasses.field(default_factory=Environment3)
    filt: FilterSettings | None = None
    sampling: Sampling | None = None
    arm: ArmTerms3 = RIGID
    diagonal_only: bool = False
    label: str = ""
    body: PhysicalCartesianPlant | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "filt", self.filt or FilterSettings.of())
        object.__setattr__(self, "_cache", {})

    @property
    def multibody(self) -> PhysicalCartesianPlant | None:
        """The multibody arm of the force path (None: K with ``arm``'s terms)."""
        return self.plant if isinstance(self.plant, PhysicalCartesianPlant) else self.body

    def uncoupled(self) -> MimoLoop:
        """This loop with K's and the compliance's off-diagonal entries dropped."""
        return dataclasses.replace(self, diagonal_only=True, arm=self.arm.diagonal(),
                                   label=f"{self.label} (diagonal K)")  # fmt: skip

    def force_path(self, corner: Corner, k_eq: float) -> tuple[np.ndarray, ...]:
        """:func:`force_path` (multibody: its own) at a corner and normal stiffness k_eq [N/m]."""
        if self.multibody is not None:
            return self.multibody.force_path(self.env, corner, k_eq, self.diagonal_only)
        K = self.plant.translational(self.diagonal_only)
        return force_path(K, self.env.matrices(corner, k_eq), self.arm)

    def plant_system(self, corner: Corner, k_eq: float) -> control.StateSpace:
        """Z: [u; u̇] (6) → −F_int (3), sampled x_ref,k (3) → −F_int,k (3) (read a sample later);
        cached per corner and k_eq."""
        key = (corner, float(k_eq))
        cache = self._cache  # type: ignore[attr-defined]
        if key not in cache:
            s = self.sampling
            if s is not None and self.multibody is not None:
                Ad, Bd, Cd, Dd = self.multibody.sampled_path(self.env, corner, k_eq, s,
                                                             self.diagonal_only)  # fmt: skip
            else:
                A, B, B1, C, D, E = self.force_path(corner, k_eq)
                if s is None:
                    cache[key] = control.ss(A, np.hstack([B, B1]), C, np.hstack([D, E]))
                    return cache[key]
                Ad, Bd, Cd, Dd = sampled_force_path(A, B, C, D, E, s, B1=B1)
            unit = control.ss(np.zeros((3, 3)), np.eye(3), np.eye(3), np.zeros((3, 3)), s.dt_s)
            cache[key] = unit * control.ss(Ad, Bd, Cd, Dd, s.dt_s)
        return cache[key]

    def controller(self, adm: Admittance3) -> control.StateSpace:
        """F_int (3) → [x_ref; v_ref] (6) (sampled: x_ref (3)): per free mode H, delay, Y, I."""
        W, ms, bs = adm.modes()
        filt, s = self.filt, self.sampling
        assert filt is not None
        chains = []
        for m, b in zip(ms, bs, strict=True):
            check_pair(m, b)
            if s is None:
                h = control.ss(lti.tf(*butterworth_analog(filt.fc_hz, filt.order)))
                y = control.ss(lti.tf([1.0], [m, b]))
                integ = control.ss([[0.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]])
                chains.append(integ * y * h)
                continue
            h, y, delay, integ = lp.sampled_controller(filt, s, m, b)
            chains.append(integ * y * delay * h)
        c = control.append(*chains)
        if s is None:  # outputs per mode [x_i, v_i] → [x_ref (3); v_ref (3)]
            out = np.zeros((6, 2 * len(chains)))
            out[:3, 0::2], out[3:, 1::2] = W, W
        else:
            out = W
        return control.ss(c.A, c.B @ W.T, out @ c.C, out @ c.D @ W.T, c.dt)

    def closed_loop(self, adm: Admittance3, corner: Corner, k_eq: float) -> control.StateSpace:
        """F_h → x_ref (continuous: and v_ref), the controller fed back through Z (F_int = F_h −
        Z x_ref)."""
        return control.feedback(self.controller(adm), self.plant_system(corner, k_eq))

    def poles(self, adm: Admittance3, corner: Corner, k_eq: float) -> np.ndarray:
        """Closed-loop poles [rad/s] (sampled: s = ln(z)/T, the buffers' z = 0 dropped)."""
        p = self.closed_loop(adm, corner, k_eq).poles()
        if self.sampling is None:
            return p
        p = p[np.abs(p) > 1e-12]
        return np.log(p.astype(complex)) / self.sampling.dt_s

    def stable(self, adm: Admittance3, corner: Corner, k_eq: float) -> bool:
        """Every closed-loop pole in the open left half plane (|z| < 1 sampled)."""
        p = self.closed_loop(adm, corner, k_eq).poles()
        return bool(np.all(p.real < 0) if self.sampling is None else np.all(np.abs(p) < 1.0))

    def lowest_stable_b(
        self, admittance: Callable[[float, float], Admittance3], m: float,
        corners: Sequence[Corner], k_eqs: Sequence[float], b_max: float = 5000.0,
        n: int = 200, tol: float = 1e-3,
    ) -> float | None:  # fmt: skip
        """Lowest b [N·s/m] of admittance(m, b) stable at every corner and k_eq (first_stable_b)."""
        check_pair(m, b_max)
        pts = [(c, float(k)) for k in k_eqs for c in corners]
        if not pts:
            raise AnalysisError("corners and k_eqs must give at least one box point")

        def ok(b: float) -> bool:
            adm = admittance(m, b)
            return all(self.stable(adm, c, k) for c, k in pts)

        return first_stable_b(ok, b_max, n, tol)


# --- the physical arm: elastic joints under the LBR-class joint controller -------------------
@dataclasses.dataclass(frozen=True, eq=False)
class PhysicalCartesianPlant(_JacobianTerms):
    """K = J T J†, T(z) the coupled commanded → reported joints per JPC tick of the free ``arm``
    (docs/analysis.md, "The physical arm"), which the hand and board load in the loop; ``sensed``
    (3, n) Σ m_b J_b beyond the sensor; ``contact`` (3, n) where the board touches (None: tip)."""

    arm: am.ArmModel
    sensed: np.ndarray
    sources: Mapping[int, str] = dataclasses.field(default_factory=dict)
    site: str = ""
    q: np.ndarray | None = None
    contact: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.arm.ctrl is None and self.arm.jpc_map is None:
            raise AnalysisError("PhysicalCartesianPlant needs an ArmModel with the JPC's law "
                                "(joints and ctrl, or the ideal joints' jpc_map)")  # fmt: skip
        object.__setattr__(self, "sensed", am._arr(self.sensed, (3, self.arm.n), "sensed"))
        if self.contact is not None:
            object.__setattr__(self, "contact", am._arr(self.contact, (3, self.arm.n), "contact"))

    @property
    def J_board(self) -> np.ndarray:
        """(3, n): the linear Jacobian where the board touches (``contact``, None: the tip), its
        springs and its face's mass acting there."""
        return self.arm.J_tip[:3] if self.contact is None else self.contact

    @property
    def J(self) -> np.ndarray:  # type: ignore[override]
        """The tip's 6×n Jacobian."""
        return self.arm.J_tip

    @functools.cached_property
    def _joint_ss(self) -> control.StateSpace:
        """T(z): joint references → reported joints (links) per JPC tick, hand and board free."""
        arm, n = self.arm, self.arm.n
        free = Environment3(k_hand_n_per_m=0.0, env_mass_kg=0.0)
        S, U, _, _ = self._ticks(free, Corner(0.0, 0.0), 0.0, None)
        nc = arm.tick_law[1]
        Cy = np.zeros((n, S.shape[0]))
        Cy[:, nc + n : nc + 2 * n] = np.eye(n)
        return control.ss(S, U, Cy, np.zeros((n, n)), arm.substep_s * arm.substeps)

    def joint_ss(self) -> control.StateSpace:
        """T(z) (n×n), sampled at the JPC's tick, as a python-control StateSpace."""
        return self._joint_ss

    def freqresp(self, f_hz: np.ndarray | float) -> np.ndarray:
        """K(e^{j2πf T}), shape (..., 6, 6) (T the JPC's tick)."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        t = self._joint_ss
        A, B, Cm = (np.asarray(x) for x in (t.A, t.B, t.C))
        eye = np.eye(A.shape[0])
        z = np.exp(2j * np.pi * f * t.dt)
        T = np.stack([Cm @ np.linalg.solve(zk * eye - A, B) for zk in z])
        out = np.einsum("ai,fij,jb->fab", self.J, T, self.J_pinv)
        return out if np.ndim(f_hz) else out[0]

    def record(self) -> dict:
        """The JSON record: site, pose, J, per joint T_ii's static gain and source."""
        T0 = np.real(self.freqresp(0.0))
        Tjj = np.real(np.diag(np.asarray(self._joint_ss.dcgain())))
        return {"site": self.site, "q_rad": None if self.q is None else list(map(float, self.q)),
                "jacobian": self.J.tolist(), "K0_diag": np.diag(T0).tolist(),
                "model": "physical: J T(z) J†, T the arm model's commanded → reported joints "
                         "per JPC tick (dynamically coupled)", "dt_s": float(self._joint_ss.dt),
                "joints": {str(j): {"T_jj_0": float(Tjj[j - 1]), "source": self.sources.get(j, "")}
                           for j in range(1, self.arm.n + 1)}}  # fmt: skip

    def _env(
        self, env: Environment3, corner: Corner, k_eq: float, axis: int | None
    ) -> tuple[np.ndarray, ...]:
        """((M_t, K_x, C, T, S), (J_b, K_tip), (J_h, K_hand, B_hand), s3), the hand's and the board
        face's inertia in M_t; ``axis``: every 3×3 reduced to its (a, a) entry (one-axis model)."""
        Kn, Ks, Kh, Bh, Me = env.parts(corner, k_eq)
        Kt = Kn + Ks
        if axis is not None:
            P = np.zeros((3, 3))
            P[axis, axis] = 1.0
            Kt, Kh, Bh, Me = (a[axis, axis] * P for a in (Kt, Kh, Bh, Me))
        arm, n = self.arm, self.arm.n
        mats = am._physical_matrices(arm, corner, 0.0, 0.0)[:5]
        Jt, Jh = self.J_board, arm.J_hand[:3]
        mats[0][:n, :n] += Jt.T @ Me @ Jt
        s3 = self.sensed + corner.m_eq * Jh + Me @ Jt
        return mats, (Jt, Kt), (Jh, Kh, Bh), s3

    def _ticks(self, env: Environment3, corner: Corner, k_eq: float, axis: int | None):
        """:func:`cobot_drill.analysis.arm_model.tick_map` with the 3-D environment (F_int (3))."""
        mats, tip, hand, s3 = self._env(env, corner, k_eq, axis)
        return am.tick_map(self.arm, *mats, tip, hand, s3, self.arm.substeps)

    def _inputs(self, axis: int | None) -> tuple[np.ndarray, list[int]]:
        rows = [0, 1, 2] if axis is None else [axis]
        return self.J_pinv[:, rows], rows

    def _path(self, env: Environment3, corner: Corner, k_eq: float, axis: int | None):
        """(A, B, B1, C, D, E) of u → Z u = −F_int (continuous): :func:`am.continuous_plant`."""
        mats, tip, hand, s3 = self._env(env, corner, k_eq, axis)
        U, rows = self._inputs(axis)
        A, B, B1, F, D, E = am.continuous_plant(self.arm, mats, tip, hand, s3, U)
        return A, B, B1, -F[rows], -D[rows], -E[rows]

    def force_path(
        self, env: Environment3, corner: Corner, k_eq: float, diagonal_only: bool = False
    ) -> tuple[np.ndarray, ...]:
        """(A, B, B1, C, D, E) of u → Z u = −F_int (continuous); diagonal_only: per axis."""
        return _per_axis(lambda a: self._path(env, corner, k_eq, a), diagonal_only)

    def sampled_path(
        self, env: Environment3, corner: Corner, k_eq: float, sampling: Sampling,
        diagonal_only: bool = False,
    ) -> tuple[np.ndarray, ...]:  # fmt: skip
        """(Ad, Bd, Cd, Dd) of x_ref,k → −F_int,k+1, state [s, x_ref,k−1] (:meth:`_ticks`)."""
        return _per_axis(lambda a: self._sampled(env, corner, k_eq, sampling, a), diagonal_only)

    def _sampled(self, env, corner, k_eq, sampling, axis):
        S, U, Fs, Fu = self._ticks(env, corner, k_eq, axis)
        Uin, rows = self._inputs(axis)
        Az, Rp, Rn, Cm, Dp, Dn = am.sample_ticks(S, U, Fs[rows], Fu[rows], Uin, sampling)
        Ns, p = S.shape[0], len(rows)
        Ad = np.block([[Az, Rp], [np.zeros((p, Ns)), np.zeros((p, p))]])
        Bd = np.vstack([Rn, np.eye(p)])
        return Ad, Bd, -np.hstack([Cm, Dp]), -Dn


def _per_axis(path: Callable, diagonal_only: bool) -> tuple[np.ndarray, ...]:
    """path(None), or the three one-axis path(a) side by side (each matrix block diagonal)."""
    if not diagonal_only:
        return path(None)
    parts = [path(a) for a in range(3)]
    return tuple(scipy.linalg.block_diag(*(np.atleast_2d(p[i]) for p in parts))
                 for i in range(len(parts[0])))  # fmt: skip


def spec_admittance(spec: ControllerSpec, pair: AdmittancePair | CartesianPair) -> Admittance3:
    """The :class:`Admittance3` of ``spec``'s task frame (``task_axes``, ``axis_modes``) and
    ``pair``: (m, b) on every admittance-controlled axis, or a pair's M, B (held axes: 1)."""
    held = tuple(mode == "held" for mode in spec.axis_modes)
    if isinstance(pair, AdmittancePair):
        M, B = (np.diag([1.0 if h else v for h in held]) for v in (pair.m, pair.b))
    else:
        free = np.array([not h for h in held])
        keep = np.outer(free, free)
        M, B = (np.where(keep, np.asarray(a), np.diag((~free).astype(float)))
                for a in (pair.M, pair.B))  # fmt: skip
    return Admittance3(_t(M), _t(B), held, _t(np.array(spec.task_axes).T))  # type: ignore[arg-type]
