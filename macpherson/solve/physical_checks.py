"""What the model computes but a real suspension cannot do: checks on a solved sweep.

A sweep's equations stay solvable well past the mechanism's reach: the bushings stretch, the
spring seats pass through each other, the wheel would have to be pulled down onto the road.
:func:`check_sweep` looks at the solved positions and names, per quantity and per side of the
design position (rebound, bump), the bad position nearest the design with its value. The
curves are kept (they are the model's honest answer up to there); the warnings say from where
they describe no real suspension (docs/modelling-choices.md):

* a coil spring's length along its design seat axis at or below zero (the seats have met or
  passed each other) or below its ``solid_length`` (the coils touch);
* the wheel load changing sign from the design's (the wheel lifts off: the road cannot pull);
* the wheel rate changing sign from the design's (the suspension snaps through: the wheel
  under a load would jump to another equilibrium);
* a joint with a URDF ``<limit lower upper>`` outside it (for the strut, the damper stroke
  ``D_slide``: the bump and rebound stops);
* the sign of the determinant of the equilibrium (KKT) matrix changing from the design's:
  the continuation has passed a dead point (toggle) of the mechanism or a loss of stability.

A design position that is already impossible (a spring at or below its solid length, a joint
outside its limit at travel 0) is a file error and refused.
"""

from __future__ import annotations

import numpy as np

from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.assembly import placements
from macpherson.solve.equilibrium import wheel_centre_height

__all__ = ["check_sweep"]

_MM = 1e3


def _first_bad(travel: np.ndarray, bad: np.ndarray) -> list[int]:
    """Per side of the design (rebound, bump): the index of the bad position nearest the
    design, if any."""
    out = []
    for side in (travel < 0.0, travel >= 0.0):
        idx = np.flatnonzero(bad & side)
        if idx.size:
            out.append(int(idx[np.argmin(np.abs(travel[idx]))]))
    return out


def _at(travel: float) -> str:
    return f"from travel {travel * _MM:+.1f} mm"


def _seat_vectors(sm: SuspensionModel, sd: SuspensionData, q: np.ndarray, kin=None) -> np.ndarray:
    """Seat A -> seat B of every spring (n, n_springs, 3) [m] at configurations ``q`` (n, nq)
    (one batched forward kinematics over the kernel's spring seats, or its result ``kin``)."""
    k = sm.kernel
    rot, tr = placements(k, sm.model, sd.data, q) if kin is None else kin

    def world(pt: np.ndarray) -> np.ndarray:
        s = k.pt_slot[pt]
        return (rot[:, s] @ k.pt_local[pt][:, :, None])[..., 0] + tr[:, s]

    return world(k.spring_b) - world(k.spring_a)


def _limited_joints(sm: SuspensionModel) -> list[tuple[str, int, float, float, str, float]]:
    """(name, idx_q, lower, upper, unit, factor) of every modelled joint with a limit."""
    out = []
    for j in sm.spec.joints:
        if j.limit is None or not sm.model.existJointName(j.name):
            continue
        jm = sm.model.joints[sm.model.getJointId(j.name)]
        if jm.nq != 1:  # a floating joint replaced by a kinematic substitute
            continue
        unit, f = ("mm", _MM) if j.type == "prismatic" else ("deg", 180.0 / np.pi)
        out.append((j.name, jm.idx_q, j.limit[0], j.limit[1], unit, f))
    return out


def _kkt_signs(
    sm: SuspensionModel, sd: SuspensionData, q: np.ndarray, lam: np.ndarray, z, rates
) -> np.ndarray:
    """Sign of det of the equilibrium (KKT) matrix at each configuration (n,), from one
    batched assembly (:func:`macpherson.solve.assembly.assemble` and
    :func:`macpherson.solve.newton.kkt_matrix`, as the sweep's Newton)."""
    from macpherson.solve.assembly import assemble, gather
    from macpherson.solve.newton import kkt_matrix

    n = q.shape[0]
    jw, rot, tr = gather(sm.kernel, sm.model, sd.data, q)
    asm = assemble(sm.kernel, jw, rot, tr, lam, np.broadcast_to(z, (n,)).astype(float), rates=rates)
    return np.linalg.slogdet(kkt_matrix(sm, asm.tangent, asm.phi_q))[0]


def check_sweep(
    sm: SuspensionModel,
    travel: np.ndarray,
    q: np.ndarray,
    lam: np.ndarray,
    wheel_rate: np.ndarray,
    *,
    design_q: np.ndarray,
    design_lam: np.ndarray,
    design_rate: float,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    data: SuspensionData | None = None,
    kkt_signs: tuple[float, np.ndarray] | None = None,
    kinematics: tuple[np.ndarray, np.ndarray] | None = None,
    design_kinematics: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[str, ...]:
    """Physically impossible positions of a solved sweep (see the module docstring).

    Args:
        sm: The model the sweep was solved on.
        travel: Positions [m] (n,); q: configurations (n, nq); lam: multipliers (n, m)
            (the last is minus the wheel load [N]); wheel_rate: (n,) [N/m].
        design_q, design_lam, design_rate: The equilibrium at travel 0 and its wheel rate
            [N/m] (the reference of every sign).
        rates: Bushing rates of a perturbed design (as for the sweep).
        data: Workspace to reuse.
        kkt_signs: Signs of det of the equilibrium matrix at the design and at each
            position ``(float, (n,))``, when the solver has them (its LU factors:
            :attr:`macpherson.solve.newton.NewtonResult.det_sign`); default: assembled here.
        kinematics: The placements of the kernel's used joints at ``q``
            (:func:`macpherson.solve.assembly.placements`), when the caller has them.
        design_kinematics: The same at ``design_q[None]`` ((1, n_used, 3, 3), (1, n_used, 3)).

    Returns:
        One warning per quantity and side naming the first bad position and the value there
        (empty when every position is possible).

    Raises:
        ModelError: the design position itself is impossible (names file, element, value and
            the valid range).
    """
    sd = sm.create_data() if data is None else data
    travel = np.asarray(travel, float)
    path = sm.spec.path
    out: list[str] = []

    # springs: length along the design seat axis (negative once the seats have passed)
    v0 = _seat_vectors(sm, sd, np.asarray(design_q, float)[None], design_kinematics)[0]
    v = _seat_vectors(sm, sd, q, kinematics)
    d0 = np.linalg.norm(v0, axis=1)
    axes = v0 / np.maximum(d0, 1e-300)[:, None]
    lengths = np.sum(v * axes, axis=-1).reshape(travel.size, len(sm.springs))
    for k, (s, spec) in enumerate(zip(sm.springs, sm.spec.springs, strict=True)):
        solid = spec.solid_length
        what = (
            f"below its solid length {solid * _MM:.1f} mm"
            if solid > 0.0
            else "at or below zero (the seats have met or passed each other)"
        )
        if d0[k] <= solid:
            raise ModelError(
                f"{path}, sus:coil_spring '{s.name}': length {d0[k] * _MM:.1f} mm at the design "
                f"position is {what}: the valid range is above {solid * _MM:.1f} mm"
            )
        for i in _first_bad(travel, lengths[:, k] <= solid):
            out.append(
                f"spring '{s.name}' length {lengths[i, k] * _MM:.1f} mm {what} {_at(travel[i])}"
            )

    # wheel load and wheel rate: their signs at the design
    load0 = -float(design_lam[-1])
    load = -lam[:, -1]
    if load0 > 0.0:
        for i in _first_bad(travel, load < 0.0):
            out.append(
                f"wheel load {load[i]:.1f} N below zero (the wheel lifts off: the road cannot "
                f"pull; design {load0:.1f} N) {_at(travel[i])}"
            )
    if design_rate > 0.0:
        for i in _first_bad(travel, wheel_rate < 0.0):
            out.append(
                f"wheel rate {wheel_rate[i] / _MM:.2f} N/mm below zero (the suspension snaps "
                f"through: a dead point or buckling; design {design_rate / _MM:.2f} N/mm) "
                f"{_at(travel[i])}"
            )

    # URDF joint limits
    for name, iq, lo, up, unit, f in _limited_joints(sm):
        rng = f"[{lo * f:+.1f}, {up * f:+.1f}] {unit}"
        v0 = float(design_q[iq])
        if not lo <= v0 <= up:
            raise ModelError(
                f"{path}, joint '{name}': {v0 * f:+.1f} {unit} at the design position is "
                f"outside its limit: the valid range is {rng}"
            )
        v = q[:, iq]
        for i in _first_bad(travel, (v < lo) | (v > up)):
            out.append(
                f"joint '{name}' at {v[i] * f:+.1f} {unit} beyond its limit {rng} {_at(travel[i])}"
            )

    # dead point / loss of stability: the sign of det(KKT) relative to the design
    if kkt_signs is not None:
        ref, signs = kkt_signs[0], np.asarray(kkt_signs[1])
    else:
        z0 = wheel_centre_height(sm, sd, sm.q0)
        signs = _kkt_signs(
            sm,
            sd,
            np.vstack([design_q[None, :], q]),
            np.vstack([design_lam[None, :], lam]),
            z0 + np.concatenate([[0.0], travel]),
            rates,
        )
        ref, signs = signs[0], signs[1:]
    for i in _first_bad(travel, signs != ref):
        out.append(
            "the equilibrium matrix's determinant changes sign from the design's (the "
            f"mechanism has passed a dead point or become unstable) {_at(travel[i])}"
        )
    return tuple(out)
